//! The space-time predictive coder (frame kind "predict"): beyond the paper.
//!
//! Each vertex, in index order, is predicted from what the decoder already has: its position in the
//! previous frame, plus (predictor 1) the mean motion of its mesh neighbours already decoded in this
//! frame, or (predictor 2) its own velocity over the last two frames corrected by its decoded
//! neighbours' change of velocity (a Dynapack-style space-time predictor), or (predictor 3) the same
//! with the velocity averaged over the vertex's one-ring, which removes most of the quantization
//! noise that a single vertex's velocity carries. Copies of a vertex split by seams (twins) are
//! welded: a vertex on a seam sees the neighbours of all its copies. The residual is quantized per
//! axis at the intra step, choosing among the lattice points that meet the bound the one with the
//! smallest residual (the guarantee is a ball, not a cube), and coded with adaptive models whose
//! context is the size of the neighbours' residuals (twins have their own).

use crate::animation::Adjacency;
use crate::field::{code_field, FieldModels};
use crate::intcoder::IntModel;
use crate::lattice::{round_div, within};
use crate::rangecoder::BitIo;

/// Number of predictors; part of the format.
pub const PREDICTORS: u32 = 4;
const CTX: usize = 7;
/// The context of a vertex without decoded neighbours.
const ALONE_CTX: usize = 5;
/// The context of a twin's residual: its copy predicts it, so it is nearly always zero.
const TWIN_CTX: usize = 6;

/// Adaptive contexts of the predictive coder, kept across the frames of a key-frame interval.
#[derive(Clone, Debug, Default)]
pub struct PredictModels {
    resid: [[IntModel; 3]; CTX],
    field: FieldModels,
    /// Per vertex, the first vertex before it at the same place in the key frame (`u32::MAX`: none).
    /// Vertices split by normals or UV seams move together; a twin predicts from its first copy.
    twin: std::sync::Arc<Vec<u32>>,
    /// With twins: the mesh adjacency with each vertex's copies welded (`Adjacency::welded`), so
    /// that a vertex on a seam is predicted from the neighbours of all its copies.
    welded: Option<std::sync::Arc<Adjacency>>,
}

impl PredictModels {
    /// Fresh models for the interval that starts with a key frame, from the key frame's twin flags
    /// (coded right after it, `code_twins`) and the mesh adjacency.
    pub fn with_twins(twin: Vec<u32>, adj: &Adjacency) -> Self {
        let welded = twin.iter().any(|&t| t != u32::MAX).then(|| std::sync::Arc::new(adj.welded(&twin)));
        PredictModels { twin: std::sync::Arc::new(twin), welded, ..Default::default() }
    }
}

/// Codes, at the end of a key frame, which vertices are copies of an earlier vertex (the same
/// original position: split by normals or UV seams, they move together). Candidates are the vertices
/// whose key-frame reconstruction equals an earlier one's; each gets one adaptive bit. Returns per
/// vertex the first copy (`u32::MAX`: none). Encoder: pass the snapped originals.
pub fn code_twins<B: BitIo>(io: &mut B, key: &[[i32; 3]], orig: Option<&[[i32; 3]]>) -> Vec<u32> {
    let mut first: std::collections::HashMap<[i32; 3], u32> = std::collections::HashMap::with_capacity(key.len());
    let mut flag = crate::rangecoder::Prob::default();
    key.iter()
        .enumerate()
        .map(|(v, p)| {
            let f = *first.entry(*p).or_insert(v as u32);
            if f as usize == v {
                return u32::MAX;
            }
            let same = orig.is_some_and(|o| o[v] == o[f as usize]);
            if io.bit(&mut flag, same) {
                f
            } else {
                u32::MAX
            }
        })
        .collect()
}

/// Buffers [`code_predict`] reuses from frame to frame (a decoder keeps one per stream; the
/// encoder can pass a fresh one). Their contents never carry over: only the allocations do.
#[derive(Debug, Default)]
pub struct PredictScratch {
    excess: Vec<[i32; 3]>,
    rabs: Vec<i32>,
    /// A spare buffer for the next reconstruction (the decoder hands back the frame it drops).
    pub spare: Vec<[i32; 3]>,
    vel: Vec<[i32; 3]>,
    smooth: Vec<[i32; 3]>,
}

/// Encoder-side inputs of one predictive frame.
pub struct PredictEnc<'a> {
    pub orig: &'a [[i32; 3]],
    pub r2: u32,
    pub predictor: u32,
    /// Level of the smooth motion field added to the base (0: none; `field.rs`).
    pub field: u32,
}

/// Context from the decoded neighbours' residuals: their mean absolute residual per coordinate in
/// quarter steps, `m = floor(4 sum / 3n)`, bucketed (0, 1-2, 3-6, 7-16, more; no neighbours).
/// Compared without dividing: `m < k` exactly when `4 sum < 3 n k`.
#[inline]
fn ctx_of(sum_abs: i64, n: i64) -> usize {
    if n == 0 {
        return ALONE_CTX;
    }
    let q = 4 * sum_abs;
    let u = 3 * n;
    // Branch-free: the bucket varies from vertex to vertex and would mispredict.
    (q >= u) as usize + (q >= 3 * u) as usize + (q >= 7 * u) as usize + (q >= 17 * u) as usize
}

/// `ceil(2^32 / n)` for n in 1..=64: the mean of up to 64 neighbours without a division.
const RECIP: [u64; 65] = {
    let mut t = [0u64; 65];
    let mut n = 1;
    while n < 65 {
        t[n] = (1u64 << 32).div_ceil(n as u64);
        n += 1;
    }
    t
};

/// The neighbour mean of the predictor, part of the format: `(sum * ceil(2^32/n) + 2^31) >> 32`
/// for n <= 64 (within one of the rounded mean), `round_div(sum, n)` above.
#[inline]
pub fn mean(sum: i64, n: i64) -> i64 {
    if n <= 64 && sum.unsigned_abs() < 1 << 31 {
        // The same value in 64 bits: |sum| * ceil(2^32/n) + 2^31 < 2^63.
        (sum * RECIP[n as usize] as i64 + (1i64 << 31)) >> 32
    } else if n <= 64 {
        ((sum as i128 * RECIP[n as usize] as i128 + (1i128 << 31)) >> 32) as i64
    } else {
        round_div(sum, n)
    }
}

/// Encoder: the residual of vertex `v` from prediction `pred`: the nearest lattice point, then the
/// cheapest one toward the prediction that still meets the bound. Out of line, to keep the
/// decoder's loop small.
#[inline(never)]
fn choose_residual(e: &PredictEnc<'_>, v: usize, pred: [i32; 3], step: i32) -> [i32; 3] {
    let s = step as i64;
    let o = e.orig[v];
    let mut r = [0i32; 3];
    for a in 0..3 {
        r[a] = round_div(o[a] as i64 - pred[a] as i64, s) as i32;
    }
    let at = |r: [i32; 3]| [pred[0] + r[0] * step, pred[1] + r[1] * step, pred[2] + r[2] * step];
    debug_assert!(within(at(r), o, e.r2));
    let mut best = r;
    let mut best_cost = r.iter().map(|x| x.unsigned_abs()).sum::<u32>();
    for mask in 1..8u32 {
        let mut c = r;
        let mut changed = false;
        for a in 0..3 {
            if mask & (1 << a) != 0 && c[a] != 0 {
                c[a] -= c[a].signum();
                changed = true;
            }
        }
        let cost = c.iter().map(|x| x.unsigned_abs()).sum::<u32>();
        if changed && cost < best_cost && within(at(c), o, e.r2) {
            best = c;
            best_cost = cost;
        }
    }
    best
}

/// Codes one predictive frame; returns the reconstruction. `prev2` is the frame before `prev` when
/// the interval has one. Encoder: pass `enc`; decoder: `None`.
#[allow(clippy::too_many_arguments)]
pub fn code_predict<B: BitIo>(
    io: &mut B,
    prev: &[[i32; 3]],
    prev2: Option<&[[i32; 3]]>,
    adj: &Adjacency,
    step: i32,
    enc: Option<PredictEnc<'_>>,
    models: &mut PredictModels,
    scratch: &mut PredictScratch,
) -> Result<Vec<[i32; 3]>, String> {
    let predictor = io.bits(enc.as_ref().map_or(0, |e| e.predictor), 2);
    if predictor >= PREDICTORS {
        return Err(format!("unknown predictor {predictor}"));
    }
    let level = io.bits(enc.as_ref().map_or(0, |e| e.field), crate::field::LEVEL_BITS);
    if level > crate::field::MAX_LEVEL {
        return Err(format!("unknown field level {level}"));
    }
    let field = if level > 0 {
        Some(code_field(io, prev, level, step, enc.as_ref().map(|e| e.orig), &mut models.field)?)
    } else {
        None
    };
    let n = prev.len();
    let mut rec = std::mem::take(&mut scratch.spare);
    rec.clear();
    rec.reserve(n);
    // Per decoded vertex: its motion minus its own base velocity, and its |residual| sum.
    let excess = &mut scratch.excess;
    let rabs = &mut scratch.rabs;
    excess.clear();
    rabs.clear();
    excess.reserve(n);
    rabs.reserve(n);
    // Neighbours: across seams when the interval has twins.
    let adj: &Adjacency = models.welded.as_deref().unwrap_or(adj);
    // Predictor 3: the velocity averaged over the vertex and its neighbours (less quantization noise).
    if let (3, Some(p2)) = (predictor, prev2) {
        smooth_velocity(prev, p2, adj, &models.twin, &mut scratch.vel, &mut scratch.smooth);
    }
    let smooth = &scratch.smooth;
    let vel = |v: usize| -> [i32; 3] {
        let mut b = match (predictor, prev2) {
            (2, Some(p2)) => [prev[v][0] - p2[v][0], prev[v][1] - p2[v][1], prev[v][2] - p2[v][2]],
            (3, Some(_)) => smooth[v],
            _ => [0; 3],
        };
        if let Some(f) = field.as_ref() {
            let m = f.motion(prev[v]);
            for a in 0..3 {
                b[a] += m[a];
            }
        }
        b
    };
    let s = step as i64;
    for v in 0..n {
        let base = vel(v);
        let mut corr = [0i64; 3];
        let cnt: i64;
        let mut sabs = 0i64;
        let twin = models.twin.get(v).copied().unwrap_or(u32::MAX) as usize;
        if twin < v {
            // A copy of an earlier vertex: its motion is the prediction.
            for a in 0..3 {
                corr[a] = excess[twin][a] as i64;
            }
            sabs = rabs[twin] as i64;
            cnt = 1;
        } else {
            // Predictor 0 takes only the context from the neighbours, the others their motion too.
            let nb = adj.earlier(v);
            for &u in nb {
                let u = u as usize;
                if predictor > 0 {
                    for a in 0..3 {
                        corr[a] += excess[u][a] as i64;
                    }
                }
                sabs += rabs[u] as i64;
            }
            cnt = nb.len() as i64;
        }
        let mut pred = [0i32; 3];
        for a in 0..3 {
            let c = if cnt > 0 { mean(corr[a], cnt) } else { 0 };
            pred[a] = (prev[v][a] as i64 + base[a] as i64 + c).clamp(-(1 << 29), 1 << 29) as i32;
        }
        let ctx = if twin < v { TWIN_CTX } else { ctx_of(sabs, cnt) };
        // Encoder: nearest lattice point, then the cheapest one toward the prediction that still
        // meets the bound.
        let want: [i32; 3] = match enc.as_ref() {
            Some(e) => choose_residual(e, v, pred, step),
            None => [0; 3],
        };
        let mut r = [0i32; 3];
        let mut q = [0i32; 3];
        let mut ex = [0i32; 3];
        for a in 0..3 {
            r[a] = models.resid[ctx][a].code(io, want[a]);
            let x = pred[a] as i64 + r[a] as i64 * s;
            if x.abs() > 1 << 29 {
                return Err(format!("vertex {v}: position out of range"));
            }
            q[a] = x as i32;
            ex[a] = q[a] - prev[v][a] - base[a];
        }
        rec.push(q);
        excess.push(ex);
        rabs.push(
            r[0].unsigned_abs().saturating_add(r[1].unsigned_abs()).saturating_add(r[2].unsigned_abs()).min(1 << 20)
                as i32,
        );
    }
    Ok(rec)
}

/// Predictor 3's base velocity: per vertex, the mean of `prev - p2` over the vertex and its
/// neighbours in `adj` (`mean`, part of the format); a copy (`twin[v] < v`) takes its first copy's.
fn smooth_velocity(
    prev: &[[i32; 3]],
    p2: &[[i32; 3]],
    adj: &Adjacency,
    twin: &[u32],
    vel: &mut Vec<[i32; 3]>,
    out: &mut Vec<[i32; 3]>,
) {
    vel.clear();
    vel.extend(prev.iter().zip(p2).map(|(p, q)| [p[0] - q[0], p[1] - q[1], p[2] - q[2]]));
    out.clear();
    out.reserve(prev.len());
    for v in 0..prev.len() {
        if let Some(&t) = twin.get(v).filter(|&&t| (t as usize) < v) {
            let first = out[t as usize];
            out.push(first);
            continue;
        }
        let mut s = vel[v].map(|x| x as i64);
        let nb = adj.neighbours(v);
        for &u in nb {
            let x = vel[u as usize];
            for a in 0..3 {
                s[a] += x[a] as i64;
            }
        }
        let k = nb.len() as i64 + 1;
        out.push([mean(s[0], k) as i32, mean(s[1], k) as i32, mean(s[2], k) as i32]);
    }
}
