//! The real window under Xvfb (lavapipe): `--screenshot` runs, as issue 34's scripted checks.
//! Without `xvfb-run` the tests print `SKIPPED` and pass, unless HYMESH_REQUIRE_GPU=1 (CI, which
//! installs it), where that is a failure.

use std::path::PathBuf;
use std::process::Command;

fn xvfb() -> bool {
    let found = Command::new("sh").args(["-c", "command -v xvfb-run"]).output().is_ok_and(|o| o.status.success());
    if !found {
        if std::env::var("HYMESH_REQUIRE_GPU").as_deref() == Ok("1") {
            panic!("HYMESH_REQUIRE_GPU=1, but xvfb-run is not installed");
        }
        eprintln!("SKIPPED: no xvfb-run");
    }
    found
}

fn run(args: &[&str]) -> (i32, String) {
    let runtime = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("xdg-runtime");
    std::fs::create_dir_all(&runtime).unwrap();
    let out = Command::new("xvfb-run")
        .args(["-a", "-s", "-screen 0 1280x800x24", env!("CARGO_BIN_EXE_hymesh-viewer")])
        .args(args)
        .env("XDG_RUNTIME_DIR", &runtime)
        .output()
        .expect("run xvfb-run");
    (out.status.code().unwrap_or(-1), String::from_utf8_lossy(&out.stderr).into_owned())
}

fn stream(name: &str) -> PathBuf {
    let dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("viewer-window-tests");
    std::fs::create_dir_all(&dir).unwrap();
    // 900 vertices walking for 120 frames.
    let n = 30;
    let mut tris = Vec::new();
    for j in 0..n - 1 {
        for i in 0..n - 1 {
            let v = (j * n + i) as u32;
            tris.push([v, v + 1, v + n as u32 + 1]);
            tris.push([v, v + n as u32 + 1, v + n as u32]);
        }
    }
    let frames = (0..120)
        .map(|f| {
            (0..n * n)
                .map(|k| {
                    let (x, y) = ((k % n) as f32 / n as f32, (k / n) as f32 / n as f32);
                    [x, y, 0.1 * (5.0 * x + 0.2 * f as f32).sin()]
                })
                .collect()
        })
        .collect();
    let anim = hymesh::Animation::new(tris, frames).unwrap();
    let mut opts = hymesh::EncodeOptions::new(hymesh::Threshold::Absolute(0.002));
    opts.device = hymesh::Device::Cpu;
    let p = dir.join(name);
    std::fs::write(&p, hymesh::Encoder::new(opts).encode(&anim).unwrap().bytes).unwrap();
    p
}

/// `--screenshot` of a stream that does not open saves the window (with the error) but fails.
#[test]
fn a_screenshot_of_a_stream_that_did_not_open_fails() {
    if !xvfb() {
        return;
    }
    let png = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("no-stream.png");
    let (code, err) = run(&["/nonexistent/clip.hym", "--screenshot", png.to_str().unwrap()]);
    assert_ne!(code, 0, "{err}");
    assert!(err.contains("cannot open /nonexistent/clip.hym"), "{err}");
}

/// A played run reports every due frame: on time + late = due, and due matches the time played.
#[test]
fn a_played_screenshot_run_counts_every_due_frame() {
    if !xvfb() {
        return;
    }
    let hym = stream("played.hym");
    let png = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("played.png");
    let (code, err) = run(&[hym.to_str().unwrap(), "--play", "--delay", "2", "--screenshot", png.to_str().unwrap()]);
    assert_eq!(code, 0, "{err}");
    // "played 2.03 s at 30.00 fps target: 61 frames due: 58 shown on time, 3 late (2 of them skipped) ..."
    let line = err.lines().find(|l| l.contains("frames due")).unwrap_or_else(|| panic!("no play summary: {err}"));
    let num = |after: &str| -> f64 {
        let rest = &line[line.find(after).unwrap_or_else(|| panic!("{after} in {line}")) + after.len()..];
        rest.trim_start().split(|c: char| !(c.is_ascii_digit() || c == '.')).next().unwrap().parse().unwrap()
    };
    let (secs, due) = (num("played"), num("target:"));
    let (on_time, late) = (num("due:"), num("on time,"));
    assert_eq!(on_time + late, due, "{line}");
    // 30 fps over the seconds played, give or take the first and last frame.
    assert!((due - 30.0 * secs).abs() <= 2.0, "{line}");
}
