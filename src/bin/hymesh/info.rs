//! `hymesh info`: a stream's header, sizes and frames.

use std::path::Path;
use std::process::ExitCode;

use hymesh::{Decoder, FrameKind, Sizes};
use serde_json::json;

use crate::args::{CliResult, MemoryArg};
use crate::out;

pub fn run(input: &Path, json: bool, memory: MemoryArg) -> CliResult<ExitCode> {
    let dec = Decoder::open_with(input, &memory.options())?;
    let h = dec.header().clone();
    let f = h.frame_count as usize;
    let sizes = Sizes::of(&dec);
    let frames: Vec<_> = dec.frames().iter().map(|e| json!({"kind": e.kind, "bytes": e.len})).collect();
    let count = |k: FrameKind| dec.frames().iter().filter(|e| e.kind == k).count();
    let mode = h.mode.map_or("unknown", |m| m.name());
    let inter = (f - count(FrameKind::Key)).max(1) as f64;
    let pct = |k: FrameKind| 100.0 * count(k) as f64 / inter;
    if json {
        let out = json!({
            "format_version": h.version,
            "vertices": h.vertex_count, "frames": f, "triangles": h.triangle_count,
            "max_error": h.max_error,
            "max_error_pct": 100.0 * h.max_error / h.extent,
            "extent": h.extent,
            "mode": mode,
            "keyframe_interval": h.keyframe_interval,
            "bytes": sizes.bytes,
            "triangle_bytes": sizes.triangle_bytes,
            "ratio": sizes.ratio,
            "ratio_positions": sizes.ratio_positions,
            "bits_per_vertex_frame": sizes.bits_per_vertex_frame,
            "key_frames": count(FrameKind::Key),
            "octree_frames": count(FrameKind::Octree),
            "delta_frames": count(FrameKind::Delta),
            "octree_pct": pct(FrameKind::Octree),
            "delta_pct": pct(FrameKind::Delta),
            "predict_frames": count(FrameKind::Predict),
            "predict_pct": pct(FrameKind::Predict),
            "frame_list": frames,
        });
        out!("{}", serde_json::to_string_pretty(&out).unwrap_or_default());
        return Ok(ExitCode::SUCCESS);
    }
    out!("{}", input.display());
    out!(
        "  {} vertices, {} triangles, {f} frames, mode {mode}, format version {}",
        h.vertex_count,
        h.triangle_count,
        h.version
    );
    out!("  max error {:.6e} ({:.4} % of extent {:.6})", h.max_error, 100.0 * h.max_error / h.extent, h.extent);
    out!(
        "  {} bytes ({} triangle list), ratio {:.2}:1 ({:.2}:1 positions only), {:.3} bits/vertex/frame",
        sizes.bytes,
        sizes.triangle_bytes,
        sizes.ratio,
        sizes.ratio_positions,
        sizes.bits_per_vertex_frame
    );
    out!(
        "  frames: {} key, {} octree ({:.1} %), {} delta ({:.1} %), {} predict ({:.1} %) of inter frames",
        count(FrameKind::Key),
        count(FrameKind::Octree),
        pct(FrameKind::Octree),
        count(FrameKind::Delta),
        pct(FrameKind::Delta),
        count(FrameKind::Predict),
        pct(FrameKind::Predict)
    );
    out!("  frame  kind    bytes");
    for (i, e) in dec.frames().iter().enumerate() {
        out!("  {i:5}  {:6}  {}", e.kind.name(), e.len);
    }
    Ok(ExitCode::SUCCESS)
}
