//! `hymesh verify`: every frame's checksum and decode and, against the original, the error.

use std::path::Path;
use std::process::ExitCode;

use hymesh::Decoder;

use crate::args::{CliResult, MemoryArg};
use crate::encode::{read_input, GltfSelect};
use crate::out;

pub fn run(
    input: &Path,
    original: Option<&Path>,
    mesh: Option<&Path>,
    select: GltfSelect,
    json: bool,
    memory: MemoryArg,
) -> CliResult<ExitCode> {
    let orig = original.map(|o| read_input(o, mesh, select)).transpose()?;
    let mut dec = Decoder::open_with(input, &memory.options().tolerant(true))?;
    let r = hymesh::verify(&mut dec, orig.as_ref())?;
    if json {
        out!("{}", serde_json::to_string_pretty(&r).unwrap_or_default());
        return Ok(if r.ok { ExitCode::SUCCESS } else { ExitCode::from(1) });
    }
    let f = r.frames;
    let bound_ok = r.error.is_none_or(|e| e.max_error <= r.bound);
    let verdict = match (bound_ok, r.damaged) {
        (false, _) => "BOUND EXCEEDED".to_string(),
        (true, true) => format!("DAMAGED ({} of {f} frames lost)", f - r.intact_frames),
        (true, false) => "OK".to_string(),
    };
    match r.error {
        Some(e) => out!(
            "{verdict}: max error {:.6e} (bound {:.6e}, {:.4} of it) at frame {} vertex {}; RMS {:.6e}; KG {:.4} %{}",
            e.max_error,
            r.bound,
            e.max_error_over_bound,
            e.max_at_frame,
            e.max_at_vertex,
            e.rms_error,
            e.kg_error,
            if r.intact_frames < f { format!(" (over the {} intact frames)", r.intact_frames) } else { String::new() }
        ),
        None if r.damaged => out!("{verdict}"),
        None => out!("{verdict}: {f} frames, every checksum matches and every frame decodes"),
    }
    if bound_ok && r.damaged && orig.is_some() {
        out!("  DAMAGED: {} of {f} frames lost", f - r.intact_frames);
    }
    for l in r.damage.lines() {
        out!("  {l}");
    }
    if !r.checksum_failures.is_empty() {
        let list: Vec<String> = r.checksum_failures.iter().map(usize::to_string).collect();
        out!("  frames failing their checksums: {}", list.join(", "));
    }
    let s = r.sizes;
    out!(
        "  {} bytes, ratio {:.2}:1 ({:.2}:1 positions only), {:.3} bits/vertex/frame, decoded at {:.1} M vertex-frames/s",
        s.bytes,
        s.ratio,
        s.ratio_positions,
        s.bits_per_vertex_frame,
        r.decode_vertex_frames_per_second / 1e6
    );
    Ok(if r.ok { ExitCode::SUCCESS } else { ExitCode::from(1) })
}
