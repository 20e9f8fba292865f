//! Rendering without a window: the same [`MeshRenderer`] as the app draws into an offscreen
//! texture, which is read back as RGBA8 pixels. Used by the rendering tests and `--render`.

use std::path::Path;

use crate::renderer::{MeshRenderer, SceneFrame, ViewParams, BACKGROUND, DEPTH_FORMAT, GHOST_COLOR, SLOT_ORIGINAL};

/// Colour format of offscreen targets; the window's surface is non-sRGB 8-bit too.
pub const COLOR_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Rgba8Unorm;
/// Samples per pixel, as in the window.
pub const SAMPLES: u32 = 4;

/// A wgpu device without a surface.
pub struct Headless {
    pub adapter_info: wgpu::AdapterInfo,
    pub device: wgpu::Device,
    pub queue: wgpu::Queue,
}

impl Headless {
    /// Finds an adapter (any backend; lavapipe counts) and opens a device on it.
    pub fn new() -> Result<Headless, String> {
        let instance = wgpu::Instance::new(wgpu::InstanceDescriptor::new_without_display_handle_from_env());
        let adapter = pollster::block_on(instance.request_adapter(&wgpu::RequestAdapterOptions {
            power_preference: wgpu::PowerPreference::default(),
            force_fallback_adapter: false,
            compatible_surface: None,
            apply_limit_buckets: false,
        }))
        .map_err(|e| format!("no wgpu adapter: {e}"))?;
        let adapter_info = adapter.get_info();
        let (device, queue) = pollster::block_on(adapter.request_device(&wgpu::DeviceDescriptor {
            label: Some("hymesh-viewer headless"),
            required_limits: wgpu::Limits::downlevel_defaults().using_resolution(adapter.limits()),
            ..Default::default()
        }))
        .map_err(|e| format!("adapter {} gave no device: {e}", adapter_info.name))?;
        Ok(Headless { adapter_info, device, queue })
    }
}

/// An RGBA8 image, rows top to bottom.
#[derive(Clone, Debug, PartialEq)]
pub struct Image {
    pub width: u32,
    pub height: u32,
    pub rgba: Vec<u8>,
}

impl Image {
    pub fn pixel(&self, x: u32, y: u32) -> [u8; 4] {
        let i = ((y * self.width + x) * 4) as usize;
        [self.rgba[i], self.rgba[i + 1], self.rgba[i + 2], self.rgba[i + 3]]
    }

    /// Writes the image as a PNG file.
    pub fn save_png(&self, path: &Path) -> Result<(), String> {
        let f = std::fs::File::create(path).map_err(|e| format!("{}: {e}", path.display()))?;
        let mut enc = png::Encoder::new(std::io::BufWriter::new(f), self.width, self.height);
        enc.set_color(png::ColorType::Rgba);
        enc.set_depth(png::BitDepth::Eight);
        let mut w = enc.write_header().map_err(|e| format!("{}: {e}", path.display()))?;
        w.write_image_data(&self.rgba).map_err(|e| format!("{}: {e}", path.display()))?;
        w.finish().map_err(|e| format!("{}: {e}", path.display()))
    }
}

/// Renders `scene` seen through `view` into a `width` × `height` image on the view's background.
pub fn render(h: &Headless, scene: &SceneFrame, view: &ViewParams, width: u32, height: u32) -> Image {
    render_with_ghost(h, scene, None, view, width, height)
}

/// [`render`], with `ghost`'s edges drawn over the scene in [`GHOST_COLOR`] as the window's ghost
/// comparison draws the original over the decoded mesh.
pub fn render_with_ghost(
    h: &Headless,
    scene: &SceneFrame,
    ghost: Option<&SceneFrame>,
    view: &ViewParams,
    width: u32,
    height: u32,
) -> Image {
    let (device, queue) = (&h.device, &h.queue);
    let mut renderer = MeshRenderer::new(device, COLOR_FORMAT, SAMPLES);
    renderer.prepare(device, queue, scene, view);
    if let Some(g) = ghost {
        let v = ViewParams { wireframe: false, ..*view };
        renderer.prepare_slot(device, queue, SLOT_ORIGINAL, g, &v, GHOST_COLOR);
    }
    let size = wgpu::Extent3d { width, height, depth_or_array_layers: 1 };
    let tex = |label, format, samples, usage| {
        device.create_texture(&wgpu::TextureDescriptor {
            label: Some(label),
            size,
            mip_level_count: 1,
            sample_count: samples,
            dimension: wgpu::TextureDimension::D2,
            format,
            usage,
            view_formats: &[],
        })
    };
    let resolved = tex(
        "offscreen colour",
        COLOR_FORMAT,
        1,
        wgpu::TextureUsages::RENDER_ATTACHMENT | wgpu::TextureUsages::COPY_SRC,
    );
    let msaa = tex("offscreen msaa", COLOR_FORMAT, SAMPLES, wgpu::TextureUsages::RENDER_ATTACHMENT);
    let depth = tex("offscreen depth", DEPTH_FORMAT, SAMPLES, wgpu::TextureUsages::RENDER_ATTACHMENT);
    let resolved_view = resolved.create_view(&Default::default());
    let msaa_view = msaa.create_view(&Default::default());
    let depth_view = depth.create_view(&Default::default());
    let mut encoder = device.create_command_encoder(&wgpu::CommandEncoderDescriptor { label: Some("offscreen") });
    {
        let bg = BACKGROUND.map(|c| c as f64 / 255.0);
        let mut pass = encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
            label: Some("offscreen"),
            color_attachments: &[Some(wgpu::RenderPassColorAttachment {
                view: &msaa_view,
                resolve_target: Some(&resolved_view),
                ops: wgpu::Operations {
                    load: wgpu::LoadOp::Clear(wgpu::Color { r: bg[0], g: bg[1], b: bg[2], a: 1.0 }),
                    store: wgpu::StoreOp::Store,
                },
                depth_slice: None,
            })],
            depth_stencil_attachment: Some(wgpu::RenderPassDepthStencilAttachment {
                view: &depth_view,
                depth_ops: Some(wgpu::Operations { load: wgpu::LoadOp::Clear(1.0), store: wgpu::StoreOp::Discard }),
                stencil_ops: None,
            }),
            timestamp_writes: None,
            occlusion_query_set: None,
            multiview_mask: None,
        });
        renderer.paint(&mut pass);
        if ghost.is_some() {
            renderer.paint_lines(&mut pass, SLOT_ORIGINAL);
        }
    }
    let row = width * 4;
    let padded = row.div_ceil(wgpu::COPY_BYTES_PER_ROW_ALIGNMENT) * wgpu::COPY_BYTES_PER_ROW_ALIGNMENT;
    let readback = device.create_buffer(&wgpu::BufferDescriptor {
        label: Some("offscreen readback"),
        size: (padded * height) as u64,
        usage: wgpu::BufferUsages::COPY_DST | wgpu::BufferUsages::MAP_READ,
        mapped_at_creation: false,
    });
    encoder.copy_texture_to_buffer(
        resolved.as_image_copy(),
        wgpu::TexelCopyBufferInfo {
            buffer: &readback,
            layout: wgpu::TexelCopyBufferLayout { offset: 0, bytes_per_row: Some(padded), rows_per_image: None },
        },
        size,
    );
    queue.submit([encoder.finish()]);
    let slice = readback.slice(..);
    slice.map_async(wgpu::MapMode::Read, |r| r.expect("map readback buffer"));
    device.poll(wgpu::PollType::Wait { submission_index: None, timeout: None }).expect("wait for the GPU");
    let data = slice.get_mapped_range().expect("read the mapped readback buffer");
    let mut rgba = Vec::with_capacity((row * height) as usize);
    for r in data.chunks(padded as usize) {
        rgba.extend_from_slice(&r[..row as usize]);
    }
    drop(data);
    readback.unmap();
    Image { width, height, rgba }
}
