//! `hymesh`: the command-line tool. Uses only the library's public API.

use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::Instant;

use clap::{Parser, Subcommand, ValueEnum};
use hymesh::{io, metrics, Animation, Decoder, Device, EncodeOptions, Encoder, FrameKind, Mode, Threshold};
use indicatif::{ProgressBar, ProgressStyle};
use serde_json::json;

#[derive(Parser)]
#[command(name = "hymesh", version, about = "Animated mesh codec with a guaranteed maximum error")]
struct Cli {
    #[command(subcommand)]
    cmd: Cmd,
}

#[derive(Clone, Copy, ValueEnum)]
enum ModeArg {
    /// Every coder per frame, the smallest kept (octree, delta, space-time prediction).
    Best,
    /// The paper's hybrid: octree or delta per frame.
    Hybrid,
    Octree,
    Delta,
}

#[derive(Clone, Copy, ValueEnum)]
enum DeviceArg {
    Auto,
    Gpu,
    Cpu,
}

#[derive(clap::Args)]
#[group(required = true, multiple = false)]
struct ThresholdArgs {
    /// Maximum Euclidean error per vertex, in the data's units.
    #[arg(long, value_name = "T", allow_negative_numbers = true)]
    max_error: Option<f64>,
    /// Maximum error as a percentage of the largest extent of frame 0's bounding box.
    #[arg(long, value_name = "P", allow_negative_numbers = true)]
    max_error_pct: Option<f64>,
}

#[derive(Subcommand)]
enum Cmd {
    /// Compress an animation (NAME.pc2 with NAME.obj, or a folder of OBJ frames) into a .hym file.
    Encode {
        input: PathBuf,
        #[arg(short, long)]
        output: PathBuf,
        #[command(flatten)]
        threshold: ThresholdArgs,
        /// Which coders inter frames may use.
        #[arg(long, value_enum, default_value = "best")]
        mode: ModeArg,
        /// A key frame (seek point) every N frames; 0 = frame 0 only.
        #[arg(long, default_value_t = 0, value_name = "N")]
        keyframe_interval: u32,
        /// OBJ with the triangle list, for a .pc2 input (default: NAME.obj beside it).
        #[arg(long)]
        mesh: Option<PathBuf>,
        /// Where the data-parallel stages run.
        #[arg(long, value_enum, default_value = "auto")]
        device: DeviceArg,
        /// Print the summary as JSON on stdout.
        #[arg(long)]
        json: bool,
    },
    /// Decompress a .hym file to OUT.pc2 (+ OUT.obj) or to a folder of OBJ frames (-o DIR/).
    Decode {
        input: PathBuf,
        #[arg(short, long)]
        output: PathBuf,
    },
    /// Show a stream's header and per-frame modes and sizes.
    Info {
        input: PathBuf,
        #[arg(long)]
        json: bool,
    },
    /// Encode throughput, GPU path against CPU path, with the per-stage split (and decode speed).
    Bench {
        /// Inputs (.pc2 / OBJ folders); none: only the generated animation.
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
        #[arg(long, default_value_t = 0.5)]
        max_error_pct: f64,
        #[arg(long, value_enum, default_value = "best")]
        mode: ModeArg,
        /// Print rows as JSON lines.
        #[arg(long)]
        json: bool,
    },
    /// Decode and measure against the original; exits 1 if the max error exceeds the stored bound.
    Verify {
        input: PathBuf,
        #[arg(long)]
        original: PathBuf,
        #[arg(long)]
        mesh: Option<PathBuf>,
        #[arg(long)]
        json: bool,
    },
}

/// `println!` that ends the program quietly when stdout is a closed pipe (`hymesh info | head`).
macro_rules! out {
    ($($t:tt)*) => {{
        use std::io::Write as _;
        if let Err(e) = writeln!(std::io::stdout().lock(), $($t)*) {
            if e.kind() == std::io::ErrorKind::BrokenPipe {
                std::process::exit(0);
            }
        }
    }};
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    match run(cli) {
        Ok(code) => code,
        Err(e) => {
            eprintln!("hymesh: error: {e}");
            ExitCode::from(2)
        }
    }
}

fn progress(len: usize, what: &str) -> ProgressBar {
    let pb = ProgressBar::new(len as u64);
    pb.set_style(
        ProgressStyle::with_template("{msg} [{bar:40}] {pos}/{len} frames ({eta})")
            .unwrap_or_else(|_| ProgressStyle::default_bar())
            .progress_chars("=> "),
    );
    pb.set_message(what.to_string());
    pb
}

fn same_file(a: &Path, b: &Path) -> bool {
    match (a.canonicalize(), b.canonicalize()) {
        (Ok(x), Ok(y)) => x == y,
        _ => false,
    }
}

fn run(cli: Cli) -> Result<ExitCode, hymesh::Error> {
    match cli.cmd {
        Cmd::Encode { input, output, threshold, mode, keyframe_interval, mesh, device, json } => {
            let mesh_path = mesh.clone().unwrap_or_else(|| input.with_extension("obj"));
            if same_file(&input, &output) || same_file(&mesh_path, &output) {
                return Err(hymesh::Error::InvalidAnimation(format!(
                    "refusing to overwrite the input {} with the output",
                    output.display()
                )));
            }
            let anim = io::read_animation(&input, mesh.as_deref())?;
            let t = match (threshold.max_error, threshold.max_error_pct) {
                (Some(t), _) => Threshold::Absolute(t),
                (_, Some(p)) => Threshold::Percent(p),
                _ => unreachable!("clap requires one"),
            };
            let mut opts = EncodeOptions::new(t);
            opts.mode = match mode {
                ModeArg::Best => Mode::Best,
                ModeArg::Hybrid => Mode::Hybrid,
                ModeArg::Octree => Mode::Octree,
                ModeArg::Delta => Mode::Delta,
            };
            opts.keyframe_interval = keyframe_interval;
            opts.device = match device {
                DeviceArg::Auto => Device::Auto,
                DeviceArg::Gpu => Device::Gpu,
                DeviceArg::Cpu => Device::Cpu,
            };
            let pb = progress(anim.frame_count(), "encoding");
            let t0 = Instant::now();
            let enc = Encoder::new(opts).encode_with_progress(&anim, &|n| pb.set_position(n as u64))?;
            let secs = t0.elapsed().as_secs_f64();
            pb.finish_and_clear();
            io::write_atomic(&output, &enc.bytes)?;
            let (v, f) = (anim.vertex_count(), anim.frame_count());
            let raw = 12.0 * v as f64 * f as f64;
            let n = |k: FrameKind| enc.stats.frames.iter().filter(|s| s.kind == Some(k)).count();
            let summary = json!({
                "input": input.display().to_string(),
                "output": output.display().to_string(),
                "vertices": v, "frames": f, "triangles": anim.triangles.len(),
                "max_error": enc.stats.max_error,
                "bytes": enc.bytes.len(),
                "ratio": raw / enc.bytes.len() as f64,
                "bits_per_vertex_frame": enc.bytes.len() as f64 * 8.0 / (v * f) as f64,
                "key_frames": n(FrameKind::Key), "octree_frames": n(FrameKind::Octree), "delta_frames": n(FrameKind::Delta),
                "predict_frames": n(FrameKind::Predict),
                "device": enc.stats.device,
                "seconds": secs,
                "vertex_frames_per_second": (v * f) as f64 / secs,
            });
            if json {
                out!("{}", serde_json::to_string_pretty(&summary).unwrap_or_default());
            } else {
                eprintln!(
                    "{} -> {}: {} vertices x {} frames, max error {:.6e}, {} bytes, ratio {:.2}:1, {:.3} bits/vertex/frame \
                     (key {}, octree {}, delta {}, predict {}) in {:.2}s on {}",
                    input.display(),
                    output.display(),
                    v,
                    f,
                    enc.stats.max_error,
                    enc.bytes.len(),
                    raw / enc.bytes.len() as f64,
                    enc.bytes.len() as f64 * 8.0 / (v * f) as f64,
                    n(FrameKind::Key),
                    n(FrameKind::Octree),
                    n(FrameKind::Delta),
                    n(FrameKind::Predict),
                    secs,
                    enc.stats.device
                );
            }
            Ok(ExitCode::SUCCESS)
        }
        Cmd::Decode { input, output } => {
            if same_file(&input, &output) {
                return Err(hymesh::Error::InvalidAnimation("refusing to overwrite the input".into()));
            }
            let mut dec = Decoder::open(&input)?;
            let pb = progress(dec.frame_count(), "decoding");
            let mut frames = Vec::with_capacity(dec.frame_count());
            for f in 0..dec.frame_count() {
                frames.push(dec.decode_frame(f)?);
                pb.set_position(f as u64 + 1);
            }
            pb.finish_and_clear();
            let h = dec.header();
            let anim = Animation {
                triangles: dec.triangles().to_vec(),
                frames,
                frame_rate: h.frame_rate,
                start_frame: h.start_frame,
            };
            let to_dir = output.to_string_lossy().ends_with('/') || output.is_dir();
            if to_dir {
                io::write_obj_folder(&output, &anim)?;
            } else {
                io::write_pc2(&output, &anim)?;
            }
            eprintln!("{} -> {}: {} frames", input.display(), output.display(), anim.frame_count());
            Ok(ExitCode::SUCCESS)
        }
        Cmd::Info { input, json } => {
            let dec = Decoder::open(&input)?;
            let h = dec.header().clone();
            let (v, f) = (h.vertex_count as usize, h.frame_count as usize);
            let bytes = dec.stream_len();
            let raw = 12.0 * v as f64 * f as f64;
            let frames: Vec<_> = dec.frames().iter().map(|e| json!({"kind": e.kind, "bytes": e.len})).collect();
            let count = |k: FrameKind| dec.frames().iter().filter(|e| e.kind == k).count();
            let mode = ["hybrid", "octree", "delta", "best"].get(h.mode as usize).copied().unwrap_or("unknown");
            let inter = (f - count(FrameKind::Key)).max(1) as f64;
            let out = json!({
                "vertices": v, "frames": f, "triangles": h.triangle_count,
                "max_error": h.max_error,
                "max_error_pct": 100.0 * h.max_error / h.extent,
                "extent": h.extent,
                "mode": mode,
                "keyframe_interval": h.keyframe_interval,
                "bytes": bytes,
                "triangle_bytes": dec.triangle_bytes(),
                "ratio": raw / bytes as f64,
                "ratio_positions": raw / (bytes - dec.triangle_bytes()) as f64,
                "bits_per_vertex_frame": bytes as f64 * 8.0 / (v * f) as f64,
                "key_frames": count(FrameKind::Key),
                "octree_frames": count(FrameKind::Octree),
                "delta_frames": count(FrameKind::Delta),
                "octree_pct": 100.0 * count(FrameKind::Octree) as f64 / inter,
                "delta_pct": 100.0 * count(FrameKind::Delta) as f64 / inter,
                "predict_frames": count(FrameKind::Predict),
                "predict_pct": 100.0 * count(FrameKind::Predict) as f64 / inter,
                "frame_list": frames,
            });
            if json {
                out!("{}", serde_json::to_string_pretty(&out).unwrap_or_default());
            } else {
                out!("{}", input.display());
                out!("  {v} vertices, {} triangles, {f} frames, mode {mode}", h.triangle_count);
                out!(
                    "  max error {:.6e} ({:.4} % of extent {:.6})",
                    h.max_error,
                    100.0 * h.max_error / h.extent,
                    h.extent
                );
                out!(
                    "  {bytes} bytes ({} triangle list), ratio {:.2}:1 ({:.2}:1 positions only), {:.3} bits/vertex/frame",
                    dec.triangle_bytes(),
                    raw / bytes as f64,
                    raw / (bytes - dec.triangle_bytes()) as f64,
                    bytes as f64 * 8.0 / (v * f) as f64
                );
                out!(
                    "  frames: {} key, {} octree ({:.1} %), {} delta ({:.1} %), {} predict ({:.1} %) of inter frames",
                    count(FrameKind::Key),
                    count(FrameKind::Octree),
                    100.0 * count(FrameKind::Octree) as f64 / inter,
                    count(FrameKind::Delta),
                    100.0 * count(FrameKind::Delta) as f64 / inter,
                    count(FrameKind::Predict),
                    100.0 * count(FrameKind::Predict) as f64 / inter
                );
                out!("  frame  kind    bytes");
                for (i, e) in dec.frames().iter().enumerate() {
                    out!("  {i:5}  {:6}  {}", e.kind.name(), e.len);
                }
            }
            Ok(ExitCode::SUCCESS)
        }
        Cmd::Bench { inputs, generate, frames, devices, max_error_pct, mode, json } => {
            bench(inputs, generate, frames, devices, max_error_pct, mode, json)?;
            Ok(ExitCode::SUCCESS)
        }
        Cmd::Verify { input, original, mesh, json } => {
            let orig = io::read_animation(&original, mesh.as_deref())?;
            let mut dec = Decoder::open(&input)?;
            if dec.vertex_count() != orig.vertex_count() || dec.frame_count() != orig.frame_count() {
                return Err(hymesh::Error::InvalidAnimation(format!(
                    "stream has {} vertices x {} frames, original has {} x {}",
                    dec.vertex_count(),
                    dec.frame_count(),
                    orig.vertex_count(),
                    orig.frame_count()
                )));
            }
            let t0 = Instant::now();
            let decoded = dec.decode_all()?;
            let dsecs = t0.elapsed().as_secs_f64();
            let e = metrics::compare(&orig, &decoded);
            let h = dec.header();
            let (v, f) = (orig.vertex_count(), orig.frame_count());
            let raw = 12.0 * v as f64 * f as f64;
            let bytes = dec.stream_len();
            let ok = e.max_error <= h.max_error;
            let out = json!({
                "ok": ok,
                "max_error": e.max_error, "bound": h.max_error, "max_error_over_bound": e.max_error / h.max_error,
                "max_at_frame": e.max_at.0, "max_at_vertex": e.max_at.1,
                "rms_error": e.rms_error, "kg_error": e.kg_error,
                "bytes": bytes,
                "ratio": raw / bytes as f64,
                "ratio_positions": raw / (bytes - dec.triangle_bytes()) as f64,
                "bits_per_vertex_frame": bytes as f64 * 8.0 / (v * f) as f64,
                "decode_seconds": dsecs,
                "decode_vertex_frames_per_second": (v * f) as f64 / dsecs,
            });
            if json {
                out!("{}", serde_json::to_string_pretty(&out).unwrap_or_default());
            } else {
                out!(
                    "{}: max error {:.6e} (bound {:.6e}, {:.4} of it) at frame {} vertex {}; RMS {:.6e}; KG {:.4} %",
                    if ok { "OK" } else { "BOUND EXCEEDED" },
                    e.max_error,
                    h.max_error,
                    e.max_error / h.max_error,
                    e.max_at.0,
                    e.max_at.1,
                    e.rms_error,
                    e.kg_error
                );
                out!(
                    "  {bytes} bytes, ratio {:.2}:1 ({:.2}:1 positions only), {:.3} bits/vertex/frame, decoded at {:.1} M vertex-frames/s",
                    raw / bytes as f64,
                    raw / (bytes - dec.triangle_bytes()) as f64,
                    bytes as f64 * 8.0 / (v * f) as f64,
                    (v * f) as f64 / dsecs / 1e6
                );
            }
            Ok(if ok { ExitCode::SUCCESS } else { ExitCode::from(1) })
        }
    }
}

fn bench(
    inputs: Vec<PathBuf>,
    generate: usize,
    frames: usize,
    devices: Vec<String>,
    pct: f64,
    mode: ModeArg,
    json: bool,
) -> Result<(), hymesh::Error> {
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
                other => return Err(hymesh::Error::Device(format!("unknown device {other:?} (cpu or gpu)"))),
            };
            let mut opts = EncodeOptions::new(Threshold::Percent(pct));
            opts.device = device;
            opts.mode = match mode {
                ModeArg::Best => Mode::Best,
                ModeArg::Hybrid => Mode::Hybrid,
                ModeArg::Octree => Mode::Octree,
                ModeArg::Delta => Mode::Delta,
            };
            let t0 = Instant::now();
            let enc = Encoder::new(opts).encode(anim)?;
            let wall = t0.elapsed().as_secs_f64();
            if let Some(r) = &reference {
                if *r != enc.bytes {
                    return Err(hymesh::Error::Device(format!(
                        "{name}: {d} produced a different file than {}",
                        devices[0]
                    )));
                }
            } else {
                reference = Some(enc.bytes.clone());
            }
            let t1 = Instant::now();
            let mut dec = Decoder::new(enc.bytes.clone())?;
            let out = dec.decode_all()?;
            let dsecs = t1.elapsed().as_secs_f64();
            let e = metrics::compare(anim, &out);
            if e.max_error > enc.stats.max_error {
                return Err(hymesh::Error::Device(format!(
                    "{name}: bound exceeded ({} > {})",
                    e.max_error, enc.stats.max_error
                )));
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
    Ok(())
}
