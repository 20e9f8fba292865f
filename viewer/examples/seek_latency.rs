//! Seek latency of the viewer's decoding worker, with and without decoder snapshots.
//!
//! `cargo run --release -p hymesh-viewer --example seek_latency -- STREAM.hym [SEEKS]`
//!
//! For each setting it opens the stream in a `FrameSource` that decodes only the frame asked for
//! (no read-ahead), waits for the snapshots to be built, then asks for SEEKS (default 200) frames
//! in a fixed pseudo-random order, each a jump from the one before, and prints the time from asking
//! to having each frame (median, 90th percentile, worst) and the frames decoded per seek.

use std::time::{Duration, Instant};

use hymesh::Decoder;
use hymesh_viewer::worker::{FrameSource, SnapshotOptions, Window};

fn main() -> Result<(), String> {
    let mut args = std::env::args().skip(1);
    let path = args.next().ok_or("usage: seek_latency STREAM.hym [SEEKS]")?;
    let seeks: usize = match args.next() {
        Some(s) => s.parse().map_err(|_| format!("SEEKS: `{s}` is not a count"))?,
        None => 200,
    };
    let bytes = std::fs::read(&path).map_err(|e| format!("{path}: {e}"))?;
    let n = Decoder::new_tolerant(bytes.clone()).map_err(|e| e.to_string())?.frame_count();
    // A fixed LCG: the same seeks on every run.
    let mut x: u64 = 0x2545_f491_4f6c_dd1d;
    let frames: Vec<usize> = (0..seeks)
        .map(|_| {
            x = x.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            (x >> 33) as usize % n
        })
        .collect();
    println!("{path}: {n} frames, {seeks} seeks");
    for snapshots in [false, true] {
        let dec = Decoder::new_tolerant(bytes.clone()).map_err(|e| e.to_string())?;
        let window = Window { ahead: 0, behind: 0 };
        let src = if snapshots {
            FrameSource::with_snapshots(dec, bytes.clone(), window, SnapshotOptions::default(), Box::new(|| {}))
        } else {
            FrameSource::spawn(dec, window, Box::new(|| {}))
        };
        let t0 = Instant::now();
        while src.snapshots().0.len() < src.snapshots().1.len() {
            std::thread::sleep(Duration::from_millis(1));
        }
        let built = t0.elapsed();
        let mut times = Vec::with_capacity(seeks);
        let mut decoded = Vec::with_capacity(seeks);
        for &f in &frames {
            let t = Instant::now();
            src.wait_for(f, false, Duration::from_secs(60))?;
            times.push(t.elapsed().as_secs_f64() * 1e3);
            decoded.push(src.stats().last_frames);
        }
        times.sort_by(f64::total_cmp);
        decoded.sort_unstable();
        let pct = |v: &[f64], p: f64| v[((v.len() - 1) as f64 * p).round() as usize];
        let (snaps, _) = src.snapshots();
        println!(
            "{:>14}: seek median {:.2} ms, p90 {:.2} ms, worst {:.2} ms; frames decoded per seek median {}, worst {}{}",
            if snapshots { "snapshots" } else { "no snapshots" },
            pct(&times, 0.5),
            pct(&times, 0.9),
            times[times.len() - 1],
            decoded[decoded.len() / 2],
            decoded[decoded.len() - 1],
            if snapshots {
                format!(" ({} snapshots, built in {:.2} s)", snaps.len(), built.as_secs_f64())
            } else {
                String::new()
            }
        );
    }
    Ok(())
}
