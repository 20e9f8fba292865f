//! Encode, open and decode times of meshes with crowded vertices and edges, which a careless
//! connectivity coder or adjacency handles in quadratic time (`hymesh::synthetic::crowded_triangles`:
//! N triangles on one edge, at one vertex, a closed fan in random order, two triangles repeated
//! N/2 times each). Three frames of gentle motion, 0.1 %, on the CPU path.
//! `cargo run --release --example crowded -- [N]` (default 20,000).
use hymesh::{Animation, Decoder, Device, EncodeOptions, Encoder, Threshold};
use std::time::Instant;

fn main() {
    let n: u32 = match std::env::args().nth(1).map(|s| s.parse()) {
        None => 20_000,
        Some(Ok(n)) if n >= 2 => n,
        Some(_) => {
            eprintln!("usage: crowded [N]  (N >= 2 triangles)");
            std::process::exit(2);
        }
    };
    println!("| mesh | triangles | bytes | encode s | open s | frames s |");
    println!("|---|---:|---:|---:|---:|---:|");
    for (name, tris, v) in hymesh::synthetic::crowded_triangles(n) {
        let frames: Vec<Vec<[f32; 3]>> = (0..3)
            .map(|f| {
                (0..v)
                    .map(|i| {
                        let a = i as f32 * 0.001;
                        [a.cos() + f as f32 * 0.01, a.sin(), (i % 7) as f32 * 0.1]
                    })
                    .collect()
            })
            .collect();
        let anim = Animation::new(tris, frames).expect("valid animation");
        let mut o = EncodeOptions::new(Threshold::Percent(0.1));
        o.device = Device::Cpu;
        let t0 = Instant::now();
        let enc = Encoder::new(o).encode(&anim).expect("encodes");
        let t1 = Instant::now();
        let mut dec = Decoder::new(enc.bytes.clone()).expect("opens");
        let t2 = Instant::now();
        let out = dec.decode_all().expect("decodes");
        let t3 = Instant::now();
        assert_eq!(out.triangles, anim.triangles, "{name}: triangles differ");
        println!(
            "| {name} | {n} | {} | {:.3} | {:.3} | {:.3} |",
            enc.bytes.len(),
            (t1 - t0).as_secs_f64(),
            (t2 - t1).as_secs_f64(),
            (t3 - t2).as_secs_f64()
        );
    }
}
