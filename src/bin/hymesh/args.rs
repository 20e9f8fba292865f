//! What the verbs share: the threshold, mode and device arguments, sizes, errors, progress, output.

use std::path::Path;

use clap::ValueEnum;
use hymesh::{Device, Mode, Threshold};
use indicatif::{ProgressBar, ProgressStyle};

/// A command-line failure: a usage error (the arguments cannot work together) or the library's.
/// Both exit with code 2.
#[derive(Debug, thiserror::Error)]
pub enum CliError {
    #[error("{0}")]
    Usage(String),
    #[error(transparent)]
    Lib(#[from] hymesh::Error),
}

pub type CliResult<T> = Result<T, CliError>;

pub fn usage<T>(msg: impl Into<String>) -> CliResult<T> {
    Err(CliError::Usage(msg.into()))
}

/// `println!` that ends the program quietly when stdout is a closed pipe (`hymesh info | head`).
#[macro_export]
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

/// Which coders inter frames may use.
#[derive(Clone, Copy, ValueEnum)]
pub enum ModeArg {
    /// Every coder per frame, the smallest kept (octree, delta, space-time prediction).
    Best,
    /// The paper's hybrid: octree or delta per frame.
    Hybrid,
    /// The paper's octree motion coder alone.
    Octree,
    /// The paper's delta coder alone.
    Delta,
}

impl ModeArg {
    pub fn mode(self) -> Mode {
        match self {
            ModeArg::Best => Mode::Best,
            ModeArg::Hybrid => Mode::Hybrid,
            ModeArg::Octree => Mode::Octree,
            ModeArg::Delta => Mode::Delta,
        }
    }
}

/// Where the data-parallel stages run.
#[derive(Clone, Copy, ValueEnum)]
pub enum DeviceArg {
    /// A hardware GPU when there is one, else the CPU.
    Auto,
    /// A GPU adapter (software ones too); an error without one.
    Gpu,
    /// All CPU cores.
    Cpu,
}

impl DeviceArg {
    pub fn device(self) -> Device {
        match self {
            DeviceArg::Auto => Device::Auto,
            DeviceArg::Gpu => Device::Gpu,
            DeviceArg::Cpu => Device::Cpu,
        }
    }
}

#[derive(clap::Args)]
#[group(required = true, multiple = false)]
pub struct ThresholdArgs {
    /// Maximum Euclidean error per vertex, in the data's units.
    #[arg(long, value_name = "T", allow_negative_numbers = true)]
    pub max_error: Option<f64>,
    /// Maximum error as a percentage of the largest extent of frame 0's bounding box.
    #[arg(long, value_name = "P", allow_negative_numbers = true)]
    pub max_error_pct: Option<f64>,
}

impl ThresholdArgs {
    pub fn threshold(&self) -> Threshold {
        match (self.max_error, self.max_error_pct) {
            (Some(t), _) => Threshold::Absolute(t),
            (_, Some(p)) => Threshold::Percent(p),
            _ => unreachable!("clap requires one"),
        }
    }
}

/// `--max-memory`: a size in bytes, with an optional K, M, G or T suffix (powers of 1024).
pub fn parse_size(s: &str) -> Result<u64, String> {
    let t = s.trim();
    let (num, mul) = match t.char_indices().last() {
        Some((i, c)) if c.is_ascii_alphabetic() => {
            let m = match c.to_ascii_uppercase() {
                'K' => 1u64 << 10,
                'M' => 1 << 20,
                'G' => 1 << 30,
                'T' => 1 << 40,
                _ => return Err(format!("{s:?}: unknown size suffix (K, M, G or T)")),
            };
            (&t[..i], m)
        }
        _ => (t, 1),
    };
    let n: f64 = num.trim().parse().map_err(|_| format!("{s:?} is not a size (like 4G or 512M)"))?;
    if !(n >= 0.0 && n * mul as f64 <= u64::MAX as f64) {
        return Err(format!("{s:?} is not a size (like 4G or 512M)"));
    }
    Ok((n * mul as f64) as u64)
}

/// The memory limit option of the verbs that open streams.
#[derive(clap::Args, Clone, Copy)]
pub struct MemoryArg {
    /// The most memory decoding may take (e.g. 8G, 512M; default 4G). A stream whose vertex and
    /// triangle counts need more is refused before anything is allocated.
    #[arg(long, value_name = "SIZE", value_parser = parse_size)]
    pub max_memory: Option<u64>,
}

impl MemoryArg {
    pub fn options(self) -> hymesh::DecodeOptions {
        hymesh::DecodeOptions::new().max_memory(self.max_memory.unwrap_or(hymesh::DEFAULT_MAX_MEMORY))
    }
}

/// A progress bar, hidden when `quiet` (indicatif hides it off a terminal by itself).
pub fn progress(len: usize, what: &str, quiet: bool) -> ProgressBar {
    if quiet {
        return ProgressBar::hidden();
    }
    let pb = ProgressBar::new(len as u64);
    pb.set_style(
        ProgressStyle::with_template("{msg} [{bar:40}] {pos}/{len} frames ({eta})")
            .unwrap_or_else(|_| ProgressStyle::default_bar())
            .progress_chars("=> "),
    );
    pb.set_message(what.to_string());
    pb
}

/// Whether two paths name the same existing file.
pub fn same_file(a: &Path, b: &Path) -> bool {
    match (a.canonicalize(), b.canonicalize()) {
        (Ok(x), Ok(y)) => x == y,
        _ => false,
    }
}

/// Whether `path` names a folder output: a trailing `/` or an existing folder.
pub fn names_folder(path: &Path) -> bool {
    path.to_string_lossy().ends_with('/') || path.is_dir()
}

/// `--animation` / `--fps`: what a glTF input (or original) bakes; other inputs ignore them.
#[derive(clap::Args)]
pub struct GltfArgs {
    /// For .gltf / .glb: the animation to bake, by name or index (default: animation 0; the rest
    /// pose when the file has none).
    #[arg(long, value_name = "NAME|INDEX")]
    pub animation: Option<String>,
    /// For .gltf / .glb: frames per second at which the animation is sampled [default: 30].
    #[arg(long, value_name = "F")]
    pub fps: Option<f32>,
}

impl GltfArgs {
    pub fn select(&self) -> crate::encode::GltfSelect<'_> {
        crate::encode::GltfSelect {
            animation: self.animation.as_deref(),
            fps: self.fps.unwrap_or(hymesh::gltf::DEFAULT_FPS),
        }
    }
}
