//! `hymesh`: the command-line tool, one file per verb. Uses only the library's public API.

mod args;
mod bench;
mod decode;
mod encode;
mod info;
mod verify;

use std::path::PathBuf;
use std::process::ExitCode;

use clap::{Parser, Subcommand};

use args::{CliResult, MemoryArg};

#[derive(Parser)]
#[command(name = "hymesh", version, about = "Animated mesh codec with a guaranteed maximum error")]
struct Cli {
    /// No progress bars and no summary lines on stderr (errors are still printed).
    #[arg(short, long, global = true)]
    quiet: bool,
    #[command(subcommand)]
    cmd: Cmd,
}

#[derive(Subcommand)]
enum Cmd {
    /// Compress an animation (NAME.pc2 with NAME.obj, a folder of OBJ frames, or glTF) into a .hym
    /// file; several inputs (or --list) encode in parallel into the folder given by -o.
    Encode(encode::EncodeArgs),
    /// Decompress a .hym file to OUT.pc2 (+ OUT.obj) or to a folder of OBJ frames (-o DIR/).
    ///
    /// A damaged stream is an error unless --keep-going is given. Exit codes: 0 success, 1 written
    /// with --keep-going but the stream is damaged (frames lost or structure repaired), 2 error.
    /// Outputs are written whole or not at all.
    Decode {
        /// The .hym stream.
        input: PathBuf,
        /// OUT.pc2 (the triangles go to OUT.obj beside it), or a folder DIR/ for one OBJ per frame.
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
        #[command(flatten)]
        memory: MemoryArg,
    },
    /// Show a stream's header and per-frame modes and sizes.
    Info {
        /// The .hym stream.
        input: PathBuf,
        /// Print it as JSON on stdout.
        #[arg(long)]
        json: bool,
        #[command(flatten)]
        memory: MemoryArg,
    },
    /// Encode throughput, GPU path against CPU path, with the per-stage split (and decode speed).
    Bench(bench::BenchArgs),
    /// Check a stream: every frame's checksum and decode, and with --original the max error against
    /// the stored bound. Exits 1 if the stream is damaged or the bound is exceeded.
    Verify {
        /// The .hym stream.
        input: PathBuf,
        /// The animation it was encoded from (measured on the intact frames).
        #[arg(long)]
        original: Option<PathBuf>,
        /// OBJ with the triangle list, for a .pc2 original (default: NAME.obj beside it).
        #[arg(long)]
        mesh: Option<PathBuf>,
        #[command(flatten)]
        gltf: args::GltfArgs,
        /// Print the report as JSON on stdout.
        #[arg(long)]
        json: bool,
        #[command(flatten)]
        memory: MemoryArg,
    },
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

fn run(cli: Cli) -> CliResult<ExitCode> {
    let quiet = cli.quiet;
    match cli.cmd {
        Cmd::Encode(a) => encode::run(a, quiet),
        Cmd::Decode { input, output, keep_going, json, memory } => {
            decode::run(&input, &output, keep_going, json, memory, quiet)
        }
        Cmd::Info { input, json, memory } => info::run(&input, json, memory),
        Cmd::Bench(a) => bench::run(a),
        Cmd::Verify { input, original, mesh, gltf, json, memory } => {
            verify::run(&input, original.as_deref(), mesh.as_deref(), gltf.select(), json, memory)
        }
    }
}
