//! Inputs the fuzz targets (`fuzz/`) found, kept as regression tests: each one made a reader panic,
//! abort or accept something wrong. The fuzz input is rebuilt here from the fields that matter.

use std::path::{Path, PathBuf};

/// A fresh folder for one test, removed when it is dropped.
struct Scratch(PathBuf);

impl Scratch {
    fn new(test: &str) -> Scratch {
        let d = std::env::temp_dir().join(format!("hymesh-fuzz-found-{}-{test}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        std::fs::create_dir_all(&d).unwrap();
        Scratch(d)
    }
}

impl Drop for Scratch {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}

/// `fuzz/artifacts/pc2/crash-f0603dd5...` (the `pc2` target, within its first 211 executions):
/// 1,280,068,684 points × 1,280,068,684 samples. `points × samples × 12` overflows u64, so the
/// truncation check passed (issue 27 item 4): an overflow panic in a debug build, a huge allocation
/// in a release one. The reader must refuse it as truncated.
#[test]
fn pc2_header_whose_size_overflows() {
    let mut b = b"POINTCACHE2\0".to_vec();
    b.extend_from_slice(&1i32.to_le_bytes());
    let huge = i32::from_le_bytes(*b"LLLL");
    b.extend_from_slice(&huge.to_le_bytes()); // points
    b.extend_from_slice(&0f32.to_le_bytes()); // start frame
    b.extend_from_slice(&1f32.to_le_bytes()); // sample rate
    b.extend_from_slice(&huge.to_le_bytes()); // samples
    b.resize(244, 0);
    let r = std::panic::catch_unwind(|| hymesh::io::parse_pc2(&b, Path::new("ovf.pc2")));
    let r = r.expect("parse_pc2 panics on a header whose size overflows");
    let e = r.expect_err("parse_pc2 accepts 1.6e18 points × samples in 244 bytes");
    assert!(e.to_string().contains("ovf.pc2"), "{e}");
}

/// An animation channel's target as `list_animations` and `read_gltf` see it, with `target` spliced
/// into a document that is otherwise valid.
fn gltf_channel_target(dir: &Path, name: &str, target: &str) -> PathBuf {
    let doc = format!(
        r#"{{"asset":{{"version":"2.0"}},
        "buffers":[{{"byteLength":8,"uri":"data:application/octet-stream;base64,AAAAAAAAgD8="}}],
        "bufferViews":[{{"buffer":0,"byteLength":8}}],
        "accessors":[{{"bufferView":0,"componentType":5126,"count":2,"type":"SCALAR","min":[0],"max":[1]}}],
        "nodes":[{{}}],
        "animations":[{{"channels":[{{"sampler":0,"target":{target}}}],
                       "samplers":[{{"input":0,"output":0}}]}}]}}"#
    );
    let path = dir.join(name);
    std::fs::write(&path, doc).unwrap();
    path
}

/// `fuzz/artifacts/gltf/crash-11df3d33...` (the `gltf` target, within its first 2,227 executions)
/// and `crash-76b7d581...` (after about 116,000): an animation channel whose target path is not one
/// of glTF's four, or whose target node is past the node list. The gltf crate's validation checks
/// neither (it does check the channel's sampler and the sampler's accessors), and
/// `target().property()` / `target().node()` then panic ("attempted to unwrap an invalid item",
/// "called `Option::unwrap()` on a `None` value") in `list_animations` and `read_gltf`, so
/// `hymesh encode x.gltf` panics. Each must be an error naming the file.
#[test]
fn gltf_channel_with_an_unknown_target_path_or_node() {
    let dir = Scratch::new("channel-target");
    for (name, target) in
        [("bad-path.gltf", r#"{"node":0,"path":"bogus"}"#), ("bad-node.gltf", r#"{"node":3,"path":"weights"}"#)]
    {
        let path = gltf_channel_target(&dir.0, name, target);
        let listed = std::panic::catch_unwind(|| hymesh::gltf::list_animations(&path));
        let listed = listed.unwrap_or_else(|_| panic!("list_animations panics on {name}"));
        assert!(listed.is_err(), "list_animations accepts {name}: {listed:?}");
        let read = std::panic::catch_unwind(|| hymesh::gltf::read_gltf(&path, None, 30.0));
        let read = read.unwrap_or_else(|_| panic!("read_gltf panics on {name}"));
        let e = read.expect_err("read_gltf accepts a channel target it cannot resolve");
        assert!(e.to_string().contains(name), "{e}");
    }
}

/// `fuzz/artifacts/gltf/crash-a9c7c26f...` (the `gltf` target, after about 47,000 executions): a
/// GLB whose header gives a total length below the header's own 12 bytes. The gltf crate (1.4.1,
/// `binary.rs:252`) computes `length - 12` unchecked: an overflow panic wherever overflow checks
/// are on (debug builds, `cargo test`), a wrapped length refused as too long in a release build.
/// hymesh must refuse it (check the length before handing the bytes to the crate).
#[test]
fn glb_whose_length_is_below_its_header() {
    let mut glb = b"glTF".to_vec();
    glb.extend_from_slice(&2u32.to_le_bytes()); // version
    glb.extend_from_slice(&0u32.to_le_bytes()); // total length: 0 < 12
    glb.resize(64, 0);
    let dir = Scratch::new("short-glb");
    let path = dir.0.join("short.glb");
    std::fs::write(&path, &glb).unwrap();
    let read = std::panic::catch_unwind(|| hymesh::gltf::read_gltf(&path, None, 30.0));
    let read = read.expect("read_gltf panics on a GLB length below 12");
    let e = read.expect_err("read_gltf accepts a GLB length below 12");
    assert!(e.to_string().contains("short.glb"), "{e}");
}
