//! Seek latency of the viewer's decoding worker, with and without decoder snapshots.
//!
//! `cargo run --release -p hymesh-viewer --example seek_latency -- STREAM.hym [SEEKS]`
//!
//! For each setting it opens the stream in a `FrameSource` that decodes only the frame asked for
//! (no read-ahead), waits for the snapshots to be built, then asks for SEEKS (default 200) frames
//! in a fixed pseudo-random order, each a jump from the one before, and prints the time from asking
//! to having each frame (median, 90th percentile, worst) and the frames decoded per seek.
//!
//! Settings: no snapshots; snapshot decoders only (no frame store), seeking back to back, and
//! waiting between seeks until the worker has rebuilt the snapshot the last seek used (a
//! `hymesh::Decoder` cannot be cloned, so the snapshot decoder a seek continues from moves on with
//! it and is rebuilt while idle); the viewer's default, where the frame store holds the whole
//! stream once filled.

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
    let snaps_only = SnapshotOptions { frame_store_bytes: 0, ..SnapshotOptions::default() };
    let configs = [
        ("no snapshots", None, false),
        ("snapshots only, back to back", Some(snaps_only), false),
        ("snapshots only, idle between seeks", Some(snaps_only), true),
        ("default (frame store + snapshots)", Some(SnapshotOptions::default()), false),
    ];
    for (name, opts, idle) in configs {
        let dec = Decoder::new_tolerant(bytes.clone()).map_err(|e| e.to_string())?;
        let window = Window { ahead: 0, behind: 0 };
        let src = match opts {
            Some(o) => FrameSource::with_snapshots(dec, bytes.clone(), window, o, Box::new(|| {})),
            None => FrameSource::spawn(dec, window, Box::new(|| {})),
        };
        // Ready: every snapshot built, or the store holding every frame.
        let t0 = Instant::now();
        let ready = |src: &FrameSource| src.stored() >= n || src.snapshots().0.len() >= src.snapshots().1.len();
        while !ready(&src) {
            std::thread::sleep(Duration::from_millis(1));
        }
        let built = t0.elapsed();
        let mut times = Vec::with_capacity(seeks);
        let mut decoded = Vec::with_capacity(seeks);
        let mut rebuild = Vec::with_capacity(seeks);
        for &f in &frames {
            if idle {
                let t = Instant::now();
                while !ready(&src) {
                    std::thread::sleep(Duration::from_micros(200));
                }
                rebuild.push(t.elapsed().as_secs_f64() * 1e3);
            }
            let t = Instant::now();
            src.wait_for(f, false, Duration::from_secs(60))?;
            times.push(t.elapsed().as_secs_f64() * 1e3);
            decoded.push(src.stats().last_frames);
        }
        times.sort_by(f64::total_cmp);
        rebuild.sort_by(f64::total_cmp);
        decoded.sort_unstable();
        let pct = |v: &[f64], p: f64| v[((v.len() - 1) as f64 * p).round() as usize];
        let wait = if idle {
            format!("; rebuild wait median {:.1} ms, worst {:.1} ms", pct(&rebuild, 0.5), rebuild[rebuild.len() - 1])
        } else {
            String::new()
        };
        println!(
            "{name}: ready in {:.2} s ({} snapshots, {} frames stored); seek median {:.2} ms, p90 {:.2} ms, \
             worst {:.2} ms; frames decoded per seek median {}, worst {}{wait}",
            built.as_secs_f64(),
            src.snapshots().1.len(),
            src.stored(),
            pct(&times, 0.5),
            pct(&times, 0.9),
            times[times.len() - 1],
            decoded[decoded.len() / 2],
            decoded[decoded.len() - 1],
        );
    }
    Ok(())
}
