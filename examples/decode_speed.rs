//! Decode speed of `.hym` files on one core: the best of `--runs N` (default 15) full decodes, in
//! vertex-frames per second, for the frames alone and with opening the stream (header, triangle list,
//! adjacency: what `BENCHMARKS.md` times), the best time to open the stream, and a digest of the
//! decoded output (to check that two builds decode alike). With `--split`, also where the time goes:
//! the best of as many runs again, frame by frame, for the key frames and the inter frames apart.
//! With `--open-only`, only the best time to open the stream over the runs (no frame decoded: finer
//! for a short stream, whose whole decode each run would also time).
//! `cargo run --release --example decode_speed -- [--runs N] [--split | --open-only] a.hym [b.hym ...]`
use std::time::Instant;

fn main() {
    let mut runs = 15usize;
    let mut split = false;
    let mut open_only = false;
    let mut files = Vec::new();
    let mut args = std::env::args().skip(1);
    while let Some(a) = args.next() {
        if a == "--split" {
            split = true;
        } else if a == "--open-only" {
            open_only = true;
        } else if a == "--runs" {
            runs = args.next().and_then(|n| n.parse().ok()).unwrap_or(runs);
        } else {
            files.push(a);
        }
    }
    for f in files {
        let bytes = match std::fs::read(&f) {
            Ok(b) => b,
            Err(e) => {
                eprintln!("{f}: {e}");
                std::process::exit(1);
            }
        };
        if open_only {
            let mut best = f64::INFINITY;
            for _ in 0..runs.max(1) {
                let b = bytes.clone();
                let t = Instant::now();
                let d = hymesh::Decoder::new(b).expect("valid stream");
                best = best.min(t.elapsed().as_secs_f64());
                std::hint::black_box(d);
            }
            println!("{f}: opened in {:.2} us (best of {runs})", best * 1e6);
            continue;
        }
        let mut best = f64::INFINITY;
        let mut best_open = f64::INFINITY;
        let mut opening = f64::INFINITY;
        let mut last = None;
        for _ in 0..runs.max(1) {
            let b = bytes.clone();
            let t0 = Instant::now();
            let mut d = hymesh::Decoder::new(b).expect("valid stream");
            let t = Instant::now();
            opening = opening.min((t - t0).as_secs_f64());
            let a = d.decode_all().expect("decodable stream");
            best = best.min(t.elapsed().as_secs_f64());
            best_open = best_open.min(t0.elapsed().as_secs_f64());
            last = Some(a);
        }
        let a = last.expect("at least one run");
        let vf = a.frames.len() * a.frames.first().map_or(0, Vec::len);
        // FNV-1a over the decoded float32 bits, to compare the output of two builds.
        let digest = a
            .frames
            .iter()
            .flatten()
            .flatten()
            .fold(0xcbf2_9ce4_8422_2325u64, |h, x| (h ^ x.to_bits() as u64).wrapping_mul(0x100_0000_01b3));
        println!(
            "{f}: {:.2} M vertex-frames/s (best of {runs}: {:.4} s for {vf} vertex-frames; with opening the stream \
             {:.2} M/s; opening {:.3} ms), output digest {digest:016x}",
            vf as f64 / best / 1e6,
            best,
            vf as f64 / best_open / 1e6,
            opening * 1e3
        );
        if split {
            // Frame by frame: the least time over the runs for the key frames together and for
            // the inter frames together (each frame timed on its own, so a little more in all).
            let v = a.frames.first().map_or(0, Vec::len);
            let (mut key, mut inter, mut counts) = (f64::INFINITY, f64::INFINITY, (0, 0));
            for _ in 0..runs.max(1) {
                let mut d = hymesh::Decoder::new(bytes.clone()).expect("valid stream");
                let (mut k, mut i, mut c) = (0.0, 0.0, (0, 0));
                for (n, e) in d.frames().to_vec().iter().enumerate() {
                    let t = Instant::now();
                    d.decode_frame(n).expect("decodable stream");
                    let dt = t.elapsed().as_secs_f64();
                    if e.kind == hymesh::FrameKind::Key {
                        (k, c.0) = (k + dt, c.0 + 1);
                    } else {
                        (i, c.1) = (i + dt, c.1 + 1);
                    }
                }
                (key, inter, counts) = (key.min(k), inter.min(i), c);
            }
            let per = |t: f64, frames: usize| t * 1e9 / (frames * v).max(1) as f64;
            println!(
                "{f}: split: opening {:.3} ms; key frames ({}) {:.3} ms, {:.1} ns a vertex; inter frames ({}) {:.3} \
                 ms, {:.1} ns a vertex-frame",
                opening * 1e3,
                counts.0,
                key * 1e3,
                per(key, counts.0),
                counts.1,
                inter * 1e3,
                per(inter, counts.1)
            );
        }
    }
}
