//! `hymesh encode`: one input into a .hym file, or a batch (several inputs, `--list`, `--shard`)
//! in parallel into a folder.

use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::Instant;

use hymesh::{io, metrics, Animation, Decoder, EncodeOptions, Encoder, FrameKind, Sizes};
use serde_json::json;

use crate::args::{names_folder, progress, same_file, usage, CliResult, DeviceArg, GltfArgs, ModeArg, ThresholdArgs};
use crate::out;

/// Compress an animation (NAME.pc2 with NAME.obj, or a folder of OBJ frames) into a .hym file;
/// several inputs (or --list) encode in parallel into the folder given by -o.
#[derive(clap::Args)]
pub struct EncodeArgs {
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
    /// Encode only shard K of N of the inputs (0 <= K < N): after reading them (arguments, then
    /// --list lines, in order), input number i (counting from 0) belongs to shard i mod N. For job
    /// arrays: every task runs the same command with its own K; up-to-date outputs are skipped
    /// and writes are atomic, so rerunning a failed task is safe.
    #[arg(long, value_name = "K/N", value_parser = parse_shard)]
    shard: Option<(usize, usize)>,
    /// A key frame (seek point) every N frames; 0 = frame 0 only.
    #[arg(long, default_value_t = 0, value_name = "N")]
    keyframe_interval: u32,
    /// OBJ with the triangle list, for a .pc2 input (default: NAME.obj beside it).
    #[arg(long)]
    mesh: Option<PathBuf>,
    #[command(flatten)]
    gltf: GltfArgs,
    /// Where the data-parallel stages run: auto takes a hardware GPU when there is one.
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
    /// Why that device, when `auto` chose or the one asked for is not there.
    #[serde(skip_serializing_if = "Option::is_none")]
    device_note: Option<String>,
    seconds: f64,
    vertex_frames_per_second: f64,
    skipped: bool,
}

fn encode_options(a: &EncodeArgs) -> EncodeOptions {
    // The summary reports the measured error from the encoder's reconstruction (bit-identical to
    // the decoder's output).
    EncodeOptions::new(a.threshold.threshold())
        .mode(a.mode.mode())
        .keyframe_interval(a.keyframe_interval)
        .device(a.device.device())
        .keep_reconstruction(true)
}

/// `--shard K/N`.
fn parse_shard(s: &str) -> Result<(usize, usize), String> {
    let bad = || format!("{s:?}: expected K/N with 0 <= K < N, like 3/8");
    let (k, n) = s.split_once('/').ok_or_else(bad)?;
    let (k, n): (usize, usize) = (k.trim().parse().map_err(|_| bad())?, n.trim().parse().map_err(|_| bad())?);
    if k >= n {
        return Err(bad());
    }
    Ok((k, n))
}

/// `--animation` / `--fps` of `encode`: what a glTF input bakes (other inputs ignore them).
#[derive(Clone, Copy)]
pub struct GltfSelect<'a> {
    pub animation: Option<&'a str>,
    pub fps: f32,
}

/// Reads an encode input: a .gltf / .glb with the chosen animation and frame rate, anything else
/// through `io::read_animation`.
pub fn read_input(input: &Path, mesh: Option<&Path>, gltf: GltfSelect) -> Result<Animation, hymesh::Error> {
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
) -> CliResult<EncodeRow> {
    check_output(input, mesh, output)?;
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
    let sizes = Sizes::new(v, f, enc.bytes.len(), enc.stats.triangle_bytes);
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
        ratio: sizes.ratio,
        bits_per_vertex_frame: sizes.bits_per_vertex_frame,
        key_frames: n(FrameKind::Key),
        octree_frames: n(FrameKind::Octree),
        delta_frames: n(FrameKind::Delta),
        predict_frames: n(FrameKind::Predict),
        device: enc.stats.device.clone(),
        device_note: enc.stats.device_note.clone(),
        seconds: secs,
        vertex_frames_per_second: (v * f) as f64 / secs,
        skipped: false,
    })
}

/// Inputs named on the command line and in `--list`.
fn batch_inputs(a: &EncodeArgs) -> CliResult<Vec<PathBuf>> {
    let mut v = a.inputs.clone();
    if let Some(list) = &a.list {
        let text = std::fs::read_to_string(list).map_err(|e| hymesh::Error::Io { path: list.clone(), source: e })?;
        let base = list.parent().unwrap_or(Path::new(""));
        for line in text.lines().map(str::trim).filter(|l| !l.is_empty() && !l.starts_with('#')) {
            let p = PathBuf::from(line);
            v.push(if p.is_absolute() { p } else { base.join(p) });
        }
    }
    if let Some((k, n)) = a.shard {
        v = v.into_iter().enumerate().filter(|(i, _)| i % n == k).map(|(_, p)| p).collect();
    }
    Ok(v)
}

/// Refuses an output that would overwrite an input file, or land inside an input folder of OBJ
/// frames (where it would replace a frame, or become one on the next read).
fn check_output(input: &Path, mesh: Option<&Path>, output: &Path) -> CliResult<()> {
    let mesh_path = mesh.map(Path::to_path_buf).unwrap_or_else(|| input.with_extension("obj"));
    if same_file(input, output) || same_file(&mesh_path, output) {
        return usage(format!("refusing to overwrite the input {} with the output", output.display()));
    }
    if input.is_dir() {
        let parent = output.parent().filter(|p| !p.as_os_str().is_empty()).unwrap_or(Path::new("."));
        if same_file(input, parent) {
            return usage(format!(
                "refusing to write {} inside the input folder {} (it holds the input's frames)",
                output.display(),
                input.display()
            ));
        }
    }
    Ok(())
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

pub fn run(a: EncodeArgs, quiet: bool) -> CliResult<ExitCode> {
    let inputs = batch_inputs(&a)?;
    let opts = encode_options(&a);
    let batch = inputs.len() > 1 || a.list.is_some() || a.shard.is_some() || names_folder(&a.output);
    if !batch {
        let input = &inputs[0];
        let pb = progress(0, "encoding", quiet);
        let row = encode_one(
            input,
            a.mesh.as_deref(),
            &a.output,
            &opts,
            a.gltf.select(),
            &|n| pb.set_length(n as u64),
            &|n| pb.set_position(n as u64),
        )?;
        pb.finish_and_clear();
        if a.json {
            out!("{}", serde_json::to_string_pretty(&row).unwrap_or_default());
        } else if !quiet {
            if let Some(note) = &row.device_note {
                eprintln!("hymesh: {note}");
            }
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
        return usage("--mesh applies to a single input; a batch reads NAME.obj beside each NAME.pc2");
    }
    // Output names must not collide: checked before anything is created.
    let mut outs: Vec<PathBuf> = Vec::new();
    for i in &inputs {
        let stem = i.file_stem().or_else(|| i.file_name()).unwrap_or_default().to_string_lossy().into_owned();
        let o = a.output.join(format!("{stem}.hym"));
        if let Some(j) = outs.iter().position(|p| *p == o) {
            return usage(format!("{} and {} would both write {}", inputs[j].display(), i.display(), o.display()));
        }
        outs.push(o);
    }
    std::fs::create_dir_all(&a.output).map_err(|e| hymesh::Error::Io { path: a.output.clone(), source: e })?;
    // One bar for the whole batch: each input adds its frames when it has been read.
    let t0 = Instant::now();
    let pb = progress(0, "encoding batch", quiet);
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
                    device_note: None,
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
            match encode_one(input, None, output, &opts, a.gltf.select(), &|n| pb.inc_length(n as u64), &tick) {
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
        Err(hymesh::Error::InvalidAnimation(format!("{}: {}", failed[0].0, failed[0].1)).into())
    }
}
