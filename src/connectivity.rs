//! The triangle list, stored once per file.
//!
//! Each index is coded as "the next vertex not yet used" (one adaptive bit, common in meshes whose
//! vertices are numbered in traversal order) or as a signed difference from the previous index, with
//! contexts by corner position.

use crate::intcoder::IntModel;
use crate::rangecoder::{BitIo, Prob};

#[derive(Clone, Debug, Default)]
struct Models {
    fresh: [Prob; 3],
    diff: [IntModel; 3],
}

/// Codes `count` triangles over `vertex_count` vertices. Encoder: pass the triangles.
pub fn code_triangles<B: BitIo>(
    io: &mut B,
    count: usize,
    vertex_count: usize,
    tris: Option<&[[u32; 3]]>,
) -> Result<Vec<[u32; 3]>, String> {
    let mut m = Models::default();
    let mut out = Vec::with_capacity(count.min(1 << 20));
    let mut next = 0u64;
    let mut last = 0i64;
    for t in 0..count {
        let mut tri = [0u32; 3];
        for j in 0..3 {
            let want = tris.map_or(0, |ts| ts[t][j]);
            let fresh = io.bit(&mut m.fresh[j], tris.is_some() && want as u64 == next);
            let idx = if fresh {
                next as i64
            } else {
                let d = m.diff[j].code(io, (last - want as i64) as i32) as i64;
                last - d
            };
            if idx < 0 || idx >= vertex_count as i64 {
                return Err(format!("triangle {t} refers to vertex {idx} of {vertex_count}"));
            }
            if idx as u64 == next {
                next += 1;
            }
            last = idx;
            tri[j] = idx as u32;
        }
        out.push(tri);
    }
    Ok(out)
}
