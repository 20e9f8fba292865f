//! The 3D renderer, shared by the window (through an egui paint callback) and the offscreen path
//! (tests, `--render`). [`MeshRenderer::prepare`] uploads what changed; [`MeshRenderer::paint`]
//! records the draws into a render pass whose colour/depth formats and sample count the renderer
//! was created for.

use std::sync::Arc;

use bytemuck::{Pod, Zeroable};
use glam::{Mat4, Vec3};
use wgpu::util::DeviceExt;

/// Depth format of the 3D view (the window asks eframe for a 32-bit depth buffer: this format).
pub const DEPTH_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Depth32Float;
/// Background of the 3D view (sRGB).
pub const BACKGROUND: [u8; 3] = [38, 40, 46];
/// Wireframe colour (sRGB) and opacity.
pub const WIRE_COLOR: [f32; 4] = [0.05, 0.05, 0.07, 0.55];
/// Colour (sRGB) and opacity of the ghost overlay: the original's edges drawn over the decoded mesh.
pub const GHOST_COLOR: [f32; 4] = [0.2, 0.95, 1.0, 0.7];
/// How far (in clip-space depth per w) wireframe lines are pulled towards the camera.
pub const WIRE_DEPTH_PULL: f32 = 3e-5;

/// The geometry of one frame and its colours. Identified by ids so that unchanged parts are not
/// uploaded again: `mesh_id` covers the triangles and edges, `frame_id` positions and normals,
/// `color_id` the colours.
#[derive(Clone, Debug)]
pub struct SceneFrame {
    pub mesh_id: u64,
    pub triangles: Arc<Vec<[u32; 3]>>,
    pub edges: Arc<Vec<[u32; 2]>>,
    pub frame_id: u64,
    pub positions: Arc<Vec<[f32; 3]>>,
    pub normals: Arc<Vec<[f32; 3]>>,
    pub color_id: u64,
    pub colors: Arc<Vec<[u8; 4]>>,
}

/// How to look at the scene.
#[derive(Clone, Copy, Debug)]
pub struct ViewParams {
    pub view_proj: Mat4,
    pub eye: Vec3,
    /// Direction towards the light.
    pub light_dir: Vec3,
    pub wireframe: bool,
    /// Flat shading: one normal per triangle (from the screen-space derivatives of the position)
    /// instead of the interpolated vertex normals.
    pub flat: bool,
}

impl ViewParams {
    /// The view of `camera` for a viewport of aspect `aspect`, lit by a light above and to the
    /// left of the camera that moves with it.
    pub fn from_camera(camera: &crate::camera::OrbitCamera, aspect: f32, wireframe: bool) -> ViewParams {
        let (right, up) = camera.right_up();
        let light_dir = (camera.back() * 0.85 + up * 0.4 - right * 0.25).normalize();
        ViewParams { view_proj: camera.view_proj(aspect), eye: camera.eye(), light_dir, wireframe, flat: false }
    }
}

#[repr(C)]
#[derive(Clone, Copy, Pod, Zeroable)]
struct Uniforms {
    view_proj: [[f32; 4]; 4],
    eye: [f32; 4],
    light_dir: [f32; 4],
    wire_color: [f32; 4],
    params: [f32; 4],
    background: [f32; 4],
}

struct GpuMesh {
    mesh_id: u64,
    index_buf: wgpu::Buffer,
    index_count: u32,
    edge_buf: wgpu::Buffer,
    edge_count: u32,
    vertex_count: usize,
    position_buf: wgpu::Buffer,
    normal_buf: wgpu::Buffer,
    color_buf: wgpu::Buffer,
    frame_id: Option<u64>,
    color_id: Option<u64>,
}

/// One mesh with its own uniforms: the decoded mesh, the original beside it (split view) or over
/// it (ghost). Each paint callback of a frame draws its own slots, so they must not share buffers.
struct Slot {
    uniform_buf: wgpu::Buffer,
    bind_group: wgpu::BindGroup,
    mesh: Option<GpuMesh>,
    wireframe: bool,
}

/// Pipelines and buffers of the 3D view.
pub struct MeshRenderer {
    background_pipeline: wgpu::RenderPipeline,
    mesh_pipeline: wgpu::RenderPipeline,
    wire_pipeline: wgpu::RenderPipeline,
    bind_group_layout: wgpu::BindGroupLayout,
    srgb_target: bool,
    slots: Vec<Slot>,
}

/// Slots the window uses: the main view, and the original (split view's right half, or the ghost).
pub const SLOT_MAIN: usize = 0;
pub const SLOT_ORIGINAL: usize = 1;

fn make_slot(device: &wgpu::Device, bgl: &wgpu::BindGroupLayout, srgb_target: bool) -> Slot {
    // Until the first `prepare`, the uniforms hold only the background (all `paint_background` reads).
    let initial = Uniforms { background: background_color(srgb_target), ..Zeroable::zeroed() };
    let uniform_buf =
        buffer(device, "hymesh-viewer uniforms", bytemuck::bytes_of(&initial), wgpu::BufferUsages::UNIFORM);
    let bind_group = device.create_bind_group(&wgpu::BindGroupDescriptor {
        label: Some("hymesh-viewer uniforms"),
        layout: bgl,
        entries: &[wgpu::BindGroupEntry { binding: 0, resource: uniform_buf.as_entire_binding() }],
    });
    Slot { uniform_buf, bind_group, mesh: None, wireframe: false }
}

fn buffer(device: &wgpu::Device, label: &str, contents: &[u8], usage: wgpu::BufferUsages) -> wgpu::Buffer {
    // Never zero-sized: wgpu rejects binding empty vertex buffers.
    let padded;
    let contents = if contents.is_empty() {
        padded = [0u8; 16];
        &padded[..]
    } else {
        contents
    };
    device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
        label: Some(label),
        contents,
        usage: usage | wgpu::BufferUsages::COPY_DST,
    })
}

/// [`BACKGROUND`] as the colour target stores it: linear for an sRGB format, as is otherwise.
fn background_color(srgb_target: bool) -> [f32; 4] {
    let c = BACKGROUND.map(|b| {
        let v = b as f32 / 255.0;
        if !srgb_target {
            v
        } else if v <= 0.04045 {
            v / 12.92
        } else {
            ((v + 0.055) / 1.055).powf(2.4)
        }
    });
    [c[0], c[1], c[2], 1.0]
}

impl MeshRenderer {
    /// Creates the pipelines for render passes with colour format `color_format`, depth format
    /// [`DEPTH_FORMAT`] and `samples` samples per pixel.
    pub fn new(device: &wgpu::Device, color_format: wgpu::TextureFormat, samples: u32) -> MeshRenderer {
        let module = device.create_shader_module(wgpu::ShaderModuleDescriptor {
            label: Some("hymesh-viewer mesh shader"),
            source: wgpu::ShaderSource::Wgsl(include_str!("mesh.wgsl").into()),
        });
        let bgl = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("hymesh-viewer uniforms"),
            entries: &[wgpu::BindGroupLayoutEntry {
                binding: 0,
                visibility: wgpu::ShaderStages::VERTEX | wgpu::ShaderStages::FRAGMENT,
                ty: wgpu::BindingType::Buffer {
                    ty: wgpu::BufferBindingType::Uniform,
                    has_dynamic_offset: false,
                    min_binding_size: wgpu::BufferSize::new(std::mem::size_of::<Uniforms>() as u64),
                },
                count: None,
            }],
        });
        let srgb_target = color_format.is_srgb();
        let slots = vec![make_slot(device, &bgl, srgb_target)];
        let layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
            label: Some("hymesh-viewer"),
            bind_group_layouts: &[Some(&bgl)],
            immediate_size: 0,
        });
        let vec3_layout = |loc: u32| wgpu::VertexBufferLayout {
            array_stride: 12,
            step_mode: wgpu::VertexStepMode::Vertex,
            attributes: match loc {
                0 => &[wgpu::VertexAttribute { format: wgpu::VertexFormat::Float32x3, offset: 0, shader_location: 0 }],
                _ => &[wgpu::VertexAttribute { format: wgpu::VertexFormat::Float32x3, offset: 0, shader_location: 1 }],
            },
        };
        let color_layout = wgpu::VertexBufferLayout {
            array_stride: 4,
            step_mode: wgpu::VertexStepMode::Vertex,
            attributes: &[wgpu::VertexAttribute {
                format: wgpu::VertexFormat::Unorm8x4,
                offset: 0,
                shader_location: 2,
            }],
        };
        let multisample = wgpu::MultisampleState { count: samples.max(1), mask: !0, alpha_to_coverage_enabled: false };
        let depth = |write: bool| wgpu::DepthStencilState {
            format: DEPTH_FORMAT,
            depth_write_enabled: Some(write),
            depth_compare: Some(wgpu::CompareFunction::LessEqual),
            stencil: wgpu::StencilState::default(),
            bias: wgpu::DepthBiasState::default(),
        };
        // The three pipelines differ in their entry points, vertex buffers, topology, depth test and
        // blending only.
        let pipeline = |label: &str,
                        vs: &str,
                        fs: &str,
                        buffers: &[Option<wgpu::VertexBufferLayout>],
                        topology: wgpu::PrimitiveTopology,
                        depth_stencil: wgpu::DepthStencilState,
                        blend: Option<wgpu::BlendState>| {
            device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
                label: Some(label),
                layout: Some(&layout),
                vertex: wgpu::VertexState {
                    module: &module,
                    entry_point: Some(vs),
                    compilation_options: wgpu::PipelineCompilationOptions::default(),
                    buffers,
                },
                primitive: wgpu::PrimitiveState { topology, cull_mode: None, ..Default::default() },
                depth_stencil: Some(depth_stencil),
                multisample,
                fragment: Some(wgpu::FragmentState {
                    module: &module,
                    entry_point: Some(fs),
                    compilation_options: wgpu::PipelineCompilationOptions::default(),
                    targets: &[Some(wgpu::ColorTargetState {
                        format: color_format,
                        blend,
                        write_mask: wgpu::ColorWrites::ALL,
                    })],
                }),
                multiview_mask: None,
                cache: None,
            })
        };
        use wgpu::PrimitiveTopology::{LineList, TriangleList};
        let mesh_pipeline = pipeline(
            "hymesh-viewer mesh",
            "vs_mesh",
            "fs_mesh",
            &[Some(vec3_layout(0)), Some(vec3_layout(1)), Some(color_layout)],
            TriangleList,
            depth(true),
            None,
        );
        let background_pipeline = pipeline(
            "hymesh-viewer background",
            "vs_background",
            "fs_background",
            &[],
            TriangleList,
            wgpu::DepthStencilState { depth_compare: Some(wgpu::CompareFunction::Always), ..depth(false) },
            None,
        );
        let wire_pipeline = pipeline(
            "hymesh-viewer wireframe",
            "vs_wire",
            "fs_wire",
            &[Some(vec3_layout(0))],
            LineList,
            depth(false),
            Some(wgpu::BlendState::PREMULTIPLIED_ALPHA_BLENDING),
        );
        MeshRenderer { background_pipeline, mesh_pipeline, wire_pipeline, bind_group_layout: bgl, srgb_target, slots }
    }

    /// Uploads the view and whatever of `scene` changed since the last call (slot [`SLOT_MAIN`]).
    pub fn prepare(&mut self, device: &wgpu::Device, queue: &wgpu::Queue, scene: &SceneFrame, view: &ViewParams) {
        self.prepare_slot(device, queue, SLOT_MAIN, scene, view, WIRE_COLOR);
    }

    /// Drops slot `slot`'s mesh (nothing is drawn there until the next prepare).
    pub fn clear_slot(&mut self, slot: usize) {
        if let Some(s) = self.slots.get_mut(slot) {
            s.mesh = None;
        }
    }

    /// [`MeshRenderer::prepare`] into slot `slot`, with lines of colour `wire_color`.
    pub fn prepare_slot(
        &mut self,
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        slot: usize,
        scene: &SceneFrame,
        view: &ViewParams,
        wire_color: [f32; 4],
    ) {
        while self.slots.len() <= slot {
            self.slots.push(make_slot(device, &self.bind_group_layout, self.srgb_target));
        }
        let srgb_target = self.srgb_target;
        let sl = &mut self.slots[slot];
        let u = Uniforms {
            view_proj: view.view_proj.to_cols_array_2d(),
            eye: view.eye.extend(1.0).to_array(),
            light_dir: view.light_dir.extend(0.0).to_array(),
            wire_color,
            params: [srgb_target as u32 as f32, WIRE_DEPTH_PULL, view.flat as u32 as f32, 0.0],
            background: background_color(srgb_target),
        };
        queue.write_buffer(&sl.uniform_buf, 0, bytemuck::bytes_of(&u));
        sl.wireframe = view.wireframe;

        let v = scene.positions.len();
        let consistent = scene.normals.len() == v && scene.colors.len() == v;
        if !consistent {
            sl.mesh = None;
            return;
        }
        let rebuild = sl.mesh.as_ref().is_none_or(|m| m.mesh_id != scene.mesh_id || m.vertex_count != v);
        if rebuild {
            let vb = wgpu::BufferUsages::VERTEX;
            sl.mesh = Some(GpuMesh {
                mesh_id: scene.mesh_id,
                index_buf: buffer(
                    device,
                    "hymesh-viewer triangles",
                    bytemuck::cast_slice(&scene.triangles),
                    wgpu::BufferUsages::INDEX,
                ),
                index_count: (scene.triangles.len() * 3) as u32,
                edge_buf: buffer(
                    device,
                    "hymesh-viewer edges",
                    bytemuck::cast_slice(&scene.edges),
                    wgpu::BufferUsages::INDEX,
                ),
                edge_count: (scene.edges.len() * 2) as u32,
                vertex_count: v,
                position_buf: buffer(device, "hymesh-viewer positions", bytemuck::cast_slice(&scene.positions), vb),
                normal_buf: buffer(device, "hymesh-viewer normals", bytemuck::cast_slice(&scene.normals), vb),
                color_buf: buffer(device, "hymesh-viewer colours", bytemuck::cast_slice(&scene.colors), vb),
                frame_id: Some(scene.frame_id),
                color_id: Some(scene.color_id),
            });
            return;
        }
        let m = sl.mesh.as_mut().expect("mesh present");
        if m.frame_id != Some(scene.frame_id) && v > 0 {
            queue.write_buffer(&m.position_buf, 0, bytemuck::cast_slice(&scene.positions));
            queue.write_buffer(&m.normal_buf, 0, bytemuck::cast_slice(&scene.normals));
            m.frame_id = Some(scene.frame_id);
        }
        if m.color_id != Some(scene.color_id) && v > 0 {
            queue.write_buffer(&m.color_buf, 0, bytemuck::cast_slice(&scene.colors));
            m.color_id = Some(scene.color_id);
        }
    }

    /// Fills the viewport with [`BACKGROUND`]: a constant-colour triangle, far cheaper on a software
    /// rasterizer than an egui-filled rectangle (egui shades every pixel through a texture lookup).
    pub fn paint_background(&self, pass: &mut wgpu::RenderPass<'_>) {
        pass.set_bind_group(0, &self.slots[SLOT_MAIN].bind_group, &[]);
        pass.set_pipeline(&self.background_pipeline);
        pass.draw(0..3, 0..1);
    }

    /// Records the draws of the last prepared scene (slot [`SLOT_MAIN`]).
    pub fn paint(&self, pass: &mut wgpu::RenderPass<'_>) {
        self.paint_slot(pass, SLOT_MAIN);
    }

    /// Records the draws of slot `slot`: its surface and, when asked for, its wireframe.
    pub fn paint_slot(&self, pass: &mut wgpu::RenderPass<'_>, slot: usize) {
        let Some(sl) = self.slots.get(slot) else { return };
        let Some(m) = &sl.mesh else { return };
        if m.vertex_count == 0 {
            return;
        }
        pass.set_bind_group(0, &sl.bind_group, &[]);
        pass.set_pipeline(&self.mesh_pipeline);
        pass.set_vertex_buffer(0, m.position_buf.slice(..));
        pass.set_vertex_buffer(1, m.normal_buf.slice(..));
        pass.set_vertex_buffer(2, m.color_buf.slice(..));
        pass.set_index_buffer(m.index_buf.slice(..), wgpu::IndexFormat::Uint32);
        pass.draw_indexed(0..m.index_count, 0, 0..1);
        if sl.wireframe {
            self.paint_lines(pass, slot);
        }
    }

    /// Records slot `slot`'s edges alone, in its line colour: the ghost overlay.
    pub fn paint_lines(&self, pass: &mut wgpu::RenderPass<'_>, slot: usize) {
        let Some(sl) = self.slots.get(slot) else { return };
        let Some(m) = &sl.mesh else { return };
        if m.edge_count > 0 && m.vertex_count > 0 {
            pass.set_bind_group(0, &sl.bind_group, &[]);
            pass.set_pipeline(&self.wire_pipeline);
            pass.set_vertex_buffer(0, m.position_buf.slice(..));
            pass.set_index_buffer(m.edge_buf.slice(..), wgpu::IndexFormat::Uint32);
            pass.draw_indexed(0..m.edge_count, 0, 0..1);
        }
    }
}

/// The paint callback of one of the window's 3D views: carries this frame's scene to the renderer
/// that lives in egui-wgpu's callback resources, into slot `slot`; `ghost`, when given, is drawn
/// as lines over it from its own slot.
pub struct ViewCallback {
    pub slot: usize,
    pub scene: Option<SceneFrame>,
    pub view: ViewParams,
    pub ghost: Option<(usize, SceneFrame)>,
}

impl egui_wgpu::CallbackTrait for ViewCallback {
    fn prepare(
        &self,
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        _screen: &egui_wgpu::ScreenDescriptor,
        _encoder: &mut wgpu::CommandEncoder,
        resources: &mut egui_wgpu::CallbackResources,
    ) -> Vec<wgpu::CommandBuffer> {
        if let Some(r) = resources.get_mut::<MeshRenderer>() {
            match &self.scene {
                Some(s) => r.prepare_slot(device, queue, self.slot, s, &self.view, WIRE_COLOR),
                None => r.clear_slot(self.slot),
            }
            if let Some((slot, g)) = &self.ghost {
                let view = ViewParams { wireframe: false, ..self.view };
                r.prepare_slot(device, queue, *slot, g, &view, GHOST_COLOR);
            }
        }
        Vec::new()
    }

    fn paint(
        &self,
        _info: egui::PaintCallbackInfo,
        pass: &mut wgpu::RenderPass<'static>,
        resources: &egui_wgpu::CallbackResources,
    ) {
        if let Some(r) = resources.get::<MeshRenderer>() {
            r.paint_background(pass);
            r.paint_slot(pass, self.slot);
            if let Some((slot, _)) = &self.ghost {
                r.paint_lines(pass, *slot);
            }
        }
    }
}
