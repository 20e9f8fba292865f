//! The command line's checks (issue 34's small bugs), run on the real binary: values outside their
//! documented range are refused, an out-of-range `--frame` is an error for `--render`, and a
//! missing file's error names it once. None of these needs a window or a GPU: they fail before.

use std::process::Command;

fn viewer(args: &[&str]) -> (bool, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_hymesh-viewer")).args(args).output().expect("run hymesh-viewer");
    (out.status.success(), String::from_utf8_lossy(&out.stderr).into_owned())
}

#[test]
fn out_of_range_values_are_refused() {
    for (args, says) in [
        (&["--msaa", "2", "--render", "/tmp/x.png", "x.hym"][..], "1 or 4"),
        (&["--msaa", "8", "--render", "/tmp/x.png", "x.hym"][..], "1 or 4"),
        (&["--highlight", "3", "--render", "/tmp/x.png", "x.hym"][..], "outside 0 to 1"),
        (&["--highlight=-0.5", "--render", "/tmp/x.png", "x.hym"][..], "outside 0 to 1"),
    ] {
        let (ok, err) = viewer(args);
        assert!(!ok, "{args:?} was accepted");
        assert!(err.contains(says), "{args:?}: {err}");
    }
}

#[test]
fn a_frame_past_the_end_and_a_missing_file_are_errors() {
    let dir = std::path::PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("viewer-cli-tests");
    std::fs::create_dir_all(&dir).unwrap();
    let frames: Vec<Vec<[f32; 3]>> =
        (0..10).map(|f| vec![[f as f32 * 0.1, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]]).collect();
    let anim = hymesh::Animation::new(vec![[0, 1, 2]], frames).unwrap();
    let mut opts = hymesh::EncodeOptions::new(hymesh::Threshold::Absolute(0.01));
    opts.device = hymesh::Device::Cpu;
    let hym = dir.join("ten.hym");
    std::fs::write(&hym, hymesh::Encoder::new(opts).encode(&anim).unwrap().bytes).unwrap();
    let png = dir.join("never.png");
    let (ok, err) = viewer(&[hym.to_str().unwrap(), "--frame", "9999", "--render", png.to_str().unwrap()]);
    assert!(!ok && err.contains("--frame 9999") && err.contains("0 to 9"), "{err}");
    assert!(!png.exists());
    let missing = dir.join("no-such-file.hym");
    let (ok, err) = viewer(&[missing.to_str().unwrap(), "--render", png.to_str().unwrap()]);
    assert!(!ok);
    assert_eq!(err.matches("no-such-file.hym").count(), 1, "{err}");
}
