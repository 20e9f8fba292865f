//! Headless rendering through the app's own renderer (offscreen wgpu target, lavapipe in CI):
//! a known frame of a generated sequence with the heatmap on, asserted on its pixels.
//!
//! Without a wgpu adapter the tests print why and pass, unless HYMESH_REQUIRE_GPU=1 (CI), where
//! a missing adapter fails them.

use std::sync::Arc;
use std::time::Duration;

use glam::Vec3;
use hymesh::{Animation, Decoder, Device, EncodeOptions, Encoder, Threshold};
use hymesh_viewer::camera::OrbitCamera;
use hymesh_viewer::colormap::{luminance, ColorMap};
use hymesh_viewer::offscreen::{render, Headless, Image};
use hymesh_viewer::renderer::{ViewParams, BACKGROUND};
use hymesh_viewer::scene::{frame_colors, scene_frame, ColorOptions};
use hymesh_viewer::stream::StreamInfo;
use hymesh_viewer::worker::{DecodedFrame, FrameSource, Window};

const W: u32 = 480;
const H: u32 = 360;
/// Grid of N × N vertices over [-1, 1]² in the XY plane, with a small travelling wave in Z.
const N: usize = 33;
const T: f64 = 0.01;
const FRAME: usize = 5;

fn gpu() -> Option<Headless> {
    match Headless::new() {
        Ok(h) => {
            eprintln!("rendering on {} ({:?})", h.adapter_info.name, h.adapter_info.backend);
            Some(h)
        }
        Err(e) => {
            if std::env::var("HYMESH_REQUIRE_GPU").as_deref() == Ok("1") {
                panic!("HYMESH_REQUIRE_GPU=1, but {e}");
            }
            eprintln!("SKIPPED: {e}; set HYMESH_REQUIRE_GPU=1 to make this a failure");
            None
        }
    }
}

fn sequence() -> Animation {
    let mut tris = Vec::new();
    for j in 0..N - 1 {
        for i in 0..N - 1 {
            let v = (j * N + i) as u32;
            let n = N as u32;
            tris.push([v, v + 1, v + n + 1]);
            tris.push([v, v + n + 1, v + n]);
        }
    }
    let frames = (0..12)
        .map(|f| {
            let mut fr = Vec::with_capacity(N * N);
            for j in 0..N {
                for i in 0..N {
                    let x = -1.0 + 2.0 * i as f32 / (N - 1) as f32;
                    let y = -1.0 + 2.0 * j as f32 / (N - 1) as f32;
                    fr.push([x, y, 0.04 * (3.0 * x + 0.4 * f as f32).sin() * (2.0 * y).cos()]);
                }
            }
            fr
        })
        .collect();
    Animation::new(tris, frames).unwrap()
}

struct Setup {
    info: StreamInfo,
    decoded: Arc<DecodedFrame>,
    original: Animation,
    camera: OrbitCamera,
}

/// Encodes the sequence on the CPU and decodes frame [`FRAME`] the way the app does (worker thread).
fn setup() -> Setup {
    let original = sequence();
    let mut opts = EncodeOptions::new(Threshold::Absolute(T));
    opts.device = Device::Cpu;
    opts.keyframe_interval = 4;
    let enc = Encoder::new(opts).encode(&original).unwrap();
    let dec = Decoder::new(enc.bytes).unwrap();
    let info = StreamInfo::from_decoder(&dec, None);
    assert_ne!(info.frames[FRAME].kind, hymesh::FrameKind::Key, "the test frame should need a seek from a key frame");
    let source = FrameSource::spawn(dec, Window::default(), Box::new(|| {}));
    let decoded = source.wait_for(FRAME, true, Duration::from_secs(60)).unwrap();
    // Looking straight at the plane from +Z, framed as the app frames it.
    let mut camera = OrbitCamera { yaw: 0.0, pitch: 0.0, ..Default::default() };
    let (c, r) = hymesh_viewer::mesh::bounding_sphere(&decoded.positions).unwrap();
    camera.frame(c, r, W as f32 / H as f32);
    Setup { info, decoded, original, camera }
}

fn draw(h: &Headless, s: &Setup, original: &[[f32; 3]], opts: ColorOptions, wireframe: bool, name: &str) -> Image {
    let (colors, summary) = frame_colors(&s.decoded.positions, Some(original), T, &opts);
    assert!(summary.is_some());
    let scene = scene_frame(&s.info, 1, &s.decoded, 1, Arc::new(colors));
    let view = ViewParams::from_camera(&s.camera, W as f32 / H as f32, wireframe);
    let img = render(h, &scene, &view, W, H);
    let dir = std::path::Path::new(env!("CARGO_TARGET_TMPDIR"));
    let path = dir.join(name);
    img.save_png(&path).unwrap();
    eprintln!("wrote {}", path.display());
    img
}

/// Pixel position of a world point.
fn project(cam: &OrbitCamera, p: [f32; 3]) -> (f32, f32) {
    let c = cam.view_proj(W as f32 / H as f32) * Vec3::from(p).extend(1.0);
    let (x, y) = (c.x / c.w, c.y / c.w);
    ((x + 1.0) * 0.5 * W as f32, (1.0 - y) * 0.5 * H as f32)
}

fn is_background(px: [u8; 4]) -> bool {
    (0..3).all(|c| (px[c] as i32 - BACKGROUND[c] as i32).abs() <= 2)
}

/// The position t in [0, 1] on `map` whose colour, under any uniform shading factor, best explains
/// the pixel.
fn best_t(map: ColorMap, px: [u8; 4]) -> f32 {
    let c = Vec3::new(px[0] as f32, px[1] as f32, px[2] as f32);
    let mut best = (f32::INFINITY, 0.0);
    for i in 0..=200 {
        let t = i as f32 / 200.0;
        let m = map.sample(t);
        let e = Vec3::new(m[0] as f32, m[1] as f32, m[2] as f32);
        let s = (c.dot(e) / e.dot(e).max(1.0)).clamp(0.5, 1.5);
        let d = (c - e * s).length_squared();
        if d < best.0 {
            best = (d, t);
        }
    }
    best.1
}

#[test]
fn heatmap_frame_renders_where_and_how_expected() {
    let Some(h) = gpu() else { return };
    let s = setup();
    // An original whose error field is known exactly: each decoded vertex displaced along Z by
    // error = T · (x + 1) / 2, from 0 on the left edge to T on the right.
    let known: Vec<[f32; 3]> =
        s.decoded.positions.iter().map(|p| [p[0], p[1], p[2] + (T as f32) * (p[0] + 1.0) * 0.5]).collect();
    let opts = ColorOptions { heatmap: true, map: ColorMap::Viridis, highlight: false, highlight_fraction: 1.0 };
    let img = draw(&h, &s, &known, opts, false, "heatmap-ramp.png");

    // The mesh covers the projected bounds of the frame, and nothing outside them.
    let pts: Vec<(f32, f32)> = s.decoded.positions.iter().map(|&p| project(&s.camera, p)).collect();
    let (x0, x1) = pts.iter().fold((f32::MAX, f32::MIN), |(a, b), p| (a.min(p.0), b.max(p.0)));
    let (y0, y1) = pts.iter().fold((f32::MAX, f32::MIN), |(a, b), p| (a.min(p.1), b.max(p.1)));
    assert!(x0 > 5.0 && x1 < W as f32 - 5.0 && y0 > 5.0 && y1 < H as f32 - 5.0, "mesh off screen: {x0} {x1} {y0} {y1}");
    assert!((y1 - y0) > 0.5 * H as f32, "framing leaves the mesh small: {} px tall", y1 - y0);
    let (mut inside, mut inside_bg, mut outside_fg) = (0, 0, 0);
    for y in 0..H {
        for x in 0..W {
            let (fx, fy) = (x as f32 + 0.5, y as f32 + 0.5);
            let bg = is_background(img.pixel(x, y));
            if fx > x0 + 6.0 && fx < x1 - 6.0 && fy > y0 + 6.0 && fy < y1 - 6.0 {
                inside += 1;
                inside_bg += bg as usize;
            } else if fx < x0 - 3.0 || fx > x1 + 3.0 || fy < y0 - 3.0 || fy > y1 + 3.0 {
                outside_fg += !bg as usize;
            }
        }
    }
    assert!(inside > 30_000, "only {inside} pixels inside");
    assert_eq!(inside_bg, 0, "{inside_bg} background pixels inside the mesh");
    assert_eq!(outside_fg, 0, "{outside_fg} mesh pixels outside its bounds");

    // Across the middle row, the colour follows the known error from 0 (left) to T (right).
    let ym = ((y0 + y1) / 2.0) as u32;
    let mut ts = Vec::new();
    for k in 0..=10 {
        let u = 0.05 + 0.9 * k as f32 / 10.0;
        let x = (x0 + u * (x1 - x0)) as u32;
        let t = best_t(ColorMap::Viridis, img.pixel(x, ym));
        assert!(
            (t - u).abs() < 0.1,
            "at {:.0} % across, colour {:?} reads as {t:.2} of T",
            u * 100.0,
            img.pixel(x, ym)
        );
        ts.push(t);
    }
    assert!(ts.windows(2).all(|w| w[1] + 0.02 >= w[0]), "not increasing: {ts:?}");
    // High error is bright yellow-green, low error dark purple.
    let right = img.pixel((x0 + 0.95 * (x1 - x0)) as u32, ym);
    let left = img.pixel((x0 + 0.05 * (x1 - x0)) as u32, ym);
    assert!(right[1] > 170 && right[2] < 110, "right (high error) {right:?}");
    assert!(left[2] > left[1] && left[1] < 60, "left (low error) {left:?}");
    assert!(luminance([right[0], right[1], right[2]]) > 5.0 * luminance([left[0], left[1], left[2]]));

    // The wireframe overlay darkens the mesh along its edges and leaves the background alone.
    let wired = draw(&h, &s, &known, opts, true, "heatmap-wireframe.png");
    let (mut changed, mut total, mut bg_changed) = (0, 0, 0);
    for y in 0..H {
        for x in 0..W {
            let (a, b) = (img.pixel(x, y), wired.pixel(x, y));
            if is_background(a) {
                let (fx, fy) = (x as f32 + 0.5, y as f32 + 0.5);
                let far = fx < x0 - 3.0 || fx > x1 + 3.0 || fy < y0 - 3.0 || fy > y1 + 3.0;
                bg_changed += (far && a != b) as usize;
                continue;
            }
            total += 1;
            if luminance([b[0], b[1], b[2]]) < luminance([a[0], a[1], a[2]]) * 0.9 {
                changed += 1;
            }
        }
    }
    assert!(changed * 20 > total, "wireframe darkened only {changed} of {total} mesh pixels");
    assert!(changed * 10 < total * 9, "wireframe darkened {changed} of {total}: not an overlay");
    assert_eq!(bg_changed, 0, "wireframe drew {bg_changed} pixels off the mesh");
}

#[test]
fn real_codec_error_is_highlighted_on_the_right_vertices() {
    let Some(h) = gpu() else { return };
    let s = setup();
    let original = &s.original.frames[FRAME];
    let errors = hymesh_viewer::colormap::vertex_errors(original, &s.decoded.positions);
    let (max, _) = hymesh::metrics::frame_errors(original, &s.decoded.positions);
    assert!(max <= T && max > 0.0, "codec error {max} vs T {T}");
    let frac = 0.6f32;
    let opts = ColorOptions { heatmap: true, map: ColorMap::Turbo, highlight: true, highlight_fraction: frac };
    let img = draw(&h, &s, original, opts, false, "heatmap-highlight.png");
    let is_magenta = |p: [u8; 4]| p[0] > 150 && p[2] > 150 && (p[1] as i32) < 60;
    let (mut high, mut low) = (0, 0);
    for (v, &e) in errors.iter().enumerate() {
        let t = e / T as f32;
        // Vertices clearly above or below the fraction, away from the border.
        let (i, j) = (v % N, v / N);
        if i == 0 || j == 0 || i == N - 1 || j == N - 1 || (t - frac).abs() < 0.1 {
            continue;
        }
        let (x, y) = project(&s.camera, s.decoded.positions[v]);
        let px = img.pixel(x as u32, y as u32);
        if t > frac {
            assert!(is_magenta(px), "vertex {v} (error {t:.2} T) at ({x:.0}, {y:.0}) is {px:?}, not highlighted");
            high += 1;
        } else {
            assert!(!is_magenta(px), "vertex {v} (error {t:.2} T) at ({x:.0}, {y:.0}) is highlighted");
            low += 1;
        }
    }
    assert!(high > 0 && low > 0, "need vertices on both sides of the fraction: {high} above, {low} below");
}

/// The ghost comparison: the original's edges drawn over the decoded mesh appear in the ghost
/// colour over the mesh and hardly outside it; flat shading changes the shading of the wavy surface
/// (each triangle one shade) but not where the mesh is.
#[test]
fn ghost_overlay_and_flat_shading() {
    use hymesh_viewer::offscreen::render_with_ghost;
    let Some(h) = gpu() else { return };
    let s = setup();
    let opts = ColorOptions { heatmap: false, map: ColorMap::Viridis, highlight: false, highlight_fraction: 1.0 };
    let orig = &s.original.frames[FRAME];
    let (colors, _) = frame_colors(&s.decoded.positions, Some(orig), T, &opts);
    let colors = Arc::new(colors);
    let scene = scene_frame(&s.info, 1, &s.decoded, 1, Arc::clone(&colors));
    let normals = Arc::new(hymesh_viewer::mesh::vertex_normals(orig, &s.info.triangles));
    let ghost = hymesh_viewer::renderer::SceneFrame {
        frame_id: 1 << 40,
        positions: Arc::new(orig.clone()),
        normals,
        ..scene.clone()
    };
    let view = ViewParams::from_camera(&s.camera, W as f32 / H as f32, false);
    let plain = render(&h, &scene, &view, W, H);
    let ghosted = render_with_ghost(&h, &scene, Some(&ghost), &view, W, H);
    let dir = std::path::Path::new(env!("CARGO_TARGET_TMPDIR"));
    ghosted.save_png(&dir.join("ghost.png")).unwrap();
    let cyanish = |p: [u8; 4]| p[2] as i32 > p[0] as i32 + 40 && p[1] as i32 > p[0] as i32 + 40;
    let (mut inside, mut outside) = (0, 0);
    for y in 0..H {
        for x in 0..W {
            let (a, b) = (plain.pixel(x, y), ghosted.pixel(x, y));
            if cyanish(b) && !cyanish(a) {
                if is_background(a) {
                    outside += 1;
                } else {
                    inside += 1;
                }
            }
        }
    }
    assert!(inside > 2000, "ghost edges over the mesh: {inside} pixels");
    assert!(outside < inside / 20, "ghost edges off the mesh: {outside} pixels");

    let flat_view = ViewParams { flat: true, ..view };
    let flat = render(&h, &scene, &flat_view, W, H);
    flat.save_png(&dir.join("flat.png")).unwrap();
    let (mut cover, mut differ) = (0usize, 0usize);
    for y in 0..H {
        for x in 0..W {
            let (a, b) = (plain.pixel(x, y), flat.pixel(x, y));
            cover += (is_background(a) != is_background(b)) as usize;
            differ += (a != b) as usize;
        }
    }
    assert!(differ > 1000, "flat shading changed {differ} pixels");
    assert!(cover < 200, "flat shading moved the mesh's outline: {cover} pixels");
}
