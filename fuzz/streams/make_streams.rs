//! Writes the base streams of the `edits` target with this checkout's encoder (no CLI needed):
//!
//! ```sh
//! RUSTC_BOOTSTRAP=1 cargo fuzz build -O make_streams
//! target/x86_64-unknown-linux-gnu/release/make_streams streams [--old DIR] [--local DIR]
//! ```
//!
//! - into `streams/`: `samples/fox-walk` at 1 % with key-frame intervals 0, 1, 3 and 5, at 0.1 %
//!   with 5, in the octree and delta modes with 3; the first 20 frames of cesium-man at 1 % with
//!   5, the first 30 of rigged-simple at 0.5 % with 10 (`../shared/data`, CC-BY 4.0);
//! - `--old DIR`: every `*.hym` of DIR (older format versions) decoded and encoded again with its
//!   mode, bound and key-frame interval, as `streams/corpus-NAME.hym`;
//! - `--local DIR`: the first 60 frames of chicken at 1 % with key frames every 25 and the first 30
//!   of dance at 1 % with 10, into DIR: their licences forbid redistributing the data, so they are
//!   not committed; fuzz with them through `HYMESH_FUZZ_STREAMS=DIR`.
//!
//! Re-run after a format change (and delete the streams of the old version).

use std::path::{Path, PathBuf};

use hymesh::{Animation, Decoder, Device, EncodeOptions, Encoder, Mode, Threshold};

fn encode(anim: &Animation, t: Threshold, mode: Mode, kfi: u32, out: &Path) {
    let mut o = EncodeOptions::new(t);
    o.device = Device::Cpu;
    o.mode = mode;
    o.keyframe_interval = kfi;
    let e = Encoder::new(o).encode(anim).unwrap_or_else(|e| panic!("{}: {e}", out.display()));
    std::fs::write(out, &e.bytes).unwrap();
    println!("{}: {} frames, {} bytes", out.display(), anim.frames.len(), e.bytes.len());
}

fn first(mut a: Animation, frames: usize) -> Animation {
    a.frames.truncate(frames);
    a
}

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let out = PathBuf::from(args.first().expect("usage: make_streams OUT [--old DIR] [--local DIR]"));
    let opt = |name: &str| args.iter().position(|a| a == name).map(|i| PathBuf::from(&args[i + 1]));
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
    let data = root.join("../shared/data");
    let read = |p: PathBuf| hymesh::io::read_animation(&p, None).unwrap_or_else(|e| panic!("{}: {e}", p.display()));
    std::fs::create_dir_all(&out).unwrap();

    let fox = read(root.join("samples/fox-walk"));
    for k in [0, 1, 3, 5] {
        encode(&fox, Threshold::Percent(1.0), Mode::Best, k, &out.join(format!("fox-walk-1pct-k{k}.hym")));
    }
    encode(&fox, Threshold::Percent(0.1), Mode::Best, 5, &out.join("fox-walk-0.1pct-k5.hym"));
    encode(&fox, Threshold::Percent(1.0), Mode::Octree, 3, &out.join("fox-walk-octree-k3.hym"));
    encode(&fox, Threshold::Percent(1.0), Mode::Delta, 3, &out.join("fox-walk-delta-k3.hym"));
    let cesium = first(read(data.join("cesium-man.pc2")), 20);
    encode(&cesium, Threshold::Percent(1.0), Mode::Best, 5, &out.join("cesium-man-20f-1pct-k5.hym"));
    let rigged = first(read(data.join("rigged-simple.pc2")), 30);
    encode(&rigged, Threshold::Percent(0.5), Mode::Best, 10, &out.join("rigged-simple-30f-0.5pct-k10.hym"));

    if let Some(old) = opt("--old") {
        let mut files: Vec<PathBuf> = std::fs::read_dir(&old)
            .unwrap()
            .flatten()
            .map(|e| e.path())
            .filter(|p| p.extension().is_some_and(|x| x == "hym"))
            .collect();
        files.sort();
        for f in files {
            let mut dec = Decoder::new(std::fs::read(&f).unwrap()).unwrap();
            let h = dec.header().clone();
            let anim = dec.decode_all().unwrap();
            let mode = h.mode.unwrap_or_default();
            let stem = f.file_stem().unwrap().to_string_lossy().replace("-v7-", "-").replace("-v8-", "-");
            encode(
                &anim,
                Threshold::Absolute(h.max_error),
                mode,
                h.keyframe_interval,
                &out.join(format!("{stem}.hym")),
            );
        }
    }
    if let Some(local) = opt("--local") {
        std::fs::create_dir_all(&local).unwrap();
        let chicken = first(read(data.join("chicken.pc2")), 60);
        encode(&chicken, Threshold::Percent(1.0), Mode::Best, 25, &local.join("chicken-60f-1pct-k25.hym"));
        let dance = first(read(data.join("dance.pc2")), 30);
        encode(&dance, Threshold::Percent(1.0), Mode::Best, 10, &local.join("dance-30f-1pct-k10.hym"));
    }
}
