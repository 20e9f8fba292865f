//! `hymesh-bench`: hymesh (hybrid, octree, delta) and its peers (grid + delta + zstd, grid + delta +
//! meshoptimizer + zstd, Google Draco) on the same sequences at the same guaranteed maximum error.
//! Writes `bench/out/results.json` (every row, every per-frame series) and `BENCHMARKS.md`;
//! `bench/plot.py` draws the PNGs from the JSON. Run it through `bash bench/run.sh`.

mod report;

use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::Instant;

use clap::Parser;
use hymesh::{io, metrics, Animation, Decoder, Device, EncodeOptions, Encoder, FrameKind, Mode, Threshold};
use hymesh_bench::{
    grid_decode, grid_encode, match_decoded, memcpy_bandwidth, same_triangles, DracoGrid, Grid, GridCodec,
};
use serde::Serialize;

#[derive(Parser)]
#[command(name = "hymesh-bench", about = "hymesh and its peers at the same guaranteed max error")]
struct Cli {
    /// Extra sequences: NAME.pc2 (NAME.obj beside it), a folder of OBJ frames, or an .obj.
    paths: Vec<PathBuf>,
    /// Folder whose NAME.pc2 + NAME.obj pairs and OBJ folders are all benchmarked.
    #[arg(long, default_value = "../shared/data")]
    data: PathBuf,
    /// Skip the data folder (only the given paths).
    #[arg(long)]
    no_data: bool,
    /// Smoke test: thresholds 0.1 % and 1 % only (plus the paper's Fig. 7/8 threshold for chicken/dance).
    #[arg(long)]
    quick: bool,
    /// Where hymesh's encoder runs its data-parallel stages.
    #[arg(long, default_value = "cpu", value_parser = clap::value_parser!(Device))]
    device: Device,
    /// Python interpreter with DracoPy installed (for the Draco peer).
    #[arg(long, default_value = "python3")]
    python: String,
    /// Leave Draco out (the report says so).
    #[arg(long)]
    no_draco: bool,
    /// Draco compression level (0-10; 10 is its strongest).
    #[arg(long, default_value_t = 10)]
    draco_level: u32,
    /// Scratch and results folder.
    #[arg(long, default_value = "bench/out")]
    work: PathBuf,
    /// The report to write.
    #[arg(long, default_value = "BENCHMARKS.md")]
    report: PathBuf,
    /// The command to name in the report (run.sh passes itself).
    #[arg(long)]
    command_line: Option<String>,
    /// Internal: time the decodes listed in this file (lines `hymesh|zstd|meshopt PATH`) and print
    /// the best whole and frames-alone seconds of each; the bench runs itself so for every
    /// `RETIME_PASSES` pass, to time each pass in a fresh process.
    #[arg(long, hide = true)]
    time_decodes: Option<PathBuf>,
}

/// One measured system at one threshold on one sequence.
#[derive(Clone, Debug, Serialize)]
pub struct Row {
    pub sequence: String,
    pub system: String,
    pub is_hymesh: bool,
    pub pct: f64,
    pub t: f64,
    pub bytes: usize,
    pub ratio: f64,
    pub bpvf: f64,
    pub max_error: f64,
    pub max_over_t: f64,
    pub rms: f64,
    pub kg: f64,
    pub encode_s: f64,
    pub decode_s: f64,
    pub encode_vfps: f64,
    pub decode_vfps: f64,
    /// hymesh only: decoding the frames once the stream is open (header, triangle list and
    /// adjacency decoded), seconds and vertex-frames per second: the rate of playback.
    pub decode_frames_s: Option<f64>,
    pub decode_frames_vfps: Option<f64>,
    /// Measured error above the bound, or a decode that did not give the original mesh back.
    pub violation: bool,
    pub note: String,
    /// Hybrid only: share of inter frames coded by the delta coder.
    pub delta_frames: Option<f64>,
    /// Hybrid only: share of inter frames where the delta coder's payload was smaller than the octree's.
    pub delta_better: Option<f64>,
}

/// Per-frame payload sizes of both coders from a hybrid encode (the paper's Fig. 6-8).
#[derive(Clone, Debug, Serialize)]
pub struct FrameSeries {
    pub sequence: String,
    pub pct: f64,
    pub vertex_count: usize,
    pub kind: Vec<String>,
    pub bytes: Vec<usize>,
    pub octree_bytes: Vec<Option<usize>>,
    pub delta_bytes: Vec<Option<usize>>,
}

#[derive(Clone, Debug, Serialize)]
pub struct SeqInfo {
    pub name: String,
    pub source: String,
    pub vertices: usize,
    pub frames: usize,
    pub triangles: usize,
    pub extent: f64,
    pub paper: bool,
    /// Threshold of the frame-wise octree-vs-delta plot.
    pub framewise_pct: f64,
}

#[derive(Clone, Debug, Serialize)]
pub struct Meta {
    pub command: String,
    pub commit: String,
    pub machine: String,
    pub cores: usize,
    pub device: String,
    pub dracopy: Option<String>,
    pub draco_level: u32,
    pub memcpy_bytes_per_s: f64,
    pub quick: bool,
    pub started: String,
    pub wall_s: f64,
}

#[derive(Clone, Debug, Serialize)]
pub struct Results {
    pub meta: Meta,
    pub sequences: Vec<SeqInfo>,
    pub rows: Vec<Row>,
    pub frame_series: Vec<FrameSeries>,
}

/// The paper's thresholds (% of the largest extent) for its sequences.
pub fn paper_thresholds(name: &str) -> &'static [f64] {
    match name {
        "chicken" => &[2.5, 5.0, 7.5, 10.0, 15.0, 20.0],
        "dance" => &[1.0, 2.0, 3.0, 4.0, 5.0, 6.0],
        _ => &[],
    }
}

/// The threshold of the paper's frame-wise figure (Fig. 7 chicken 5 %, Fig. 8 dance 1 %); 1 % elsewhere.
pub fn framewise_threshold(name: &str) -> f64 {
    match name {
        "chicken" => 5.0,
        _ => 1.0,
    }
}

pub const PRODUCTION: [f64; 5] = [0.05, 0.1, 0.25, 0.5, 1.0];

fn thresholds(name: &str, quick: bool) -> Vec<f64> {
    let mut t: Vec<f64> = if quick { vec![0.1, 1.0, framewise_threshold(name)] } else { PRODUCTION.to_vec() };
    if !quick {
        t.extend_from_slice(paper_thresholds(name));
    }
    t.sort_by(f64::total_cmp);
    t.dedup();
    t
}

fn discover(data: &Path) -> Result<Vec<PathBuf>, String> {
    let mut out = Vec::new();
    let rd = std::fs::read_dir(data).map_err(|e| format!("{}: {e}", data.display()))?;
    let mut entries: Vec<PathBuf> = rd.filter_map(|e| e.ok().map(|e| e.path())).collect();
    entries.sort();
    for p in entries {
        if p.is_dir() {
            if io::obj_folder_files(&p).is_ok() {
                out.push(p);
            }
        } else if p.extension().is_some_and(|e| e.eq_ignore_ascii_case("pc2")) && p.with_extension("obj").exists() {
            out.push(p);
        }
    }
    Ok(out)
}

fn seq_name(p: &Path) -> String {
    let s = p.file_stem().or_else(|| p.file_name()).map(|s| s.to_string_lossy().into_owned()).unwrap_or_default();
    s.trim_end_matches('/').to_string()
}

fn shell(cmd: &str, args: &[&str]) -> Option<String> {
    let o = Command::new(cmd).args(args).output().ok()?;
    o.status.success().then(|| String::from_utf8_lossy(&o.stdout).trim().to_string())
}

fn machine() -> String {
    let cpu = std::fs::read_to_string("/proc/cpuinfo")
        .ok()
        .and_then(|s| {
            s.lines()
                .find(|l| l.starts_with("model name"))
                .map(|l| l.split(':').nth(1).unwrap_or("").trim().to_string())
        })
        .unwrap_or_else(|| "unknown CPU".into());
    let nproc = shell("nproc", &[]).unwrap_or_else(|| "?".into());
    let mem = std::fs::read_to_string("/proc/meminfo")
        .ok()
        .and_then(|s| {
            s.lines()
                .find(|l| l.starts_with("MemTotal"))
                .map(|l| l.split_whitespace().nth(1).unwrap_or("0").parse::<f64>().unwrap_or(0.0))
        })
        .map(|kb| format!("{:.0} GiB", kb / 1048576.0))
        .unwrap_or_default();
    format!("{cpu}, nproc {nproc}, {mem} RAM, {} {}", std::env::consts::OS, std::env::consts::ARCH)
}

fn commit() -> String {
    let h = shell("git", &["rev-parse", "--short", "HEAD"]).unwrap_or_else(|| "unknown".into());
    let dirty = shell("git", &["status", "--porcelain", "--untracked-files=no"]).is_some_and(|s| !s.is_empty());
    if dirty {
        format!("{h} (with uncommitted changes in the working tree)")
    } else {
        h
    }
}

struct Measure {
    bytes: usize,
    encode_s: f64,
    decode_s: f64,
    /// hymesh only: the frames alone, once the stream is open.
    decode_frames_s: Option<f64>,
    decoded: Animation,
    note: String,
    violation: bool,
}

fn make_row(seq: &str, system: &str, is_hymesh: bool, anim: &Animation, pct: f64, t: f64, m: &Measure) -> Row {
    let vf = (anim.vertex_count() * anim.frame_count()) as f64;
    let e = metrics::compare(anim, &m.decoded);
    let exceeds = e.max_error > t || !e.max_error.is_finite();
    let mut note = m.note.clone();
    if exceeds {
        let (f, v) = e.max_at;
        let msg = format!("max error {:.6e} > T {:.6e} at frame {f}, vertex {v}", e.max_error, t);
        note = if note.is_empty() { msg } else { format!("{note}; {msg}") };
    }
    Row {
        sequence: seq.into(),
        system: system.into(),
        is_hymesh,
        pct,
        t,
        bytes: m.bytes,
        ratio: 12.0 * vf / m.bytes as f64,
        bpvf: 8.0 * m.bytes as f64 / vf,
        max_error: e.max_error,
        max_over_t: e.max_error / t,
        rms: e.rms_error,
        kg: e.kg_error,
        encode_s: m.encode_s,
        decode_s: m.decode_s,
        encode_vfps: vf / m.encode_s,
        decode_vfps: vf / m.decode_s,
        decode_frames_s: m.decode_frames_s,
        decode_frames_vfps: m.decode_frames_s.map(|x| vf / x),
        violation: exceeds || m.violation,
        note,
        delta_frames: None,
        delta_better: None,
    }
}

/// Decodes are timed as the best of at least this many runs (decoding is short, so one run is noisy)...
pub const DECODE_RUNS: usize = 5;
/// ... and of as many more as fill this many seconds (at most `DECODE_MAX_RUNS`), so that a burst of
/// other work on a shared machine cannot cover every run of a short decode.
pub const DECODE_MIN_S: f64 = 0.3;
/// Enough for the shortest decode here to fill `DECODE_MIN_S` (fox-walk's take 0.1–0.4 ms: at 500
/// runs, hymesh's were timed over as little as 0.15 s, and windows that short read up to a fifth
/// slow in some runs on a shared 2-core machine).
pub const DECODE_MAX_RUNS: usize = 5000;
/// Passes of timing every decode again once every sequence is encoded, each pass over every
/// sequence in turn, each sequence's decodes in a fresh process (each decode is timed
/// `1 + RETIME_PASSES` times in all, minutes apart; the best is kept), against bursts of other work
/// on a shared machine and against one process's draw of addresses: both move a short decode's
/// best time by several percent, and a slow spell of the machine lasts minutes, so passes run
/// back to back would all fall in it (docs/PERFORMANCE.md, "How speed is measured").
pub const RETIME_PASSES: usize = 5;

/// Runs `f` at least `runs` times and until `DECODE_MIN_S` seconds have been timed (at most
/// `DECODE_MAX_RUNS` times); returns its last result and the shortest time.
fn best_of<T>(runs: usize, mut f: impl FnMut() -> Result<T, String>) -> Result<(T, f64), String> {
    let mut best = f64::INFINITY;
    let mut total = 0.0;
    let mut out = None;
    let mut done = 0;
    while done < runs.max(1) || (total < DECODE_MIN_S && done < DECODE_MAX_RUNS) {
        let t = Instant::now();
        let r = f()?;
        let s = t.elapsed().as_secs_f64();
        best = best.min(s);
        total += s;
        done += 1;
        out = Some(r);
    }
    Ok((out.expect("at least one run"), best))
}

/// hymesh's decode of `bytes`, timed whole (opening the stream, then every frame) and the frames
/// alone, once the stream is open: the decoded animation and the best time of each.
fn time_hymesh_decode(bytes: &[u8]) -> Result<(Animation, f64, f64), String> {
    let mut frames_s = f64::INFINITY;
    let (decoded, decode_s) = best_of(DECODE_RUNS, || {
        let mut d = Decoder::new(bytes.to_vec()).map_err(|e| e.to_string())?;
        let t = Instant::now();
        let a = d.decode_all().map_err(|e| e.to_string())?;
        frames_s = frames_s.min(t.elapsed().as_secs_f64());
        Ok(a)
    })?;
    Ok((decoded, decode_s, frames_s))
}

/// A stream kept to time its decode a second time, after the sequence's other thresholds.
enum Retime {
    Hymesh(Vec<u8>),
    Grid(GridCodec, Vec<u8>),
}

fn run_hymesh(anim: &Animation, pct: f64, mode: Mode, device: Device) -> Result<(Measure, hymesh::Encoded), String> {
    let mut opts = EncodeOptions::new(Threshold::Percent(pct));
    opts.mode = mode;
    opts.device = device;
    let t0 = Instant::now();
    let enc = Encoder::new(opts).encode(anim).map_err(|e| e.to_string())?;
    let encode_s = t0.elapsed().as_secs_f64();
    let (decoded, decode_s, frames_s) = time_hymesh_decode(&enc.bytes)?;
    let mut note = format!("device {}", enc.stats.device);
    let violation = decoded.triangles != anim.triangles;
    if violation {
        note.push_str("; decoded triangle list differs");
    }
    let decode_frames_s = Some(frames_s);
    Ok((Measure { bytes: enc.bytes.len(), encode_s, decode_s, decode_frames_s, decoded, note, violation }, enc))
}

fn run_grid(anim: &Animation, grid: &Grid, codec: GridCodec) -> Result<(Measure, Vec<u8>), String> {
    let t0 = Instant::now();
    let bytes = grid_encode(codec, grid, &anim.triangles, &anim.frames);
    let encode_s = t0.elapsed().as_secs_f64();
    let (dec, decode_s) = best_of(DECODE_RUNS, || grid_decode(codec, &bytes))?;
    let violation = !same_triangles(&anim.triangles, &dec.triangles);
    let note = if violation { "decoded triangle list differs".into() } else { String::new() };
    let decoded = Animation { triangles: dec.triangles, frames: dec.frames, frame_rate: None, start_frame: None };
    Ok((Measure { bytes: bytes.len(), encode_s, decode_s, decode_frames_s: None, decoded, note, violation }, bytes))
}

fn write_raw(path: &Path, anim: &Animation) -> std::io::Result<()> {
    let mut b = Vec::with_capacity(16 + anim.vertex_count() * anim.frame_count() * 12 + anim.triangles.len() * 12);
    b.extend_from_slice(b"HYMB");
    for n in [anim.vertex_count(), anim.frame_count(), anim.triangles.len()] {
        b.extend_from_slice(&(n as u32).to_le_bytes());
    }
    for f in &anim.frames {
        for p in f {
            for c in p {
                b.extend_from_slice(&c.to_le_bytes());
            }
        }
    }
    for t in &anim.triangles {
        for i in t {
            b.extend_from_slice(&i.to_le_bytes());
        }
    }
    std::fs::write(path, b)
}

#[derive(serde::Deserialize)]
struct DracoFrame {
    bytes: usize,
    shared: usize,
    enc_s: f64,
    dec_s: f64,
}

#[derive(serde::Deserialize)]
struct DracoOut {
    dracopy: String,
    frames: Vec<DracoFrame>,
}

/// Runs the Draco helper on `raw` at `grid`; returns the two rows' measurements (connectivity every
/// frame, connectivity once) and DracoPy's version.
fn run_draco(
    cli: &Cli,
    raw: &Path,
    anim: &Animation,
    grid: &Grid,
    t: f64,
) -> Result<(Measure, Measure, String), String> {
    let bits = (64 - grid.span_steps.saturating_sub(1).leading_zeros()).max(1);
    if bits > 30 {
        return Err(format!("the grid needs {bits} bits per axis; Draco allows 30"));
    }
    let range = grid.step * ((1u64 << bits) - 1) as f64;
    let dgrid = DracoGrid::new(grid.origin, range, bits);
    let job = serde_json::json!({
        "bits": bits,
        "range": range,
        "origin": grid.origin,
        "compression_level": cli.draco_level,
    });
    let job_path = cli.work.join("draco-job.json");
    let out_bin = cli.work.join("draco-out.bin");
    let out_json = cli.work.join("draco-out.json");
    std::fs::write(&job_path, job.to_string()).map_err(|e| e.to_string())?;
    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("draco_peer.py");
    let st = Command::new(&cli.python)
        .arg(&script)
        .args([raw, &job_path, &out_bin, &out_json])
        .status()
        .map_err(|e| format!("{}: {e}", cli.python))?;
    if !st.success() {
        return Err(format!("{} {} failed ({st})", cli.python, script.display()));
    }
    let out: DracoOut = serde_json::from_str(&std::fs::read_to_string(&out_json).map_err(|e| e.to_string())?)
        .map_err(|e| e.to_string())?;
    let bin = std::fs::read(&out_bin).map_err(|e| e.to_string())?;
    let mut pos = 0usize;
    let mut rd = |n: usize| -> Result<&[u8], String> {
        let s = bin.get(pos..pos + n).ok_or("draco output truncated")?;
        pos += n;
        Ok(s)
    };
    let mut frames = Vec::with_capacity(anim.frame_count());
    let mut problems: Vec<String> = Vec::new();
    let (mut face_frames, mut faces_lost) = (0usize, 0i64);
    for (f, orig) in anim.frames.iter().enumerate() {
        let n = u32::from_le_bytes(rd(4)?.try_into().unwrap()) as usize;
        let pts: Vec<[f32; 3]> = rd(n * 12)?
            .chunks_exact(12)
            .map(|c| [0, 1, 2].map(|a| f32::from_le_bytes(c[a * 4..a * 4 + 4].try_into().unwrap())))
            .collect();
        let nf = u32::from_le_bytes(rd(4)?.try_into().unwrap()) as usize;
        if nf != anim.triangles.len() {
            face_frames += 1;
            faces_lost = faces_lost.max(anim.triangles.len() as i64 - nf as i64);
        }
        match match_decoded(&dgrid, orig, &pts, t) {
            Ok(m) => frames.push(m),
            Err(e) => {
                problems.push(format!("frame {f}: {e}"));
                frames.push(vec![[f32::INFINITY; 3]; orig.len()]);
            }
        }
    }
    let _ = std::fs::remove_file(&out_bin);
    if out.frames.len() != anim.frame_count() {
        return Err("draco helper returned the wrong number of frames".into());
    }
    let every: usize = out.frames.iter().map(|f| f.bytes).sum();
    let once: usize = every - out.frames.iter().map(|f| f.shared).sum::<usize>();
    let enc_s: f64 = out.frames.iter().map(|f| f.enc_s).sum();
    let dec_s: f64 = out.frames.iter().map(|f| f.dec_s).sum();
    let violation = !problems.is_empty();
    let mut note = format!("{bits} quantization bits");
    if violation {
        note = format!("{note}; {} frames not matched: {}", problems.len(), problems[0]);
    }
    if face_frames > 0 {
        note = format!(
            "{note}; in {face_frames} frames Draco dropped up to {faces_lost} triangles (degenerate there: vertices with identical positions merged)"
        );
    }
    let decoded = Animation { triangles: anim.triangles.clone(), frames, frame_rate: None, start_frame: None };
    let a = Measure {
        bytes: every,
        encode_s: enc_s,
        decode_s: dec_s,
        decode_frames_s: None,
        decoded: decoded.clone(),
        note: note.clone(),
        violation,
    };
    let b = Measure { bytes: once, encode_s: enc_s, decode_s: dec_s, decode_frames_s: None, decoded, note, violation };
    Ok((a, b, out.dracopy))
}

fn now_utc() -> String {
    shell("date", &["-u", "+%Y-%m-%d %H:%M UTC"]).unwrap_or_default()
}

fn main() {
    if let Err(e) = real_main() {
        eprintln!("hymesh-bench: {e}");
        std::process::exit(1);
    }
}

/// `--time-decodes LIST`: times each listed stream's decode as [`time_hymesh_decode`] and
/// [`best_of`] do, and prints `WHOLE_S FRAMES_S` a line (`-` for frames where there is none).
fn time_decodes_child(list: &Path) -> Result<(), String> {
    let text = std::fs::read_to_string(list).map_err(|e| format!("{}: {e}", list.display()))?;
    for line in text.lines() {
        let (kind, path) = line.split_once(' ').ok_or_else(|| format!("bad line {line:?}"))?;
        let bytes = std::fs::read(path).map_err(|e| format!("{path}: {e}"))?;
        let out = match kind {
            "hymesh" => {
                let (_, whole, frames) = time_hymesh_decode(&bytes)?;
                format!("{whole:e} {frames:e}")
            }
            _ => {
                let codec = match kind {
                    "zstd" => GridCodec::Zstd,
                    "meshopt" => GridCodec::Meshopt,
                    _ => return Err(format!("unknown decoder {kind:?}")),
                };
                let (_, s) = best_of(DECODE_RUNS, || grid_decode(codec, &bytes))?;
                format!("{s:e} -")
            }
        };
        println!("{out}");
    }
    Ok(())
}

/// `retime`'s streams written once to the work folder, with the list that names them, for the
/// passes of timing them again in fresh processes ([`RetimeFiles::time`]); removed when dropped.
struct RetimeFiles {
    files: Vec<PathBuf>,
    list: PathBuf,
    count: usize,
}

impl RetimeFiles {
    fn write(work: &Path, tag: &str, retime: &[(usize, Retime)]) -> Result<RetimeFiles, String> {
        let mut out =
            RetimeFiles { files: Vec::new(), list: work.join(format!("retime-{tag}.txt")), count: retime.len() };
        let mut list = String::new();
        for (k, (_, what)) in retime.iter().enumerate() {
            let (kind, bytes) = match what {
                Retime::Hymesh(b) => ("hymesh", b),
                Retime::Grid(GridCodec::Zstd, b) => ("zstd", b),
                Retime::Grid(GridCodec::Meshopt, b) => ("meshopt", b),
            };
            let path = work.join(format!("retime-{tag}-{k}.bin"));
            std::fs::write(&path, bytes).map_err(|e| format!("{}: {e}", path.display()))?;
            list.push_str(&format!("{kind} {}\n", path.display()));
            out.files.push(path);
        }
        std::fs::write(&out.list, &list).map_err(|e| format!("{}: {e}", out.list.display()))?;
        Ok(out)
    }

    /// One pass in a fresh process (this binary, with `--time-decodes`): each stream's best whole
    /// time and, for hymesh, frames-alone time, in the order of `retime`.
    fn time(&self) -> Result<Vec<(f64, Option<f64>)>, String> {
        let exe = std::env::current_exe().map_err(|e| format!("this program's path: {e}"))?;
        let out = std::process::Command::new(&exe)
            .arg("--time-decodes")
            .arg(&self.list)
            .stderr(std::process::Stdio::inherit())
            .output()
            .map_err(|e| format!("{}: {e}", exe.display()))?;
        if !out.status.success() {
            return Err(format!("timing the decodes in a fresh process failed ({})", out.status));
        }
        let text = String::from_utf8_lossy(&out.stdout);
        let times: Vec<(f64, Option<f64>)> = text
            .lines()
            .map(|l| {
                let (w, f) = l.split_once(' ')?;
                Some((w.parse().ok()?, f.parse().ok()))
            })
            .collect::<Option<_>>()
            .ok_or_else(|| format!("unreadable timings from the fresh process: {text:?}"))?;
        if times.len() != self.count {
            return Err(format!("{} timings from the fresh process for {} decodes", times.len(), self.count));
        }
        Ok(times)
    }
}

impl Drop for RetimeFiles {
    fn drop(&mut self) {
        for f in self.files.iter().chain([&self.list]) {
            let _ = std::fs::remove_file(f);
        }
    }
}

fn real_main() -> Result<(), String> {
    let cli = Cli::parse();
    if let Some(list) = &cli.time_decodes {
        return time_decodes_child(list);
    }
    let wall = Instant::now();
    let started = now_utc();
    std::fs::create_dir_all(&cli.work).map_err(|e| format!("{}: {e}", cli.work.display()))?;
    let device = cli.device;
    let mut inputs = if cli.no_data { Vec::new() } else { discover(&cli.data)? };
    inputs.extend(cli.paths.iter().cloned());
    if inputs.is_empty() {
        return Err("no sequences (none in --data, none given)".into());
    }
    eprintln!("hymesh-bench: measuring memcpy bandwidth");
    let bw = memcpy_bandwidth(256, 8);
    let mut rows: Vec<Row> = Vec::new();
    let mut series: Vec<FrameSeries> = Vec::new();
    let mut seqs: Vec<SeqInfo> = Vec::new();
    let mut dracopy = None;
    // Per sequence: its vertex-frames, its rows to time again and their streams.
    let mut retimes: Vec<(f64, Vec<usize>, RetimeFiles)> = Vec::new();
    for input in &inputs {
        let name = seq_name(input);
        let anim = io::read_animation(input, None).map_err(|e| e.to_string())?;
        let (v, fc) = (anim.vertex_count(), anim.frame_count());
        let extent = anim.largest_extent();
        eprintln!(
            "hymesh-bench: {name}: {v} vertices, {fc} frames, {} triangles, extent {extent}",
            anim.triangles.len()
        );
        seqs.push(SeqInfo {
            name: name.clone(),
            source: input.display().to_string(),
            vertices: v,
            frames: fc,
            triangles: anim.triangles.len(),
            extent,
            paper: !paper_thresholds(&name).is_empty(),
            framewise_pct: framewise_threshold(&name),
        });
        let raw = cli.work.join(format!("{name}.raw"));
        if !cli.no_draco {
            write_raw(&raw, &anim).map_err(|e| format!("{}: {e}", raw.display()))?;
        }
        let mut retime: Vec<(usize, Retime)> = Vec::new();
        for pct in thresholds(&name, cli.quick) {
            let t = Threshold::Percent(pct).resolve(&anim).map_err(|e| e.to_string())?;
            for mode in [Mode::Best, Mode::Hybrid, Mode::Octree, Mode::Delta] {
                let (m, enc) = run_hymesh(&anim, pct, mode, device)?;
                let mut row = make_row(&name, &format!("hymesh {}", mode.name()), true, &anim, pct, t, &m);
                if (enc.stats.max_error - t).abs() > 1e-12 * t {
                    row.note.push_str(&format!("; encoder resolved T to {:.6e}", enc.stats.max_error));
                }
                if mode == Mode::Hybrid {
                    let inter: Vec<_> = enc.stats.frames.iter().filter(|f| f.kind != Some(FrameKind::Key)).collect();
                    let n = inter.len().max(1) as f64;
                    row.delta_frames =
                        Some(inter.iter().filter(|f| f.kind == Some(FrameKind::Delta)).count() as f64 / n);
                    row.delta_better = Some(
                        inter
                            .iter()
                            .filter(|f| matches!((f.delta_bytes, f.octree_bytes), (Some(d), Some(o)) if d < o))
                            .count() as f64
                            / n,
                    );
                    series.push(FrameSeries {
                        sequence: name.clone(),
                        pct,
                        vertex_count: v,
                        kind: enc
                            .stats
                            .frames
                            .iter()
                            .map(|f| f.kind.map(|k| format!("{k:?}").to_lowercase()).unwrap_or_default())
                            .collect(),
                        bytes: enc.stats.frames.iter().map(|f| f.bytes).collect(),
                        octree_bytes: enc.stats.frames.iter().map(|f| f.octree_bytes).collect(),
                        delta_bytes: enc.stats.frames.iter().map(|f| f.delta_bytes).collect(),
                    });
                }
                log_row(pct, &row);
                retime.push((rows.len(), Retime::Hymesh(enc.bytes)));
                rows.push(row);
            }
            let grid = Grid::for_bound(&anim.frames, t)
                .ok_or_else(|| format!("{name}: T={t} too small for a float32 grid"))?;
            let mut peer_rows = Vec::new();
            for codec in [GridCodec::Zstd, GridCodec::Meshopt] {
                let (m, bytes) = run_grid(&anim, &grid, codec)?;
                retime.push((rows.len() + peer_rows.len(), Retime::Grid(codec, bytes)));
                peer_rows.push(make_row(&name, codec.name(), false, &anim, pct, t, &m));
            }
            if !cli.no_draco {
                let (every, once, ver) = run_draco(&cli, &raw, &anim, &grid, t)?;
                dracopy = Some(ver);
                peer_rows.push(make_row(&name, "Draco (connectivity every frame)", false, &anim, pct, t, &every));
                peer_rows.push(make_row(&name, "Draco (connectivity once)", false, &anim, pct, t, &once));
            }
            for row in peer_rows {
                log_row(pct, &row);
                rows.push(row);
            }
        }
        let _ = std::fs::remove_file(&raw);
        let files = RetimeFiles::write(&cli.work, &seqs.len().to_string(), &retime)?;
        retimes.push(((v * fc) as f64, retime.into_iter().map(|(i, _)| i).collect(), files));
    }
    // Every decode timed again in `RETIME_PASSES` passes, each over every sequence in turn and
    // each sequence's in a fresh process: a burst of other work on a shared machine (which can
    // cover a whole window of a short decode, and at times every pass over one sequence run back
    // to back) rarely covers them all, nor does an unlucky process.
    for pass in 1..=RETIME_PASSES {
        eprintln!(
            "hymesh-bench: timing every decode again, pass {pass} of {RETIME_PASSES} (a fresh process a sequence)"
        );
        for (vf, indices, files) in &retimes {
            for (i, (whole, frames)) in indices.iter().zip(files.time()?) {
                let row = &mut rows[*i];
                if let Some(frames) = frames {
                    let frames = row.decode_frames_s.map_or(frames, |f| f.min(frames));
                    row.decode_frames_s = Some(frames);
                    row.decode_frames_vfps = Some(vf / frames);
                }
                row.decode_s = row.decode_s.min(whole);
                row.decode_vfps = vf / row.decode_s;
            }
        }
    }
    let meta = Meta {
        command: cli.command_line.clone().unwrap_or_else(|| std::env::args().collect::<Vec<_>>().join(" ")),
        commit: commit(),
        machine: machine(),
        cores: std::thread::available_parallelism().map_or(1, |n| n.get()),
        device: format!("{:?}", cli.device).to_lowercase(),
        dracopy,
        draco_level: cli.draco_level,
        memcpy_bytes_per_s: bw,
        quick: cli.quick,
        started,
        wall_s: wall.elapsed().as_secs_f64(),
    };
    let res = Results { meta, sequences: seqs, rows, frame_series: series };
    let json = cli.work.join("results.json");
    std::fs::write(&json, serde_json::to_string_pretty(&res).map_err(|e| e.to_string())?)
        .map_err(|e| format!("{}: {e}", json.display()))?;
    std::fs::write(&cli.report, report::markdown(&res)).map_err(|e| format!("{}: {e}", cli.report.display()))?;
    let bad: Vec<&Row> = res.rows.iter().filter(|r| r.violation).collect();
    eprintln!(
        "hymesh-bench: wrote {} and {} ({} rows, {:.0} s)",
        cli.report.display(),
        json.display(),
        res.rows.len(),
        res.meta.wall_s
    );
    for r in &bad {
        eprintln!("hymesh-bench: BOUND VIOLATION: {} {} at {}%: {}", r.sequence, r.system, r.pct, r.note);
    }
    Ok(())
}

/// One progress line per measured row, on stderr.
fn log_row(pct: f64, row: &Row) {
    eprintln!(
        "  {pct:>5}% {:<34} {:>10} B  ratio {:>8.2}  max/T {:.4}  enc {:.2}s dec {:.2}s{}",
        row.system,
        row.bytes,
        row.ratio,
        row.max_over_t,
        row.encode_s,
        row.decode_s,
        if row.violation { "  ** BOUND VIOLATED **" } else { "" }
    );
}
