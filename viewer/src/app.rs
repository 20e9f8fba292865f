//! The eframe application: file handling, panels, input, and the 3D view's paint callback.

//!
//! Each panel's drawing sits in its own file below `app/`, as `impl ViewerApp` blocks: [`top_bar`],
//! [`transport`] (the bottom panel), [`side_panel`], [`view_3d`] and [`screenshot`].

mod errors;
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

use crate::camera::View;
use crate::colormap::ColorMap;
use crate::playback::{next_key, prev_key, PlayMeter, Playback};
use crate::renderer::MeshRenderer;
use crate::scene::{frame_colors, ColorOptions, FrameErrorSummary};
use crate::settings::{Compare, Settings};
use crate::stream::StreamInfo;
use crate::worker::{DecodedFrame, FrameSource, SnapshotOptions, Window};
use errors::ErrorSeries;
use screenshot::Screenshot;

/// Samples per pixel of the window (eframe's multisampling); the renderer's pipelines match it.
pub const MSAA_SAMPLES: u16 = 4;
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
    pub compare: Option<Compare>,
    /// Neither read nor write the saved settings (screenshot runs).
    pub no_persist: bool,
    /// Samples per pixel of the window; must be what eframe was given as `multisampling`.
    pub msaa: u32,
    /// Set when a `--screenshot` run fails (the stream did not open, or the PNG was not saved): the
    /// process then exits with an error.
    pub failure: Arc<Mutex<Option<String>>>,
}

/// Normals of one of the original's frames: (original id, frame, normals).
type OriginalNormals = (u64, usize, Arc<Vec<[f32; 3]>>);

struct Document {
    info: StreamInfo,
    source: FrameSource,
    mesh_id: u64,
    /// The stream's bytes (for the error series' own decoder).
    bytes: Arc<Vec<u8>>,
    /// The bytes-per-frame picture (see [`crate::timeline::bytes_image`]) and its largest frame.
    bytes_plot: Option<(egui::TextureHandle, usize)>,
}

/// The original animation: the one loaded (kept while another loads, and when that one fails),
/// the one loading, and the last failure.
#[derive(Default)]
pub struct OriginalSlot {
    loaded: Option<LoadedOriginal>,
    loading: Option<(PathBuf, Receiver<Result<Animation, String>>)>,
    error: Option<String>,
}

struct LoadedOriginal {
    path: PathBuf,
    anim: Arc<Animation>,
    id: u64,
}

impl OriginalSlot {
    /// A load of `path` has started; its answer comes on `rx`.
    fn start(&mut self, path: PathBuf, rx: Receiver<Result<Animation, String>>) {
        self.loading = Some((path, rx));
        self.error = None;
    }

    /// Takes a finished load: on success it replaces the loaded original (returns true), on
    /// failure the loaded one stays and the error is kept to show.
    fn poll(&mut self, id: impl FnOnce() -> u64) -> bool {
        let Some((path, rx)) = &self.loading else { return false };
        let r = match rx.try_recv() {
            Ok(r) => r,
            Err(TryRecvError::Empty) => return false,
            Err(TryRecvError::Disconnected) => Err("the loading thread stopped".into()),
        };
        let path = path.clone();
        self.loading = None;
        match r {
            Ok(anim) => {
                self.loaded = Some(LoadedOriginal { path, anim: Arc::new(anim), id: id() });
                true
            }
            Err(e) => {
                let kept = match &self.loaded {
                    Some(l) => format!(" (still showing {})", l.path.display()),
                    None => String::new(),
                };
                self.error = Some(format!("original {}: {e}{kept}", path.display()));
                false
            }
        }
    }

    fn clear(&mut self) {
        *self = OriginalSlot::default();
    }

    fn is_empty(&self) -> bool {
        self.loaded.is_none() && self.loading.is_none() && self.error.is_none()
    }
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

pub struct ViewerApp {
    settings: Settings,
    doc: Option<Document>,
    open_error: Option<String>,
    original: OriginalSlot,
    /// Per-frame max and RMS error of the open stream against the original.
    errors: Option<ErrorSeries>,
    /// Normals of the original's frame on screen (A/B and split views): (original id, frame, normals).
    original_normals: Option<OriginalNormals>,
    /// The vertex under the pointer in the 3D view and its error.
    hover: Option<(usize, f64)>,
    /// A one-line message (what was saved, where), shown in the top bar.
    status: Option<String>,
    show_help: bool,

    playback: Playback,
    shown: Option<Arc<DecodedFrame>>,
    colors: Option<Colors>,
    ids: u64,
    stream_text: String,
    original_text: String,
    mesh_path: Option<PathBuf>,
    has_renderer: bool,
    last_time: Option<f64>,
    frame_pending: Framing,
    meter: PlayMeter,
    ui_fps: f64,
    screenshot: Option<Screenshot>,
    notify: Arc<dyn Fn() + Send + Sync>,
    persist: bool,
    /// A file dialog open on its own thread (the UI keeps running): what it is for, and its answer.
    dialog: Option<(Pick, Receiver<Option<PathBuf>>)>,
    /// The window title last set.
    title: String,
    /// The screenshot button's result: the file saved, or why not.
    saved: Arc<Mutex<Option<Result<PathBuf, String>>>>,
    /// Where the followed mesh's centre was (follow mode).
    follow_center: Option<glam::Vec3>,
    failure: Arc<Mutex<Option<String>>>,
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
        let has_renderer = if let Some(rs) = &cc.wgpu_render_state {
            let r = MeshRenderer::new(&rs.device, rs.target_format, launch.msaa.max(1));
            rs.renderer.write().callback_resources.insert(r);
            true
        } else {
            false
        };
        ViewerApp::with_context(&cc.egui_ctx, cc.storage, has_renderer, launch)
    }

    /// Creates the app on an egui context (eframe's, or a bare one in tests), with the saved
    /// settings of `storage`; `has_renderer`: whether a [`MeshRenderer`] is installed in the
    /// context's paint callback resources.
    pub fn with_context(
        ctx: &egui::Context,
        storage: Option<&dyn eframe::Storage>,
        has_renderer: bool,
        launch: Launch,
    ) -> ViewerApp {
        let mut settings = if launch.no_persist { Settings::default() } else { Settings::from_storage(storage) };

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
        if let Some(c) = launch.compare {
            settings.compare = c;
        }
        let ctx = ctx.clone();
        let mut app = ViewerApp {
            playback: Playback::new(1, 30.0),
            settings,
            doc: None,
            open_error: (!has_renderer).then(|| "no wgpu renderer: the 3D view is unavailable".to_owned()),
            original: OriginalSlot::default(),
            errors: None,
            original_normals: None,
            hover: None,
            status: None,
            show_help: false,
            shown: None,
            colors: None,
            ids: 0,
            stream_text: String::new(),
            original_text: String::new(),
            mesh_path: launch.mesh.clone(),
            has_renderer,
            last_time: None,
            frame_pending: Framing::None,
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
            title: String::new(),
            saved: Arc::new(Mutex::new(None)),
            follow_center: None,
            failure: Arc::clone(&launch.failure),
        };
        if let Some(p) = &launch.stream {
            app.open_stream(p);
        }
        if let Some(p) = &launch.original {
            app.load_original(p);
        }
        if let Some(f) = launch.frame {
            let n = app.playback.frame_count();
            if app.doc.is_some() && f >= n {
                app.status = Some(format!("--frame {f}: the stream has frames 0 to {}; showing {}", n - 1, n - 1));
                eprintln!("hymesh-viewer: --frame {f}: the stream has frames 0 to {}; showing frame {}", n - 1, n - 1);
            }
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
    ///
    /// The stream is opened tolerantly ([`Decoder::new_tolerant`]): frames lost to damage are marked
    /// on the timeline and skipped by playback, and the rest plays.
    pub fn open_stream(&mut self, path: &Path) {
        self.stream_text = path.display().to_string();
        let opened = std::fs::read(path)
            .map_err(|e| e.to_string())
            .and_then(|b| Decoder::new_tolerant(b.clone()).map(|d| (d, b)).map_err(|e| e.to_string()));
        let (dec, bytes) = match opened {
            Ok(d) => d,
            Err(e) => {
                self.open_error = Some(format!("cannot open {}: {e}", path.display()));
                return;
            }
        };
        let info = StreamInfo::from_decoder(&dec, Some(path.to_path_buf()));
        let notify = Arc::clone(&self.notify);
        let bytes = Arc::new(bytes);
        let source = FrameSource::with_snapshots(
            dec,
            bytes.to_vec(),
            Window::default(),
            SnapshotOptions::default(),
            Box::new(move || notify()),
        );
        let mut pb = Playback::new(info.frame_count(), info.frame_rate());
        pb.set_speed(self.settings.speed);
        pb.looping = self.settings.looping;
        self.playback = pb;
        let canonical = path.canonicalize().unwrap_or_else(|_| path.to_path_buf());
        if self.settings.last_file.as_deref() != Some(canonical.as_path()) {
            self.frame_pending = Framing::Current;
        }
        self.settings.remember(&canonical);
        self.settings.last_file = Some(canonical);
        let mesh_id = self.next_id();
        self.doc = Some(Document { info, source, mesh_id, bytes, bytes_plot: None });
        self.shown = None;
        self.colors = None;
        self.errors = None;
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
        self.original.start(path.to_path_buf(), rx);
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
        let mut ids = self.ids;
        if self.original.poll(|| {
            ids += 1;
            ids
        }) {
            self.errors = None;
            self.original_normals = None;
            if let Some(l) = &self.original.loaded {
                if let Ok(c) = l.path.canonicalize() {
                    self.settings.remember(&c);
                }
            }
        }
        self.ids = ids;
    }

    /// Whether an original is loaded or loading (the top bar's Clear button).
    pub fn has_original(&self) -> bool {
        !self.original.is_empty()
    }

    /// Whether an original is being read.
    pub fn original_loading(&self) -> bool {
        self.original.loading.is_some()
    }

    /// The path of the loaded original, if any.
    pub fn original_path(&self) -> Option<&Path> {
        self.original.loaded.as_ref().map(|l| l.path.as_path())
    }

    /// The original, when it is loaded and fits the open stream; otherwise why not.
    fn matching_original(&self) -> Result<(&Arc<Animation>, u64), String> {
        let Some(LoadedOriginal { anim, id, .. }) = &self.original.loaded else {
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
        self.meter.interrupt();
    }

    fn handle_keys(&mut self, ctx: &egui::Context) {
        if ctx.egui_wants_keyboard_input() {
            return;
        }
        let keys = self.doc.as_ref().map(|d| d.info.keys.clone()).unwrap_or_default();
        let n = self.playback.frame_count();
        let events = ctx.input(|i| i.events.clone());
        let presses = |k: Key| key_presses(&events, k);
        for _ in 0..presses(Key::Space).total() {
            self.playback.toggle();
            self.meter.interrupt();
        }
        // Every press counts: ten quick presses within one frame step ten frames.
        let (r, l) = (presses(Key::ArrowRight), presses(Key::ArrowLeft));
        let steps = (r.plain + 10 * r.shifted) as i64 - (l.plain + 10 * l.shifted) as i64;
        if r.total() + l.total() > 0 {
            self.playback.step(steps);
        }
        for _ in 0..presses(Key::PageDown).total() + presses(Key::ArrowDown).total() {
            let f = next_key(&keys, self.playback.frame());
            self.seek(f);
        }
        for _ in 0..presses(Key::PageUp).total() + presses(Key::ArrowUp).total() {
            let f = prev_key(&keys, self.playback.frame());
            self.seek(f);
        }
        if presses(Key::Home).total() > 0 {
            self.seek(0);
        }
        if presses(Key::End).total() > 0 {
            self.seek(n - 1);
        }
        let toggled = |k: Key| presses(k).total() % 2 == 1;
        if presses(Key::F).total() > 0 {
            self.frame_pending = Framing::Current;
        }
        if presses(Key::A).total() > 0 {
            self.frame_pending = Framing::Animation;
        }
        if toggled(Key::W) {
            self.settings.wireframe = !self.settings.wireframe;
        }
        if toggled(Key::H) {
            self.settings.heatmap = !self.settings.heatmap;
        }
        if toggled(Key::L) {
            self.settings.flat = !self.settings.flat;
        }
        if toggled(Key::C) {
            self.settings.follow = !self.settings.follow;
        }
        if toggled(Key::G) {
            self.settings.grid = !self.settings.grid;
        }
        if toggled(Key::O) {
            self.settings.compare =
                if self.settings.compare == Compare::Original { Compare::Decoded } else { Compare::Original };
        }
        if toggled(Key::S) {
            self.settings.compare =
                if self.settings.compare == Compare::Split { Compare::Decoded } else { Compare::Split };
        }
        if toggled(Key::Y) {
            self.settings.compare =
                if self.settings.compare == Compare::Ghost { Compare::Decoded } else { Compare::Ghost };
        }
        if toggled(Key::P) {
            self.settings.side_panel = !self.settings.side_panel;
        }
        for (k, view) in [(Key::Num1, View::Front), (Key::Num3, View::Side), (Key::Num7, View::Top)] {
            if presses(k).total() > 0 {
                self.settings.camera.set_view(view);
            }
        }
        if presses(Key::X).total() > 0 {
            self.go_to_worst();
        }
        if (presses(Key::F1).total() + presses(Key::Questionmark).total()) % 2 == 1 {
            self.show_help = !self.show_help;
        }
        if presses(Key::Escape).total() > 0 {
            self.show_help = false;
        }
    }

    /// Seeks to the frame with the largest error (needs the error series).
    fn go_to_worst(&mut self) {
        if let Some(f) = self.errors.as_ref().and_then(|e| e.worst()).map(|w| w.0) {
            self.playback.pause();
            self.seek(f);
        }
    }

    /// Advances the clock, tells the worker, picks the frame to show, and colours it.
    fn update_frame(&mut self, now: f64) {
        let dt = self.last_time.map_or(0.0, |t| now - t);
        self.last_time = Some(now);
        if dt > 0.0 {
            self.ui_fps = if self.ui_fps > 0.0 { 0.9 * self.ui_fps + 0.1 / dt } else { 1.0 / dt };
        }
        let was_playing = self.playback.playing;
        let passed = self.playback.tick_frames(dt);
        let Some(doc) = &self.doc else { return };
        // Frames lost to damage are played over, not waited for.
        self.playback.skip_lost(&doc.source.lost());
        let want = self.playback.frame();
        doc.source.request(want, self.playback.looping);
        if was_playing {
            self.meter.seconds += dt.min(crate::playback::MAX_TICK);
        }
        let got = doc.source.get(want);
        if self.playback.playing && !self.meter.is_current(want) {
            self.meter.entered(want, passed, got.is_some());
        }
        match got {
            Some(f) => {
                self.meter.shown(want);
                self.shown = Some(f)
            }
            None => {
                if self.shown.is_none() {
                    self.shown = doc.source.nearest_before(want);
                }
            }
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
        // The per-frame series: bounds from the start, errors too once the original matches.
        if self.errors.as_ref().is_none_or(|e| e.key != (key.mesh_id, orig_id)) {
            let doc = self.doc.as_ref().expect("open");
            self.errors = Some(ErrorSeries::spawn(
                Arc::clone(&doc.bytes),
                doc.info.frame_count(),
                orig,
                (doc.mesh_id, orig_id),
                Arc::clone(&self.notify),
            ));
        }
    }

    /// What the 3D view's overlay says about the frame under the playhead: its number and kind,
    /// and whether what is on screen is that frame, one still decoding, or a stand-in for a lost one.
    pub fn overlay_text(&self) -> Option<String> {
        let doc = self.doc.as_ref()?;
        let f = self.playback.frame();
        let kind = doc.info.frames[f].kind;
        let mut text = format!("frame {f} / {}  ·  {}", doc.info.frame_count() - 1, kind.name());
        let shown = self.shown.as_ref().map(|s| s.index);
        if shown != Some(f) {
            let stale = match shown {
                Some(s) => format!(" (showing frame {s})"),
                None => String::new(),
            };
            if doc.source.error(f).is_some() {
                text.push_str(&format!("  ·  lost{stale}"));
            } else {
                text.push_str(&format!("  ·  decoding…{stale}"));
            }
        }
        Some(text)
    }

    /// The playback state (tests, `--screenshot`).
    pub fn playback(&self) -> &Playback {
        &self.playback
    }

    /// The settings as they would be saved.
    pub fn settings(&self) -> &Settings {
        &self.settings
    }

    /// The error of the stream's last failed open, if any.
    pub fn open_error(&self) -> Option<&str> {
        self.open_error.as_deref()
    }

    /// The frame on screen, if any.
    pub fn shown_frame(&self) -> Option<usize> {
        self.shown.as_ref().map(|f| f.index)
    }

    /// The frame's error summary, when the original is loaded and matches.
    pub fn error_summary(&self) -> Option<FrameErrorSummary> {
        self.colors.as_ref().and_then(|c| c.summary)
    }

    /// Frames lost to damage in the open stream.
    pub fn lost_frames(&self) -> Vec<std::ops::Range<usize>> {
        self.doc.as_ref().map(|d| d.source.lost()).unwrap_or_default()
    }

    /// The per-frame error series: (frame, max, rms) of the worst frame when complete.
    pub fn worst_frame(&self) -> Option<(usize, f64, f64)> {
        self.errors.as_ref().filter(|e| e.complete() && e.has_errors()).and_then(|e| e.worst())
    }

    /// The unit of distances: metres for a glTF original (its format's unit), else the data's own
    /// unnamed units.
    fn unit_name(&self) -> String {
        let gltf = self
            .original_path()
            .and_then(|p| p.extension())
            .is_some_and(|e| e.eq_ignore_ascii_case("gltf") || e.eq_ignore_ascii_case("glb"));
        if gltf { "m" } else { "units" }.to_owned()
    }

    /// A file name for what is saved from frame `f`: `STEM-frame-F.EXT`.
    fn output_path(&self, f: usize, ext: &str) -> PathBuf {
        let stem = self
            .doc
            .as_ref()
            .and_then(|d| d.info.path.as_ref())
            .and_then(|p| p.file_stem())
            .map(|s| s.to_string_lossy().into_owned())
            .unwrap_or_else(|| "hymesh".into());
        PathBuf::from(format!("{stem}-frame-{f}.{ext}"))
    }

    /// The in-window screenshot button: saves the window as PNG in the working directory.
    fn save_screenshot(&mut self, ctx: &egui::Context) {
        let path = self.output_path(self.playback.frame(), "png");
        let done = Arc::clone(&self.saved);
        let ctx2 = ctx.clone();
        ctx.request_screenshot(move |img| {
            let r = screenshot::save_color_image(&img, &path).map(|()| path.clone());
            *done.lock().unwrap_or_else(|e| e.into_inner()) = Some(r);
            ctx2.request_repaint();
        });
        self.status = Some("saving the screenshot…".into());
    }

    /// Writes the decoded frame on screen as OBJ (positions and the stream's triangles) in the
    /// working directory, whole or not at all.
    pub fn export_obj(&mut self) -> Option<PathBuf> {
        self.export_obj_in(Path::new("."))
    }

    /// [`ViewerApp::export_obj`] into `dir`; returns the file written.
    pub fn export_obj_in(&mut self, dir: &Path) -> Option<PathBuf> {
        let (doc, f) = (self.doc.as_ref()?, self.shown.as_ref()?);
        let path = dir.join(self.output_path(f.index, "obj"));
        let text = hymesh::io::obj_text(&f.positions, &doc.info.triangles);
        match hymesh::io::write_atomic(&path, text.as_bytes()) {
            Ok(()) => {
                self.status = Some(format!("saved decoded frame {} as {}", f.index, path.display()));
                Some(path)
            }
            Err(e) => {
                self.status = Some(format!("cannot export frame {}: {e}", f.index));
                None
            }
        }
    }

    /// Shows what the screenshot button saved, once it is saved.
    fn poll_saved(&mut self) {
        if let Some(r) = self.saved.lock().unwrap_or_else(|e| e.into_inner()).take() {
            self.status = Some(match r {
                Ok(p) => format!("saved the window as {}", p.display()),
                Err(e) => format!("cannot save the screenshot: {e}"),
            });
        }
    }

    /// Whether `--screenshot` found nothing to show (the stream failed to open).
    pub fn failed(&self) -> bool {
        self.open_error.is_some() && self.doc.is_none()
    }

    /// One frame of the whole window: input, the clock, and every panel. eframe calls it from
    /// [`eframe::App::ui`]; tests call it on a bare [`egui::Context`].
    pub fn show(&mut self, ui: &mut egui::Ui) {
        let ctx = ui.ctx().clone();
        let now = ctx.input(|i| i.time);
        self.handle_dropped_files(&ctx);
        self.poll_original();
        self.poll_dialog();
        self.handle_keys(&ctx);
        self.update_frame(now);
        if let Some(e) = &mut self.errors {
            e.poll();
        }
        self.poll_saved();
        self.update_title(&ctx);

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
        if self.settings.side_panel {
            egui::Panel::right("side").frame(panel).resizable(true).default_size(330.0).min_size(200.0).show(
                ui,
                |ui| {
                    self.side_panel(ui);
                },
            );
        }
        egui::CentralPanel::no_frame().show(ui, |ui| {
            self.view_3d(ui);
        });
        if self.show_help {
            self.help_window(&ctx);
        }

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

    /// The window title names the open file.
    fn update_title(&mut self, ctx: &egui::Context) {
        let name = self
            .doc
            .as_ref()
            .and_then(|d| d.info.path.as_ref())
            .and_then(|p| p.file_name())
            .map(|n| n.to_string_lossy().into_owned());
        let title = match name {
            Some(n) => format!("{n} — hymesh viewer"),
            None => "hymesh viewer".to_owned(),
        };
        if title != self.title {
            ctx.send_viewport_cmd(egui::ViewportCommand::Title(title.clone()));
            self.title = title;
        }
    }

    /// Whether the `?` / F1 help overlay is open.
    pub fn help_shown(&self) -> bool {
        self.show_help
    }

    /// The window title last set.
    pub fn title(&self) -> &str {
        &self.title
    }

    /// The `?` / F1 overlay: every key.
    fn help_window(&mut self, ctx: &egui::Context) {
        let mut open = true;
        egui::Window::new("Keys").open(&mut open).collapsible(false).resizable(false).show(ctx, |ui| {
            egui::Grid::new("keys").num_columns(2).striped(true).show(ui, |ui| {
                for (k, what) in HELP {
                    ui.label(egui::RichText::new(*k).strong());
                    ui.label(*what);
                    ui.end_row();
                }
            });
        });
        if !open {
            self.show_help = false;
        }
    }
}

/// The keys, as the help overlay and the README list them.
pub const HELP: &[(&str, &str)] = &[
    ("Space", "play / pause"),
    ("Left / Right", "step one frame (Shift: 10)"),
    ("Page Up / Down, Up / Down", "previous / next key frame"),
    ("Home / End", "first / last frame"),
    ("X", "go to the frame with the largest error"),
    ("O", "show the original / the decoded mesh (A/B)"),
    ("S", "split view: decoded | original, one camera"),
    ("Y", "ghost: the original's edges over the decoded mesh"),
    ("F, double click", "frame the current frame"),
    ("A", "frame the whole animation"),
    ("C", "follow the mesh (the camera keeps it centred)"),
    ("1 / 3 / 7", "front / side / top view"),
    ("W", "wireframe"),
    ("L", "flat shading"),
    ("G", "ground grid and axes"),
    ("H", "heatmap on / off"),
    ("P", "side panel on / off"),
    ("? or F1", "this help (Esc closes it)"),
    ("left drag", "orbit"),
    ("right / middle drag, Shift + drag", "pan"),
    ("wheel, pinch", "zoom"),
];

/// Presses of a key in one frame's events, with and without Shift.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Presses {
    pub plain: usize,
    pub shifted: usize,
}

impl Presses {
    pub fn total(&self) -> usize {
        self.plain + self.shifted
    }
}

/// Every press of `key` in `events` (key repeats included): several presses that arrive within
/// one frame each count, where `InputState::key_pressed` would report them once.
pub fn key_presses(events: &[egui::Event], key: Key) -> Presses {
    let mut p = Presses::default();
    for e in events {
        if let egui::Event::Key { key: k, pressed: true, modifiers, .. } = e {
            if *k == key {
                if modifiers.shift {
                    p.shifted += 1;
                } else {
                    p.plain += 1;
                }
            }
        }
    }
    p
}

/// What the camera is asked to frame on the next frame.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Framing {
    None,
    /// The frame under the playhead.
    Current,
    /// Every frame of the animation (the original's, or the decoded frames seen so far).
    Animation,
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
        self.show(ui);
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
                "hymesh-viewer: played {:.2} s at {:.2} fps target: {} ({:.1} fps shown, display {:.0} fps)",
                self.meter.seconds,
                self.playback.effective_fps(),
                self.meter.summary(),
                (self.meter.on_time + self.meter.shown_late) as f64 / self.meter.seconds,
                self.ui_fps
            );
        }
    }
}
