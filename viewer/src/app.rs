//! The eframe application: file handling, panels, input, and the 3D view's paint callback.

//!
//! Each panel's drawing sits in its own file below `app/`, as `impl ViewerApp` blocks: [`top_bar`],
//! [`transport`] (the bottom panel), [`side_panel`], [`view_3d`] and [`screenshot`].

mod screenshot;
mod side_panel;
mod top_bar;
mod transport;
mod view_3d;

use std::path::{Path, PathBuf};
use std::sync::mpsc::{self, Receiver, TryRecvError};
use std::sync::{Arc, Mutex};
use std::time::Duration;

use egui::{Color32, Key};
use hymesh::{Animation, Decoder};

use crate::colormap::ColorMap;
use crate::playback::{next_key, prev_key, Playback};
use crate::renderer::MeshRenderer;
use crate::scene::{frame_colors, ColorOptions, FrameErrorSummary};
use crate::settings::Settings;
use crate::stream::StreamInfo;
use crate::worker::{DecodedFrame, FrameSource, Window};
use screenshot::Screenshot;

/// Samples per pixel of the window (eframe's multisampling); the renderer's pipelines match it.
pub const MSAA_SAMPLES: u16 = 4;
/// Height of the bytes-per-frame plot, in points.
const PLOT_HEIGHT: f32 = 130.0;
/// Depth bits asked of eframe: a [`crate::renderer::DEPTH_FORMAT`] buffer.
pub const DEPTH_BITS: u8 = 32;

/// What the command line asked for.
#[derive(Clone, Debug, Default)]
pub struct Launch {
    pub stream: Option<PathBuf>,
    pub original: Option<PathBuf>,
    pub mesh: Option<PathBuf>,
    /// Start on this frame.
    pub frame: Option<usize>,
    /// Start playing.
    pub play: bool,
    /// Take a screenshot of the window, save it here as PNG, and quit.
    pub screenshot: Option<PathBuf>,
    /// Seconds to run (playing, when `play`) before the screenshot.
    pub screenshot_delay: f64,
    pub wireframe: Option<bool>,
    pub highlight: Option<f32>,
    pub colormap: Option<ColorMap>,
    /// Neither read nor write the saved settings (screenshot runs).
    pub no_persist: bool,
    /// Samples per pixel of the window; must be what eframe was given as `multisampling`.
    pub msaa: u32,
}

struct Document {
    info: StreamInfo,
    source: FrameSource,
    mesh_id: u64,
    /// The bytes-per-frame picture (see [`crate::timeline::bytes_image`]) and its largest frame.
    bytes_plot: Option<(egui::TextureHandle, usize)>,
}

enum Original {
    None,
    Loading { path: PathBuf, rx: Receiver<Result<Animation, String>> },
    Loaded { path: PathBuf, anim: Arc<Animation>, id: u64 },
    Failed { path: PathBuf, error: String },
}

#[derive(Clone, Copy, PartialEq)]
struct ColorKey {
    mesh_id: u64,
    frame: usize,
    original: u64,
    opts: ColorOptions,
}

struct Colors {
    key: ColorKey,
    id: u64,
    colors: Arc<Vec<[u8; 4]>>,
    summary: Option<FrameErrorSummary>,
}

/// Counts how playback keeps up: frames shown while playing, and those shown late because the
/// worker had not decoded them yet.
#[derive(Default)]
struct PlayMeter {
    shown: usize,
    late: usize,
    seconds: f64,
    last_shown: Option<usize>,
}

pub struct ViewerApp {
    settings: Settings,
    doc: Option<Document>,
    open_error: Option<String>,
    original: Original,
    playback: Playback,
    shown: Option<Arc<DecodedFrame>>,
    colors: Option<Colors>,
    ids: u64,
    stream_text: String,
    original_text: String,
    mesh_path: Option<PathBuf>,
    has_renderer: bool,
    last_time: Option<f64>,
    frame_pending: bool,
    meter: PlayMeter,
    ui_fps: f64,
    screenshot: Option<Screenshot>,
    notify: Arc<dyn Fn() + Send + Sync>,
    persist: bool,
    /// A file dialog open on its own thread (the UI keeps running): what it is for, and its answer.
    dialog: Option<(Pick, Receiver<Option<PathBuf>>)>,
}

/// What a file dialog picks.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Pick {
    Stream,
    Original,
}

impl ViewerApp {
    /// Creates the app: installs the renderer in egui-wgpu's callback resources and opens what
    /// the command line names.
    pub fn new(cc: &eframe::CreationContext<'_>, launch: Launch) -> ViewerApp {
        let mut settings = if launch.no_persist { Settings::default() } else { Settings::from_storage(cc.storage) };
        if let Some(w) = launch.wireframe {
            settings.wireframe = w;
        }
        if let Some(h) = launch.highlight {
            settings.highlight = true;
            settings.highlight_fraction = h.clamp(0.0, 1.0);
        }
        if let Some(m) = launch.colormap {
            settings.colormap = m;
        }
        let has_renderer = if let Some(rs) = &cc.wgpu_render_state {
            let r = MeshRenderer::new(&rs.device, rs.target_format, launch.msaa.max(1));
            rs.renderer.write().callback_resources.insert(r);
            true
        } else {
            false
        };
        let ctx = cc.egui_ctx.clone();
        let mut app = ViewerApp {
            playback: Playback::new(1, 30.0),
            settings,
            doc: None,
            open_error: (!has_renderer).then(|| "no wgpu renderer: the 3D view is unavailable".to_owned()),
            original: Original::None,
            shown: None,
            colors: None,
            ids: 0,
            stream_text: String::new(),
            original_text: String::new(),
            mesh_path: launch.mesh.clone(),
            has_renderer,
            last_time: None,
            frame_pending: false,
            meter: PlayMeter::default(),
            ui_fps: 0.0,
            screenshot: launch.screenshot.clone().map(|path| Screenshot {
                path,
                delay: launch.screenshot_delay.max(0.0),
                started: None,
                ready_frames: 0,
                requested: false,
                done: Arc::new(Mutex::new(None)),
            }),
            notify: Arc::new(move || ctx.request_repaint()),
            persist: !launch.no_persist,
            dialog: None,
        };
        if let Some(p) = &launch.stream {
            app.open_stream(p);
        }
        if let Some(p) = &launch.original {
            app.load_original(p);
        }
        if let Some(f) = launch.frame {
            app.playback.seek(f);
        }
        if launch.play {
            app.playback.play();
        }
        app
    }

    fn next_id(&mut self) -> u64 {
        self.ids += 1;
        self.ids
    }

    /// Opens a `.hym`; on failure keeps what was open and shows the decoder's error.
    pub fn open_stream(&mut self, path: &Path) {
        self.stream_text = path.display().to_string();
        let dec = match Decoder::open(path) {
            Ok(d) => d,
            Err(e) => {
                self.open_error = Some(format!("cannot open {}: {e}", path.display()));
                return;
            }
        };
        let info = StreamInfo::from_decoder(&dec, Some(path.to_path_buf()));
        let notify = Arc::clone(&self.notify);
        let source = FrameSource::spawn(dec, Window::default(), Box::new(move || notify()));
        let mut pb = Playback::new(info.frame_count(), info.frame_rate());
        pb.set_speed(self.settings.speed);
        pb.looping = self.settings.looping;
        self.playback = pb;
        let canonical = path.canonicalize().unwrap_or_else(|_| path.to_path_buf());
        self.frame_pending = self.settings.last_file.as_deref() != Some(canonical.as_path());
        self.settings.last_file = Some(canonical);
        let mesh_id = self.next_id();
        self.doc = Some(Document { info, source, mesh_id, bytes_plot: None });
        self.shown = None;
        self.colors = None;
        self.meter = PlayMeter::default();
        self.open_error = None;
    }

    /// Starts reading the original animation in the background.
    pub fn load_original(&mut self, path: &Path) {
        self.original_text = path.display().to_string();
        let (tx, rx) = mpsc::channel();
        let (p, mesh) = (path.to_path_buf(), self.mesh_path.clone());
        let notify = Arc::clone(&self.notify);
        std::thread::spawn(move || {
            let r = hymesh::io::read_animation(&p, mesh.as_deref()).map_err(|e| e.to_string());
            let _ = tx.send(r);
            notify();
        });
        self.original = Original::Loading { path: path.to_path_buf(), rx };
    }

    /// Opens the desktop's file dialog on its own thread, so that playback and redraws go on: rfd
    /// asks the XDG desktop portal, or runs zenity where no portal answers (a bare X server).
    fn browse(&mut self, pick: Pick) {
        let (tx, rx) = mpsc::channel();
        let notify = Arc::clone(&self.notify);
        std::thread::spawn(move || {
            let dialog = match pick {
                Pick::Stream => rfd::FileDialog::new().add_filter("hymesh stream", &["hym"]),
                Pick::Original => rfd::FileDialog::new().add_filter("animation", &["pc2", "obj", "gltf", "glb"]),
            };
            let _ = tx.send(dialog.pick_file());
            notify();
        });
        self.dialog = Some((pick, rx));
    }

    /// Acts on a file dialog's answer (nothing when it was cancelled).
    fn poll_dialog(&mut self) {
        let Some((pick, rx)) = &self.dialog else { return };
        let pick = *pick;
        let answer = match rx.try_recv() {
            Ok(a) => a,
            Err(mpsc::TryRecvError::Empty) => return,
            Err(mpsc::TryRecvError::Disconnected) => None,
        };
        self.dialog = None;
        if let Some(p) = answer {
            match pick {
                Pick::Stream => {
                    self.stream_text = p.display().to_string();
                    self.open_stream(&p);
                }
                Pick::Original => {
                    self.original_text = p.display().to_string();
                    self.load_original(&p);
                }
            }
        }
    }

    fn poll_original(&mut self) {
        if let Original::Loading { path, rx } = &self.original {
            let path = path.clone();
            match rx.try_recv() {
                Ok(Ok(anim)) => {
                    let id = self.next_id();
                    self.original = Original::Loaded { path, anim: Arc::new(anim), id };
                }
                Ok(Err(error)) => self.original = Original::Failed { path, error },
                Err(TryRecvError::Empty) => {}
                Err(TryRecvError::Disconnected) => {
                    self.original = Original::Failed { path, error: "the loading thread stopped".into() }
                }
            }
        }
    }

    /// The original, when it is loaded and fits the open stream; otherwise why not.
    fn matching_original(&self) -> Result<(&Arc<Animation>, u64), String> {
        let Original::Loaded { anim, id, .. } = &self.original else {
            return Err(String::new());
        };
        let Some(doc) = &self.doc else {
            return Err(String::new());
        };
        let (v, f) = (doc.info.vertex_count(), doc.info.frame_count());
        if anim.vertex_count() != v || anim.frame_count() != f {
            return Err(format!(
                "the original has {} vertices × {} frames, the stream {v} × {f}",
                anim.vertex_count(),
                anim.frame_count()
            ));
        }
        Ok((anim, *id))
    }

    fn color_options(&self) -> ColorOptions {
        ColorOptions {
            heatmap: self.settings.heatmap,
            map: self.settings.colormap,
            highlight: self.settings.highlight,
            highlight_fraction: self.settings.highlight_fraction,
        }
    }

    fn handle_dropped_files(&mut self, ctx: &egui::Context) {
        let dropped: Vec<PathBuf> = ctx.input(|i| i.raw.dropped_files.iter().map(|f| f.path().to_path_buf()).collect());
        for p in dropped {
            if p.extension().is_some_and(|e| e.eq_ignore_ascii_case("hym")) {
                self.open_stream(&p);
            } else {
                self.load_original(&p);
            }
        }
    }

    fn seek(&mut self, f: usize) {
        self.playback.seek(f);
    }

    fn handle_keys(&mut self, ctx: &egui::Context) {
        if ctx.egui_wants_keyboard_input() {
            return;
        }
        let keys = self.doc.as_ref().map(|d| d.info.keys.clone()).unwrap_or_default();
        let n = self.playback.frame_count();
        ctx.input_mut(|i| {
            let big = i.modifiers.shift;
            if i.consume_key(egui::Modifiers::NONE, Key::Space) {
                self.playback.toggle();
            }
            if i.key_pressed(Key::ArrowRight) {
                self.playback.step(if big { 10 } else { 1 });
            }
            if i.key_pressed(Key::ArrowLeft) {
                self.playback.step(if big { -10 } else { -1 });
            }
            if i.key_pressed(Key::PageDown) || i.key_pressed(Key::ArrowDown) {
                let f = next_key(&keys, self.playback.frame());
                self.playback.seek(f);
            }
            if i.key_pressed(Key::PageUp) || i.key_pressed(Key::ArrowUp) {
                let f = prev_key(&keys, self.playback.frame());
                self.playback.seek(f);
            }
            if i.key_pressed(Key::Home) {
                self.playback.seek(0);
            }
            if i.key_pressed(Key::End) {
                self.playback.seek(n - 1);
            }
            if i.key_pressed(Key::F) {
                self.frame_pending = true;
            }
            if i.key_pressed(Key::W) {
                self.settings.wireframe = !self.settings.wireframe;
            }
            if i.key_pressed(Key::H) {
                self.settings.heatmap = !self.settings.heatmap;
            }
        });
    }

    /// Advances the clock, tells the worker, picks the frame to show, and colours it.
    fn update_frame(&mut self, now: f64) {
        let dt = self.last_time.map_or(0.0, |t| now - t);
        self.last_time = Some(now);
        if dt > 0.0 {
            self.ui_fps = if self.ui_fps > 0.0 { 0.9 * self.ui_fps + 0.1 / dt } else { 1.0 / dt };
        }
        let was_playing = self.playback.playing;
        self.playback.tick(dt);
        let Some(doc) = &self.doc else { return };
        let want = self.playback.frame();
        doc.source.request(want, self.playback.looping);
        if was_playing {
            self.meter.seconds += dt.min(crate::playback::MAX_TICK);
        }
        match doc.source.get(want) {
            Some(f) => {
                if self.playback.playing && self.meter.last_shown != Some(want) {
                    self.meter.shown += 1;
                    self.meter.last_shown = Some(want);
                }
                self.shown = Some(f)
            }
            None => {
                if self.playback.playing && self.meter.last_shown != Some(want) {
                    self.meter.late += 1;
                    self.meter.last_shown = Some(want);
                }
                if self.shown.is_none() {
                    self.shown = doc.source.nearest_before(want);
                }
            }
        }
        if doc.source.error(want).is_some() {
            self.playback.pause();
        }
        let Some(shown) = self.shown.clone() else {
            return;
        };
        let (orig, orig_id) = match self.matching_original() {
            Ok((a, id)) => (Some(Arc::clone(a)), id),
            Err(_) => (None, 0),
        };
        let key = ColorKey { mesh_id: doc.mesh_id, frame: shown.index, original: orig_id, opts: self.color_options() };
        if self.colors.as_ref().is_none_or(|c| c.key != key) {
            let t = doc.info.threshold();
            let o = orig.as_ref().map(|a| a.frames[shown.index].as_slice());
            let (colors, summary) = frame_colors(&shown.positions, o, t, &key.opts);
            let id = self.next_id();
            self.colors = Some(Colors { key, id, colors: Arc::new(colors), summary });
        }
    }
}

/// The side and top panels' frame without its fill: the window's clear colour (see
/// [`eframe::App::clear_color`]) is the panel colour already. Every egui fill is a textured quad that a
/// software rasterizer shades pixel by pixel; on lavapipe at 1280x800 the panel fills and the 3D view's
/// background together cost a third of each frame.
fn panel_frame(style: &egui::Style) -> egui::Frame {
    egui::Frame::side_top_panel(style).fill(Color32::TRANSPARENT)
}

impl eframe::App for ViewerApp {
    fn ui(&mut self, ui: &mut egui::Ui, _frame: &mut eframe::Frame) {
        let ctx = ui.ctx().clone();
        let now = ctx.input(|i| i.time);
        self.handle_dropped_files(&ctx);
        self.poll_original();
        self.poll_dialog();
        self.handle_keys(&ctx);
        self.update_frame(now);

        let panel = panel_frame(ui.style());
        egui::Panel::top("files").frame(panel).show(ui, |ui| {
            ui.add_space(4.0);
            self.top_bar(ui);
            ui.add_space(2.0);
        });
        egui::Panel::bottom("timeline").frame(panel).resizable(false).show(ui, |ui| {
            ui.add_space(4.0);
            self.transport(ui);
            self.timeline(ui);
        });
        egui::Panel::right("side").frame(panel).resizable(true).default_size(330.0).min_size(240.0).show(ui, |ui| {
            self.side_panel(ui);
        });
        egui::CentralPanel::no_frame().show(ui, |ui| {
            self.view_3d(ui);
        });

        if ctx.input(|i| !i.raw.hovered_files.is_empty()) {
            let r = ctx.content_rect();
            ctx.layer_painter(egui::LayerId::new(
                egui::Order::Foreground,
                egui::Id::unique("hymesh-viewer drop overlay"),
            ))
            .rect_filled(r, 0.0, Color32::from_black_alpha(140));
        }

        self.screenshot_step(&ctx, now);
        if self.playback.playing {
            ctx.request_repaint_after(Duration::from_secs_f64(self.playback.time_to_next_frame().clamp(0.001, 0.1)));
        }
    }

    /// The window is cleared to the panels' colour, so that the panels need not fill themselves.
    fn clear_color(&self, visuals: &egui::Visuals) -> [f32; 4] {
        visuals.panel_fill.to_normalized_gamma_f32()
    }

    fn save(&mut self, storage: &mut dyn eframe::Storage) {
        if self.persist {
            self.settings.save(storage);
        }
    }

    fn on_exit(&mut self) {
        if self.meter.seconds > 0.0 {
            eprintln!(
                "hymesh-viewer: played {:.2} s at {:.2} fps target: {} frames shown on time, {} late ({:.1} fps shown, display {:.0} fps)",
                self.meter.seconds,
                self.playback.effective_fps(),
                self.meter.shown,
                self.meter.late,
                self.meter.shown as f64 / self.meter.seconds,
                self.ui_fps
            );
        }
    }
}
