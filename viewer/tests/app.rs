//! The whole app driven headless: a bare egui context runs `ViewerApp::show` frame by frame with
//! synthetic input (keys, pointer drags, window sizes), no window and no GPU. Each test is the
//! repro of a bug of issue 34, or checks a comparison feature.

use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use egui::{Event, Key, Modifiers, PointerButton, Pos2, RawInput, Rect, Vec2};
use hymesh::{Animation, Decoder, Device, EncodeOptions, Encoder, Threshold};
use hymesh_viewer::app::{Launch, ViewerApp};

const V_SIDE: usize = 12;

fn animation(frames: usize) -> Animation {
    let n = V_SIDE;
    let mut tris = Vec::new();
    for j in 0..n - 1 {
        for i in 0..n - 1 {
            let v = (j * n + i) as u32;
            tris.push([v, v + 1, v + n as u32 + 1]);
            tris.push([v, v + n as u32 + 1, v + n as u32]);
        }
    }
    let frames = (0..frames)
        .map(|f| {
            (0..n * n)
                .map(|k| {
                    let (x, y) = ((k % n) as f32 / n as f32, (k / n) as f32 / n as f32);
                    // It walks along +X, as the chicken walks off screen.
                    [x + 0.05 * f as f32, y, 0.1 * (4.0 * x + 0.3 * f as f32).sin()]
                })
                .collect()
        })
        .collect();
    Animation::new(tris, frames).unwrap()
}

fn dir() -> PathBuf {
    let d = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("viewer-app-tests");
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// Writes `NAME.hym` (key frames every `key_interval`) and the original `NAME.pc2` + `NAME.obj`.
fn files(name: &str, frames: usize, key_interval: u32) -> (PathBuf, PathBuf, Vec<u8>) {
    let anim = animation(frames);
    let mut opts = EncodeOptions::new(Threshold::Absolute(0.002));
    opts.device = Device::Cpu;
    opts.keyframe_interval = key_interval;
    let bytes = Encoder::new(opts).encode(&anim).unwrap().bytes;
    let d = dir();
    let (hym, pc2) = (d.join(format!("{name}.hym")), d.join(format!("{name}.pc2")));
    std::fs::write(&hym, &bytes).unwrap();
    hymesh::io::write_pc2(&pc2, &anim).unwrap();
    (hym, pc2, bytes)
}

struct Harness {
    ctx: egui::Context,
    app: ViewerApp,
    time: f64,
    size: Vec2,
}

impl Harness {
    fn new(launch: Launch, size: Vec2) -> Harness {
        let ctx = egui::Context::default();
        let app = ViewerApp::with_context(&ctx, None, false, Launch { no_persist: true, ..launch });
        Harness { ctx, app, time: 0.0, size }
    }

    fn frame(&mut self, events: Vec<Event>) {
        let input = RawInput {
            screen_rect: Some(Rect::from_min_size(Pos2::ZERO, self.size)),
            time: Some(self.time),
            events,
            ..Default::default()
        };
        let app = &mut self.app;
        let _ = self.ctx.run_ui(input, |ui| app.show(ui));
        self.time += 1.0 / 30.0;
    }

    /// Runs frames (real time passing, for the worker threads) until `done` or a timeout.
    fn until(&mut self, what: &str, mut done: impl FnMut(&ViewerApp) -> bool) {
        let deadline = Instant::now() + Duration::from_secs(30);
        while !done(&self.app) {
            assert!(Instant::now() < deadline, "timed out waiting for {what}");
            self.frame(Vec::new());
            std::thread::sleep(Duration::from_millis(2));
        }
        self.frame(Vec::new());
    }

    fn settle(&mut self) {
        self.until("the frame", |a| {
            a.shown_frame() == Some(a.playback().frame()) || a.overlay_text().is_some_and(|t| t.contains("lost"))
        });
    }
}

fn key(k: Key, shift: bool) -> Event {
    let modifiers = if shift { Modifiers::SHIFT } else { Modifiers::NONE };
    Event::Key { key: k, physical_key: None, pressed: true, repeat: false, modifiers }
}

fn open(hym: &Path, original: Option<&Path>, size: Vec2) -> Harness {
    let launch = Launch {
        stream: Some(hym.to_path_buf()),
        original: original.map(Path::to_path_buf),
        msaa: 1,
        ..Default::default()
    };
    let mut h = Harness::new(launch, size);
    h.settle();
    if original.is_some() {
        h.until("the original", |a| a.error_summary().is_some());
    }
    h
}

/// Bug 1: a failed original load kept nothing; now the good original stays, and the error shows.
#[test]
fn a_failed_original_load_keeps_the_loaded_one() {
    let (hym, pc2, _) = files("keep", 20, 0);
    let mut h = open(&hym, Some(&pc2), Vec2::new(1280.0, 800.0));
    let bad = dir().join("not-an-animation.png");
    std::fs::write(&bad, b"\x89PNG not really").unwrap();
    for p in [bad.as_path(), Path::new("/nonexistent/dir/x.pc2")] {
        h.app.load_original(p);
        h.until("the failed load", |a| !a.original_loading());
        assert!(h.app.error_summary().is_some(), "the heatmap's original was dropped after loading {}", p.display());
        assert_eq!(h.app.original_path(), Some(pc2.as_path()));
    }
}

/// Bug 5: ten quick Left presses within one frame step ten frames, not one.
#[test]
fn quick_key_presses_each_count() {
    let (hym, _, _) = files("keys", 40, 0);
    let mut h = open(&hym, None, Vec2::new(1280.0, 800.0));
    let start = 25;
    h.frame(vec![key(Key::End, false)]);
    assert_eq!(h.app.playback().frame(), 39);
    for _ in 0..14 {
        h.frame(vec![key(Key::ArrowLeft, false)]);
    }
    assert_eq!(h.app.playback().frame(), start);
    h.frame((0..10).map(|_| key(Key::ArrowLeft, false)).collect());
    assert_eq!(h.app.playback().frame(), start - 10);
    h.frame(vec![key(Key::ArrowRight, true), key(Key::ArrowRight, false), key(Key::ArrowRight, false)]);
    assert_eq!(h.app.playback().frame(), start + 2);
}

/// Bug 4: on a stream with a damaged frame, the lost frames are known at once, the overlay says
/// so instead of "decoding…" forever, and playback plays over them.
#[test]
fn lost_frames_are_marked_and_played_over() {
    let (_, _, mut bytes) = files("damaged-src", 30, 10);
    let e = Decoder::new(bytes.clone()).unwrap().frames()[14];
    bytes[e.offset as usize + 2] ^= 0x5a;
    let hym = dir().join("damaged.hym");
    std::fs::write(&hym, &bytes).unwrap();
    let mut h = Harness::new(
        Launch { stream: Some(hym), frame: Some(16), msaa: 1, ..Default::default() },
        Vec2::new(1280.0, 800.0),
    );
    h.until("the lost frame's overlay", |a| a.overlay_text().is_some_and(|t| t.contains("lost")));
    assert_eq!(h.app.lost_frames(), vec![14..20]);
    let t = h.app.overlay_text().unwrap();
    assert!(!t.contains("decoding"), "{t}");
    // Play from frame 12: it goes past the lost frames without stopping in them.
    h.frame(vec![key(Key::Home, false)]);
    for _ in 0..12 {
        h.frame(vec![key(Key::ArrowRight, false)]);
    }
    h.settle();
    h.frame(vec![key(Key::Space, false)]);
    let deadline = Instant::now() + Duration::from_secs(30);
    let mut seen = Vec::new();
    while h.app.playback().frame() < 22 {
        assert!(Instant::now() < deadline, "playback stalled at {}", h.app.playback().frame());
        h.frame(Vec::new());
        assert!(h.app.playback().playing, "playback stopped at frame {}", h.app.playback().frame());
        seen.push(h.app.playback().frame());
        std::thread::sleep(Duration::from_millis(10));
    }
    assert!(seen.iter().all(|f| !(14..20).contains(f)), "played into the lost frames: {seen:?}");
}

/// Bug 6: at 960×600 every button stays on screen (across: the side panel scrolls down); the side panel's edge resizes the panel
/// instead of orbiting the camera.
#[test]
fn a_narrow_window_keeps_every_button_and_the_panel_edge() {
    let (hym, pc2, _) = files("narrow", 20, 0);
    let size = Vec2::new(960.0, 600.0);
    let mut h = open(&hym, Some(&pc2), size);
    h.frame(Vec::new());
    let off: Vec<Rect> = h.ctx.viewport(|v| {
        v.prev_pass
            .widgets
            .layers()
            .flat_map(|(_, ws)| ws.iter())
            .filter(|w| w.sense.senses_click() && w.visible && w.rect.is_positive())
            .filter(|w| w.rect.right() > size.x + 0.5)
            .map(|w| w.rect)
            .collect()
    });
    assert!(off.is_empty(), "widgets off screen: {off:?}");

    // Drag the side panel's edge 60 points to the left.
    let camera = h.app.settings().camera;
    // The panel's resize handle: a tall, thin drag area at its edge.
    let edge = h.ctx.viewport(|v| {
        v.prev_pass
            .widgets
            .layers()
            .flat_map(|(_, ws)| ws.iter())
            .filter(|w| w.sense.senses_drag() && w.rect.width() < 24.0 && w.rect.height() > 200.0)
            .map(|w| w.rect.center().x)
            // Not the side panel's scroll bar, at the window's right edge.
            .filter(|&x| x < size.x - 100.0)
            .reduce(f32::min)
    });
    eprintln!("side panel edge at x = {edge:?}");
    let edge = edge.expect("the side panel's resize handle");
    let y = 250.0;
    h.frame(vec![Event::PointerMoved(Pos2::new(edge, y))]);
    h.frame(vec![Event::PointerButton {
        pos: Pos2::new(edge, y),
        button: PointerButton::Primary,
        pressed: true,
        modifiers: Modifiers::NONE,
    }]);
    for i in 1..=6 {
        h.frame(vec![Event::PointerMoved(Pos2::new(edge - 10.0 * i as f32, y))]);
    }
    h.frame(vec![Event::PointerButton {
        pos: Pos2::new(edge - 60.0, y),
        button: PointerButton::Primary,
        pressed: false,
        modifiers: Modifiers::NONE,
    }]);
    h.frame(Vec::new());
    assert_eq!(h.app.settings().camera, camera, "dragging the panel edge orbited the camera");
    // And the panel can be hidden (P), giving the view the whole width.
    assert!(h.app.settings().side_panel);
    h.frame(vec![key(Key::P, false)]);
    assert!(!h.app.settings().side_panel);
}

/// Bug 7: the window title names the file; a missing file's error names its path once.
#[test]
fn the_title_names_the_file_and_errors_name_the_path_once() {
    let (hym, _, _) = files("titled", 10, 0);
    let mut h = open(&hym, None, Vec2::new(1280.0, 800.0));
    assert!(h.app.title().starts_with("titled.hym"), "{}", h.app.title());
    let missing = dir().join("missing-file.hym");
    h.app.open_stream(&missing);
    let e = h.app.open_error().unwrap().to_owned();
    assert_eq!(e.matches("missing-file.hym").count(), 1, "{e}");
    // The failed open keeps the stream that was open.
    h.frame(Vec::new());
    assert!(h.app.title().starts_with("titled.hym"));
}

/// The error series: the worst frame is found, and X goes there.
#[test]
fn go_to_the_worst_frame() {
    let (hym, pc2, _) = files("worst", 30, 0);
    let mut h = open(&hym, Some(&pc2), Vec2::new(1280.0, 800.0));
    h.until("the error series", |a| a.worst_frame().is_some());
    let (f, max, rms) = h.app.worst_frame().unwrap();
    assert!(max > 0.0 && max <= 0.002 + 1e-9 && rms <= max, "{max} {rms}");
    h.frame(vec![key(Key::X, false)]);
    assert_eq!(h.app.playback().frame(), f);
    h.settle();
    let s = h.app.error_summary().unwrap();
    assert!((s.max - max).abs() < 1e-12, "frame {f}: {} vs {max}", s.max);
}

/// Follow mode: as the mesh walks along +X (0.05 a frame), the camera's target goes with it.
#[test]
fn the_camera_follows_the_mesh() {
    let (hym, _, _) = files("follow", 30, 0);
    let mut h = open(&hym, None, Vec2::new(1280.0, 800.0));
    h.frame(vec![key(Key::C, false)]);
    assert!(h.app.settings().follow);
    let x0 = h.app.settings().camera.target[0];
    for _ in 0..10 {
        h.frame(vec![key(Key::ArrowRight, false)]);
        h.settle();
    }
    let moved = h.app.settings().camera.target[0] - x0;
    assert!((moved - 0.5).abs() < 0.02, "the target moved {moved}");
    // Without follow it stays.
    h.frame(vec![key(Key::C, false)]);
    let x1 = h.app.settings().camera.target[0];
    h.frame(vec![key(Key::ArrowRight, false)]);
    h.settle();
    assert_eq!(h.app.settings().camera.target[0], x1);
}

/// A/B, split and ghost switch with their keys; exporting the frame writes an OBJ with its vertices.
#[test]
fn comparison_modes_and_obj_export() {
    use hymesh_viewer::settings::Compare;
    let (hym, pc2, _) = files("compare", 10, 0);
    let mut h = open(&hym, Some(&pc2), Vec2::new(1280.0, 800.0));
    for (k, want) in
        [(Key::O, Compare::Original), (Key::O, Compare::Decoded), (Key::S, Compare::Split), (Key::Y, Compare::Ghost)]
    {
        h.frame(vec![key(k, false)]);
        assert_eq!(h.app.settings().compare, want);
    }
    // ? and F1 open the key overlay, Esc closes it.
    h.frame(vec![key(Key::F1, false)]);
    assert!(h.app.help_shown());
    h.frame(vec![key(Key::Escape, false)]);
    assert!(!h.app.help_shown());
    h.frame(vec![key(Key::Questionmark, false)]);
    assert!(h.app.help_shown());
    let p = h.app.export_obj_in(&dir()).expect("exported");
    assert_eq!(p, dir().join("compare-frame-0.obj"));
    let mesh = hymesh::io::read_obj(&p).unwrap();
    assert_eq!(mesh.positions.len(), V_SIDE * V_SIDE);
}
