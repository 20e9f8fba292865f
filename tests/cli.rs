//! The `hymesh` command line on the bundled sample, on generated data, and on the shared data sets.

mod common;

use std::path::{Path, PathBuf};
use std::process::Command;

use common::{animate, grid, Motion};

fn hymesh() -> Command {
    Command::new(env!("CARGO_BIN_EXE_hymesh"))
}

fn run_ok(cmd: &mut Command) -> String {
    let out = cmd.output().unwrap();
    assert!(out.status.success(), "{:?} failed: {}", cmd, String::from_utf8_lossy(&out.stderr));
    String::from_utf8_lossy(&out.stdout).into_owned()
}

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

#[test]
fn bundled_sample_round_trip() {
    let dir = tempfile::tempdir().unwrap();
    let hym = dir.path().join("fox.hym");
    let sample = root().join("samples/fox-walk");
    run_ok(hymesh().args(["encode"]).arg(&sample).arg("-o").arg(&hym).args([
        "--max-error-pct",
        "0.5",
        "--device",
        "cpu",
    ]));
    let v: serde_json::Value =
        serde_json::from_str(&run_ok(hymesh().arg("verify").arg(&hym).arg("--original").arg(&sample).arg("--json")))
            .unwrap();
    assert_eq!(v["ok"], true);
    assert!(v["max_error_over_bound"].as_f64().unwrap() <= 1.0);
    let info: serde_json::Value = serde_json::from_str(&run_ok(hymesh().arg("info").arg(&hym).arg("--json"))).unwrap();
    assert_eq!(info["vertices"], 290);
    assert_eq!(info["format_version"], 9);
    assert_eq!(info["frames"], 22);
    assert_eq!(info["frame_list"].as_array().unwrap().len(), 22);
    // Decode to an OBJ folder and to PC2; both read back to the same frames.
    let objdir = dir.path().join("out");
    run_ok(hymesh().arg("decode").arg(&hym).arg("-o").arg(format!("{}/", objdir.display())));
    let pc2 = dir.path().join("out.pc2");
    run_ok(hymesh().arg("decode").arg(&hym).arg("-o").arg(&pc2));
    let a = hymesh::io::read_animation(&objdir, None).unwrap();
    let b = hymesh::io::read_animation(&pc2, None).unwrap();
    let c = hymesh::Decoder::open(&hym).unwrap().decode_all().unwrap();
    assert_eq!(a.frames, c.frames);
    assert_eq!(b.frames, c.frames);
    assert_eq!(a.triangles, c.triangles);
    // The decoded output verifies against the original too (as files).
    run_ok(hymesh().arg("verify").arg(&hym).arg("--original").arg(&sample));
}

#[test]
fn pc2_input_modes_and_keyframes() {
    let dir = tempfile::tempdir().unwrap();
    let (base, tris) = grid(12, 9);
    let anim = animate(&base, &tris, 15, Motion::Twist, 2.0, 1.0, 4);
    let pc2 = common::write_pc2(dir.path(), "twist", &anim);
    for mode in ["hybrid", "octree", "delta"] {
        let hym = dir.path().join(format!("{mode}.hym"));
        let s: serde_json::Value =
            serde_json::from_str(&run_ok(hymesh().arg("encode").arg(&pc2).arg("-o").arg(&hym).args([
                "--max-error",
                "0.002",
                "--keyframe-interval",
                "5",
                "--device",
                "cpu",
                "--json",
                "--mode",
                mode,
            ])))
            .unwrap();
        assert_eq!(s["key_frames"], 3);
        if mode == "octree" {
            assert_eq!(s["delta_frames"], 0);
        }
        if mode == "delta" {
            assert_eq!(s["octree_frames"], 0);
        }
        run_ok(hymesh().arg("verify").arg(&hym).arg("--original").arg(&pc2));
    }
}

#[test]
fn verify_fails_when_the_bound_is_exceeded() {
    let dir = tempfile::tempdir().unwrap();
    let (base, tris) = grid(6, 6);
    let anim = animate(&base, &tris, 4, Motion::Bend, 1.0, 0.0, 4);
    let pc2 = common::write_pc2(dir.path(), "a", &anim);
    let hym = dir.path().join("a.hym");
    run_ok(hymesh().arg("encode").arg(&pc2).arg("-o").arg(&hym).args(["--max-error", "0.001", "--device", "cpu"]));
    let mut moved = anim.clone();
    moved.frames[2][7][0] += 0.01;
    let other = common::write_pc2(dir.path(), "b", &moved);
    let out = hymesh().arg("verify").arg(&hym).arg("--original").arg(&other).output().unwrap();
    assert_eq!(out.status.code(), Some(1), "{}", String::from_utf8_lossy(&out.stdout));
    assert!(String::from_utf8_lossy(&out.stdout).contains("BOUND EXCEEDED"));
}

fn err_of(cmd: &mut Command) -> String {
    let out = cmd.output().unwrap();
    assert_eq!(out.status.code(), Some(2), "expected an error from {cmd:?}");
    String::from_utf8_lossy(&out.stderr).into_owned()
}

#[test]
fn clear_errors_for_bad_inputs() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("x.hym");
    let e = err_of(hymesh().args(["encode", "/nonexistent/a.pc2", "-o"]).arg(&out).args(["--max-error", "1"]));
    assert!(e.contains("/nonexistent/a.pc2"), "{e}");
    // A folder whose third frame has another vertex count.
    let folder = dir.path().join("frames");
    std::fs::create_dir(&folder).unwrap();
    for i in 0..4 {
        let extra = if i == 2 { "v 9 9 9\n" } else { "" };
        std::fs::write(folder.join(format!("f_{i}.obj")), format!("v 0 0 0\nv 1 0 0\nv 0 1 {i}\n{extra}f 1 2 3\n"))
            .unwrap();
    }
    let e = err_of(hymesh().arg("encode").arg(&folder).arg("-o").arg(&out).args(["--max-error", "0.1"]));
    assert!(e.contains("f_2.obj") && e.contains("4 vertices"), "{e}");
    // PC2 without its OBJ.
    let (base, tris) = grid(3, 3);
    let pc2 = common::write_pc2(dir.path(), "lonely", &animate(&base, &tris, 2, Motion::Rigid, 1.0, 0.0, 1));
    std::fs::remove_file(pc2.with_extension("obj")).unwrap();
    let e = err_of(hymesh().arg("encode").arg(&pc2).arg("-o").arg(&out).args(["--max-error", "0.1"]));
    assert!(e.contains("--mesh"), "{e}");
    // Non-positive threshold.
    let e = err_of(
        hymesh().arg("encode").arg(root().join("samples/fox-walk")).arg("-o").arg(&out).args(["--max-error", "-1"]),
    );
    assert!(e.contains("threshold"), "{e}");
    assert!(!out.exists(), "no output may be written on error");
    // Not a .hym file.
    let e = err_of(hymesh().arg("info").arg(pc2.as_path()));
    assert!(e.contains("bad magic"), "{e}");
    // Refuses to overwrite its input.
    let e = err_of(
        hymesh()
            .arg("encode")
            .arg(&pc2)
            .arg("-o")
            .arg(&pc2)
            .args(["--max-error", "0.1", "--mesh"])
            .arg(root().join("samples/fox-walk/frame_0000.obj")),
    );
    assert!(e.contains("refusing"), "{e}");
}

/// The paper's sequences and the glTF characters in ../shared/data, when present beside the checkout.
#[test]
fn shared_data_sets_meet_the_bound() {
    let data = root().join("../shared/data");
    if !data.join("README.md").exists() {
        eprintln!("skipping: ../shared/data not present");
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    for name in ["chicken.pc2", "dance.pc2", "cesium-man.pc2", "rigged-simple.pc2", "fox-walk"] {
        let input = data.join(name);
        let hym = dir.path().join(format!("{}.hym", Path::new(name).file_stem().unwrap().to_string_lossy()));
        run_ok(hymesh().arg("encode").arg(&input).arg("-o").arg(&hym).args([
            "--max-error-pct",
            "1",
            "--device",
            "cpu",
            "--keyframe-interval",
            "50",
        ]));
        let v: serde_json::Value =
            serde_json::from_str(&run_ok(hymesh().arg("verify").arg(&hym).arg("--original").arg(&input).arg("--json")))
                .unwrap();
        assert_eq!(v["ok"], true, "{name}: {v}");
    }
}

#[test]
fn batch_encode_parallel_summary_and_skip() {
    let dir = tempfile::tempdir().unwrap();
    let (base, tris) = grid(10, 8);
    let a = common::write_pc2(dir.path(), "bend", &animate(&base, &tris, 6, Motion::Bend, 1.0, 0.0, 1));
    let b = common::write_pc2(dir.path(), "twist", &animate(&base, &tris, 9, Motion::Twist, 1.0, 0.0, 2));
    let list = dir.path().join("inputs.txt");
    std::fs::write(&list, format!("# two inputs\n{}\n\n{}\n", a.display(), root().join("samples/fox-walk").display()))
        .unwrap();
    let out = dir.path().join("out");
    let j: serde_json::Value = serde_json::from_str(&run_ok(
        hymesh().args(["encode"]).arg(&b).arg("--list").arg(&list).arg("-o").arg(format!("{}/", out.display())).args([
            "--max-error-pct",
            "0.5",
            "--device",
            "cpu",
            "--json",
        ]),
    ))
    .unwrap();
    let rows = j["outputs"].as_array().unwrap();
    assert_eq!(rows.len(), 3);
    for name in ["bend", "twist", "fox-walk"] {
        let hym = out.join(format!("{name}.hym"));
        assert!(hym.exists(), "{name}.hym missing");
        let row = rows.iter().find(|r| r["output"].as_str().unwrap().ends_with(&format!("{name}.hym"))).unwrap();
        assert!(row["measured_max_error"].as_f64().unwrap() <= row["max_error"].as_f64().unwrap());
        assert_eq!(row["skipped"], false);
    }
    // Identical to a single encode of the same input.
    let single = dir.path().join("single.hym");
    run_ok(hymesh().arg("encode").arg(&a).arg("-o").arg(&single).args(["--max-error-pct", "0.5", "--device", "cpu"]));
    assert_eq!(std::fs::read(&single).unwrap(), std::fs::read(out.join("bend.hym")).unwrap());
    // A rerun skips complete outputs; a bad input is reported, and --keep-going carries on.
    let bad = dir.path().join("missing.pc2");
    let o = hymesh()
        .arg("encode")
        .arg(&a)
        .arg(&bad)
        .arg("-o")
        .arg(&out)
        .args(["--max-error-pct", "0.5", "--device", "cpu", "--keep-going", "--json"])
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(3));
    let j: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(j["outputs"][0]["skipped"], true);
    assert!(j["failed"][0]["input"].as_str().unwrap().ends_with("missing.pc2"));
    // Without --keep-going the run fails.
    let o =
        hymesh().arg("encode").arg(&bad).arg(&a).arg("-o").arg(&out).args(["--max-error-pct", "0.5"]).output().unwrap();
    assert_eq!(o.status.code(), Some(2));
}
