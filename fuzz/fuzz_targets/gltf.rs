//! The glTF / GLB reader on any bytes. `hymesh::gltf` reads a path, so the input is written to a
//! per-process folder under /dev/shm (or the temp dir): a GLB (`glTF` magic) whole, as `model`;
//! otherwise the bytes before the first NUL as `model` (the JSON) and the rest as `buffer.bin`, a
//! file its buffers may name. `list_animations` and `read_gltf` must return a value or an error,
//! never panic or abort, in bounded memory; a baked animation must validate and have the frame count
//! its listed time range gives.
//!
//! Limits of the harness, not of the reader: a buffer URI other than `data:` and `buffer.bin`
//! (a path that could name any file: issue 27 item 7) is skipped, and so is an animation longer than
//! `MAX_FRAMES` frames at 30 fps (a two-key file can honestly ask for 2^24 frames). (Unresolvable
//! channel targets and GLB lengths below the header, which it found, are refused by the reader.)
#![no_main]

use std::path::PathBuf;
use std::sync::OnceLock;

use hymesh::gltf::{list_animations, read_gltf};
use libfuzzer_sys::fuzz_target;

const FPS: f32 = 30.0;
const MAX_FRAMES: f64 = 4096.0;

fn dir() -> &'static PathBuf {
    static D: OnceLock<PathBuf> = OnceLock::new();
    D.get_or_init(|| {
        let root =
            if std::path::Path::new("/dev/shm").is_dir() { PathBuf::from("/dev/shm") } else { std::env::temp_dir() };
        let d = root.join(format!("hymesh-fuzz-gltf-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        std::fs::create_dir_all(&d).expect("create the fuzz folder");
        d
    })
}

fn uris_confined(doc: &gltf::Document) -> bool {
    doc.buffers().all(|b| match b.source() {
        gltf::buffer::Source::Bin => true,
        gltf::buffer::Source::Uri(u) => u.starts_with("data:") || u == "buffer.bin",
    })
}

fuzz_target!(|data: &[u8]| {
    let (model, buffer) = if data.starts_with(b"glTF") {
        (data, &[][..])
    } else {
        match data.iter().position(|&b| b == 0) {
            Some(i) => (&data[..i], &data[i + 1..]),
            None => (data, &[][..]),
        }
    };
    match gltf::Gltf::from_slice_without_validation(model) {
        Ok(g) if !uris_confined(&g.document) => return,
        _ => {}
    }
    let d = dir();
    let path = d.join("model");
    std::fs::write(&path, model).expect("write the model");
    std::fs::write(d.join("buffer.bin"), buffer).expect("write the buffer");

    let listed = list_animations(&path);
    if std::env::var_os("HYMESH_FUZZ_VERBOSE").is_some() {
        eprintln!("list_animations: {:?}", listed.as_ref().map(Vec::len));
    }
    let Ok(list) = listed else {
        assert!(read_gltf(&path, None, FPS).is_err(), "read_gltf reads what list_animations refuses");
        return;
    };
    let span = list.first().map_or(0.0, |a| (a.end as f64 - a.start as f64) * FPS as f64);
    let frames = (span + 1e-4).floor() + 1.0;
    if frames.is_nan() || frames > MAX_FRAMES {
        return;
    }
    for (i, a) in list.iter().enumerate() {
        assert_eq!(a.index, i);
        assert!(a.start <= a.end || a.start.is_nan() || a.end.is_nan(), "animation {i}: start after end");
    }
    let got = read_gltf(&path, None, FPS);
    if std::env::var_os("HYMESH_FUZZ_VERBOSE").is_some() {
        eprintln!(
            "{} animations; read_gltf: {:?}",
            list.len(),
            got.as_ref().map(|a| (a.frames.len(), a.frames[0].len()))
        );
    }
    if let Ok(anim) = got {
        anim.validate().expect("read_gltf returns a valid animation");
        assert_eq!(anim.frames.len(), frames as usize, "frame count differs from the listed time range");
        assert_eq!(anim.frame_rate, Some(FPS));
        let v = anim.frames[0].len() as u32;
        assert!(anim.triangles.iter().flatten().all(|&i| i < v));
    }
});
