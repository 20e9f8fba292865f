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

/// Compress an animation (NAME.pc2 with NAME.obj, or a folder of OBJ frames) into a .hym file;
/// several inputs (or --list) encode in parallel into the folder given by -o.
#[derive(clap::Args)]
struct EncodeArgs {
    /// Input animations. With more than one, `-o` is a folder that receives one NAME.hym each.
    #[arg(required_unless_present = "list")]
    inputs: Vec<PathBuf>,
    /// A file listing inputs, one per line (blank lines and lines starting with # ignored).
    #[arg(long, value_name = "FILE")]
    list: Option<PathBuf>,
    /// Output .hym file, or a folder (trailing `/`, or existing) for a batch.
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
    /// For .gltf / .glb inputs: the animation to bake, by name or index (default: animation 0; the
    /// rest pose when the file has none).
    #[arg(long, value_name = "NAME|INDEX")]
    animation: Option<String>,
    /// For .gltf / .glb inputs: frames per second at which the animation is sampled [default: 30].
    #[arg(long, value_name = "F")]
    fps: Option<f32>,
    /// Where the data-parallel stages run.
    #[arg(long, value_enum, default_value = "auto")]
    device: DeviceArg,
    /// Print the summary as JSON on stdout.
    #[arg(long)]
    json: bool,
    /// In a batch, report a failing input and go on with the others (exit code 3 at the end).
    #[arg(long)]
    keep_going: bool,
    /// In a batch, re-encode outputs that are already complete and newer than their input.
    #[arg(long)]
    force: bool,
}

#[derive(Subcommand)]
enum Cmd {
    /// Compress an animation (NAME.pc2 with NAME.obj, or a folder of OBJ frames) into a .hym file.
    Encode(EncodeArgs),
    /// Decompress a .hym file to OUT.pc2 (+ OUT.obj) or to a folder of OBJ frames (-o DIR/).
    ///
    /// A damaged stream is an error unless --keep-going is given. Exit codes: 0 success, 1 written
    /// with --keep-going but the stream is damaged (frames lost or structure repaired), 2 error.
    Decode {
        input: PathBuf,
        #[arg(short, long)]
        output: PathBuf,
        /// Recover a damaged stream: write every intact frame and list the lost ones (a damaged frame
        /// and those depending on it up to the next key frame) on stderr. In PC2 output, which needs
        /// every frame, a lost frame holds the last intact frame before it (the first intact one
        /// after it at the start); in OBJ folder output a lost frame has no file.
        #[arg(long)]
        keep_going: bool,
        /// Print the summary (with the lost frames) as JSON on stdout.
        #[arg(long)]
        json: bool,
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
    /// Check a stream: every frame's checksum and decode, and with --original the max error against
    /// the stored bound. Exits 1 if the stream is damaged or the bound is exceeded.
    Verify {
        input: PathBuf,
        /// The animation it was encoded from (measured on the intact frames).
        #[arg(long)]
        original: Option<PathBuf>,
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
        Cmd::Encode(args) => cmd_encode(args),
        Cmd::Decode { input, output, keep_going, json } => {
            if same_file(&input, &output) {
                return Err(hymesh::Error::InvalidAnimation("refusing to overwrite the input".into()));
            }
            let to_dir = output.to_string_lossy().ends_with('/') || output.is_dir();
            if keep_going {
                return decode_keep_going(&input, &output, to_dir, json);
            }
            let mut dec = Decoder::open(&input).map_err(keep_going_hint)?;
            let pb = progress(dec.frame_count(), "decoding");
            let mut frames = Vec::with_capacity(dec.frame_count());
            for f in 0..dec.frame_count() {
                frames.push(dec.decode_frame(f).map_err(keep_going_hint)?);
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
            if to_dir {
                io::write_obj_folder(&output, &anim)?;
            } else {
                io::write_pc2(&output, &anim)?;
            }
            if json {
                let n = anim.frame_count();
                let out = json!({
                    "input": input.display().to_string(), "output": output.display().to_string(),
                    "frames": n, "intact_frames": n, "lost_frames": [], "damage": [],
                });
                out!("{}", serde_json::to_string_pretty(&out).unwrap_or_default());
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
                "format_version": h.version,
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
                out!(
                    "  {v} vertices, {} triangles, {f} frames, mode {mode}, format version {}",
                    h.triangle_count,
                    h.version
                );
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
            let orig = original.as_deref().map(|o| io::read_animation(o, mesh.as_deref())).transpose()?;
            let mut dec = Decoder::open_tolerant(&input)?;
            if let Some(orig) = &orig {
                if dec.vertex_count() != orig.vertex_count() || dec.frame_count() != orig.frame_count() {
                    return Err(hymesh::Error::InvalidAnimation(format!(
                        "stream has {} vertices x {} frames, original has {} x {}",
                        dec.vertex_count(),
                        dec.frame_count(),
                        orig.vertex_count(),
                        orig.frame_count()
                    )));
                }
            }
            let t0 = Instant::now();
            let (frames, lost) = dec.decode_all_keep_going();
            let dsecs = t0.elapsed().as_secs_f64();
            let (v, f) = (dec.vertex_count(), dec.frame_count());
            // Frames failing their own checksum (a lost range's later frames are checked too).
            let bad_crc: Vec<usize> = (0..f).filter(|&i| dec.located(i) && dec.check_frame(i).is_err()).collect();
            let report = DamageReport::new(&dec, &lost);
            let intact: Vec<usize> = (0..f).filter(|&i| frames[i].is_some()).collect();
            let h = dec.header();
            let raw = 12.0 * v as f64 * f as f64;
            let bytes = dec.stream_len();
            let mut out = json!({
                "frames": f, "intact_frames": intact.len(),
                "lost_frames": report.lost_json(), "checksum_failures": bad_crc, "damage": report.other,
                "damaged": report.damaged(), "bound": h.max_error,
                "bytes": bytes,
                "ratio": raw / bytes as f64,
                "ratio_positions": raw / (bytes - dec.triangle_bytes()) as f64,
                "bits_per_vertex_frame": bytes as f64 * 8.0 / (v * f) as f64,
                "decode_seconds": dsecs,
                "decode_vertex_frames_per_second": (intact.len() * v) as f64 / dsecs,
            });
            // Against the original: measured on the intact frames.
            let mut bound_ok = true;
            let mut line = None;
            if let Some(orig) = &orig {
                let pick = |fr: Vec<Vec<[f32; 3]>>| Animation { frames: fr, ..Animation::default() };
                let o = pick(intact.iter().map(|&i| orig.frames[i].clone()).collect());
                let d = pick(intact.iter().map(|&i| frames[i].clone().unwrap_or_default()).collect());
                let e = metrics::compare(&o, &d);
                let at_frame = intact.get(e.max_at.0).copied().unwrap_or(0);
                bound_ok = e.max_error <= h.max_error;
                let m = out.as_object_mut().expect("object");
                for (k, val) in [
                    ("max_error", json!(e.max_error)),
                    ("max_error_over_bound", json!(e.max_error / h.max_error)),
                    ("max_at_frame", json!(at_frame)),
                    ("max_at_vertex", json!(e.max_at.1)),
                    ("rms_error", json!(e.rms_error)),
                    ("kg_error", json!(e.kg_error)),
                ] {
                    m.insert(k.into(), val);
                }
                line = Some(format!(
                    "max error {:.6e} (bound {:.6e}, {:.4} of it) at frame {} vertex {}; RMS {:.6e}; KG {:.4} %{}",
                    e.max_error,
                    h.max_error,
                    e.max_error / h.max_error,
                    at_frame,
                    e.max_at.1,
                    e.rms_error,
                    e.kg_error,
                    if intact.len() < f {
                        format!(" (over the {} intact frames)", intact.len())
                    } else {
                        String::new()
                    }
                ));
            }
            let ok = bound_ok && !report.damaged() && bad_crc.is_empty();
            out.as_object_mut().expect("object").insert("ok".into(), json!(ok));
            if json {
                out!("{}", serde_json::to_string_pretty(&out).unwrap_or_default());
            } else {
                let verdict = match (bound_ok, report.damaged()) {
                    (false, _) => "BOUND EXCEEDED".to_string(),
                    (true, true) => format!("DAMAGED ({} of {f} frames lost)", f - intact.len()),
                    (true, false) => "OK".to_string(),
                };
                match line {
                    Some(l) => out!("{verdict}: {l}"),
                    None if report.damaged() => out!("{verdict}"),
                    None => out!("{verdict}: {f} frames, every checksum matches and every frame decodes"),
                }
                if bound_ok && report.damaged() && orig.is_some() {
                    out!("  DAMAGED: {} of {f} frames lost", f - intact.len());
                }
                for l in report.lines() {
                    out!("  {l}");
                }
                if !bad_crc.is_empty() {
                    let list: Vec<String> = bad_crc.iter().map(usize::to_string).collect();
                    out!("  frames failing their checksums: {}", list.join(", "));
                }
                out!(
                    "  {bytes} bytes, ratio {:.2}:1 ({:.2}:1 positions only), {:.3} bits/vertex/frame, decoded at {:.1} M vertex-frames/s",
                    raw / bytes as f64,
                    raw / (bytes - dec.triangle_bytes()) as f64,
                    bytes as f64 * 8.0 / (v * f) as f64,
                    (intact.len() * v) as f64 / dsecs / 1e6
                );
            }
            Ok(if ok { ExitCode::SUCCESS } else { ExitCode::from(1) })
        }
    }
}

/// Points a user who hit a damaged stream to the recovery mode.
fn keep_going_hint(e: hymesh::Error) -> hymesh::Error {
    match e {
        hymesh::Error::Corrupt { offset, frame, message } => hymesh::Error::Corrupt {
            offset,
            frame,
            message: format!("{message} (decode --keep-going writes the intact frames)"),
        },
        e => e,
    }
}

/// What a tolerant decode found: lost frame ranges and other damage, for stderr, stdout and JSON.
struct DamageReport {
    lost: Vec<hymesh::LostRange>,
    /// Damage that is not the cause of a lost range (a damaged index, bytes out of place).
    other: Vec<String>,
}

impl DamageReport {
    fn new(dec: &Decoder, lost: &[hymesh::LostRange]) -> DamageReport {
        let other =
            dec.damage().iter().filter(|d| !lost.iter().any(|l| l.cause == **d)).map(|d| d.to_string()).collect();
        DamageReport { lost: lost.to_vec(), other }
    }
    fn damaged(&self) -> bool {
        !self.lost.is_empty() || !self.other.is_empty()
    }
    fn lost_json(&self) -> serde_json::Value {
        self.lost
            .iter()
            .map(|l| {
                json!({
                    "first": l.frames.start, "last": l.frames.end - 1, "count": l.frames.len(),
                    "cause": l.cause.to_string(), "offset": l.cause.offset,
                })
            })
            .collect()
    }
    fn lines(&self) -> Vec<String> {
        let mut v: Vec<String> = self
            .lost
            .iter()
            .map(|l| {
                let which = if l.frames.len() == 1 {
                    format!("frame {}", l.frames.start)
                } else {
                    format!("frames {}-{}", l.frames.start, l.frames.end - 1)
                };
                format!("lost {which}: {}", l.cause)
            })
            .collect();
        v.extend(self.other.iter().map(|d| format!("damage (no frame lost by it): {d}")));
        v
    }
}

/// `decode --keep-going`: writes every intact frame; exit 1 when the stream was damaged.
fn decode_keep_going(input: &Path, output: &Path, to_dir: bool, json: bool) -> Result<ExitCode, hymesh::Error> {
    let mut dec = Decoder::open_tolerant(input)?;
    let (frames, lost) = dec.decode_all_keep_going();
    let report = DamageReport::new(&dec, &lost);
    let n = frames.len();
    let intact = frames.iter().filter(|f| f.is_some()).count();
    let Some(first) = frames.iter().flatten().next().cloned() else {
        let cause = lost.first().map(|l| l.cause.to_string()).unwrap_or_default();
        return Err(hymesh::Error::InvalidAnimation(format!(
            "{}: no frame could be decoded, nothing written ({cause})",
            input.display()
        )));
    };
    let filled_with = if to_dir {
        io::write_obj_frames(output, dec.triangles(), &frames)?;
        "not written"
    } else {
        // PC2 needs every frame: a lost frame holds the last intact one before it.
        let mut last = first;
        let filled = frames
            .into_iter()
            .map(|f| {
                if let Some(p) = f {
                    last = p;
                }
                last.clone()
            })
            .collect();
        let h = dec.header();
        let anim = Animation {
            triangles: dec.triangles().to_vec(),
            frames: filled,
            frame_rate: h.frame_rate,
            start_frame: h.start_frame,
        };
        io::write_pc2(output, &anim)?;
        "last intact frame before it"
    };
    for l in report.lines() {
        eprintln!("hymesh: {l}");
    }
    eprintln!("{} -> {}: {intact} of {n} frames intact, {} lost", input.display(), output.display(), n - intact);
    if json {
        let out = json!({
            "input": input.display().to_string(), "output": output.display().to_string(),
            "frames": n, "intact_frames": intact, "lost_frames": report.lost_json(), "damage": report.other,
            "lost_frame_written_as": filled_with,
        });
        out!("{}", serde_json::to_string_pretty(&out).unwrap_or_default());
    }
    Ok(if report.damaged() { ExitCode::from(1) } else { ExitCode::SUCCESS })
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
                Err(e) => return Err(e),
            };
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

/// What one encode did, for the summary.
#[derive(serde::Serialize)]
struct EncodeRow {
    input: String,
    output: String,
    vertices: usize,
    frames: usize,
    triangles: usize,
    max_error: f64,
    measured_max_error: f64,
    bytes: usize,
    ratio: f64,
    bits_per_vertex_frame: f64,
    key_frames: usize,
    octree_frames: usize,
    delta_frames: usize,
    predict_frames: usize,
    device: String,
    seconds: f64,
    vertex_frames_per_second: f64,
    skipped: bool,
}

fn encode_options(a: &EncodeArgs) -> EncodeOptions {
    let t = match (a.threshold.max_error, a.threshold.max_error_pct) {
        (Some(t), _) => Threshold::Absolute(t),
        (_, Some(p)) => Threshold::Percent(p),
        _ => unreachable!("clap requires one"),
    };
    let mut opts = EncodeOptions::new(t);
    opts.mode = match a.mode {
        ModeArg::Best => Mode::Best,
        ModeArg::Hybrid => Mode::Hybrid,
        ModeArg::Octree => Mode::Octree,
        ModeArg::Delta => Mode::Delta,
    };
    opts.keyframe_interval = a.keyframe_interval;
    opts.device = match a.device {
        DeviceArg::Auto => Device::Auto,
        DeviceArg::Gpu => Device::Gpu,
        DeviceArg::Cpu => Device::Cpu,
    };
    // The summary reports the measured error from the encoder's reconstruction (bit-identical to
    // the decoder's output).
    opts.keep_reconstruction = true;
    opts
}

/// `--animation` / `--fps` of `encode`: what a glTF input bakes (other inputs ignore them).
#[derive(Clone, Copy)]
struct GltfSelect<'a> {
    animation: Option<&'a str>,
    fps: f32,
}

impl<'a> GltfSelect<'a> {
    fn new(a: &'a EncodeArgs) -> Self {
        GltfSelect { animation: a.animation.as_deref(), fps: a.fps.unwrap_or(hymesh::gltf::DEFAULT_FPS) }
    }
}

/// Reads an encode input: a .gltf / .glb with the chosen animation and frame rate, anything else
/// through `io::read_animation`.
fn read_input(input: &Path, mesh: Option<&Path>, gltf: GltfSelect) -> Result<Animation, hymesh::Error> {
    let ext = input.extension().map(|e| e.to_string_lossy().to_ascii_lowercase()).unwrap_or_default();
    if !input.is_dir() && (ext == "gltf" || ext == "glb") {
        return hymesh::gltf::read_gltf(input, gltf.animation, gltf.fps);
    }
    io::read_animation(input, mesh)
}

/// Encodes one input into `output`; `progress(frames_done)` as it goes.
fn encode_one(
    input: &Path,
    mesh: Option<&Path>,
    output: &Path,
    opts: &EncodeOptions,
    gltf: GltfSelect,
    on_start: &dyn Fn(usize),
    progress: &(dyn Fn(usize) + Sync),
) -> Result<EncodeRow, hymesh::Error> {
    let mesh_path = mesh.map(Path::to_path_buf).unwrap_or_else(|| input.with_extension("obj"));
    if same_file(input, output) || same_file(&mesh_path, output) {
        return Err(hymesh::Error::InvalidAnimation(format!(
            "refusing to overwrite the input {} with the output",
            output.display()
        )));
    }
    let anim = read_input(input, mesh, gltf)?;
    on_start(anim.frame_count());
    let t0 = Instant::now();
    let enc = Encoder::new(opts.clone()).encode_with_progress(&anim, progress)?;
    let secs = t0.elapsed().as_secs_f64();
    io::write_atomic(output, &enc.bytes)?;
    let recon = Animation {
        triangles: Vec::new(),
        frames: enc.reconstruction.clone().unwrap_or_default(),
        frame_rate: None,
        start_frame: None,
    };
    let measured = metrics::compare(&anim, &recon).max_error;
    let (v, f) = (anim.vertex_count(), anim.frame_count());
    let n = |k: FrameKind| enc.stats.frames.iter().filter(|s| s.kind == Some(k)).count();
    Ok(EncodeRow {
        input: input.display().to_string(),
        output: output.display().to_string(),
        vertices: v,
        frames: f,
        triangles: anim.triangles.len(),
        max_error: enc.stats.max_error,
        measured_max_error: measured,
        bytes: enc.bytes.len(),
        ratio: 12.0 * (v * f) as f64 / enc.bytes.len() as f64,
        bits_per_vertex_frame: enc.bytes.len() as f64 * 8.0 / (v * f) as f64,
        key_frames: n(FrameKind::Key),
        octree_frames: n(FrameKind::Octree),
        delta_frames: n(FrameKind::Delta),
        predict_frames: n(FrameKind::Predict),
        device: enc.stats.device.clone(),
        seconds: secs,
        vertex_frames_per_second: (v * f) as f64 / secs,
        skipped: false,
    })
}

/// Inputs named on the command line and in `--list`.
fn batch_inputs(a: &EncodeArgs) -> Result<Vec<PathBuf>, hymesh::Error> {
    let mut v = a.inputs.clone();
    if let Some(list) = &a.list {
        let text = std::fs::read_to_string(list).map_err(|e| hymesh::Error::Io { path: list.clone(), source: e })?;
        let base = list.parent().unwrap_or(Path::new(""));
        for line in text.lines().map(str::trim).filter(|l| !l.is_empty() && !l.starts_with('#')) {
            let p = PathBuf::from(line);
            v.push(if p.is_absolute() { p } else { base.join(p) });
        }
    }
    Ok(v)
}

/// A batch output is up to date when it parses as a complete stream and is newer than its input.
fn up_to_date(input: &Path, output: &Path) -> bool {
    let mtime = |p: &Path| std::fs::metadata(p).and_then(|m| m.modified()).ok();
    let newest_input = if input.is_dir() {
        io::obj_folder_files(input).ok().and_then(|fs| fs.iter().filter_map(|f| mtime(f)).max())
    } else {
        [mtime(input), mtime(&input.with_extension("obj"))].into_iter().flatten().max()
    };
    match (mtime(output), newest_input) {
        (Some(o), Some(i)) if o >= i => Decoder::open(output).is_ok(),
        _ => false,
    }
}

fn cmd_encode(a: EncodeArgs) -> Result<ExitCode, hymesh::Error> {
    let inputs = batch_inputs(&a)?;
    let opts = encode_options(&a);
    let batch = inputs.len() > 1 || a.list.is_some() || a.output.is_dir() || a.output.to_string_lossy().ends_with('/');
    if !batch {
        let input = &inputs[0];
        let pb = progress(0, "encoding");
        let row = encode_one(
            input,
            a.mesh.as_deref(),
            &a.output,
            &opts,
            GltfSelect::new(&a),
            &|n| pb.set_length(n as u64),
            &|n| pb.set_position(n as u64),
        )?;
        pb.finish_and_clear();
        if a.json {
            out!("{}", serde_json::to_string_pretty(&row).unwrap_or_default());
        } else {
            eprintln!(
                "{} -> {}: {} vertices x {} frames, max error {:.6e} (measured {:.6e}), {} bytes, ratio {:.2}:1, \
                 {:.3} bits/vertex/frame (key {}, octree {}, delta {}, predict {}) in {:.2}s on {}",
                row.input,
                row.output,
                row.vertices,
                row.frames,
                row.max_error,
                row.measured_max_error,
                row.bytes,
                row.ratio,
                row.bits_per_vertex_frame,
                row.key_frames,
                row.octree_frames,
                row.delta_frames,
                row.predict_frames,
                row.seconds,
                row.device
            );
        }
        return Ok(ExitCode::SUCCESS);
    }
    if a.mesh.is_some() {
        return Err(hymesh::Error::InvalidAnimation(
            "--mesh applies to a single input; a batch reads NAME.obj beside each NAME.pc2".into(),
        ));
    }
    std::fs::create_dir_all(&a.output).map_err(|e| hymesh::Error::Io { path: a.output.clone(), source: e })?;
    // Output names must not collide.
    let mut outs: Vec<PathBuf> = Vec::new();
    for i in &inputs {
        let stem = i.file_stem().or_else(|| i.file_name()).unwrap_or_default().to_string_lossy().into_owned();
        let o = a.output.join(format!("{stem}.hym"));
        if outs.contains(&o) {
            return Err(hymesh::Error::InvalidAnimation(format!("two inputs would both write {}", o.display())));
        }
        outs.push(o);
    }
    // One bar for the whole batch: each input adds its frames when it has been read.
    let t0 = Instant::now();
    let pb = progress(0, "encoding batch");
    let total = std::sync::atomic::AtomicUsize::new(0);
    let failed = std::sync::Mutex::new(Vec::<(String, String)>::new());
    use rayon::prelude::*;
    let rows: Vec<Option<EncodeRow>> = inputs
        .par_iter()
        .zip(outs.par_iter())
        .map(|(input, output)| {
            if failed.lock().map(|f| !f.is_empty()).unwrap_or(false) && !a.keep_going {
                return None;
            }
            if !a.force && up_to_date(input, output) {
                return Some(EncodeRow {
                    input: input.display().to_string(),
                    output: output.display().to_string(),
                    vertices: 0,
                    frames: 0,
                    triangles: 0,
                    max_error: 0.0,
                    measured_max_error: 0.0,
                    bytes: std::fs::metadata(output).map(|m| m.len() as usize).unwrap_or(0),
                    ratio: 0.0,
                    bits_per_vertex_frame: 0.0,
                    key_frames: 0,
                    octree_frames: 0,
                    delta_frames: 0,
                    predict_frames: 0,
                    device: String::new(),
                    seconds: 0.0,
                    vertex_frames_per_second: 0.0,
                    skipped: true,
                });
            }
            let last = std::sync::atomic::AtomicUsize::new(0);
            let tick = |n: usize| {
                let prev = last.swap(n, std::sync::atomic::Ordering::Relaxed);
                let done = total.fetch_add(n.saturating_sub(prev), std::sync::atomic::Ordering::Relaxed) + n - prev;
                pb.set_position(done as u64);
            };
            match encode_one(input, None, output, &opts, GltfSelect::new(&a), &|n| pb.inc_length(n as u64), &tick) {
                Ok(r) => Some(r),
                Err(e) => {
                    pb.suspend(|| eprintln!("hymesh: error: {}: {e}", input.display()));
                    if let Ok(mut f) = failed.lock() {
                        f.push((input.display().to_string(), e.to_string()));
                    }
                    None
                }
            }
        })
        .collect();
    pb.finish_and_clear();
    let failed = failed.into_inner().unwrap_or_default();
    let rows: Vec<EncodeRow> = rows.into_iter().flatten().collect();
    if a.json {
        let j = json!({
            "outputs": rows,
            "failed": failed.iter().map(|(i, e)| json!({"input": i, "error": e})).collect::<Vec<_>>(),
            "seconds": t0.elapsed().as_secs_f64(),
        });
        out!("{}", serde_json::to_string_pretty(&j).unwrap_or_default());
    } else {
        out!("| input | frames | vertices | ratio | max error (bound) | time s |");
        out!("|---|---:|---:|---:|---|---:|");
        for r in &rows {
            if r.skipped {
                out!("| {} | up to date, skipped | | | | |", r.input);
            } else {
                out!(
                    "| {} | {} | {} | {:.2} | {:.4e} ({:.4e}) | {:.2} |",
                    r.input,
                    r.frames,
                    r.vertices,
                    r.ratio,
                    r.measured_max_error,
                    r.max_error,
                    r.seconds
                );
            }
        }
        for (i, e) in &failed {
            out!("| {i} | FAILED: {e} | | | | |");
        }
        out!(
            "{} encoded, {} up to date, {} failed, in {:.2}s",
            rows.iter().filter(|r| !r.skipped).count(),
            rows.iter().filter(|r| r.skipped).count(),
            failed.len(),
            t0.elapsed().as_secs_f64()
        );
    }
    if failed.is_empty() {
        Ok(ExitCode::SUCCESS)
    } else if a.keep_going {
        Ok(ExitCode::from(3))
    } else {
        Err(hymesh::Error::InvalidAnimation(format!("{}: {}", failed[0].0, failed[0].1)))
    }
}
