//! The space-time predictive coder (frame kind "predict"): beyond the paper.
//!
//! Each vertex, in index order, is predicted from what the decoder already has: its position in the
//! previous frame, plus (predictor 1) the mean motion of its mesh neighbours already decoded in this
//! frame, or (predictor 2) its own velocity over the last two frames corrected by its decoded
//! neighbours' change of velocity (a Dynapack-style space-time predictor), or (predictor 3) the same
//! with the velocity averaged over the vertex's one-ring, which removes most of the quantization
//! noise that a single vertex's velocity carries. Copies of a vertex split by seams (twins) are
//! welded: a vertex on a seam sees the neighbours of all its copies. The residual is quantized per
//! axis at the intra step, choosing among the lattice points toward the prediction that meet the
//! bound the one that costs the fewest bits (the guarantee is a ball, not a cube), and coded with
//! adaptive models whose context is the size of the neighbours' residuals (twins have their own),
//! and, where the encoder finds it pays, each sign in the context of the previous vertex's sign
//! (format 7: residual signs follow each other).

use crate::coders::field::{code_field, FieldEnc, FieldModels};
use crate::container::{put_varint, read_varint, VarintError};
use crate::entropy::intcoder::IntModel;
use crate::entropy::rangecoder::{BitIo, Prob, RangeDecoderOf, RangeEncoder};
use crate::mesh::adjacency::Adjacency;
use crate::mesh::lattice::{round_div, within};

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
    let mut first = FirstAt::new(key);
    let mut flag = crate::entropy::rangecoder::Prob::default();
    (0..key.len())
        .map(|v| {
            let f = first.first(v);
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

/// The first vertex at each position of a frame, found in vertex order: an open-addressing table
/// of vertex indices, at most half full, hashed by multiply-add-shift with multipliers drawn per
/// table. The result does not depend on them; drawing them keeps the expected work per vertex
/// constant whatever positions a stream holds, as a keyed hash does (`std`'s map took 16 ns a
/// vertex on 2,338 random positions, this 3.4).
struct FirstAt<'a> {
    key: &'a [[i32; 3]],
    table: Vec<u32>,
    mul: [u64; 4],
    bits: u32,
}

impl<'a> FirstAt<'a> {
    fn new(key: &'a [[i32; 3]]) -> Self {
        use std::hash::BuildHasher;
        let bits = (2 * key.len()).next_power_of_two().trailing_zeros().max(1);
        let rs = std::collections::hash_map::RandomState::new();
        let mul = std::array::from_fn(|i| rs.hash_one(i) | 1);
        FirstAt { key, table: vec![u32::MAX; 1 << bits], mul, bits }
    }

    /// The first vertex at vertex `v`'s position (`v` itself if none before it), for `v` in
    /// ascending order.
    fn first(&mut self, v: usize) -> u32 {
        let p = self.key[v];
        let m = &self.mul;
        let h = (p[0] as u32 as u64)
            .wrapping_mul(m[0])
            .wrapping_add((p[1] as u32 as u64).wrapping_mul(m[1]))
            .wrapping_add((p[2] as u32 as u64).wrapping_mul(m[2]))
            .wrapping_add(m[3]);
        let mask = self.table.len() - 1;
        let mut i = (h >> (64 - self.bits)) as usize;
        loop {
            let t = self.table[i];
            if t == u32::MAX {
                self.table[i] = v as u32;
                return v as u32;
            }
            if self.key[t as usize] == p {
                return t;
            }
            i = (i + 1) & mask;
        }
    }
}

/// Buffers [`code_predict`] reuses from frame to frame (a decoder keeps one per stream; the
/// encoder can pass a fresh one). Their contents never carry over: only the allocations do.
#[derive(Debug, Default)]
pub struct PredictScratch {
    done: Vec<[i32; 4]>,
    /// A spare buffer for the next reconstruction (the decoder hands back the frame it drops).
    pub spare: Vec<[i32; 3]>,
    vel: Vec<[i32; 3]>,
    smooth: Vec<[i32; 3]>,
    /// The motion field at each vertex (frames with a field).
    motion: Vec<[i32; 3]>,
}

/// Encoder-side inputs of one predictive frame.
#[derive(Clone, Copy)]
pub struct PredictEnc<'a> {
    pub orig: &'a [[i32; 3]],
    pub r2: u32,
    pub predictor: u32,
    /// Level of the smooth motion field added to the base (0: none; `field.rs`).
    pub field: u32,
    /// The field's node vectors at that level (`field::fit`), where the caller has them.
    pub field_fit: Option<&'a [[f64; 3]]>,
    /// Code each residual's sign in the context of the previous vertex's residual on its axis.
    pub signs: bool,
}

/// Context from the decoded neighbours' residuals: their mean absolute residual per coordinate in
/// quarter steps, `m = floor(4 sum / 3n)`, bucketed (0, 1-2, 3-6, 7-16, more; no neighbours).
/// Compared without dividing: `m < k` exactly when `4 sum < 3 n k`.
#[inline]
fn ctx_of(sum_abs: i64, n: i64) -> usize {
    if (n as u64) < CTX_TABLE.len() as u64 {
        // Up to 4 neighbours (nearly every vertex): one lookup.
        // (The sums are never negative; as unsigned, one would still index in bounds.)
        return CTX_TABLE[n as usize][((4 * sum_abs) as u64).min(CTX_Q_MAX as u64) as usize] as usize;
    }
    ctx_of_q(4 * sum_abs, n)
}

/// `4 sum` at and above which every count up to 4 is in the top bucket.
const CTX_Q_MAX: i64 = 17 * 3 * 4;

/// [`ctx_of_q`] for counts 0 to 4, by `min(4 sum, CTX_Q_MAX)`.
static CTX_TABLE: [[u8; CTX_Q_MAX as usize + 1]; 5] = {
    let mut t = [[0u8; CTX_Q_MAX as usize + 1]; 5];
    let mut n = 0;
    while n < 5 {
        let mut q = 0;
        while q <= CTX_Q_MAX {
            t[n][q as usize] = ctx_of_q(q, n as i64) as u8;
            q += 1;
        }
        n += 1;
    }
    t
};

/// The bucket of `q = 4 sum` over `n` neighbours, by comparisons. Branch-free: the bucket varies
/// from vertex to vertex and would mispredict.
#[inline]
const fn ctx_of_q(q: i64, n: i64) -> usize {
    if n == 0 {
        return ALONE_CTX;
    }
    let u = 3 * n;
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
    if n <= 64 {
        // One 64 x 64 -> 128-bit multiply, no test of the magnitude.
        ((sum as i128 * RECIP[n as usize] as i128 + (1i128 << 31)) >> 32) as i64
    } else {
        round_div(sum, n)
    }
}

/// [`mean`] of three sums with one count. Where every sum fits in 32 bits (always, on any stream
/// an encoder writes) the product fits in 64, so that is one 64-bit multiply per sum; one test for
/// the three.
#[inline(always)]
fn mean3(s: [i64; 3], n: i64) -> [i64; 3] {
    // Each `s + 2^31` in [0, 2^32) exactly when `s` fits in an i32: the three high halves are zero.
    let h = 1i64 << 31;
    let small = (s[0].wrapping_add(h) | s[1].wrapping_add(h) | s[2].wrapping_add(h)) as u64 >> 32 == 0;
    if n <= 64 && small {
        let r = RECIP[n as usize] as i64;
        // |s| < 2^31 and r <= 2^32: |s r| + 2^31 < 2^63.
        s.map(|x| (x * r + (1 << 31)) >> 32)
    } else {
        s.map(|x| mean(x, n))
    }
}

/// Encoder: the residual of vertex `v` from prediction `pred`: the nearest lattice point, then the
/// one toward the prediction that still meets the bound and costs the fewest bits in the residual
/// models as they stand. Out of line, to keep the decoder's loop small.
#[inline(never)]
fn choose_residual(
    e: &PredictEnc<'_>,
    v: usize,
    pred: [i32; 3],
    step: i32,
    models: &[IntModel; 3],
    sign: [usize; 3],
) -> [i32; 3] {
    let s = step as i64;
    let o = e.orig[v];
    let mut r = [0i32; 3];
    for a in 0..3 {
        r[a] = round_div(o[a] as i64 - pred[a] as i64, s) as i32;
    }
    let at = |r: [i32; 3]| [pred[0] + r[0] * step, pred[1] + r[1] * step, pred[2] + r[2] * step];
    debug_assert!(within(at(r), o, e.r2));
    // Cost: the bits the residual models would spend now (then the smaller magnitude sum). Each
    // axis has two values, its residual and that one step toward zero: their bits once each.
    let toward = r.map(|x| x - x.signum());
    let bits: [[u32; 2]; 3] =
        std::array::from_fn(|a| [models[a].cost_in(r[a], sign[a]), models[a].cost_in(toward[a], sign[a])]);
    let mut best = r;
    let mut best_cost = (bits[0][0] + bits[1][0] + bits[2][0], r.iter().map(|x| x.unsigned_abs()).sum::<u32>());
    for mask in 1..8u32 {
        // Axes that move: those in the mask whose residual is not zero already.
        let moved: [bool; 3] = std::array::from_fn(|a| mask & (1 << a) != 0 && r[a] != 0);
        if !moved.contains(&true) {
            continue;
        }
        let c: [i32; 3] = std::array::from_fn(|a| if moved[a] { toward[a] } else { r[a] });
        if within(at(c), o, e.r2) {
            let k = (
                (0..3).map(|a| bits[a][moved[a] as usize]).sum::<u32>(),
                c.iter().map(|x| x.unsigned_abs()).sum::<u32>(),
            );
            if k < best_cost {
                best = c;
                best_cost = k;
            }
        }
    }
    best
}

/// Codes one predictive frame into (or from) `lanes`; returns the reconstruction. `prev2` is the
/// frame before `prev` when the interval has one. Encoder: pass `enc`; decoder: `None`.
#[allow(clippy::too_many_arguments)]
fn code_predict<L: Lanes>(
    lanes: &mut L,
    prev: &[[i32; 3]],
    prev2: Option<&[[i32; 3]]>,
    adj: &Adjacency,
    step: i32,
    enc: Option<PredictEnc<'_>>,
    sign_bit: bool,
    models: &mut PredictModels,
    scratch: &mut PredictScratch,
) -> Result<Vec<[i32; 3]>, String> {
    let io = &mut LaneIo { lanes: &mut *lanes, lane: 0 };
    let predictor = io.bits(enc.as_ref().map_or(0, |e| e.predictor), 2);
    if predictor >= PREDICTORS {
        return Err(format!("unknown predictor {predictor}"));
    }
    let level = io.bits(enc.as_ref().map_or(0, |e| e.field), crate::coders::field::LEVEL_BITS);
    if level > crate::coders::field::MAX_LEVEL {
        return Err(format!("unknown field level {level}"));
    }
    // Version 7 on: one bit, sign contexts (an encoder always writes it).
    let signs = sign_bit && io.bits(enc.as_ref().map_or(0, |e| e.signs as u32), 1) == 1;
    let field = if level > 0 {
        Some(code_field(
            io,
            prev,
            level,
            step,
            enc.as_ref().map(|e| FieldEnc { orig: e.orig, fit: e.field_fit }),
            &mut models.field,
        )?)
    } else {
        None
    };
    let n = prev.len();
    let mut rec = std::mem::take(&mut scratch.spare);
    rec.clear();
    rec.reserve(n);
    // Neighbours: across seams when the interval has twins.
    let adj: &Adjacency = models.welded.as_deref().unwrap_or(adj);
    let twin: &[u32] = if models.twin.len() == n { &models.twin } else { &[] };
    // The base velocity: none, the vertex's own (predictor 2), or its one-ring mean (predictor 3).
    let vel_mode = match (predictor, prev2) {
        (2, Some(_)) => Velocity::Own,
        (3, Some(_)) => Velocity::Smooth,
        _ => Velocity::None,
    };
    if let Some(p2) = prev2.filter(|_| vel_mode != Velocity::None) {
        scratch.vel.clear();
        scratch.vel.extend(prev.iter().zip(p2).map(|(p, q)| [p[0] - q[0], p[1] - q[1], p[2] - q[2]]));
        // The zero entry the adjacency slots' padding points to.
        scratch.vel.push([0; 3]);
    }
    // The field depends on the previous frame alone: evaluated for every vertex first, in a loop
    // of its own (vectorised, and out of the way of the decoding's dependency chain).
    if let Some(f) = &field {
        f.motion_all(prev, &mut scratch.motion);
    }
    let mut frame = Frame {
        prev,
        adj,
        twin,
        motion: if field.is_some() { &scratch.motion } else { &[] },
        vel: &scratch.vel,
        step,
        corr: predictor > 0,
        enc: enc.as_ref(),
        resid: &mut models.resid,
        done: &mut scratch.done,
        smooth: &mut scratch.smooth,
        rec: &mut rec,
    };
    // One copy of the loop per base and sign mode, so that the per-vertex work has no mode tests.
    let run = if signs {
        Frame::run_for::<L, true>(vel_mode, field.is_some())
    } else {
        Frame::run_for::<L, false>(vel_mode, field.is_some())
    };
    run(&mut frame, lanes)?;
    Ok(rec)
}

/// Payloads of at least [`lanes_min`] bytes are in three lanes, shorter ones in one: half a byte a
/// vertex (where the decoding is bound by the range coder's dependency chain, which three coders
/// overlap), at least [`LANES_MIN_FLOOR`] and at most this. Part of the format (version 8 on; in
/// versions 4 to 7 this for every mesh).
pub const LANES_MIN: usize = 1024;
/// The least [`lanes_min`]. Part of the format (version 8 on).
pub const LANES_MIN_FLOOR: usize = 128;

/// The payload length from which a predictive frame over `vertices` vertices is three lanes
/// (version 8 on): `ceil(vertices / 2)` within [`LANES_MIN_FLOOR`, `LANES_MIN`].
pub fn lanes_min(vertices: usize) -> usize {
    vertices.div_ceil(2).clamp(LANES_MIN_FLOOR, LANES_MIN)
}

/// Where a predictive frame's decisions go: lane `a` takes axis `a`'s residuals, lane 0 also the
/// frame's parameters and field. In three lanes (three range coders) the decoder works the three
/// axes of a vertex in parallel; in one, every lane is the same coder (`docs/FORMAT.md`).
trait Lanes: Sized {
    /// Whether the frame loop codes a vertex's three residuals through [`Lanes::residuals`] (else
    /// one by one, as they are used).
    const GROUPED: bool = false;
    fn bit(&mut self, lane: usize, prob: &mut Prob, bit: bool) -> bool;
    fn bits(&mut self, lane: usize, value: u32, nbits: u32) -> u32;
    /// One vertex's three residuals, axis `a` in lane `a` (the loop calls it where
    /// [`Lanes::GROUPED`]).
    fn residuals(&mut self, models: &mut [IntModel; 3], want: [i32; 3], sign: [usize; 3]) -> [i32; 3] {
        std::array::from_fn(|a| models[a].code_in(&mut LaneIo { lanes: &mut *self, lane: a }, want[a], sign[a]))
    }
}

/// Three coders, one per lane.
impl<B: BitIo> Lanes for [B; 3] {
    const GROUPED: bool = true;
    #[inline(always)]
    fn bit(&mut self, lane: usize, prob: &mut Prob, bit: bool) -> bool {
        self[lane].bit(prob, bit)
    }
    #[inline(always)]
    fn bits(&mut self, lane: usize, value: u32, nbits: u32) -> u32 {
        self[lane].bits(value, nbits)
    }
    /// Out of line with every decision inline: the three coders' state stays in registers across
    /// the three residuals, where the integer model's nonzero path, out of line, would take it
    /// through memory and back once a nonzero residual, on the decoding's dependency chain. One
    /// lane keeps the residuals coded one by one inside the loop, as they are used: grouped there,
    /// most of them zero, they cost more than they save (docs/PERFORMANCE.md).
    #[inline(never)]
    fn residuals(&mut self, models: &mut [IntModel; 3], want: [i32; 3], sign: [usize; 3]) -> [i32; 3] {
        let [m0, m1, m2] = models;
        [
            m0.code_in_inline(&mut LaneIo { lanes: &mut *self, lane: 0 }, want[0], sign[0]),
            m1.code_in_inline(&mut LaneIo { lanes: &mut *self, lane: 1 }, want[1], sign[1]),
            m2.code_in_inline(&mut LaneIo { lanes: &mut *self, lane: 2 }, want[2], sign[2]),
        ]
    }
}

/// One coder for every lane (held by value: one indirection less on every decision).
struct One<B>(B);

impl<B: BitIo> Lanes for One<B> {
    #[inline(always)]
    fn bit(&mut self, _lane: usize, prob: &mut Prob, bit: bool) -> bool {
        self.0.bit(prob, bit)
    }
    #[inline(always)]
    fn bits(&mut self, _lane: usize, value: u32, nbits: u32) -> u32 {
        self.0.bits(value, nbits)
    }
}

/// Encoder: both layouts at once, three lanes and one, from one pass over the frame (each decision
/// is coded in both with the probability it had before it; the models adapt once).
struct Both {
    lanes: [RangeEncoder; 3],
    one: RangeEncoder,
}

impl Lanes for Both {
    #[inline]
    fn bit(&mut self, lane: usize, prob: &mut Prob, bit: bool) -> bool {
        let mut before = *prob;
        self.one.bit(&mut before, bit);
        self.lanes[lane].bit(prob, bit);
        bit
    }
    #[inline]
    fn bits(&mut self, lane: usize, value: u32, nbits: u32) -> u32 {
        self.one.bits(value, nbits);
        BitIo::bits(&mut self.lanes[lane], value, nbits)
    }
}

/// One lane of a [`Lanes`], as a [`BitIo`] for the integer models.
struct LaneIo<'a, L> {
    lanes: &'a mut L,
    lane: usize,
}

impl<L: Lanes> BitIo for LaneIo<'_, L> {
    #[inline(always)]
    fn bit(&mut self, prob: &mut Prob, bit: bool) -> bool {
        self.lanes.bit(self.lane, prob, bit)
    }
    #[inline(always)]
    fn bits(&mut self, value: u32, nbits: u32) -> u32 {
        self.lanes.bits(self.lane, value, nbits)
    }
}

/// Decoder: one predictive frame from its payload; `lanes_min`: the length from which the stream's
/// payloads are three lanes (`None` in version 3, where every payload is one lane; [`LANES_MIN`] in
/// versions 4 to 7; [`lanes_min`] from version 8); `sign_bit`: whether its header has the
/// sign-context bit (version 7 on); `WIDE`: its range coder.
#[allow(clippy::too_many_arguments)]
pub fn decode_predict<const WIDE: bool>(
    payload: &[u8],
    lanes_min: Option<usize>,
    sign_bit: bool,
    prev: &[[i32; 3]],
    prev2: Option<&[[i32; 3]]>,
    adj: &Adjacency,
    step: i32,
    models: &mut PredictModels,
    scratch: &mut PredictScratch,
) -> Result<Vec<[i32; 3]>, String> {
    if lanes_min.is_some_and(|m| payload.len() >= m) {
        let mut l = split_lanes(payload)?.map(RangeDecoderOf::<WIDE>::new);
        code_predict(&mut l, prev, prev2, adj, step, None, sign_bit, models, scratch)
    } else {
        let mut one = One(RangeDecoderOf::<WIDE>::new(payload));
        code_predict(&mut one, prev, prev2, adj, step, None, sign_bit, models, scratch)
    }
}

/// How an encoder expects a predictive frame's payload to come out: it decides the work of
/// [`encode_predict`], never its result.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum LaneHint {
    /// Well under the stream's [`lanes_min`]: coded in one lane first, and again in both layouts
    /// only if that reaches it.
    One,
    /// Near it, or unknown: coded in both layouts at once.
    Both,
    /// Well over: coded in three lanes only, kept when they come to at least [`three_alone`]
    /// bytes, and coded again in both layouts otherwise. Above that length the one-lane coding
    /// cannot be under `lanes_min`: it makes the same decisions at the same probabilities, so the
    /// streams differ only by their flushes and lengths (under 25 bytes together) and by the
    /// coder's truncation, which costs under 0.04 bits per bit coded. (Were it ever wrong, the
    /// payload would still decode the same, being three lanes of `lanes_min` bytes or more.)
    Three,
}

/// Three lanes of at least this many bytes are kept without the one-lane coding ([`LaneHint`]):
/// a quarter more than `lanes_min`, and at least 64 bytes more.
fn three_alone(lanes_min: usize) -> usize {
    lanes_min + (lanes_min / 4).max(64)
}

impl LaneHint {
    /// The hint for a candidate whose payload was `last` bytes in the previous frame (0: none), in
    /// a stream whose payloads are three lanes from `lanes_min` bytes.
    pub fn after(last: usize, lanes_min: usize) -> LaneHint {
        if last == 0 {
            LaneHint::Both
        } else if last * 4 < lanes_min * 3 {
            LaneHint::One
        } else if last * 2 >= lanes_min * 3 {
            LaneHint::Three
        } else {
            LaneHint::Both
        }
    }
}

/// Encoder: one predictive frame; returns its payload (in three lanes or one, by [`lanes_min`]) and
/// the reconstruction, the same whatever `hint` says.
#[allow(clippy::too_many_arguments)]
pub fn encode_predict(
    prev: &[[i32; 3]],
    prev2: Option<&[[i32; 3]]>,
    adj: &Adjacency,
    step: i32,
    enc: PredictEnc<'_>,
    models: &mut PredictModels,
    scratch: &mut PredictScratch,
    hint: LaneHint,
) -> (Vec<u8>, Vec<[i32; 3]>) {
    let start = (hint != LaneHint::Both).then(|| models.clone());
    let lanes_min = lanes_min(prev.len());
    match hint {
        LaneHint::One => {
            let mut one = One(RangeEncoder::new());
            let rec = code_predict(&mut one, prev, prev2, adj, step, Some(enc), true, models, scratch)
                .expect("encoder input in range");
            let one = one.0.finish();
            if one.len() < lanes_min {
                return (one, rec);
            }
        }
        LaneHint::Three => {
            let mut lanes: [RangeEncoder; 3] = std::array::from_fn(|_| RangeEncoder::new());
            let rec = code_predict(&mut lanes, prev, prev2, adj, step, Some(enc), true, models, scratch)
                .expect("encoder input in range");
            let joined = join_lanes(lanes.map(RangeEncoder::finish));
            if joined.len() >= three_alone(lanes_min) {
                return (joined, rec);
            }
        }
        LaneHint::Both => {}
    }
    if let Some(m) = start {
        *models = m;
    }
    let mut both = Both { lanes: std::array::from_fn(|_| RangeEncoder::new()), one: RangeEncoder::new() };
    let rec = code_predict(&mut both, prev, prev2, adj, step, Some(enc), true, models, scratch)
        .expect("encoder input in range");
    let payload = layout(both.one.finish(), both.lanes.map(RangeEncoder::finish), lanes_min);
    (payload, rec)
}

/// The payload of a frame coded both ways: one lane when that is under `lanes_min` bytes, else
/// three, at least `lanes_min` bytes long (zeros appended to the last lane decode the same), so
/// that its length tells the decoder which.
fn layout(one: Vec<u8>, lanes: [Vec<u8>; 3], lanes_min: usize) -> Vec<u8> {
    if one.len() < lanes_min {
        return one;
    }
    let mut l = join_lanes(lanes);
    if l.len() < lanes_min {
        l.resize(lanes_min, 0);
    }
    l
}

/// The three lanes as one payload: the lengths of lanes 0 and 1 as varints, then the lanes.
fn join_lanes(lanes: [Vec<u8>; 3]) -> Vec<u8> {
    let mut out = Vec::with_capacity(lanes.iter().map(Vec::len).sum::<usize>() + 8);
    for l in &lanes[..2] {
        put_varint(&mut out, l.len() as u64);
    }
    for l in &lanes {
        out.extend_from_slice(l);
    }
    out
}

/// Splits a payload written by [`join_lanes`] (lane 2 runs to its end).
fn split_lanes(payload: &[u8]) -> Result<[&[u8]; 3], String> {
    let mut pos = 0usize;
    let mut len = [0usize; 2];
    for (i, l) in len.iter_mut().enumerate() {
        *l = match read_varint(payload, &mut pos, 5) {
            Ok(v) => v as usize,
            Err(VarintError::Truncated) => return Err(format!("lane {i}'s length runs past the payload")),
            Err(VarintError::TooLong) => return Err(format!("lane {i}'s length is longer than 5 bytes")),
        };
    }
    let rest = payload.len() - pos;
    if len[0] > rest || len[1] > rest - len[0] {
        return Err(format!("lanes of {} and {} bytes in a payload of {rest} bytes after the lengths", len[0], len[1]));
    }
    let (a, r) = payload[pos..].split_at(len[0]);
    let (b, c) = r.split_at(len[1]);
    Ok([a, b, c])
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Velocity {
    None,
    Own,
    Smooth,
}

/// What the loop over one predictive frame's vertices reads and writes.
struct Frame<'a, 'e> {
    prev: &'a [[i32; 3]],
    adj: &'a Adjacency,
    /// Per vertex its first copy (`u32::MAX`: none), or empty.
    twin: &'a [u32],
    /// Per vertex the motion field's vector (frames with a field; [`crate::coders::field::Field::motion`]).
    motion: &'a [[i32; 3]],
    /// Per vertex `prev - prev2` (velocity modes only), then a zero entry.
    vel: &'a [[i32; 3]],
    step: i32,
    /// Whether the neighbours' motion corrects the prediction (predictors 1-3).
    corr: bool,
    enc: Option<&'a PredictEnc<'e>>,
    resid: &'a mut [[IntModel; 3]; CTX],
    /// Per decoded vertex: its motion minus its base (lanes 0-2) and its |residual| sum (lane 3).
    done: &'a mut Vec<[i32; 4]>,
    /// Predictor 3: per decoded vertex, its base velocity.
    smooth: &'a mut Vec<[i32; 3]>,
    rec: &'a mut Vec<[i32; 3]>,
}

/// A copy of [`Frame::run`].
type Run<'a, 'e, L> = fn(&mut Frame<'a, 'e>, &mut L) -> Result<(), String>;

impl<'a, 'e> Frame<'a, 'e> {
    /// The copy of [`Frame::run`] for a base and, `SIGNS`, a sign mode.
    fn run_for<L: Lanes, const SIGNS: bool>(vel: Velocity, field: bool) -> Run<'a, 'e, L> {
        #[cfg(target_arch = "x86_64")]
        if vel == Velocity::Smooth && crate::compute::kernels::sse41() {
            return if field { Frame::run_sse41::<L, 2, true, SIGNS> } else { Frame::run_sse41::<L, 2, false, SIGNS> };
        }
        match (vel, field) {
            (Velocity::None, false) => Frame::run::<L, 0, false, SIGNS>,
            (Velocity::None, true) => Frame::run::<L, 0, true, SIGNS>,
            (Velocity::Own, false) => Frame::run::<L, 1, false, SIGNS>,
            (Velocity::Own, true) => Frame::run::<L, 1, true, SIGNS>,
            (Velocity::Smooth, false) => Frame::run::<L, 2, false, SIGNS>,
            (Velocity::Smooth, true) => Frame::run::<L, 2, true, SIGNS>,
        }
    }

    /// [`Frame::run`] compiled for SSE4.1, for predictor 3 where the CPU has it ([`Frame::run_for`]
    /// chooses it at run time; the same integers). Its gathers widen 32-bit lanes to 64, one
    /// instruction there; the other predictors' copies gain nothing from it and stay in SSE2
    /// (docs/PERFORMANCE.md has both measurements).
    #[cfg(target_arch = "x86_64")]
    fn run_sse41<L: Lanes, const VEL: u8, const FIELD: bool, const SIGNS: bool>(
        &mut self,
        lanes: &mut L,
    ) -> Result<(), String> {
        // SAFETY: `run_for` picks this copy only where the CPU has SSE4.1.
        unsafe { self.run_sse41_unchecked::<L, VEL, FIELD, SIGNS>(lanes) }
    }

    /// [`Frame::run_sse41`]'s body.
    ///
    /// # Safety
    /// The CPU must have SSE4.1.
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "sse4.1")]
    unsafe fn run_sse41_unchecked<L: Lanes, const VEL: u8, const FIELD: bool, const SIGNS: bool>(
        &mut self,
        lanes: &mut L,
    ) -> Result<(), String> {
        self.run::<L, VEL, FIELD, SIGNS>(lanes)
    }

    /// Codes every vertex. `VEL`: 0 no base velocity, 1 the vertex's own, 2 the mean over the
    /// vertex and its neighbours (`mean`, part of the format; a copy takes its first copy's).
    /// `FIELD`: the motion field is added to the base. `SIGNS`: each residual's sign is coded in
    /// the context of the previous vertex's residual on its axis (zero, positive, negative).
    #[inline(always)] // into `run_sse41_unchecked`, which compiles it for SSE4.1
    fn run<L: Lanes, const VEL: u8, const FIELD: bool, const SIGNS: bool>(
        &mut self,
        lanes: &mut L,
    ) -> Result<(), String> {
        let n = self.prev.len();
        let s = self.step as i64;
        // Indexed by vertex, with a zero entry at n for the slots' padding (never written; the
        // other entries are written before they are read, so they need no clearing).
        if self.done.len() != n + 1 {
            self.done.clear();
            self.done.resize(n + 1, [0; 4]);
        }
        self.smooth.clear();
        if VEL == 2 {
            self.smooth.reserve(n);
        }
        // SIGNS: the previous vertex's residuals (none before the first).
        let mut last = [0i32; 3];
        for v in 0..n {
            let p = self.prev[v];
            let twin = self.twin.get(v).map_or(usize::MAX, |&t| t as usize);
            // The neighbours' motion (lanes 0-2) and |residual| sum (lane 3).
            let mut acc = [0i64; 4];
            let cnt: i64;
            let mut base = [0i32; 3];
            if twin < v {
                // A copy of an earlier vertex: its motion is the prediction.
                acc = self.done[twin].map(|x| x as i64);
                cnt = 1;
                if VEL == 2 {
                    base = self.smooth[twin];
                }
            } else {
                // Predictor 0 takes only the context from the neighbours, the others their motion
                // too. Predictor 3 also sums the velocities over the whole row.
                let sl = self.adj.slots(v);
                let mut sv = [0i64; 3];
                if VEL == 2 {
                    sv = self.vel[v].map(|x| x as i64);
                }
                // The same two gathers over the fixed-size slots and over the row: kept apart,
                // because over the fixed arrays the compiler unrolls them.
                let (len, below);
                if sl.fits {
                    (len, below) = (sl.len as usize, sl.below as usize);
                    // Fixed trip counts; the padding (index n) reads zeros.
                    for &u in &sl.earlier {
                        let d = self.done[u as usize];
                        for a in 0..4 {
                            acc[a] += d[a] as i64;
                        }
                    }
                    if VEL == 2 {
                        for &u in &sl.all {
                            let x = self.vel[u as usize];
                            for a in 0..3 {
                                sv[a] += x[a] as i64;
                            }
                        }
                    }
                } else {
                    let row;
                    (row, below) = self.adj.row(v);
                    len = row.len();
                    for &u in &row[..below] {
                        let d = self.done[u as usize];
                        for a in 0..4 {
                            acc[a] += d[a] as i64;
                        }
                    }
                    if VEL == 2 {
                        for &u in row {
                            let x = self.vel[u as usize];
                            for a in 0..3 {
                                sv[a] += x[a] as i64;
                            }
                        }
                    }
                }
                if VEL == 2 {
                    let k = len as i64 + 1;
                    base = mean3(sv, k).map(|x| x as i32);
                }
                // A velocity base (`VEL` 1 or 2) comes only with predictors 2 and 3, which take
                // the neighbours' motion: only the copies without one test for predictor 0.
                if VEL == 0 && !self.corr {
                    acc[..3].fill(0);
                }
                cnt = below as i64;
            }
            if VEL == 2 {
                self.smooth.push(base);
            } else if VEL == 1 {
                base = self.vel[v];
            }
            if FIELD {
                let m = self.motion[v];
                for a in 0..3 {
                    base[a] += m[a];
                }
            }
            let mut pred = [0i32; 3];
            let c3 = if cnt > 0 { mean3([acc[0], acc[1], acc[2]], cnt) } else { [0; 3] };
            for a in 0..3 {
                let c = c3[a];
                pred[a] = (p[a] as i64 + base[a] as i64 + c).clamp(-(1 << 29), 1 << 29) as i32;
            }
            let ctx = if twin < v { TWIN_CTX } else { ctx_of(acc[3], cnt) };
            // The sign contexts: 0 (none, or the previous residual zero), 1 (it was positive), 2.
            let sign: [usize; 3] = if SIGNS { last.map(|x| (x > 0) as usize + 2 * (x < 0) as usize) } else { [0; 3] };
            // Encoder: nearest lattice point, then the cheapest (in bits) one toward the prediction
            // that still meets the bound.
            let want: [i32; 3] = match self.enc {
                Some(e) => choose_residual(e, v, pred, self.step, &self.resid[ctx], sign),
                None => [0; 3],
            };
            let mut q = [0i32; 3];
            let mut d = [0i32; 4];
            let mut rabs = 0u64;
            let res = if L::GROUPED { lanes.residuals(&mut self.resid[ctx], want, sign) } else { [0; 3] };
            for a in 0..3 {
                let r = if L::GROUPED {
                    res[a]
                } else {
                    self.resid[ctx][a].code_in(&mut LaneIo { lanes: &mut *lanes, lane: a }, want[a], sign[a])
                };
                if SIGNS {
                    last[a] = r;
                }
                let x = pred[a] as i64 + r as i64 * s;
                if x.abs() > 1 << 29 {
                    return Err(format!("vertex {v}: position out of range"));
                }
                q[a] = x as i32;
                // Two's complement, 32 bits (part of the format): only a stream no encoder writes
                // (a vertex across the whole range and back, plus the field) can leave that range.
                d[a] = q[a].wrapping_sub(p[a]).wrapping_sub(base[a]);
                rabs += r.unsigned_abs() as u64;
            }
            d[3] = rabs.min(1 << 20) as i32;
            self.rec.push(q);
            self.done[v] = d;
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn first_at_is_a_map_of_first_positions() {
        let mut lcg = crate::test_rng::lcg(99);
        for (n, spread) in [(0usize, 1u64), (1, 1), (7, 2), (500, 40), (3000, 3), (2000, 1 << 32)] {
            // Few distinct positions (many copies), or almost all distinct, negative ones too.
            let key: Vec<[i32; 3]> =
                (0..n).map(|_| std::array::from_fn(|_| (lcg(spread) as i64 - (spread / 2) as i64) as i32)).collect();
            let mut want = std::collections::HashMap::new();
            let mut first = FirstAt::new(&key);
            for v in 0..n {
                assert_eq!(first.first(v), *want.entry(key[v]).or_insert(v as u32), "n {n}, vertex {v}");
            }
        }
    }

    #[test]
    fn context_table_is_the_comparisons() {
        for n in 0..=9i64 {
            for sum in (0..400).chain([1 << 20, 9 << 20]) {
                assert_eq!(ctx_of(sum, n), ctx_of_q(4 * sum, n), "sum {sum}, n {n}");
            }
        }
    }

    /// The encoder's shortcuts decide its work, never its output: a frame coded in one lane or in
    /// three lanes first ([`LaneHint`]) and a field coded from given node vectors give the same
    /// payload, reconstruction and models as the plain path, for frames under and over
    /// the mesh's [`lanes_min`], with and without sign contexts; and the decoder reconstructs the
    /// same.
    #[test]
    fn encoder_shortcuts_do_not_change_the_payload() {
        let (rings, segments) = crate::compute::synthetic::tube_shape(1500);
        let tri = crate::compute::synthetic::tube_triangles(rings, segments);
        let n = rings * segments;
        let adj = Adjacency::new(n, &tri);
        let snap = |t: f32| -> Vec<[i32; 3]> {
            crate::compute::synthetic::tube_frame(rings, segments, t)
                .iter()
                .map(|p| p.map(|x| (x * 4000.0) as i32))
                .collect()
        };
        let (prev2, prev) = (snap(0.0), snap(0.1));
        let mut rnd = crate::test_rng::lcg(7);
        let mut sizes = Vec::new();
        for noise in [0, 40] {
            // A translation codes to a few bytes (one lane), a moving, noisy tube to kilobytes
            // (three lanes).
            let moved =
                if noise == 0 { prev.iter().map(|p| [p[0] + 30, p[1] - 20, p[2] + 10]).collect() } else { snap(0.2) };
            let orig: Vec<[i32; 3]> =
                moved.iter().map(|p| p.map(|x| x + rnd(2 * noise + 1) as i32 - noise as i32)).collect();
            for ((predictor, field), signs) in
                [(1, 0), (3, 0), (3, 2), (2, 3)].into_iter().zip([false, true, false, true])
            {
                let fit = (field > 0).then(|| crate::coders::field::fit(&prev, &orig, field));
                let code = |hint: LaneHint, given: bool| {
                    let e = PredictEnc {
                        orig: &orig,
                        r2: 27,
                        predictor,
                        field,
                        field_fit: if given { fit.as_deref() } else { None },
                        signs,
                    };
                    let mut m = PredictModels::default();
                    let mut scratch = PredictScratch::default();
                    let (payload, rec) = encode_predict(&prev, Some(&prev2), &adj, 7, e, &mut m, &mut scratch, hint);
                    (payload, rec, format!("{:?}", m.resid))
                };
                let plain = code(LaneHint::Both, false);
                let what = format!("predictor {predictor}, field {field}, signs {signs}");
                for hint in [LaneHint::One, LaneHint::Three] {
                    assert_eq!(code(hint, false), plain, "{hint:?} first, {what}");
                }
                assert_eq!(code(LaneHint::One, true), plain, "given fit, {what}");
                assert_eq!(code(LaneHint::Both, true), plain, "both, {what}");
                // The portable copies of the loops (where this CPU runs SSE4.1 ones) code the same.
                crate::compute::kernels::set_portable(true);
                assert_eq!(code(LaneHint::Both, false), plain, "portable, {what}");
                // The decoder reconstructs what the encoder did, and its models end the same, in
                // either copy.
                for portable in [true, false] {
                    crate::compute::kernels::set_portable(portable);
                    let mut m = PredictModels::default();
                    let mut scratch = PredictScratch::default();
                    let dec = decode_predict::<true>(
                        &plain.0,
                        Some(lanes_min(n)),
                        true,
                        &prev,
                        Some(&prev2),
                        &adj,
                        7,
                        &mut m,
                        &mut scratch,
                    );
                    assert_eq!(dec.as_ref(), Ok(&plain.1), "decoded, portable {portable}, {what}");
                    assert_eq!(format!("{:?}", m.resid), plain.2, "decoder's models, portable {portable}, {what}");
                }
                sizes.push(plain.0.len());
            }
        }
        // One lane, and three lanes long enough to be kept alone, were both covered.
        let lm = lanes_min(n);
        assert!(sizes.iter().any(|&l| l < lm) && sizes.iter().any(|&l| l >= three_alone(lm)), "sizes {sizes:?}");
    }

    #[test]
    fn lanes_from_half_a_byte_a_vertex_within_bounds() {
        for (v, want) in [(0, 128), (255, 128), (256, 128), (257, 129), (290, 145), (2047, 1024), (1 << 20, 1024)] {
            assert_eq!(lanes_min(v), want, "{v} vertices");
        }
        // Three lanes kept alone leave the one-lane coding at least 64 bytes of margin.
        for v in [0, 290, 1000, 2048, 5000] {
            assert!(three_alone(lanes_min(v)) >= lanes_min(v) + 64);
        }
    }

    #[test]
    fn lanes_layout_by_length() {
        let lanes = || [vec![1u8; 300], vec![2u8; 200], vec![3u8; 100]];
        // Under LANES_MIN in one lane: kept as it is.
        assert_eq!(layout(vec![7; LANES_MIN - 1], lanes(), LANES_MIN), vec![7; LANES_MIN - 1]);
        // Otherwise three lanes, padded to LANES_MIN; they split back, the padding in lane 2.
        let p = layout(vec![7; LANES_MIN], lanes(), LANES_MIN);
        assert_eq!(p.len(), LANES_MIN);
        let [a, b, c] = split_lanes(&p).unwrap();
        assert_eq!((a, b), (&[1u8; 300][..], &[2u8; 200][..]));
        assert_eq!(&c[..100], &[3u8; 100][..]);
        assert!(c[100..].iter().all(|&x| x == 0));
        // Long lanes: two-byte lengths, no padding.
        let big = [vec![4u8; 5000], vec![5u8; 130], vec![]];
        let p = layout(vec![0; 6000], big.clone(), LANES_MIN);
        assert_eq!(p.len(), 2 + 2 + 5130);
        assert_eq!(split_lanes(&p).unwrap(), [&big[0][..], &big[1][..], &big[2][..]]);
    }

    #[test]
    fn damaged_lane_lengths_are_errors() {
        assert!(split_lanes(&[]).unwrap_err().contains("runs past"));
        assert!(split_lanes(&[0x80, 0x80]).unwrap_err().contains("runs past"));
        assert!(split_lanes(&[0xFF; 8]).unwrap_err().contains("longer than 5 bytes"));
        assert!(split_lanes(&[5, 0, 1, 2, 3]).unwrap_err().contains("lanes of 5 and 0 bytes"));
        assert!(split_lanes(&[2, 2, 1, 2, 3]).unwrap_err().contains("lanes of 2 and 2 bytes"));
        // Lengths at the limit of the payload: lane 2 empty.
        assert_eq!(split_lanes(&[1, 2, 9, 8, 7]).unwrap(), [&[9u8][..], &[8u8, 7][..], &[][..]]);
    }

    #[test]
    fn mean3_is_mean() {
        // Around the 32-bit boundary of the fast path and far beyond it, for every count.
        let edges =
            [0i64, 1, -1, 2, 3, -5, 1 << 20, (1 << 31) - 1, -(1 << 31), 1 << 31, -(1 << 31) - 1, 1 << 40, -(1 << 45)];
        let mut seed = 0x9e37_79b9_7f4a_7c15u64;
        let mut rnd = move || {
            seed ^= seed << 13;
            seed ^= seed >> 7;
            seed ^= seed << 17;
            seed
        };
        for n in 1..=70i64 {
            for i in 0..400 {
                let s = std::array::from_fn(|a| match i % 3 {
                    0 => edges[(i / 3 + a * 5) % edges.len()],
                    1 => (rnd() as i64) >> (33 + (a as u32)),
                    _ => (rnd() as i64) >> 20,
                });
                assert_eq!(mean3(s, n), s.map(|x| mean(x, n)), "sums {s:?}, n {n}");
            }
        }
    }
}
