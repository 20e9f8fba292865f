//! `hymesh bench`: encode throughput of one machine's devices, GPU path against CPU path, with the
//! per-stage split and the decode speed. It stays in the CLI because it answers a user's question
//! about their own machine and inputs ("is the GPU worth it here?"); `bash bench/run.sh` is the
//! project's benchmark against the peers.

use std::path::PathBuf;
use std::process::ExitCode;
use std::time::Instant;

use hymesh::{io, metrics, Animation, Decoder, Device, EncodeOptions, Encoder, Threshold};
use serde_json::json;

use crate::args::{usage, CliResult, ModeArg};
use crate::out;

#[derive(clap::Args)]
pub struct BenchArgs {
    /// Inputs (.pc2 / OBJ folders / glTF); none: only the generated animation.
    inputs: Vec<PathBuf>,
    /// Also bench a generated deforming tube of about this many vertices (0: none).
    #[arg(long, default_value_t = 1_000_000)]
    generate: usize,
    /// Frames of the generated animation.
    #[arg(long, default_value_t = 6)]
    frames: usize,
    /// Devices to compare.
    #[arg(long, value_delimiter = ',', default_value = "cpu,gpu")]
    devices: Vec<String>,
    /// The bound, as a percentage of frame 0's largest extent.
    #[arg(long, default_value_t = 0.5)]
    max_error_pct: f64,
    /// Which coders inter frames may use.
    #[arg(long, value_enum, default_value = "best")]
    mode: ModeArg,
    /// Print rows as JSON lines.
    #[arg(long)]
    json: bool,
}

pub fn run(a: BenchArgs) -> CliResult<ExitCode> {
    let BenchArgs { inputs, generate, frames, devices, max_error_pct: pct, mode, json } = a;
    let mut sets: Vec<(String, Animation)> = Vec::new();
    for i in &inputs {
        sets.push((i.file_stem().unwrap_or_default().to_string_lossy().into_owned(), io::read_animation(i, None)?));
    }
    if generate > 0 {
        let a = hymesh::synthetic::deforming_tube(generate, frames);
        sets.push((format!("tube-{}k", a.vertex_count() / 1000), a));
    }
    if !json {
        out!(
            "| sequence | V x F | device | encode vertex-frames/s | wall s | fit s | check s | transfer s | entropy coding + decisions s | bytes | decode vertex-frames/s |"
        );
        out!("|---|---|---|---:|---:|---:|---:|---:|---:|---:|---:|");
    }
    for (name, anim) in &sets {
        let mut reference: Option<Vec<u8>> = None;
        for d in &devices {
            let device = match d.as_str() {
                "cpu" => Device::Cpu,
                "gpu" => Device::Gpu,
                other => return usage(format!("unknown device {other:?} (cpu or gpu)")),
            };
            let opts = EncodeOptions::new(Threshold::Percent(pct)).device(device).mode(mode.mode());
            let t0 = Instant::now();
            let enc = match Encoder::new(opts).encode(anim) {
                Ok(e) => e,
                Err(hymesh::Error::Device(why)) => {
                    if json {
                        out!("{}", json!({"sequence": name, "device": d, "unavailable": why}));
                    } else {
                        out!(
                            "| {name} | {} x {} | {d}: not available ({why}) | | | | | | | | |",
                            anim.vertex_count(),
                            anim.frame_count()
                        );
                    }
                    continue;
                }
                Err(e) => return Err(e.into()),
            };
            let wall = t0.elapsed().as_secs_f64();
            if let Some(r) = &reference {
                if *r != enc.bytes {
                    return Err(hymesh::Error::Device(format!(
                        "{name}: {d} produced a different file than {}",
                        devices[0]
                    ))
                    .into());
                }
            } else {
                reference = Some(enc.bytes.clone());
            }
            // The decode (opening the stream, then every frame) is short: the best of at least
            // 5 runs and of as many as fill 0.3 s (at most 500), like the main benchmark's.
            let (mut dsecs, mut total, mut runs, mut decoded) = (f64::INFINITY, 0.0, 0, None);
            while runs < 5 || (total < 0.3 && runs < 500) {
                let t1 = Instant::now();
                let out = Decoder::new(enc.bytes.clone())?.decode_all()?;
                let s = t1.elapsed().as_secs_f64();
                (dsecs, total, runs, decoded) = (dsecs.min(s), total + s, runs + 1, Some(out));
            }
            let out = decoded.expect("at least one decode");
            let e = metrics::compare(anim, &out);
            if e.max_error > enc.stats.max_error {
                return Err(hymesh::Error::Device(format!(
                    "{name}: bound exceeded ({} > {})",
                    e.max_error, enc.stats.max_error
                ))
                .into());
            }
            let vf = (anim.vertex_count() * anim.frame_count()) as f64;
            let st = enc.stats.times;
            let row = json!({
                "sequence": name, "vertices": anim.vertex_count(), "frames": anim.frame_count(),
                "device": enc.stats.device, "encode_vf_per_s": vf / wall, "wall_s": wall,
                "fit_s": st.fit, "check_s": st.check, "transfer_s": st.transfer, "coding_s": enc.stats.coding_seconds,
                "bytes": enc.bytes.len(), "decode_vf_per_s": vf / dsecs,
            });
            if json {
                out!("{row}");
            } else {
                out!(
                    "| {name} | {} x {} | {} | {:.3e} | {:.2} | {:.2} | {:.2} | {:.2} | {:.2} | {} | {:.3e} |",
                    anim.vertex_count(),
                    anim.frame_count(),
                    enc.stats.device,
                    vf / wall,
                    wall,
                    st.fit,
                    st.check,
                    st.transfer,
                    enc.stats.coding_seconds,
                    enc.bytes.len(),
                    vf / dsecs
                );
            }
        }
    }
    Ok(ExitCode::SUCCESS)
}
