//! Intra coder for frame 0 and key frames: per-axis uniform quantization that meets the bound,
//! spatial prediction from already-decoded mesh neighbours, adaptive arithmetic coding.
//!
//! Vertex `v` is predicted, as the frame's header chooses, by the mean of its neighbours with a
//! smaller index (all decoded before it), or by the mean of its parallelogram predictions `a + b - c`
//! (a triangle `(v, a, b)` across whose edge `ab` lies a triangle `(a, b, c)`, all three decoded
//! before `v`), or by the mean of the two; where a prediction has no terms, by the neighbour mean,
//! else by vertex `v - 1`. The quantized residual is coded per axis, with contexts by which
//! prediction was used. A vertex at exactly the position of an earlier one (a copy split by a normal
//! or UV seam) is coded as a copy: one flag and the distance back to the latest such vertex.

use crate::entropy::intcoder::IntModel;
use crate::entropy::rangecoder::BitIo;
use crate::mesh::adjacency::Adjacency;
use crate::mesh::lattice::round_div;

/// Adaptive contexts of the intra coder: by axis, and by the prediction (none, neighbour mean,
/// parallelograms).
#[derive(Clone, Debug, Default)]
pub struct IntraModels {
    resid: [[IntModel; 3]; 3],
    /// "A copy of an earlier vertex", by whether the vertex before was one.
    copy: [crate::entropy::rangecoder::Prob; 2],
    /// How far back the copied vertex is, minus one.
    back: IntModel,
}

/// Quantizes a snapped frame to the intra grid of step `step` (indices, not positions).
pub fn intra_quantize(orig: &[[i32; 3]], step: i32) -> Vec<[i32; 3]> {
    orig.iter().map(|o| o.map(|c| round_div(c as i64, step as i64) as i32)).collect()
}

/// How far back the encoder looks for a vertex to copy (encoder choice, not part of the format).
const MAX_COPY_BACK: usize = 8;

/// Key-frame predictors: neighbour mean, parallelograms, the mean of the two. Part of the format.
pub const INTRA_PREDICTORS: u32 = 3;

/// Encoder-side inputs of a key frame: its grid indices, its snapped positions, the predictor.
#[derive(Clone, Copy)]
pub struct IntraEnc<'a> {
    pub indices: &'a [[i32; 3]],
    pub orig: &'a [[i32; 3]],
    pub predictor: u32,
}

/// Codes the grid indices of one key frame; returns the reconstructed lattice positions.
/// Encoder: pass the frame's indices and its snapped positions (copies are vertices whose snapped
/// positions are equal). Decoder: pass `None`.
pub fn code_intra<B: BitIo>(
    io: &mut B,
    adj: &Adjacency,
    vertex_count: usize,
    step: i32,
    enc: Option<IntraEnc<'_>>,
    models: &mut IntraModels,
) -> Result<Vec<[i32; 3]>, String> {
    let indices = enc.map(|e| e.indices);
    let predictor = io.bits(enc.map_or(0, |e| e.predictor), 2);
    if predictor >= INTRA_PREDICTORS {
        return Err(format!("unknown key-frame predictor {predictor}"));
    }
    let limit = (crate::mesh::lattice::MAX_COORD * 2 / step as i64) as i32;
    let mut q = vec![[0i32; 3]; vertex_count];
    // Encoder: the latest vertex at each snapped position.
    let mut latest: std::collections::HashMap<[i32; 3], usize> = std::collections::HashMap::new();
    let mut was_copy = false;
    for v in 0..vertex_count {
        let mut sum = [0i64; 3];
        let (row, below) = adj.row(v);
        for &nb in &row[..below] {
            for a in 0..3 {
                sum[a] += q[nb as usize][a] as i64;
            }
        }
        let n = below as i64;
        let par = if predictor > 0 { adj.parallelograms(v) } else { &[] };
        let ctx = if !par.is_empty() { 2 } else { (n > 0) as usize };
        let pred: [i32; 3] = if !par.is_empty() {
            let mut p = [0i64; 3];
            for &[a, b, c] in par {
                for x in 0..3 {
                    p[x] += q[a as usize][x] as i64 + q[b as usize][x] as i64 - q[c as usize][x] as i64;
                }
            }
            let k = par.len() as i64;
            // Predictor 2: (parallelogram mean + neighbour mean) / 2, over one denominator.
            let p = if predictor == 2 { [0, 1, 2].map(|x| p[x] * n + sum[x] * k) } else { p };
            let d = if predictor == 2 { 2 * k * n } else { k };
            p.map(|s| round_div(s, d).clamp(-(limit as i64), limit as i64) as i32)
        } else if n > 0 {
            sum.map(|s| round_div(s, n) as i32)
        } else if v > 0 {
            q[v - 1]
        } else {
            [0; 3]
        };
        // Encoder: a copy of a vertex a few back, unless the prediction is exact already (a distant
        // copy, or one that the prediction gets right, costs more to point at than the vertex costs
        // to code: distinct vertices snap to one lattice point at coarse thresholds).
        let earlier =
            enc.and_then(|e| latest.insert(e.orig[v], v).filter(|&w| v - w <= MAX_COPY_BACK && e.indices[v] != pred));
        if v > 0 {
            let is_copy = io.bit(&mut models.copy[was_copy as usize], earlier.is_some());
            was_copy = is_copy;
            if is_copy {
                let back = models.back.code_unsigned(io, earlier.map_or(0, |w| (v - w - 1) as u32)) as usize;
                if back >= v {
                    return Err(format!("vertex {v}: copy of vertex {} before the first", v as i64 - back as i64 - 1));
                }
                q[v] = q[v - back - 1];
                continue;
            }
        }
        for a in 0..3 {
            let want = indices.map_or(0, |ix| ix[v][a].wrapping_sub(pred[a]));
            let r = models.resid[ctx][a].code(io, want);
            let val = pred[a] as i64 + r as i64;
            if val.abs() > limit as i64 {
                return Err(format!("vertex {v}: key-frame coordinate out of range"));
            }
            q[v][a] = val as i32;
        }
    }
    Ok(q.into_iter().map(|c| c.map(|x| x * step)).collect())
}
