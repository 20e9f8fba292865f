//! Decode speed of `.hym` files on one core: the best of `--runs N` (default 15) full decodes, in
//! vertex-frames per second, for the frames alone and with opening the stream (header, triangle list,
//! adjacency: what `BENCHMARKS.md` times), the best time to open the stream, and a digest of the
//! decoded output (to check that two builds decode alike). `cargo run --release --example decode_speed -- a.hym [b.hym ...]`
use std::time::Instant;

fn main() {
    let mut runs = 15usize;
    let mut files = Vec::new();
    let mut args = std::env::args().skip(1);
    while let Some(a) = args.next() {
        if a == "--runs" {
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
    }
}
