//! The decoder's memory on a stream of many vertices that cost almost nothing to store: `write N
//! FILE` encodes N vertices at one point (no triangles, one frame, absolute bound 0.01) and prints
//! the file's size; `read FILE` reads its header alone (`Header::read`), opens it and decodes it,
//! printing this process's peak resident memory (Linux `VmHWM`) after each step.
//! `cargo run --release --example memory -- write 4194304 equal.hym`, then `... -- read equal.hym`.
use hymesh::{Animation, Decoder, Device, EncodeOptions, Encoder, Header, Threshold};

fn peak_mb() -> String {
    std::fs::read_to_string("/proc/self/status")
        .ok()
        .and_then(|s| s.lines().find(|l| l.starts_with("VmHWM:")).map(|l| l[6..].trim().to_string()))
        .unwrap_or_else(|| "unknown (no /proc/self/status)".into())
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    match args.iter().map(String::as_str).collect::<Vec<_>>()[..] {
        ["write", n, file] => {
            let n: usize = n.parse()?;
            let anim = Animation::new(vec![], vec![vec![[1.0f32, 2.0, 3.0]; n]])?;
            let mut o = EncodeOptions::new(Threshold::Absolute(0.01));
            o.device = Device::Cpu;
            let enc = Encoder::new(o).encode(&anim)?;
            std::fs::write(file, &enc.bytes)?;
            println!("{file}: {n} vertices in {} bytes", enc.bytes.len());
        }
        ["read", file] => {
            let bytes = std::fs::read(file)?;
            let h = Header::read(&bytes)?;
            println!("header: {} vertices, {} frames; peak {}", h.vertex_count, h.frame_count, peak_mb());
            let mut d = Decoder::new(bytes)?;
            println!("opened: peak {}", peak_mb());
            let a = d.decode_all()?;
            println!("decoded {} frames: peak {}", a.frames.len(), peak_mb());
        }
        _ => return Err("usage: memory write N FILE | memory read FILE".into()),
    }
    Ok(())
}
