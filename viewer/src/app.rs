//! The eframe application: file handling, panels, input, and the 3D view's paint callback.

use std::path::{Path, PathBuf};
use std::sync::mpsc::{self, Receiver, TryRecvError};
use std::sync::{Arc, Mutex};
use std::time::Duration;

use egui::{Color32, Key, PointerButton, Rect, Sense, Stroke, Vec2};
use hymesh::{Animation, Decoder, FrameKind};

use crate::colormap::{format_distance, legend_ticks, ColorMap};
use crate::playback::{next_key, prev_key, Playback, SPEED_RANGE};
use crate::renderer::{MeshRenderer, ViewCallback, ViewParams, BACKGROUND};
use crate::scene::{frame_colors, scene_frame, ColorOptions, FrameErrorSummary};
use crate::settings::Settings;
use crate::stream::StreamInfo;
use crate::timeline::{frame_at, frame_at_plot_x, frame_span, kind_color, kind_runs};
use crate::worker::{DecodedFrame, FrameSource, Window};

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

struct Screenshot {
    path: PathBuf,
    delay: f64,
    started: Option<f64>,
    ready_frames: u32,
    requested: bool,
    done: Arc<Mutex<Option<Result<(), String>>>>,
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

    fn top_bar(&mut self, ui: &mut egui::Ui) {
        ui.horizontal(|ui| {
            ui.label("Stream");
            let r = ui.add(
                egui::TextEdit::singleline(&mut self.stream_text).hint_text("path to a .hym file").desired_width(320.0),
            );
            let enter = r.lost_focus() && ui.input(|i| i.key_pressed(Key::Enter));
            if ui.button("Open").clicked() || enter {
                let p = PathBuf::from(self.stream_text.trim());
                self.open_stream(&p);
            }
            let free = self.dialog.is_none();
            if ui.add_enabled(free, egui::Button::new("Browse…")).on_hover_text("choose a .hym file").clicked() {
                self.browse(Pick::Stream);
            }
            ui.separator();
            ui.label("Original");
            let r = ui.add(
                egui::TextEdit::singleline(&mut self.original_text)
                    .hint_text(".pc2 (NAME.obj beside it) or OBJ folder")
                    .desired_width(320.0),
            );
            let enter = r.lost_focus() && ui.input(|i| i.key_pressed(Key::Enter));
            if ui.button("Load").clicked() || enter {
                let p = PathBuf::from(self.original_text.trim());
                self.load_original(&p);
            }
            if ui
                .add_enabled(free, egui::Button::new("Browse…"))
                .on_hover_text("choose a .pc2, .obj, .gltf or .glb file")
                .clicked()
            {
                self.browse(Pick::Original);
            }
            if !free {
                ui.spinner();
                ui.label("choosing a file…");
            }
            if !matches!(self.original, Original::None) && ui.button("Clear").clicked() {
                self.original = Original::None;
            }
            ui.label(egui::RichText::new("or drop files on the window").weak());
        });
        if let Some(e) = &self.open_error {
            ui.colored_label(Color32::from_rgb(255, 110, 100), e);
        }
        match &self.original {
            Original::Loading { path, .. } => {
                ui.horizontal(|ui| {
                    ui.spinner();
                    ui.label(format!("reading {}", path.display()));
                });
            }
            Original::Failed { path, error } => {
                ui.colored_label(Color32::from_rgb(255, 110, 100), format!("original {}: {error}", path.display()));
            }
            Original::Loaded { path, anim, .. } => match self.matching_original() {
                Err(e) if !e.is_empty() => {
                    ui.colored_label(Color32::from_rgb(255, 110, 100), format!("original {}: {e}", path.display()));
                }
                _ => {
                    ui.label(
                        egui::RichText::new(format!(
                            "original {}: {} vertices × {} frames",
                            path.display(),
                            anim.vertex_count(),
                            anim.frame_count()
                        ))
                        .weak(),
                    );
                }
            },
            Original::None => {}
        }
    }

    fn transport(&mut self, ui: &mut egui::Ui) {
        let keys = self.doc.as_ref().map(|d| d.info.keys.clone()).unwrap_or_default();
        let n = self.playback.frame_count();
        ui.horizontal(|ui| {
            if ui.button("|<").on_hover_text("previous key frame (Page Up)").clicked() {
                let f = prev_key(&keys, self.playback.frame());
                self.seek(f);
            }
            if ui.button("<").on_hover_text("step back (Left)").clicked() {
                self.playback.step(-1);
            }
            let label = if self.playback.playing { "Pause" } else { " Play " };
            if ui.button(label).on_hover_text("play / pause (Space)").clicked() {
                self.playback.toggle();
            }
            if ui.button(">").on_hover_text("step forward (Right)").clicked() {
                self.playback.step(1);
            }
            if ui.button(">|").on_hover_text("next key frame (Page Down)").clicked() {
                let f = next_key(&keys, self.playback.frame());
                self.seek(f);
            }
            let mut looping = self.playback.looping;
            if ui.checkbox(&mut looping, "loop").changed() {
                self.playback.looping = looping;
                self.settings.looping = looping;
            }
            let mut speed = self.playback.speed();
            ui.label("speed");
            if ui
                .add(
                    egui::Slider::new(&mut speed, SPEED_RANGE.0..=SPEED_RANGE.1)
                        .logarithmic(true)
                        .suffix("×")
                        .max_decimals(2),
                )
                .changed()
            {
                self.playback.set_speed(speed);
                self.settings.speed = self.playback.speed();
            }
            ui.label(format!("{:.1} fps", self.playback.effective_fps()));
            ui.separator();
            let mut f = self.playback.frame();
            ui.spacing_mut().slider_width = (ui.available_width() - 90.0).max(100.0);
            if ui
                .add(egui::Slider::new(&mut f, 0..=n.saturating_sub(1)).text(format!("/ {}", n.saturating_sub(1))))
                .changed()
            {
                self.seek(f);
            }
        });
    }

    fn timeline(&mut self, ui: &mut egui::Ui) {
        let Some(doc) = &mut self.doc else { return };
        let mut seek_to = None;
        let n = doc.info.frame_count();
        let current = self.playback.frame();
        let kinds: Vec<FrameKind> = doc.info.frames.iter().map(|e| e.kind).collect();
        let cached = doc.source.cached();

        // The kind strip, with the decoded-ahead frames underneath and the playhead.
        let width = ui.available_width();
        let (rect, resp) = ui.allocate_exact_size(Vec2::new(width, 22.0), Sense::click_and_drag());
        let p = ui.painter_at(rect);
        let strip = Rect::from_min_max(rect.min, egui::pos2(rect.max.x, rect.min.y + 16.0));
        p.rect_filled(rect, 2.0, Color32::from_gray(30));
        for (a, b, k) in kind_runs(&kinds) {
            let (x0, _) = frame_span(a, strip.left(), strip.width(), n);
            let (_, x1) = frame_span(b - 1, strip.left(), strip.width(), n);
            p.rect_filled(Rect::from_x_y_ranges(x0..=x1, strip.y_range()), 0.0, kind_color(k));
        }
        for &f in &cached {
            let (x0, x1) = frame_span(f, strip.left(), strip.width(), n);
            p.rect_filled(
                Rect::from_x_y_ranges(x0..=x1.max(x0 + 1.0), strip.bottom() + 2.0..=rect.bottom()),
                0.0,
                Color32::from_gray(150),
            );
        }
        let (x0, x1) = frame_span(current, strip.left(), strip.width(), n);
        let xc = (x0 + x1) / 2.0;
        p.line_segment([egui::pos2(xc, rect.top()), egui::pos2(xc, rect.bottom())], Stroke::new(2.0, Color32::WHITE));
        if let Some(pos) = resp.interact_pointer_pos() {
            if resp.clicked() || resp.dragged() {
                seek_to = frame_at(pos.x, strip.left(), strip.width(), n);
            }
        }
        if let Some(pos) = resp.hover_pos() {
            if let Some(f) = frame_at(pos.x, strip.left(), strip.width(), n) {
                let e = doc.info.frames[f];
                resp.on_hover_text(format!("frame {f}: {} ({} bytes)", e.kind.name(), e.len));
            }
        }

        // Bytes per frame: one picture, made once per stream.
        let (texture, top) = doc
            .bytes_plot
            .get_or_insert_with(|| {
                let frames: Vec<(FrameKind, usize)> =
                    doc.info.frames.iter().map(|e| (e.kind, e.len as usize)).collect();
                let max_side = ui.ctx().input(|i| i.max_texture_side).max(1);
                let (w, px, top) = crate::timeline::bytes_image(&frames, max_side);
                let image = egui::ColorImage::new([w, crate::timeline::BYTES_IMAGE_ROWS], px);
                (ui.ctx().load_texture("bytes per frame", image, egui::TextureOptions::NEAREST), top)
            })
            .clone();
        let top = top.max(1) as f64;
        let present: Vec<FrameKind> = [FrameKind::Key, FrameKind::Octree, FrameKind::Delta, FrameKind::Predict]
            .into_iter()
            .filter(|k| kinds.contains(k))
            .collect();
        let resp = egui_plot::Plot::new("bytes per frame")
            .height(PLOT_HEIGHT)
            .allow_zoom(false)
            .allow_drag(false)
            .allow_scroll(false)
            .allow_boxed_zoom(false)
            .allow_double_click_reset(false)
            .include_y(0.0)
            .include_y(top)
            .include_x(-0.5)
            .include_x(n as f64 - 0.5)
            .y_axis_label("bytes")
            .legend(egui_plot::Legend::default().position(egui_plot::Corner::RightTop))
            // No background fill: on a software rasterizer each filled area is shaded pixel by pixel.
            .show_background(false)
            .show(ui, |pu| {
                pu.image(egui_plot::PlotImage::new(
                    "",
                    texture.id(),
                    egui_plot::PlotPoint::new(n as f64 / 2.0 - 0.5, top / 2.0),
                    Vec2::new(n as f32, top as f32),
                ));
                // One invisible bar per kind, for the legend's entries.
                for k in present {
                    let bar = egui_plot::Bar::new(0.0, 0.0).width(0.0).stroke(Stroke::NONE);
                    pu.bar_chart(egui_plot::BarChart::new(k.name(), vec![bar]).color(kind_color(k)));
                }
                pu.vline(egui_plot::VLine::new("current frame", current as f64).color(Color32::WHITE).width(1.5));
                pu.pointer_coordinate()
            });
        if resp.response.clicked() || resp.response.dragged() {
            seek_to = resp.inner.and_then(|p| frame_at_plot_x(p.x, n)).or(seek_to);
        }
        if let Some(f) = seek_to {
            self.seek(f);
        }
    }

    fn side_panel(&mut self, ui: &mut egui::Ui) {
        egui::ScrollArea::vertical().show(ui, |ui| {
            ui.heading("Stream");
            if let Some(doc) = &self.doc {
                let i = &doc.info;
                let (k, o, d, p) = i.kind_counts();
                let st = doc.source.stats();
                egui::Grid::new("stats").num_columns(2).striped(true).show(ui, |ui| {
                    let name = i
                        .path
                        .as_ref()
                        .and_then(|p| p.file_name())
                        .map(|n| n.to_string_lossy().into_owned())
                        .unwrap_or_default();
                    ui.label("file");
                    ui.label(name);
                    ui.end_row();
                    ui.label("vertices");
                    ui.label(i.vertex_count().to_string());
                    ui.end_row();
                    ui.label("triangles");
                    ui.label(i.triangles.len().to_string());
                    ui.end_row();
                    ui.label("frames");
                    ui.label(format!("{}  (key {k}, octree {o}, delta {d}, predict {p})", i.frame_count()));
                    ui.end_row();
                    ui.label("frame rate");
                    match i.header.frame_rate {
                        Some(r) if (r as f64 - i.frame_rate()).abs() < 1e-6 => ui.label(format!("{r:.2} fps")),
                        Some(r) => ui
                            .label(format!("{:.0} fps (stream says {r:.2}: not a playback rate)", i.frame_rate()))
                            .on_hover_text(
                                "PC2 caches store the sample interval in frames, which the stream keeps as 1/interval",
                            ),
                        None => ui.label(format!("{:.0} fps (assumed)", i.frame_rate())),
                    };
                    ui.end_row();
                    ui.label("threshold T");
                    ui.label(format!("{}  ({:.3} % of extent)", format_distance(i.threshold()), i.threshold_percent()));
                    ui.end_row();
                    ui.label("file size");
                    ui.label(format_bytes(i.stream_len));
                    ui.end_row();
                    ui.label("ratio");
                    ui.label(format!("{:.1} : 1", i.ratio()));
                    ui.end_row();
                    ui.label("bits / vertex / frame");
                    ui.label(format!("{:.3}", i.bits_per_vertex_frame()));
                    ui.end_row();
                    ui.label("decode speed");
                    if st.frames > 0 {
                        let fps = st.frames_per_second();
                        ui.label(format!(
                            "{fps:.0} frames/s, {:.1} Mvert/s ({} seeks)",
                            fps * i.vertex_count() as f64 / 1e6,
                            st.seeks
                        ));
                    } else {
                        ui.label("–");
                    }
                    ui.end_row();
                    if self.playback.playing {
                        ui.label("display");
                        ui.label(format!("{:.0} fps", self.ui_fps));
                        ui.end_row();
                    }
                    if self.meter.shown + self.meter.late > 0 {
                        ui.label("played");
                        ui.label(format!("{} frames on time, {} late", self.meter.shown, self.meter.late));
                        ui.end_row();
                    }
                });
            } else {
                ui.label("No stream open. Give a .hym on the command line, type its path above, or drop it here.");
            }

            ui.separator();
            ui.heading("Error");
            self.error_section(ui);

            ui.separator();
            ui.heading("View");
            ui.checkbox(&mut self.settings.wireframe, "wireframe (W)");
            if ui.button("frame the mesh (F)").clicked() {
                self.frame_pending = true;
            }
            ui.add_space(6.0);
            ui.label(
                egui::RichText::new(
                    "drag: orbit · right/middle drag or shift+drag: pan · wheel: zoom\n\
                     Space: play/pause · Left/Right: step (shift: 10) · PgUp/PgDn or Up/Down: key frames · Home/End",
                )
                .weak()
                .small(),
            );
        });
    }

    fn error_section(&mut self, ui: &mut egui::Ui) {
        let Some(doc) = &self.doc else {
            ui.label("–");
            return;
        };
        let t = doc.info.threshold();
        if self.matching_original().is_err() {
            ui.label("Load the original (--original INPUT, the field above, or drop it) to see each vertex's error.");
            return;
        }
        ui.checkbox(&mut self.settings.heatmap, "heatmap (H)");
        egui::ComboBox::from_label("colour map").selected_text(self.settings.colormap.name()).show_ui(ui, |ui| {
            for m in ColorMap::ALL {
                ui.selectable_value(&mut self.settings.colormap, m, m.name());
            }
        });
        legend(ui, self.settings.colormap, t);
        if let Some(s) = self.colors.as_ref().and_then(|c| c.summary) {
            egui::Grid::new("errors").num_columns(2).show(ui, |ui| {
                ui.label("max error");
                ui.label(format!("{}  ({:.1} % of T)", format_distance(s.max), 100.0 * s.max / t));
                ui.end_row();
                ui.label("RMS error");
                ui.label(format!("{}  ({:.1} % of T)", format_distance(s.rms), 100.0 * s.rms / t));
                ui.end_row();
                ui.label("above T");
                if s.above_threshold == 0 {
                    ui.label("none (as guaranteed)");
                } else {
                    ui.colored_label(Color32::from_rgb(255, 110, 100), format!("{} vertices!", s.above_threshold));
                }
                ui.end_row();
            });
            ui.checkbox(&mut self.settings.highlight, "highlight vertices above");
            ui.add(egui::Slider::new(&mut self.settings.highlight_fraction, 0.0..=1.0).text("× T"));
            ui.label(format!(
                "{} of {} vertices above {} ({:.0} % of T)",
                s.above_fraction,
                doc.info.vertex_count(),
                format_distance(self.settings.highlight_fraction as f64 * t),
                100.0 * self.settings.highlight_fraction
            ));
        }
    }

    fn view_3d(&mut self, ui: &mut egui::Ui) {
        let (rect, resp) = ui.allocate_exact_size(ui.available_size(), Sense::click_and_drag());
        if !self.has_renderer {
            // With a renderer, the paint callback draws the background itself (far cheaper).
            ui.painter().rect_filled(rect, 0.0, Color32::from_rgb(BACKGROUND[0], BACKGROUND[1], BACKGROUND[2]));
        }
        let aspect = rect.width() / rect.height().max(1.0);
        let cam = &mut self.settings.camera;
        let shift = ui.input(|i| i.modifiers.shift);
        let d = resp.drag_delta();
        if resp.dragged_by(PointerButton::Secondary)
            || resp.dragged_by(PointerButton::Middle)
            || (shift && resp.dragged_by(PointerButton::Primary))
        {
            cam.pan(d.x, d.y, rect.height());
        } else if resp.dragged_by(PointerButton::Primary) {
            cam.orbit(d.x, d.y);
        }
        if resp.hovered() {
            let (scroll, zoom) = ui.input(|i| (i.smooth_scroll_delta.y, i.zoom_delta()));
            if scroll != 0.0 {
                cam.zoom((-scroll * 0.0025).exp());
            }
            if zoom != 1.0 {
                cam.zoom(1.0 / zoom);
            }
        }
        if resp.double_clicked() {
            self.frame_pending = true;
        }
        if self.frame_pending {
            // Frame the frame under the playhead (not a stale one still on screen while it decodes).
            let current = self.shown.as_ref().filter(|f| self.playback.playing || f.index == self.playback.frame());
            if let Some((c, r)) = current.and_then(|f| crate::mesh::bounding_sphere(&f.positions)) {
                self.settings.camera.frame(c, r, aspect);
                self.frame_pending = false;
            }
        }
        let scene = match (&self.doc, &self.shown, &self.colors) {
            (Some(doc), Some(f), Some(c)) => Some(scene_frame(&doc.info, doc.mesh_id, f, c.id, Arc::clone(&c.colors))),
            _ => None,
        };
        if self.has_renderer {
            let view = ViewParams::from_camera(&self.settings.camera, aspect, self.settings.wireframe);
            ui.painter().add(egui_wgpu::Callback::new_paint_callback(rect, ViewCallback { scene, view }));
        }
        // Overlays: frame number and kind, and any decoding error for it.
        if let Some(doc) = &self.doc {
            let f = self.playback.frame();
            let kind = doc.info.frames[f].kind;
            let mut text = format!("frame {f} / {}  ·  {}", doc.info.frame_count() - 1, kind.name());
            if self.shown.as_ref().is_some_and(|s| s.index != f) {
                text.push_str("  ·  decoding…");
            }
            ui.painter().text(
                rect.left_top() + Vec2::new(10.0, 8.0),
                egui::Align2::LEFT_TOP,
                text,
                egui::FontId::proportional(15.0),
                Color32::from_gray(230),
            );
            if let Some(e) = doc.source.error(f) {
                ui.painter().text(
                    rect.left_top() + Vec2::new(10.0, 30.0),
                    egui::Align2::LEFT_TOP,
                    format!("cannot decode frame {f}: {e}"),
                    egui::FontId::proportional(15.0),
                    Color32::from_rgb(255, 110, 100),
                );
            }
        } else {
            ui.painter().text(
                rect.center(),
                egui::Align2::CENTER_CENTER,
                "open a .hym stream",
                egui::FontId::proportional(20.0),
                Color32::from_gray(160),
            );
        }
    }

    fn screenshot_step(&mut self, ctx: &egui::Context, now: f64) {
        let Some(s) = &mut self.screenshot else {
            return;
        };
        if let Some(res) = s.done.lock().unwrap_or_else(|e| e.into_inner()).take() {
            match res {
                Ok(()) => eprintln!("hymesh-viewer: saved screenshot {}", s.path.display()),
                Err(e) => eprintln!("hymesh-viewer: screenshot failed: {e}"),
            }
            ctx.send_viewport_cmd(egui::ViewportCommand::Close);
            return;
        }
        if s.requested {
            ctx.request_repaint();
            return;
        }
        let started = *s.started.get_or_insert(now);
        let loading = matches!(self.original, Original::Loading { .. });
        let frame_ready = match (&self.doc, &self.shown) {
            (Some(_), Some(f)) => self.playback.playing || f.index == self.playback.frame(),
            (Some(d), None) => d.source.error(self.playback.frame()).is_some(),
            (None, _) => true,
        };
        let waited = now - started;
        let ready = !loading && frame_ready && waited >= s.delay;
        s.ready_frames = if ready { s.ready_frames + 1 } else { 0 };
        if !ready {
            // Wake up when the delay is over (loading and decoding wake the UI themselves); no
            // continuous repaint, so that a `--play` run is measured as it plays for a user.
            let wait = if waited < s.delay { s.delay - waited } else { 0.1 };
            ctx.request_repaint_after(Duration::from_secs_f64(wait.max(0.001)));
            return;
        }
        if s.ready_frames >= 3 {
            s.requested = true;
            let (done, path) = (Arc::clone(&s.done), s.path.clone());
            let ctx2 = ctx.clone();
            ctx.request_screenshot(move |img| {
                let r = save_color_image(&img, &path);
                *done.lock().unwrap_or_else(|e| e.into_inner()) = Some(r);
                ctx2.request_repaint();
            });
        }
        ctx.request_repaint();
    }
}

/// The colour bar with ticks in the data's units.
fn legend(ui: &mut egui::Ui, map: ColorMap, threshold: f64) {
    let w = ui.available_width().min(300.0);
    let (rect, _) = ui.allocate_exact_size(Vec2::new(w, 34.0), Sense::hover());
    let p = ui.painter_at(rect.expand(2.0));
    let bar = Rect::from_min_size(rect.min + Vec2::new(6.0, 0.0), Vec2::new(w - 24.0, 14.0));
    let steps = 64;
    for i in 0..steps {
        let c = map.sample((i as f32 + 0.5) / steps as f32);
        let x0 = bar.left() + bar.width() * i as f32 / steps as f32;
        let x1 = bar.left() + bar.width() * (i + 1) as f32 / steps as f32 + 0.5;
        p.rect_filled(Rect::from_x_y_ranges(x0..=x1, bar.y_range()), 0.0, Color32::from_rgb(c[0], c[1], c[2]));
    }
    for (i, v) in legend_ticks(threshold, 4).into_iter().enumerate() {
        let x = bar.left() + bar.width() * i as f32 / 4.0;
        p.line_segment(
            [egui::pos2(x, bar.bottom()), egui::pos2(x, bar.bottom() + 4.0)],
            Stroke::new(1.0, Color32::GRAY),
        );
        let label = if i == 4 { format!("{} = T", format_distance(v)) } else { format_distance(v) };
        let align = if i == 4 { egui::Align2::RIGHT_TOP } else { egui::Align2::CENTER_TOP };
        let x = if i == 4 { x + 14.0 } else { x };
        p.text(
            egui::pos2(x, bar.bottom() + 5.0),
            align,
            label,
            egui::FontId::proportional(11.0),
            ui.visuals().text_color(),
        );
    }
}

/// The side and top panels' frame without its fill: the window's clear colour (see
/// [`eframe::App::clear_color`]) is the panel colour already. Every egui fill is a textured quad that a
/// software rasterizer shades pixel by pixel; on lavapipe at 1280x800 the panel fills and the 3D view's
/// background together cost a third of each frame.
fn panel_frame(style: &egui::Style) -> egui::Frame {
    egui::Frame::side_top_panel(style).fill(Color32::TRANSPARENT)
}

fn format_bytes(n: usize) -> String {
    match n {
        n if n >= 1 << 20 => format!("{:.2} MiB ({n} B)", n as f64 / (1 << 20) as f64),
        n if n >= 1 << 10 => format!("{:.1} KiB ({n} B)", n as f64 / 1024.0),
        n => format!("{n} B"),
    }
}

fn save_color_image(img: &egui::ColorImage, path: &Path) -> Result<(), String> {
    let rgba: Vec<u8> = img.pixels.iter().flat_map(|c| c.to_srgba_unmultiplied()).collect();
    let image = crate::offscreen::Image { width: img.size[0] as u32, height: img.size[1] as u32, rgba };
    image.save_png(path)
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
