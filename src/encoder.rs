//! The encoder: snaps the animation to the lattice, codes frame 0 and key frames intra, and every
//! other frame with the octree coder, the delta coder, or both (hybrid: the smaller is kept).
//!
//! Closed loop: every frame is predicted from the reconstruction the decoder will have. Key-frame
//! intervals are independent and are encoded in parallel; the result does not depend on it.

use std::sync::atomic::{AtomicUsize, Ordering};

use rayon::prelude::*;

use crate::animation::{Adjacency, Animation};
use crate::backend::{Backend, CpuBackend, StageTimes};
use crate::connectivity::code_triangles;
use crate::container::{FrameKind, Header, Writer};
use crate::delta::{choose_depth, code_delta, delta_range, DeltaModels, DeltaParams};
use crate::error::{Error, Result};
use crate::intra::{code_intra, intra_quantize, IntraModels};
use crate::lattice::Lattice;
use crate::octree::{code_octree, FitCache, OctreeEnc, OctreeModels, OctreeStats};
use crate::predict::{code_predict, PredictEnc, PredictModels};
use crate::rangecoder::RangeEncoder;

/// The guaranteed maximum error, as users state it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Threshold {
    /// A distance in the data's units.
    Absolute(f64),
    /// A percentage of the largest extent of frame 0's bounding box (the paper's definition).
    Percent(f64),
}

impl Threshold {
    /// The absolute distance for `anim`.
    pub fn resolve(self, anim: &Animation) -> Result<f64> {
        let t = match self {
            Threshold::Absolute(t) => t,
            Threshold::Percent(p) => {
                if !(p.is_finite() && p > 0.0) {
                    return Err(Error::InvalidThreshold(format!("percentage must be positive and finite, got {p}")));
                }
                let e = anim.largest_extent();
                if e <= 0.0 {
                    return Err(Error::InvalidThreshold(
                        "a percentage threshold needs frame 0 to have a non-zero extent; give an absolute max error"
                            .into(),
                    ));
                }
                p / 100.0 * e
            }
        };
        if !(t.is_finite() && t > 0.0) {
            return Err(Error::InvalidThreshold(format!("max error must be positive and finite, got {t}")));
        }
        Ok(t)
    }
}

/// Which coders the encoder may use for inter frames.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Mode {
    /// Every coder on every frame (octree, delta and the space-time predictive coder), the
    /// smallest kept: the best compression.
    #[default]
    Best,
    /// Both of the paper's coders on every frame, the smaller kept (the paper's hybrid).
    Hybrid,
    /// The octree motion coder only.
    Octree,
    /// The delta coder only.
    Delta,
}

impl Mode {
    pub(crate) fn code(self) -> u8 {
        match self {
            Mode::Hybrid => 0,
            Mode::Octree => 1,
            Mode::Delta => 2,
            Mode::Best => 3,
        }
    }
    pub fn name(self) -> &'static str {
        match self {
            Mode::Best => "best",
            Mode::Hybrid => "hybrid",
            Mode::Octree => "octree",
            Mode::Delta => "delta",
        }
    }
}

/// Where the encoder's data-parallel stages run.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Device {
    /// A GPU adapter when one is found, the CPU otherwise.
    #[default]
    Auto,
    /// A GPU adapter, or an error.
    Gpu,
    /// The CPU (all cores).
    Cpu,
}

/// Encoder settings.
#[derive(Clone, Debug)]
pub struct EncodeOptions {
    pub max_error: Threshold,
    pub mode: Mode,
    /// A key frame every this many frames; 0 for frame 0 only.
    pub keyframe_interval: u32,
    pub device: Device,
    /// Keep the encoder's own reconstruction (what the decoder will output) in [`Encoded`].
    pub keep_reconstruction: bool,
    /// Octree depth limit.
    pub max_depth: u32,
}

impl EncodeOptions {
    pub fn new(max_error: Threshold) -> Self {
        EncodeOptions {
            max_error,
            mode: Mode::Best,
            keyframe_interval: 0,
            device: Device::Auto,
            keep_reconstruction: false,
            max_depth: 16,
        }
    }
}

/// What the encoder did with one frame.
#[derive(Clone, Debug, Default, serde::Serialize)]
pub struct FrameStats {
    pub kind: Option<FrameKind>,
    /// Payload bytes of the coded frame (without its 5-6 byte length and checksum).
    pub bytes: usize,
    /// Payload bytes the octree coder needed (when it ran).
    pub octree_bytes: Option<usize>,
    /// Payload bytes the delta coder needed (when it ran).
    pub delta_bytes: Option<usize>,
    /// Payload bytes the predictive coder needed (when it ran).
    pub predict_bytes: Option<usize>,
    /// Predictor of a predictive frame.
    pub predictor: Option<u32>,
    /// Delta bit depth chosen (when the delta coder ran).
    pub delta_bits: Option<u32>,
    /// Octree shape (when the octree coder ran).
    pub octree_cells: Option<u32>,
    pub octree_leaves: Option<u32>,
    pub octree_residual_leaves: Option<u32>,
    pub octree_vec_step: Option<i32>,
}

/// Summary of an encode.
#[derive(Clone, Debug, Default)]
pub struct EncodeStats {
    pub max_error: f64,
    pub triangle_bytes: usize,
    pub frames: Vec<FrameStats>,
    pub device: String,
    pub times: StageTimes,
    /// Seconds in entropy coding and decisions outside the backend stages.
    pub coding_seconds: f64,
}

/// An encoded stream.
#[derive(Clone, Debug)]
pub struct Encoded {
    pub bytes: Vec<u8>,
    pub stats: EncodeStats,
    /// The decoder's output, bit for bit, when [`EncodeOptions::keep_reconstruction`] was set.
    pub reconstruction: Option<Vec<Vec<[f32; 3]>>>,
}

/// Encodes animations into `.hym` streams.
///
/// ```
/// use hymesh::{Animation, Decoder, EncodeOptions, Encoder, Threshold, Device};
/// // A square moving along x.
/// let tris = vec![[0, 1, 2], [0, 2, 3]];
/// let frames = (0..10)
///     .map(|f| {
///         let x = f as f32 * 0.1;
///         vec![[x, 0.0, 0.0], [x + 1.0, 0.0, 0.0], [x + 1.0, 1.0, 0.0], [x, 1.0, 0.0]]
///     })
///     .collect();
/// let anim = Animation::new(tris, frames)?;
/// let mut opts = EncodeOptions::new(Threshold::Absolute(0.01));
/// opts.device = Device::Cpu;
/// let encoded = Encoder::new(opts).encode(&anim)?;
/// let decoded = Decoder::new(encoded.bytes)?.decode_all()?;
/// for (f, frame) in decoded.frames.iter().enumerate() {
///     for (v, p) in frame.iter().enumerate() {
///         let o = anim.frames[f][v];
///         let d = ((p[0] - o[0]).powi(2) + (p[1] - o[1]).powi(2) + (p[2] - o[2]).powi(2)).sqrt();
///         assert!(d <= 0.01);
///     }
/// }
/// # Ok::<(), hymesh::Error>(())
/// ```
#[derive(Clone, Debug)]
pub struct Encoder {
    opts: EncodeOptions,
}

/// One coded frame.
struct CodedFrame {
    kind: FrameKind,
    payload: Vec<u8>,
    stats: FrameStats,
    rec: Vec<[i32; 3]>,
}

/// Models of one key-frame interval.
#[derive(Clone, Default)]
struct Models {
    intra: IntraModels,
    octree: OctreeModels,
    delta: DeltaModels,
    predict: PredictModels,
}

struct Ctx<'a> {
    lattice: Lattice,
    adj: &'a Adjacency,
    opts: &'a EncodeOptions,
}

impl Encoder {
    pub fn new(opts: EncodeOptions) -> Self {
        Encoder { opts }
    }

    pub fn options(&self) -> &EncodeOptions {
        &self.opts
    }

    /// Encodes `anim`.
    pub fn encode(&self, anim: &Animation) -> Result<Encoded> {
        self.encode_with_progress(anim, &|_| {})
    }

    /// Encodes `anim`, calling `progress(frames_done)` as frames complete (from any thread).
    pub fn encode_with_progress(&self, anim: &Animation, progress: &(dyn Fn(usize) + Sync)) -> Result<Encoded> {
        anim.validate()?;
        let t = self.opts.max_error.resolve(anim)?;
        let (lo, _) = anim.bounds(0);
        let mut max_abs = 0f64;
        for f in &anim.frames {
            for p in f {
                for c in p {
                    max_abs = max_abs.max(c.abs() as f64);
                }
            }
        }
        let lattice = Lattice::new(t, lo.map(f64::from), max_abs)?;
        let snapped: Vec<Vec<[i32; 3]>> = anim
            .frames
            .par_iter()
            .enumerate()
            .map(|(f, fr)| {
                fr.iter()
                    .map(|&p| lattice.snap(p).ok_or(Error::RangeTooLarge { frame: f, max_error: t }))
                    .collect::<Result<Vec<_>>>()
            })
            .collect::<Result<_>>()?;
        let v = anim.vertex_count();
        let adj = Adjacency::new(v, &anim.triangles);
        let mut tri_enc = RangeEncoder::new();
        code_triangles(&mut tri_enc, anim.triangles.len(), v, Some(&anim.triangles)).expect("validated triangles");
        let tri_bytes = tri_enc.finish();

        let mut backend = crate::make_backend(self.opts.device)?;
        let device_name = backend.name();
        let ctx = Ctx { lattice, adj: &adj, opts: &self.opts };
        let f_count = anim.frame_count();
        let ki = self.opts.keyframe_interval as usize;
        let intervals: Vec<std::ops::Range<usize>> = if ki == 0 {
            std::iter::once(0..f_count).collect()
        } else {
            (0..f_count).step_by(ki).map(|s| s..(s + ki).min(f_count)).collect()
        };
        let done = AtomicUsize::new(0);
        let tick = || progress(done.fetch_add(1, Ordering::Relaxed) + 1);
        let t0 = std::time::Instant::now();
        let (coded, times): (Vec<Vec<CodedFrame>>, StageTimes) = if device_name == "cpu" {
            let res: Vec<(Vec<CodedFrame>, StageTimes)> = intervals
                .par_iter()
                .map(|r| {
                    let mut b = CpuBackend::default();
                    let c = encode_interval(&ctx, &snapped[r.clone()], &mut b, &tick);
                    (c, b.times())
                })
                .collect();
            let mut total = CpuBackend::default();
            let mut out = Vec::new();
            for (c, t) in res {
                total.add_times(t);
                out.push(c);
            }
            (out, total.times())
        } else {
            let out =
                intervals.iter().map(|r| encode_interval(&ctx, &snapped[r.clone()], backend.as_mut(), &tick)).collect();
            (out, backend.times())
        };
        let total = t0.elapsed().as_secs_f64();

        let header = Header {
            vertex_count: v as u32,
            frame_count: f_count as u32,
            triangle_count: anim.triangles.len() as u32,
            keyframe_interval: self.opts.keyframe_interval,
            max_error: t,
            extent: anim.largest_extent(),
            lattice_origin: lattice.origin,
            lattice_unit: lattice.unit,
            lattice_r2: lattice.r2,
            mode: self.opts.mode.code(),
            frame_rate: anim.frame_rate,
            start_frame: anim.start_frame,
        };
        let mut w = Writer::new(&header, &tri_bytes);
        let mut stats = EncodeStats {
            max_error: t,
            triangle_bytes: tri_bytes.len(),
            device: device_name,
            times,
            coding_seconds: (total - times.fit - times.check - times.transfer).max(0.0),
            ..Default::default()
        };
        let mut recon = self.opts.keep_reconstruction.then(|| Vec::with_capacity(f_count));
        for frame in coded.into_iter().flatten() {
            w.frame(frame.kind, &frame.payload);
            stats.frames.push(frame.stats);
            if let Some(r) = recon.as_mut() {
                r.push(frame.rec.iter().map(|&q| lattice.to_f32(q)).collect());
            }
        }
        Ok(Encoded { bytes: w.finish(), stats, reconstruction: recon })
    }
}

/// Vector quantization steps tried per octree frame, as fractions of the intra half-step.
fn vec_steps(resid_step: i32) -> Vec<i32> {
    let k = (resid_step - 1) / 2;
    let mut v: Vec<i32> = [k / 4, k / 2, k].iter().map(|&s| s.max(1)).collect();
    v.dedup();
    v
}

/// Encodes one key-frame interval. In hybrid mode the per-frame choice is greedy, and a greedy
/// choice can cost more later (a delta frame's reconstruction is a noisier base for the next octree
/// frame), so the interval is also coded octree-only and delta-only and the smallest of the three
/// is kept: hybrid is never larger than either coder alone.
fn encode_interval(
    ctx: &Ctx<'_>,
    frames: &[Vec<[i32; 3]>],
    backend: &mut dyn Backend,
    tick: &(dyn Fn() + Sync),
) -> Vec<CodedFrame> {
    let size = |c: &Vec<CodedFrame>| c.iter().map(|f| f.payload.len() + 6).sum::<usize>();
    if ctx.opts.mode != Mode::Hybrid || frames.len() < 2 {
        return encode_interval_mode(ctx, ctx.opts.mode, frames, backend, tick);
    }
    let noop = || {};
    let candidates: Vec<Vec<CodedFrame>> = if backend.name() == "cpu" {
        let mut b = [CpuBackend::default(), CpuBackend::default(), CpuBackend::default()];
        let [b0, b1, b2] = &mut b;
        let (h, (o, d)) = rayon::join(
            || encode_interval_mode(ctx, Mode::Hybrid, frames, b0, tick),
            || {
                rayon::join(
                    || encode_interval_mode(ctx, Mode::Octree, frames, b1, &noop),
                    || encode_interval_mode(ctx, Mode::Delta, frames, b2, &noop),
                )
            },
        );
        for x in &b {
            backend.add_times(x.times());
        }
        vec![h, o, d]
    } else {
        vec![
            encode_interval_mode(ctx, Mode::Hybrid, frames, backend, tick),
            encode_interval_mode(ctx, Mode::Octree, frames, backend, &noop),
            encode_interval_mode(ctx, Mode::Delta, frames, backend, &noop),
        ]
    };
    candidates.into_iter().min_by_key(size).unwrap()
}

fn encode_interval_mode(
    ctx: &Ctx<'_>,
    mode: Mode,
    frames: &[Vec<[i32; 3]>],
    backend: &mut dyn Backend,
    tick: &(dyn Fn() + Sync),
) -> Vec<CodedFrame> {
    let mut models = Models::default();
    let step = ctx.lattice.intra_step();
    let mut out: Vec<CodedFrame> = Vec::with_capacity(frames.len());
    // Key frame.
    let mut enc = RangeEncoder::new();
    let idx = intra_quantize(&frames[0], step);
    let rec = code_intra(&mut enc, ctx.adj, frames[0].len(), step, Some(&idx), &mut models.intra)
        .expect("encoder input in range");
    let payload = enc.finish();
    out.push(CodedFrame {
        kind: FrameKind::Key,
        stats: FrameStats { kind: Some(FrameKind::Key), bytes: payload.len(), ..Default::default() },
        payload,
        rec,
    });
    tick();
    for orig in &frames[1..] {
        let prev = &out.last().unwrap().rec;
        backend.begin_frame(prev, orig);
        let octree = matches!(mode, Mode::Best | Mode::Hybrid | Mode::Octree)
            .then(|| best_octree(ctx, prev, orig, &models.octree, backend));
        let delta = matches!(mode, Mode::Best | Mode::Hybrid | Mode::Delta).then(|| {
            let (min, range) = delta_range(prev, orig);
            let mask = backend.delta_check(prev, orig, min, range, ctx.lattice.r2);
            let params = DeltaParams { q: choose_depth(mask), min, range };
            let mut m = models.delta.clone();
            let mut enc = RangeEncoder::new();
            let rec = code_delta(&mut enc, prev, Some((orig, params)), &mut m).expect("encoder input in range");
            (enc.finish(), rec, m, params.q)
        });
        let predict = (mode == Mode::Best).then(|| {
            let prev2 = (out.len() >= 2).then(|| out[out.len() - 2].rec.as_slice());
            let preds: &[u32] = if prev2.is_some() { &[1, 2] } else { &[1] };
            preds
                .iter()
                .map(|&p| {
                    let mut m = models.predict.clone();
                    let mut enc = RangeEncoder::new();
                    let e = PredictEnc { orig, r2: ctx.lattice.r2, predictor: p };
                    let rec = code_predict(&mut enc, prev, prev2, ctx.adj, step, Some(e), &mut m)
                        .expect("encoder input in range");
                    (enc.finish(), rec, m, p)
                })
                .min_by_key(|c| c.0.len())
                .unwrap()
        });
        let mut stats = FrameStats {
            octree_bytes: octree.as_ref().map(|o| o.0.len()),
            delta_bytes: delta.as_ref().map(|d| d.0.len()),
            predict_bytes: predict.as_ref().map(|d| d.0.len()),
            delta_bits: delta.as_ref().map(|d| d.3),
            octree_cells: octree.as_ref().map(|o| o.3.cells),
            octree_leaves: octree.as_ref().map(|o| o.3.leaves),
            octree_residual_leaves: octree.as_ref().map(|o| o.3.residual_leaves),
            octree_vec_step: octree.as_ref().map(|o| o.4),
            ..Default::default()
        };
        let sizes = [
            octree.as_ref().map_or(usize::MAX, |o| o.0.len()),
            delta.as_ref().map_or(usize::MAX, |d| d.0.len()),
            predict.as_ref().map_or(usize::MAX, |p| p.0.len()),
        ];
        // Ties go to the earlier coder: the paper's hybrid keeps the octree unless the delta frame
        // is strictly smaller.
        let pick = (0..3).min_by_key(|&i| (sizes[i], i)).unwrap();
        let frame = match pick {
            0 => {
                let (payload, rec, m, _, _) = octree.unwrap();
                models.octree = m;
                stats.kind = Some(FrameKind::Octree);
                stats.bytes = payload.len();
                CodedFrame { kind: FrameKind::Octree, payload, stats, rec }
            }
            1 => {
                let (payload, rec, m, _) = delta.unwrap();
                models.delta = m;
                stats.kind = Some(FrameKind::Delta);
                stats.bytes = payload.len();
                CodedFrame { kind: FrameKind::Delta, payload, stats, rec }
            }
            _ => {
                let (payload, rec, m, p) = predict.unwrap();
                models.predict = m;
                stats.kind = Some(FrameKind::Predict);
                stats.predictor = Some(p);
                stats.bytes = payload.len();
                CodedFrame { kind: FrameKind::Predict, payload, stats, rec }
            }
        };
        debug_assert!(frame.rec.iter().zip(orig).all(|(p, o)| crate::lattice::within(*p, *o, ctx.lattice.r2)));
        out.push(frame);
        tick();
    }
    out
}

type OctreeTrial = (Vec<u8>, Vec<[i32; 3]>, OctreeModels, OctreeStats, i32);

/// Codes a frame with the octree coder at each candidate vector step; keeps the smallest.
fn best_octree(
    ctx: &Ctx<'_>,
    prev: &[[i32; 3]],
    orig: &[[i32; 3]],
    models: &OctreeModels,
    backend: &mut dyn Backend,
) -> OctreeTrial {
    let resid_step = ctx.lattice.intra_step();
    let mut best: Option<OctreeTrial> = None;
    // A cell's fit depends only on its cube, not on the vector step: trials share the fits.
    let mut fit_cache = FitCache::default();
    for vs in vec_steps(resid_step) {
        let mut m = models.clone();
        let mut enc = RangeEncoder::new();
        let e = OctreeEnc {
            orig,
            r2: ctx.lattice.r2,
            vec_step: vs,
            max_depth: ctx.opts.max_depth,
            resid_step,
            backend: &mut *backend,
            fit_cache: &mut fit_cache,
        };
        let (rec, st) = code_octree(&mut enc, prev, Some(e), &mut m).expect("encoder input in range");
        let bytes = enc.finish();
        if best.as_ref().is_none_or(|b| bytes.len() < b.0.len()) {
            best = Some((bytes, rec, m, st, vs));
        }
    }
    best.unwrap()
}
