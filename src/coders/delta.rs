//! The delta coder of the paper's section III, on the lattice.
//!
//! The deltas from the reconstructed previous frame are quantized linearly over their range with
//! `q` bits per axis (eq. 1-2: step `ceil(range / 2^q)`), choosing the smallest `q` whose
//! reconstruction meets the bound for every vertex (`delta_check`), and coded with adaptive
//! arithmetic coding (one adaptive bit tree per axis and bit depth).

use crate::compute::kernels::delta_check::{delta_quantize, delta_step};
use crate::entropy::intcoder::{BitTree, IntModel};
use crate::entropy::rangecoder::BitIo;

/// The per-frame parameters of a delta frame.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct DeltaParams {
    pub q: u32,
    pub min: [i32; 3],
    pub range: [u32; 3],
}

/// Adaptive contexts of the delta coder, kept across the frames of a key-frame interval.
#[derive(Clone, Debug, Default)]
pub struct DeltaModels {
    trees: Vec<Option<Box<[BitTree; 3]>>>,
    min: [IntModel; 3],
    range: [IntModel; 3],
}

/// Range of the deltas `orig - prev` per axis.
pub fn delta_range(prev: &[[i32; 3]], orig: &[[i32; 3]]) -> ([i32; 3], [u32; 3]) {
    let mut lo = [i32::MAX; 3];
    let mut hi = [i32::MIN; 3];
    for (p, o) in prev.iter().zip(orig) {
        for a in 0..3 {
            let d = o[a] - p[a];
            lo[a] = lo[a].min(d);
            hi[a] = hi[a].max(d);
        }
    }
    (lo, [0, 1, 2].map(|a| (hi[a] as i64 - lo[a] as i64) as u32))
}

/// Picks the smallest bit depth whose reconstruction meets the bound, from the failure mask of
/// `delta_check` (bit q set = depth q fails).
pub fn choose_depth(fail_mask: u32) -> u32 {
    (!fail_mask).trailing_zeros().min(31)
}

/// Codes one delta frame; returns its reconstruction. Encoder: `enc` holds the original and the
/// chosen parameters. Decoder: pass `None`.
pub fn code_delta<B: BitIo>(
    io: &mut B,
    prev: &[[i32; 3]],
    enc: Option<(&[[i32; 3]], DeltaParams)>,
    models: &mut DeltaModels,
) -> Result<Vec<[i32; 3]>, String> {
    let pe = enc.map(|e| e.1);
    let q = io.bits(pe.map_or(0, |p| p.q), 5);
    let mut min = [0i32; 3];
    let mut range = [0u32; 3];
    for a in 0..3 {
        min[a] = models.min[a].code(io, pe.map_or(0, |p| p.min[a]));
        let r = models.range[a].code_unsigned(io, pe.map_or(0, |p| p.range[a]));
        if r >= 1 << 31 {
            return Err(format!("delta range {r} out of bounds"));
        }
        range[a] = r;
    }
    let step = range.map(|r| delta_step(r, q));
    let levels = [0, 1, 2].map(|a| (range[a] + step[a] / 2) / step[a]);
    let bits = levels.map(|l| 32 - l.leading_zeros());
    let qi = q as usize;
    if models.trees.len() <= qi {
        models.trees.resize_with(qi + 1, || None);
    }
    let trees = models.trees[qi].get_or_insert_with(|| Box::new([0, 1, 2].map(|_| BitTree::new(q + 1))));
    let mut out = Vec::with_capacity(prev.len());
    for (v, p) in prev.iter().enumerate() {
        let mut r = [0i32; 3];
        for a in 0..3 {
            let want = enc.map_or(0, |(orig, _)| delta_quantize(orig[v][a].wrapping_sub(p[a]), min[a], step[a]));
            // A depth's tree has q+1 bits, enough for every level 0..=2^q.
            let x = if bits[a] == 0 { 0 } else { trees[a].code(io, want) };
            if x > levels[a] {
                return Err(format!("vertex {v}: delta level {x} above the {} levels of the frame", levels[a]));
            }
            let val = p[a] as i64 + min[a] as i64 + x as i64 * step[a] as i64;
            if val.abs() > 1 << 29 {
                return Err(format!("vertex {v}: position out of range"));
            }
            r[a] = val as i32;
        }
        out.push(r);
    }
    Ok(out)
}
