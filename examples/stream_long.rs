//! Streams a long generated animation through `StreamEncoder` into a file, frame by frame, then
//! decodes it frame by frame, and reports the process's peak resident memory after each phase
//! against the raw size of the sequence (Linux: VmHWM from /proc/self/status).
//!
//! `cargo run --release --example stream_long -- [VERTICES] [FRAMES] [KEYFRAME_INTERVAL]`

use hymesh::synthetic::{tube_frame, tube_shape, tube_triangles};
use hymesh::{Decoder, Device, EncodeOptions, StreamEncoder, Threshold};

fn peak_rss_kib() -> Option<u64> {
    let s = std::fs::read_to_string("/proc/self/status").ok()?;
    s.lines().find(|l| l.starts_with("VmHWM:"))?.split_whitespace().nth(1)?.parse().ok()
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<usize> = std::env::args().skip(1).filter_map(|a| a.parse().ok()).collect();
    let vertices = args.first().copied().unwrap_or(50_000);
    let frames = args.get(1).copied().unwrap_or(2_000);
    let kfi = args.get(2).copied().unwrap_or(100) as u32;
    let (r, s) = tube_shape(vertices);
    let v = r * s;
    let raw_mib = (v * frames * 12) as f64 / (1 << 20) as f64;
    let dir = std::env::temp_dir().join(format!("hymesh-stream-{}", std::process::id()));
    std::fs::create_dir_all(&dir)?;
    let path = dir.join("long.hym");
    let before = peak_rss_kib().unwrap_or(0);

    let mut opts = EncodeOptions::new(Threshold::Absolute(0.002));
    opts.device = Device::Cpu;
    opts.keyframe_interval = kfi;
    opts.magnitude_limit = Some(10.0);
    let t0 = std::time::Instant::now();
    let file = std::io::BufWriter::new(std::fs::File::create(&path)?);
    let tris = tube_triangles(r, s);
    let mut enc = StreamEncoder::new(file, &tris, &tube_frame(r, s, 0.0), opts)?;
    for f in 1..frames {
        enc.push_frame(&tube_frame(r, s, f as f32 / 60.0))?;
    }
    enc.finish()?;
    let enc_s = t0.elapsed().as_secs_f64();
    let after_enc = peak_rss_kib().unwrap_or(0);
    let bytes = std::fs::metadata(&path)?.len();

    let t1 = std::time::Instant::now();
    let mut dec = Decoder::open(&path)?;
    let mut sum = 0f64;
    for f in 0..dec.frame_count() {
        sum += dec.decode_frame(f)?[f % v][1] as f64;
    }
    let dec_s = t1.elapsed().as_secs_f64();
    let after_dec = peak_rss_kib().unwrap_or(0);
    std::fs::remove_dir_all(&dir)?;

    println!("| vertices x frames | key-frame interval | raw | .hym | peak RSS before | after streaming encode | after frame-by-frame decode | encode s | decode s |");
    println!("|---|---:|---:|---:|---:|---:|---:|---:|---:|");
    println!(
        "| {v} x {frames} | {kfi} | {raw_mib:.0} MiB | {:.1} MiB | {:.1} MiB | {:.1} MiB | {:.1} MiB | {enc_s:.1} | {dec_s:.1} |",
        bytes as f64 / (1 << 20) as f64,
        before as f64 / 1024.0,
        after_enc as f64 / 1024.0,
        after_dec as f64 / 1024.0,
    );
    eprintln!("(checksum {sum})");
    Ok(())
}
