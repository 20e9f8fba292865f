//! Encoder input hardening (issue 6, item 3) and "nothing is lost" (item 4): every bad input gets an
//! error naming the file, the frame and the value before any output is written, and an existing
//! output survives a failing or killed run untouched.

mod common;

use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use common::{animate, grid, Motion};
use hymesh::{Animation, Device, EncodeOptions, Encoder, Error, Threshold};

fn hymesh() -> Command {
    Command::new(env!("CARGO_BIN_EXE_hymesh"))
}

const OLD: &[u8] = b"an existing output that must survive";

/// Runs `hymesh encode INPUT -o DIR/out.hym ARGS` over an existing output; checks that it fails with
/// exit code 2, leaves the output and the folder as they were, and returns stderr.
fn encode_fails(input: &Path, args: &[&str]) -> String {
    let out_dir = tempfile::tempdir().unwrap();
    let out = out_dir.path().join("out.hym");
    std::fs::write(&out, OLD).unwrap();
    let r = hymesh().arg("encode").arg(input).arg("-o").arg(&out).args(args).output().unwrap();
    let err = String::from_utf8_lossy(&r.stderr).into_owned();
    assert_eq!(r.status.code(), Some(2), "encode {} {args:?} did not fail: {err}", input.display());
    assert_eq!(std::fs::read(&out).unwrap(), OLD, "the existing output was touched");
    let names: Vec<_> = std::fs::read_dir(out_dir.path()).unwrap().map(|e| e.unwrap().file_name()).collect();
    assert_eq!(names, ["out.hym"], "files left beside the output");
    assert!(err.starts_with("hymesh: error: "), "{err}");
    err
}

fn assert_has(err: &str, parts: &[&str]) {
    for p in parts {
        assert!(err.contains(p), "error {err:?} does not mention {p:?}");
    }
}

fn obj_folder(dir: &Path, name: &str, frames: &[String]) -> PathBuf {
    let d = dir.join(name);
    std::fs::create_dir(&d).unwrap();
    for (i, text) in frames.iter().enumerate() {
        std::fs::write(d.join(format!("f_{i}.obj")), text).unwrap();
    }
    d
}

fn tri_obj(z: &str) -> String {
    format!("v 0 0 0\nv 1 0 0\nv 0 1 {z}\nf 1 2 3\n")
}

/// A PC2 (with its OBJ) of 6 points over 3 frames, one coordinate replaced.
fn pc2_with(dir: &Path, name: &str, frame: usize, point: usize, value: f32) -> PathBuf {
    let (base, tris) = grid(3, 2);
    let mut anim = animate(&base, &tris, 3, Motion::Rigid, 1.0, 0.0, 1);
    anim.frames[frame][point][1] = value;
    let p = dir.join(format!("{name}.pc2"));
    std::fs::write(&p, hymesh::io::pc2_bytes(&anim.frames, 0.0, 1.0)).unwrap();
    std::fs::write(p.with_extension("obj"), hymesh::io::obj_text(&anim.frames[0], &anim.triangles)).unwrap();
    p
}

fn pc2_header(points: i32, samples: i32) -> Vec<u8> {
    let mut b = b"POINTCACHE2\0".to_vec();
    for x in [1i32, points] {
        b.extend_from_slice(&x.to_le_bytes());
    }
    b.extend_from_slice(&0f32.to_le_bytes());
    b.extend_from_slice(&1f32.to_le_bytes());
    b.extend_from_slice(&samples.to_le_bytes());
    b
}

#[test]
fn non_finite_coordinates() {
    let dir = tempfile::tempdir().unwrap();
    let t = ["--max-error", "0.01"];
    for bad in ["nan", "inf", "-inf", "1e40"] {
        let folder = obj_folder(dir.path(), &format!("f{bad}"), &[tri_obj("0"), tri_obj("0.1"), tri_obj(bad)]);
        let e = encode_fails(&folder, &t);
        assert_has(&e, &["f_2.obj", "line 3", "non-finite", bad]);
    }
    for (name, value, shown) in [("nan", f32::NAN, "NaN"), ("inf", f32::INFINITY, "inf")] {
        let p = pc2_with(dir.path(), name, 1, 4, value);
        let e = encode_fails(&p, &t);
        assert_has(&e, &[&format!("{name}.pc2"), "frame 1", "point 4", "non-finite", shown]);
    }
    // The library names frame, vertex and value too.
    let e = Animation::new(vec![], vec![vec![[0.0; 3]], vec![[0.0, f32::NAN, 0.0]]]).unwrap_err().to_string();
    assert_has(&e, &["frame 1", "vertex 0", "NaN"]);
}

#[test]
fn triangles_past_the_vertex_list() {
    let dir = tempfile::tempdir().unwrap();
    let folder = obj_folder(dir.path(), "tri", &[tri_obj("0"), "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 9\n".into()]);
    let e = encode_fails(&folder, &["--max-error", "0.01"]);
    assert_has(&e, &["f_1.obj", "line 4", "face index 9", "3 vertices"]);
    let e = Animation::new(vec![[0, 1, 5]], vec![vec![[0.0; 3]; 3]]).unwrap_err().to_string();
    assert_has(&e, &["triangle 0", "vertex 5", "3 vertices"]);
}

#[test]
fn frames_with_other_vertex_counts() {
    let dir = tempfile::tempdir().unwrap();
    let four = "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 9 9 9\nf 1 2 3\n".to_string();
    let folder = obj_folder(dir.path(), "count", &[tri_obj("0"), tri_obj("1"), four]);
    let e = encode_fails(&folder, &["--max-error", "0.01"]);
    assert_has(&e, &["f_2.obj", "frame 2", "4 vertices", "f_0.obj", "has 3"]);
    // A PC2 whose mesh has another vertex count.
    let p = pc2_with(dir.path(), "mesh", 0, 0, 0.0);
    let mesh = dir.path().join("other.obj");
    std::fs::write(&mesh, tri_obj("0")).unwrap();
    let e = encode_fails(&p, &["--max-error", "0.01", "--mesh", mesh.to_str().unwrap()]);
    assert_has(&e, &["other.obj", "3 vertices", "mesh.pc2", "6 points"]);
    let e = Animation::new(vec![], vec![vec![[0.0; 3]; 3], vec![[0.0; 3]; 2]]).unwrap_err().to_string();
    assert_has(&e, &["frame 1", "2 vertices", "frame 0 has 3"]);
}

#[test]
fn empty_files_and_zero_counts() {
    let dir = tempfile::tempdir().unwrap();
    let t = ["--max-error", "0.01"];
    let empty_obj = dir.path().join("empty.obj");
    std::fs::write(&empty_obj, "").unwrap();
    assert_has(&encode_fails(&empty_obj, &t), &["empty.obj", "no vertices"]);
    let faces_only = dir.path().join("faces.obj");
    std::fs::write(&faces_only, "# no vertices\nf 1 2 3\n").unwrap();
    assert_has(&encode_fails(&faces_only, &t), &["faces.obj", "line 2", "face index 1"]);
    let empty_pc2 = dir.path().join("empty.pc2");
    std::fs::write(&empty_pc2, "").unwrap();
    assert_has(&encode_fails(&empty_pc2, &t), &["empty.pc2", "not a Point Cache 2 file"]);
    let empty_dir = dir.path().join("nothing");
    std::fs::create_dir(&empty_dir).unwrap();
    assert_has(&encode_fails(&empty_dir, &t), &["nothing", "no .obj files"]);
    // Zero points, zero frames, negative counts, a header promising more than the file holds.
    for (name, points, samples, want) in [
        ("zero-points", 0, 3, "0 points"),
        ("zero-frames", 4, 0, "0 samples"),
        ("negative", -1, 2, "-1 points"),
        ("short", 1000, 1000, "truncated"),
    ] {
        let p = dir.path().join(format!("{name}.pc2"));
        let mut b = pc2_header(points, samples);
        b.extend_from_slice(&[0u8; 48]);
        std::fs::write(&p, b).unwrap();
        std::fs::write(p.with_extension("obj"), tri_obj("0")).unwrap();
        assert_has(&encode_fails(&p, &t), &[&format!("{name}.pc2"), want]);
    }
    // The library refuses empty animations.
    assert_has(&Animation::new(vec![], vec![]).unwrap_err().to_string(), &["no frames"]);
    assert_has(&Animation::new(vec![], vec![vec![]]).unwrap_err().to_string(), &["frame 0", "no vertices"]);
}

#[test]
fn bad_thresholds() {
    let dir = tempfile::tempdir().unwrap();
    let folder = obj_folder(dir.path(), "ok", &[tri_obj("0"), tri_obj("0.5")]);
    for (flag, value, shown) in [
        ("--max-error", "0", "0"),
        ("--max-error", "-1", "-1"),
        ("--max-error", "NaN", "NaN"),
        ("--max-error", "inf", "inf"),
        ("--max-error", "-inf", "-inf"),
        ("--max-error-pct", "0", "0"),
        ("--max-error-pct", "-2.5", "-2.5"),
        ("--max-error-pct", "nan", "NaN"),
        ("--max-error-pct", "inf", "inf"),
    ] {
        let e = encode_fails(&folder, &[&format!("{flag}={value}")]);
        assert_has(&e, &["threshold", &format!("got {shown}")]);
    }
    // Finer than float32 resolves here: refused with the smallest bound that works.
    let e = encode_fails(&folder, &["--max-error", "1e-12"]);
    assert_has(&e, &["1e-12", "use a max error of at least"]);
    // A percentage of a zero extent (all vertices at one point).
    let point = obj_folder(dir.path(), "point", &["v 1 1 1\nv 1 1 1\nv 1 1 1\nf 1 2 3\n".into(), tri_obj("0")]);
    assert_has(&encode_fails(&point, &["--max-error-pct", "1"]), &["non-zero extent"]);
    // The library: the same checks.
    let anim = Animation::new(vec![[0, 1, 2]], vec![vec![[0.0; 3], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]]]).unwrap();
    for t in [Threshold::Absolute(0.0), Threshold::Absolute(f64::NAN), Threshold::Percent(-1.0)] {
        let mut o = EncodeOptions::new(t);
        o.device = Device::Cpu;
        assert!(matches!(Encoder::new(o).encode(&anim), Err(Error::InvalidThreshold(_))), "{t:?}");
    }
}

#[test]
fn missing_and_unreadable_files() {
    let dir = tempfile::tempdir().unwrap();
    let t = ["--max-error", "0.01"];
    let missing = dir.path().join("missing.pc2");
    assert_has(&encode_fails(&missing, &t), &["missing.pc2"]);
    let missing_obj = dir.path().join("gone.obj");
    assert_has(&encode_fails(&missing_obj, &t), &["gone.obj", "No such file"]);
    let p = pc2_with(dir.path(), "cache", 0, 0, 0.0);
    let e = encode_fails(&p, &["--max-error", "0.01", "--mesh", dir.path().join("nomesh.obj").to_str().unwrap()]);
    assert_has(&e, &["nomesh.obj", "No such file"]);
    // Unreadable: a folder where a file must be (root can read any file, so permissions cannot be
    // used to make one unreadable here).
    let e = encode_fails(&p, &["--max-error", "0.01", "--mesh", dir.path().to_str().unwrap()]);
    assert_has(&e, &[dir.path().to_str().unwrap()]);
    let odd = dir.path().join("cache.abc");
    std::fs::write(&odd, "x").unwrap();
    assert_has(&encode_fails(&odd, &t), &["cache.abc", "unknown input type"]);
}

#[test]
fn decode_errors_leave_outputs_alone() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out.pc2");
    std::fs::write(&out, OLD).unwrap();
    for (name, bytes) in [("empty.bin", Vec::new()), ("junk.bin", b"not a stream at all, just words".to_vec())] {
        let p = dir.path().join(name);
        std::fs::write(&p, bytes).unwrap();
        for keep_going in [false, true] {
            let mut c = hymesh();
            c.arg("decode").arg(&p).arg("-o").arg(&out);
            if keep_going {
                c.arg("--keep-going");
            }
            let r = c.output().unwrap();
            assert_eq!(r.status.code(), Some(2));
            assert_eq!(std::fs::read(&out).unwrap(), OLD);
        }
    }
    let names: Vec<_> = std::fs::read_dir(dir.path()).unwrap().map(|e| e.unwrap().file_name()).collect();
    assert_eq!(names.len(), 3, "{names:?}");
}

// ---- killed mid-write ----

/// A generated animation big enough that writing its output takes a while.
fn big_input(dir: &Path) -> PathBuf {
    let anim = hymesh::synthetic::deforming_tube(20_000, 30);
    let p = dir.join("big.pc2");
    hymesh::io::write_pc2(&p, &anim).unwrap();
    p
}

/// Spawns `cmd` with the output `out` (holding OLD) and kills it once `trigger` says so; checks the
/// output is either untouched or complete (`done`), and that nothing else holds its name.
fn kill_and_check(mut cmd: Command, out: &Path, mut trigger: impl FnMut(Duration) -> bool, done: &[u8]) -> bool {
    std::fs::write(out, OLD).unwrap();
    let mut child = cmd.stdout(Stdio::null()).stderr(Stdio::null()).spawn().unwrap();
    let t0 = Instant::now();
    let mut killed = false;
    loop {
        if child.try_wait().unwrap().is_some() {
            break;
        }
        if trigger(t0.elapsed()) {
            child.kill().unwrap();
            killed = true;
            break;
        }
    }
    child.wait().unwrap();
    let now = std::fs::read(out).unwrap();
    assert!(now == OLD || now == done, "output is neither the old file nor the complete new one ({} bytes)", now.len());
    killed && now == OLD
}

fn remove_temporaries(dir: &Path, keep_prefix: &str) {
    for e in std::fs::read_dir(dir).unwrap() {
        let e = e.unwrap();
        if !e.file_name().to_string_lossy().starts_with(keep_prefix) {
            std::fs::remove_file(e.path()).unwrap();
        }
    }
}

#[test]
fn killed_runs_leave_the_old_output() {
    let dir = tempfile::tempdir().unwrap();
    let input = big_input(dir.path());
    let work = dir.path().join("work");
    std::fs::create_dir(&work).unwrap();
    let out = work.join("out.hym");
    let encode = || {
        let mut c = hymesh();
        c.arg("encode").arg(&input).arg("-o").arg(&out).args(["--max-error-pct", "0.5", "--device", "cpu"]);
        c
    };
    // The complete result, and how long a run takes.
    let t0 = Instant::now();
    assert!(encode().status().unwrap().success());
    let full = t0.elapsed();
    let reference = std::fs::read(&out).unwrap();
    assert!(hymesh::Decoder::new(reference.clone()).is_ok());
    // Kill while the temporary file exists (between its creation and the rename); a kill that lands
    // after the rename leaves the complete file, so try a few times.
    let others =
        |d: &Path| std::fs::read_dir(d).unwrap().filter(|e| e.as_ref().unwrap().file_name() != "out.hym").count();
    let mid_write = (0..3).any(|_| {
        let hit = kill_and_check(encode(), &out, |_| others(&work) > 0, &reference);
        if hit {
            // The temporary file of the killed run is left behind, under another name.
            assert!(others(&work) > 0);
            remove_temporaries(&work, "out.hym");
        }
        hit
    });
    assert!(mid_write, "never killed while the temporary file existed");
    // Kill at points spread over the run.
    let mut kills = 0;
    for k in 1..=4 {
        let at = full.mul_f64(k as f64 / 5.0);
        kills += kill_and_check(encode(), &out, |t| t >= at, &reference) as usize;
    }
    assert!(kills > 0, "no run was killed before it finished (run takes {full:?})");
    // Leftovers of killed runs are hidden temporary files, never under the output's name.
    for e in std::fs::read_dir(&work).unwrap() {
        let name = e.unwrap().file_name().to_string_lossy().into_owned();
        assert!(name == "out.hym" || (name.starts_with(".out.hym.") && name.contains("tmp")), "{name}");
    }

    // Decoding to PC2 (a 7 MB output): killed while its temporary file exists.
    let dec_dir = dir.path().join("dec");
    std::fs::create_dir(&dec_dir).unwrap();
    let pc2 = dec_dir.join("out.pc2");
    let decode = || {
        let mut c = hymesh();
        c.arg("decode").arg(&out).arg("-o").arg(&pc2);
        c
    };
    std::fs::write(&out, &reference).unwrap();
    assert!(decode().status().unwrap().success());
    let decoded = std::fs::read(&pc2).unwrap();
    let others = |d: &Path| {
        std::fs::read_dir(d)
            .unwrap()
            .filter(|e| !e.as_ref().unwrap().file_name().to_string_lossy().starts_with("out."))
            .count()
    };
    let mid_write = (0..3).any(|_| {
        let hit = kill_and_check(decode(), &pc2, |_| others(&dec_dir) > 0, &decoded);
        remove_temporaries(&dec_dir, "out.");
        hit
    });
    assert!(mid_write, "never killed while the temporary file existed");
    assert_eq!(hymesh::io::parse_pc2(&decoded, &pc2).unwrap().frames.len(), 30);
}
