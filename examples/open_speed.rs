//! The best time to open `.hym` streams (header, triangle list, adjacency: `Decoder::new`) over many
//! openings, finer than `decode_speed`'s opening figure for a short stream, whose whole decode
//! each run also times. `cargo run --release --example open_speed -- [--runs N] a.hym [b.hym ...]`
//! (default 50,000 openings; `experiments/README.md` compares builds with it).
use std::time::Instant;

fn main() {
    let mut runs = 50_000usize;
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
        for _ in 0..runs.max(1) {
            let b = bytes.clone();
            let t = Instant::now();
            let d = match hymesh::Decoder::new(b) {
                Ok(d) => d,
                Err(e) => {
                    eprintln!("{f}: {e}");
                    std::process::exit(1);
                }
            };
            best = best.min(t.elapsed().as_secs_f64());
            std::hint::black_box(d);
        }
        println!("{f}: opened in {:.2} us (best of {runs})", best * 1e6);
    }
}
