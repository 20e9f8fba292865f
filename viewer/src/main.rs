//! hymesh-viewer: plays back `.hym` streams, with error heatmaps against the original.

use std::path::PathBuf;
use std::process::ExitCode;
use std::sync::Arc;

use clap::{Parser, ValueEnum};
use hymesh_viewer::app::{Launch, ViewerApp, DEPTH_BITS, MSAA_SAMPLES};
use hymesh_viewer::camera::OrbitCamera;
use hymesh_viewer::colormap::ColorMap;
use hymesh_viewer::offscreen::{render, Headless};
use hymesh_viewer::renderer::ViewParams;
use hymesh_viewer::scene::{frame_colors, scene_frame, ColorOptions};
use hymesh_viewer::settings::Compare;
use hymesh_viewer::stream::StreamInfo;
use hymesh_viewer::worker::DecodedFrame;

#[derive(Clone, Copy, Debug, ValueEnum)]
enum MapArg {
    Viridis,
    Turbo,
}

impl From<MapArg> for ColorMap {
    fn from(m: MapArg) -> ColorMap {
        match m {
            MapArg::Viridis => ColorMap::Viridis,
            MapArg::Turbo => ColorMap::Turbo,
        }
    }
}

#[derive(Clone, Copy, Debug, ValueEnum)]
enum CompareArg {
    Decoded,
    Original,
    Split,
    Ghost,
}

impl From<CompareArg> for Compare {
    fn from(c: CompareArg) -> Compare {
        match c {
            CompareArg::Decoded => Compare::Decoded,
            CompareArg::Original => Compare::Original,
            CompareArg::Split => Compare::Split,
            CompareArg::Ghost => Compare::Ghost,
        }
    }
}

/// Plays back hymesh `.hym` streams; with the original loaded, colours every vertex by its error.
#[derive(Parser, Debug)]
#[command(version, about)]
struct Args {
    /// The `.hym` stream to open.
    stream: Option<PathBuf>,
    /// The original animation, for the error heatmap: a `.pc2` (NAME.obj beside it), an `.obj`
    /// folder, or an `.obj`.
    #[arg(long)]
    original: Option<PathBuf>,
    /// Triangle list of a `.pc2` original when it is not NAME.obj beside it.
    #[arg(long)]
    mesh: Option<PathBuf>,
    /// Frame to start on.
    #[arg(long)]
    frame: Option<usize>,
    /// Start playing.
    #[arg(long)]
    play: bool,
    /// Draw the wireframe overlay.
    #[arg(long)]
    wireframe: bool,
    /// Highlight vertices above this fraction of T (0 to 1).
    #[arg(long, value_name = "FRACTION", value_parser = parse_fraction)]
    highlight: Option<f32>,
    /// Colour map of the heatmap.
    #[arg(long, value_enum)]
    colormap: Option<MapArg>,
    /// What the 3D view shows, with the original loaded: the decoded mesh, the original in its
    /// place, both side by side with one camera, or the original's edges over the decoded mesh.
    #[arg(long, value_enum)]
    compare: Option<CompareArg>,
    /// Open the window, wait until the frame is shown (and `--delay` seconds), save a screenshot
    /// of the whole window as PNG, and quit.
    #[arg(long, value_name = "PNG")]
    screenshot: Option<PathBuf>,
    /// Seconds to run before `--screenshot` (playing, with `--play`).
    #[arg(long, default_value_t = 0.0)]
    delay: f64,
    /// Render the frame without a window (offscreen, same renderer) to this PNG, and quit.
    #[arg(long, value_name = "PNG")]
    render: Option<PathBuf>,
    /// Size of `--render` images (and of the window).
    #[arg(long, default_value_t = 1280)]
    width: u32,
    #[arg(long, default_value_t = 800)]
    height: u32,
    /// Samples per pixel in the window (1 or 4); by default 4, or 1 on a software rasterizer
    /// (lavapipe, llvmpipe), where multisampling costs most of the frame.
    #[arg(long, value_parser = parse_msaa)]
    msaa: Option<u32>,
}

fn parse_fraction(s: &str) -> Result<f32, String> {
    let v: f32 = s.parse().map_err(|_| format!("`{s}` is not a number"))?;
    if (0.0..=1.0).contains(&v) {
        Ok(v)
    } else {
        Err(format!("{v} is outside 0 to 1 (a fraction of T)"))
    }
}

fn parse_msaa(s: &str) -> Result<u32, String> {
    match s {
        "1" => Ok(1),
        "4" => Ok(4),
        _ => Err(format!("`{s}`: samples per pixel are 1 or 4")),
    }
}

fn main() -> ExitCode {
    let args = Args::parse();
    if let Some(out) = &args.render {
        return match render_headless(&args, out) {
            Ok(()) => ExitCode::SUCCESS,
            Err(e) => {
                eprintln!("hymesh-viewer: {e}");
                ExitCode::FAILURE
            }
        };
    }
    let launch = Launch {
        stream: args.stream.clone(),
        original: args.original.clone(),
        mesh: args.mesh.clone(),
        frame: args.frame,
        play: args.play,
        screenshot: args.screenshot.clone(),
        screenshot_delay: args.delay,
        wireframe: args.wireframe.then_some(true),
        highlight: args.highlight,
        colormap: args.colormap.map(Into::into),
        compare: args.compare.map(Into::into),
        // A screenshot run must not disturb the user's saved settings.
        no_persist: args.screenshot.is_some(),
        msaa: args.msaa.unwrap_or_else(auto_msaa),
        failure: Default::default(),
    };
    let failure = std::sync::Arc::clone(&launch.failure);
    let options = eframe::NativeOptions {
        viewport: egui::ViewportBuilder::default()
            .with_title("hymesh viewer")
            .with_inner_size([args.width as f32, args.height as f32])
            .with_drag_and_drop(true),
        renderer: eframe::Renderer::Wgpu,
        multisampling: launch.msaa as u16,
        depth_buffer: DEPTH_BITS,
        persist_window: args.screenshot.is_none(),
        ..Default::default()
    };
    let r = eframe::run_native("hymesh-viewer", options, Box::new(move |cc| Ok(Box::new(ViewerApp::new(cc, launch)))));
    match r {
        // The failure was printed when it happened.
        Ok(()) if failure.lock().unwrap_or_else(|e| e.into_inner()).is_some() => ExitCode::FAILURE,
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("hymesh-viewer: {e}");
            ExitCode::FAILURE
        }
    }
}

/// 4 samples per pixel, or 1 when the adapter eframe will most likely get is a CPU one.
fn auto_msaa() -> u32 {
    let instance = wgpu::Instance::new(wgpu::InstanceDescriptor::new_without_display_handle_from_env());
    let adapter = pollster::block_on(instance.request_adapter(&wgpu::RequestAdapterOptions::default()));
    match adapter.map(|a| a.get_info().device_type) {
        Ok(wgpu::DeviceType::Cpu) => 1,
        _ => MSAA_SAMPLES as u32,
    }
}

/// `--render`: decode the frame, colour it, render it offscreen, save it.
fn render_headless(args: &Args, out: &std::path::Path) -> Result<(), String> {
    let path = args.stream.as_ref().ok_or("--render needs a stream")?;
    // The decoder's error for a missing file already names it.
    let mut dec = hymesh::Decoder::open(path).map_err(|e| format!("cannot open: {e}"))?;
    let info = StreamInfo::from_decoder(&dec, Some(path.clone()));
    let f = args.frame.unwrap_or(0);
    if f >= info.frame_count() {
        return Err(format!("--frame {f}: the stream has frames 0 to {}", info.frame_count() - 1));
    }
    let positions = dec.decode_frame(f).map_err(|e| e.to_string())?;
    let normals = hymesh_viewer::mesh::vertex_normals(&positions, &info.triangles);
    let frame =
        DecodedFrame { index: f, positions: Arc::new(positions), normals: Arc::new(normals), decode_seconds: 0.0 };
    let original = match &args.original {
        Some(p) => Some(hymesh::io::read_animation(p, args.mesh.as_deref()).map_err(|e| e.to_string())?),
        None => None,
    };
    let opts = ColorOptions {
        heatmap: true,
        map: args.colormap.map(Into::into).unwrap_or_default(),
        highlight: args.highlight.is_some(),
        highlight_fraction: args.highlight.unwrap_or(1.0),
    };
    let orig_frame = original.as_ref().and_then(|a| a.frames.get(f)).map(Vec::as_slice);
    let (colors, summary) = frame_colors(&frame.positions, orig_frame, info.threshold(), &opts);
    if let Some(s) = summary {
        eprintln!("frame {f}: max error {:.6e}, RMS {:.6e}, T {:.6e}", s.max, s.rms, info.threshold());
    }
    let scene = scene_frame(&info, 1, &frame, 1, Arc::new(colors));
    let aspect = args.width as f32 / args.height as f32;
    let mut cam = OrbitCamera::default();
    let (c, r) = hymesh_viewer::mesh::bounding_sphere(&frame.positions).ok_or("empty frame")?;
    cam.frame(c, r, aspect);
    let h = Headless::new()?;
    eprintln!("rendering on {} ({:?})", h.adapter_info.name, h.adapter_info.backend);
    let img = render(&h, &scene, &ViewParams::from_camera(&cam, aspect, args.wireframe), args.width, args.height);
    img.save_png(out)
}
