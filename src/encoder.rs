//! The encoder: snaps the animation to the lattice, codes frame 0 and key frames intra, and every
//! other frame with the octree coder, the delta coder, or both (hybrid: the smaller is kept).
//!
//! Closed loop: every frame is predicted from the reconstruction the decoder will have. Key-frame
//! intervals are independent and are encoded in parallel; the result does not depend on it.

use std::sync::atomic::{AtomicUsize, Ordering};

use rayon::prelude::*;

use crate::animation::{frame_bounds, largest_extent, Adjacency, Animation};
use crate::backend::{Backend, CpuBackend, StageTimes};
use crate::connectivity::{code_triangles, NearWalk};
use crate::container::{FrameKind, Header, Writer};
use crate::delta::{choose_depth, code_delta, delta_range, DeltaModels, DeltaParams};
use crate::error::{Error, Result};
use crate::field::{fit as field_fit, MAX_LEVEL as FIELD_LEVELS};
use crate::intra::{code_intra, intra_quantize, IntraEnc, IntraModels, INTRA_PREDICTORS};
use crate::lattice::Lattice;
use crate::octree::{code_octree, FitCache, OctreeEnc, OctreeModels, OctreeStats};
use crate::predict::{code_twins, encode_predict, LaneHint, PredictEnc, PredictModels, PredictScratch};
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
    /// The mode a header's code names (`None` for a code no version assigns).
    pub(crate) fn from_code(code: u8) -> Option<Mode> {
        [Mode::Hybrid, Mode::Octree, Mode::Delta, Mode::Best].into_iter().find(|m| m.code() == code)
    }
    /// Its name on the command line and in reports.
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
    /// A hardware GPU adapter when one is found; the CPU otherwise, and also when the only adapter is a
    /// software rasterizer (lavapipe), which is slower than the CPU path.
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
    /// The largest coordinate magnitude of any frame. By default [`Encoder`] measures it and
    /// [`StreamEncoder`] allows frame 0's magnitude plus 64 times its extent; frames beyond a limit
    /// are rejected. It enters the float32 rounding margin of the bound.
    pub magnitude_limit: Option<f64>,
}

impl EncodeOptions {
    /// The defaults for a bound: mode [`Mode::Best`], key frame 0 only, device [`Device::Auto`].
    pub fn new(max_error: Threshold) -> Self {
        EncodeOptions {
            max_error,
            mode: Mode::Best,
            keyframe_interval: 0,
            device: Device::Auto,
            keep_reconstruction: false,
            max_depth: 16,
            magnitude_limit: None,
        }
    }
    /// Sets [`EncodeOptions::mode`].
    pub fn mode(mut self, mode: Mode) -> Self {
        self.mode = mode;
        self
    }
    /// Sets [`EncodeOptions::keyframe_interval`].
    pub fn keyframe_interval(mut self, n: u32) -> Self {
        self.keyframe_interval = n;
        self
    }
    /// Sets [`EncodeOptions::device`].
    pub fn device(mut self, device: Device) -> Self {
        self.device = device;
        self
    }
    /// Sets [`EncodeOptions::keep_reconstruction`].
    pub fn keep_reconstruction(mut self, on: bool) -> Self {
        self.keep_reconstruction = on;
        self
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
        let max_abs = anim.frames.iter().map(|f| frame_max_abs(f)).fold(0.0, f64::max);
        let limit = match self.opts.magnitude_limit {
            Some(m) => {
                if let Some((f, _)) = anim.frames.iter().enumerate().find(|(_, fr)| frame_max_abs(fr) > m) {
                    return Err(beyond_limit(f, m));
                }
                m
            }
            None => max_abs,
        };
        let setup =
            Setup::new(&self.opts, t, &anim.triangles, &anim.frames[0], limit, anim.frame_rate, anim.start_frame)?;
        let lattice = setup.lattice;
        let snapped: Vec<Vec<[i32; 3]>> =
            anim.frames.par_iter().enumerate().map(|(f, fr)| setup.snap(f, fr)).collect::<Result<_>>()?;

        let mut backend = crate::make_backend(self.opts.device)?;
        let device_name = backend.name();
        let ctx = Ctx { lattice, adj: &setup.adj, opts: &self.opts };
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

        let mut header = setup.header.clone();
        header.frame_count = f_count as u32;
        let mut w = Writer::new(Vec::with_capacity(1 << 16), &header, &setup.tri_bytes).expect("writing to memory");
        let mut stats = EncodeStats {
            max_error: t,
            triangle_bytes: setup.tri_bytes.len(),
            device: device_name,
            times,
            coding_seconds: (total - times.fit - times.check - times.transfer).max(0.0),
            ..Default::default()
        };
        let mut recon = self.opts.keep_reconstruction.then(|| Vec::with_capacity(f_count));
        for frame in coded.into_iter().flatten() {
            w.frame(frame.kind, &frame.payload).expect("writing to memory");
            stats.frames.push(frame.stats);
            if let Some(r) = recon.as_mut() {
                r.push(frame.rec.iter().map(|&q| lattice.to_f32(q)).collect());
            }
        }
        Ok(Encoded { bytes: w.finish().expect("writing to memory"), stats, reconstruction: recon })
    }
}

fn frame_max_abs(f: &[[f32; 3]]) -> f64 {
    f.iter().flatten().fold(0f64, |m, c| m.max(c.abs() as f64))
}

fn beyond_limit(frame: usize, limit: f64) -> Error {
    Error::InvalidAnimation(format!(
        "frame {frame} has coordinates beyond the magnitude limit {limit:e} the stream was started with; \
         set EncodeOptions::magnitude_limit higher"
    ))
}

/// What is fixed before the first frame is coded: the lattice, the mesh adjacency, the coded
/// triangle list and the header.
struct Setup {
    lattice: Lattice,
    adj: Adjacency,
    tri_bytes: Vec<u8>,
    header: Header,
    t: f64,
}

impl Setup {
    /// `magnitude`: the largest coordinate magnitude any frame will have.
    fn new(
        opts: &EncodeOptions,
        t: f64,
        triangles: &[[u32; 3]],
        frame0: &[[f32; 3]],
        magnitude: f64,
        frame_rate: Option<f32>,
        start_frame: Option<f32>,
    ) -> Result<Setup> {
        let (lo, _) = frame_bounds(frame0);
        let extent = largest_extent(frame0);
        let lattice = Lattice::new(t, lo.map(f64::from), magnitude)?;
        let v = frame0.len();
        let adj = Adjacency::new(v, triangles);
        let mut tri_enc = RangeEncoder::new();
        code_triangles(&mut tri_enc, triangles.len(), v, Some(triangles), NearWalk::Capped)
            .expect("validated triangles");
        let header = Header {
            version: crate::container::VERSION,
            vertex_count: v as u32,
            frame_count: 0,
            triangle_count: triangles.len() as u32,
            keyframe_interval: opts.keyframe_interval,
            max_error: t,
            extent,
            lattice_origin: lattice.origin,
            lattice_unit: lattice.unit,
            lattice_r2: lattice.r2,
            mode: Some(opts.mode),
            frame_rate,
            start_frame,
        };
        let tri_bytes = tri_enc.finish_at_least(crate::container::min_triangle_block(triangles.len()));
        Ok(Setup { lattice, adj, tri_bytes, header, t })
    }

    fn snap(&self, f: usize, frame: &[[f32; 3]]) -> Result<Vec<[i32; 3]>> {
        frame
            .iter()
            .map(|&p| self.lattice.snap(p).ok_or(Error::RangeTooLarge { frame: f, max_error: self.t }))
            .collect()
    }
}

/// Encodes frames one at a time, for exporters that never hold the whole animation: memory stays
/// bounded by one key-frame interval of input in [`Mode::Best`] and [`Mode::Hybrid`] (which compare
/// whole intervals coded by several coders; set `keyframe_interval`), and by two reconstructed
/// frames in [`Mode::Octree`] and [`Mode::Delta`]. The output is byte-identical to [`Encoder::encode`] of the same
/// frames with the same options, provided `EncodeOptions::magnitude_limit` is set (a stream cannot
/// know the largest coordinate in advance: by default it allows frame 0's magnitude plus 64 times
/// its extent, and rejects a frame beyond that).
///
/// ```
/// use hymesh::{EncodeOptions, Device, StreamEncoder, Threshold, Decoder};
/// let tri = vec![[0, 1, 2]];
/// let frame = |f: usize| vec![[f as f32 * 0.1, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]];
/// let mut opts = EncodeOptions::new(Threshold::Absolute(0.001));
/// opts.device = Device::Cpu;
/// opts.keyframe_interval = 8;
/// let mut enc = StreamEncoder::new(std::io::Cursor::new(Vec::new()), &tri, &frame(0), opts)?;
/// for f in 1..20 {
///     enc.push_frame(&frame(f))?;
/// }
/// let (out, _stats) = enc.finish()?;
/// assert_eq!(Decoder::new(out.into_inner())?.frame_count(), 20);
/// # Ok::<(), hymesh::Error>(())
/// ```
pub struct StreamEncoder<W: std::io::Write + std::io::Seek> {
    opts: EncodeOptions,
    setup: Setup,
    writer: Writer<W>,
    backend: Box<dyn Backend>,
    coder: IntervalCoder,
    /// Hybrid mode: the current interval's snapped frames (coded when it is complete).
    pending: Vec<Vec<[i32; 3]>>,
    frame: usize,
    limit: f64,
    stats: EncodeStats,
}

impl<W: std::io::Write + std::io::Seek> StreamEncoder<W> {
    /// Starts a stream with its triangles and first frame, writing the header to `out`.
    pub fn new(out: W, triangles: &[[u32; 3]], first_frame: &[[f32; 3]], opts: EncodeOptions) -> Result<Self> {
        let probe = Animation {
            triangles: triangles.to_vec(),
            frames: vec![first_frame.to_vec()],
            frame_rate: None,
            start_frame: None,
        };
        probe.validate()?;
        let t = opts.max_error.resolve(&probe)?;
        let limit = opts.magnitude_limit.unwrap_or_else(|| frame_max_abs(first_frame) + 64.0 * probe.largest_extent());
        let setup = Setup::new(&opts, t, triangles, first_frame, limit, None, None)?;
        let writer = Writer::new(out, &setup.header, &setup.tri_bytes).map_err(|e| Error::io("stream output", e))?;
        let backend = crate::make_backend(opts.device)?;
        let stats = EncodeStats {
            max_error: t,
            triangle_bytes: setup.tri_bytes.len(),
            device: backend.name(),
            ..Default::default()
        };
        let mut s = StreamEncoder {
            coder: IntervalCoder::new(opts.mode, false),
            opts,
            setup,
            writer,
            backend,
            pending: Vec::new(),
            frame: 0,
            limit,
            stats,
        };
        s.push_frame(first_frame)?;
        Ok(s)
    }

    /// Codes the next frame (it must have the first frame's vertex count).
    pub fn push_frame(&mut self, frame: &[[f32; 3]]) -> Result<()> {
        let v = self.setup.header.vertex_count as usize;
        if frame.len() != v {
            return Err(Error::InvalidAnimation(format!(
                "frame {} has {} vertices, frame 0 has {v}",
                self.frame,
                frame.len()
            )));
        }
        if let Some((i, p)) = frame.iter().enumerate().find(|(_, p)| !p.iter().all(|c| c.is_finite())) {
            return Err(Error::InvalidAnimation(format!(
                "frame {}, vertex {i}: non-finite coordinate {p:?}",
                self.frame
            )));
        }
        if frame_max_abs(frame) > self.limit {
            return Err(beyond_limit(self.frame, self.limit));
        }
        if self.frame as u64 >= crate::container::MAX_FRAMES as u64 {
            return Err(Error::InvalidAnimation(format!("more than {} frames", crate::container::MAX_FRAMES)));
        }
        let snapped = self.setup.snap(self.frame, frame)?;
        let ki = self.opts.keyframe_interval as usize;
        let key = self.frame == 0 || (ki > 0 && self.frame.is_multiple_of(ki));
        if matches!(self.opts.mode, Mode::Hybrid | Mode::Best) {
            if key {
                self.flush_pending()?;
            }
            self.pending.push(snapped);
        } else {
            if key {
                self.coder = IntervalCoder::new(self.opts.mode, false);
            }
            let ctx = Ctx { lattice: self.setup.lattice, adj: &self.setup.adj, opts: &self.opts };
            let c = self.coder.code(&ctx, &snapped, self.backend.as_mut());
            self.writer.frame(c.kind, &c.payload).map_err(|e| Error::io("stream output", e))?;
            self.stats.frames.push(c.stats);
        }
        self.frame += 1;
        Ok(())
    }

    fn flush_pending(&mut self) -> Result<()> {
        if self.pending.is_empty() {
            return Ok(());
        }
        let ctx = Ctx { lattice: self.setup.lattice, adj: &self.setup.adj, opts: &self.opts };
        let coded = encode_interval(&ctx, &self.pending, self.backend.as_mut(), &|| {});
        for c in coded {
            self.writer.frame(c.kind, &c.payload).map_err(|e| Error::io("stream output", e))?;
            self.stats.frames.push(c.stats);
        }
        self.pending.clear();
        Ok(())
    }

    /// Frames pushed so far.
    pub fn frames(&self) -> usize {
        self.frame
    }

    /// Codes what is left, writes the index, patches the header; returns the output and the stats.
    pub fn finish(mut self) -> Result<(W, EncodeStats)> {
        self.flush_pending()?;
        self.stats.times = self.backend.times();
        let out = self.writer.finish_patching().map_err(|e| Error::io("stream output", e))?;
        Ok((out, self.stats))
    }
}

/// Vector quantization steps tried per octree frame, as fractions of the intra half-step.
fn vec_steps(resid_step: i32) -> Vec<i32> {
    let k = (resid_step - 1) / 2;
    let mut v: Vec<i32> = [k / 4, k / 2, k].iter().map(|&s| s.max(1)).collect();
    v.dedup();
    v
}

/// Encodes one key-frame interval. In the hybrid and best modes the per-frame choice is greedy, and
/// a greedy choice can cost more later (a delta or predicted frame's reconstruction is a noisier
/// base for the next octree frame), so the interval is also coded by the single coders it must never
/// lose to (hybrid: octree-only and delta-only; best: octree-only) and the smallest is kept.
fn encode_interval(
    ctx: &Ctx<'_>,
    frames: &[Vec<[i32; 3]>],
    backend: &mut dyn Backend,
    tick: &(dyn Fn() + Sync),
) -> Vec<CodedFrame> {
    let size = |c: &Vec<CodedFrame>| c.iter().map(|f| f.payload.len() + 6).sum::<usize>();
    // The greedy mode first, then the single-coder passes it must never lose to.
    let modes: &[Mode] = match ctx.opts.mode {
        Mode::Hybrid => &[Mode::Hybrid, Mode::Octree, Mode::Delta],
        Mode::Best => &[Mode::Best, Mode::Octree],
        m @ (Mode::Octree | Mode::Delta) => {
            return encode_interval_mode(ctx, m, frames, backend, tick);
        }
    };
    if frames.len() < 2 {
        return encode_interval_mode(ctx, modes[0], frames, backend, tick);
    }
    let noop = || {};
    let candidates: Vec<Vec<CodedFrame>> = if backend.name() == "cpu" {
        let (times, coded): (Vec<StageTimes>, Vec<Vec<CodedFrame>>) = modes
            .par_iter()
            .enumerate()
            .map(|(i, &m)| {
                let mut b = CpuBackend::default();
                let t: &(dyn Fn() + Sync) = if i == 0 { tick } else { &noop };
                let c = encode_interval_mode(ctx, m, frames, &mut b, t);
                (b.times(), c)
            })
            .unzip();
        for t in times {
            backend.add_times(t);
        }
        coded
    } else {
        modes
            .iter()
            .enumerate()
            .map(|(i, &m)| encode_interval_mode(ctx, m, frames, backend, if i == 0 { tick } else { &noop }))
            .collect()
    };
    candidates.into_iter().min_by_key(size).unwrap()
}

/// Codes the frames of one key-frame interval one at a time: the first is a key frame, the others
/// inter frames predicted from the coder's own reconstruction.
struct IntervalCoder {
    mode: Mode,
    models: Models,
    prev: Option<Vec<[i32; 3]>>,
    prev2: Option<Vec<[i32; 3]>>,
    /// Keep each frame's reconstruction in its [`CodedFrame`].
    keep: bool,
    /// Per predictive candidate (predictor + 4 x field level), its bytes in the last frame (0: not
    /// tried yet), for its [`LaneHint`] (which decides the work, not the bytes).
    cand_len: [usize; 16],
    /// Frames to go before the sign-context trial runs again (it runs on every frame while it
    /// comes close to paying, else on every [`SIGN_PROBE`]th).
    sign_wait: u32,
}

impl IntervalCoder {
    fn new(mode: Mode, keep: bool) -> Self {
        IntervalCoder {
            mode,
            models: Models::default(),
            prev: None,
            prev2: None,
            keep,
            cand_len: [0; 16],
            sign_wait: 0,
        }
    }

    fn code(&mut self, ctx: &Ctx<'_>, orig: &[[i32; 3]], backend: &mut dyn Backend) -> CodedFrame {
        let step = ctx.lattice.intra_step();
        let frame = match self.prev.as_ref() {
            None => {
                let idx = intra_quantize(orig, step);
                // Every key-frame predictor (they give the same reconstruction); the smallest kept.
                let (payload, rec, models, twins) = (0..INTRA_PREDICTORS)
                    .map(|predictor| {
                        let mut enc = RangeEncoder::new();
                        let mut models = self.models.intra.clone();
                        let e = IntraEnc { indices: &idx, orig, predictor };
                        let rec = code_intra(&mut enc, ctx.adj, orig.len(), step, Some(e), &mut models)
                            .expect("encoder input in range");
                        let twins = code_twins(&mut enc, &rec, Some(orig));
                        (enc.finish_at_least(crate::container::min_key_payload(orig.len())), rec, models, twins)
                    })
                    .min_by_key(|c| c.0.len())
                    .expect("at least one predictor");
                self.models.intra = models;
                self.models.predict = PredictModels::with_twins(twins, ctx.adj);
                CodedFrame {
                    kind: FrameKind::Key,
                    // The container adds the key frame's sync prefix to its payload.
                    stats: FrameStats {
                        kind: Some(FrameKind::Key),
                        bytes: payload.len() + crate::container::KEY_PREFIX_LEN,
                        ..Default::default()
                    },
                    payload,
                    rec,
                }
            }
            Some(prev) => {
                let prev = prev.as_slice();
                backend.begin_frame(prev, orig);
                let models = &self.models;
                let prev2 = self.prev2.as_deref();
                let run_octree = |b: &mut dyn Backend| best_octree(ctx, prev, orig, &models.octree, b);
                let run_delta = |b: &mut dyn Backend| {
                    let (min, range) = delta_range(prev, orig);
                    let mask = b.delta_check(prev, orig, min, range, ctx.lattice.r2);
                    let params = DeltaParams { q: choose_depth(mask), min, range };
                    let mut m = models.delta.clone();
                    let mut enc = RangeEncoder::new();
                    let rec = code_delta(&mut enc, prev, Some((orig, params)), &mut m).expect("encoder input in range");
                    (enc.finish(), rec, m, params.q)
                };
                let cand_len = &self.cand_len;
                let try_signs = self.sign_wait == 0;
                let run_predict = || {
                    // Predictor x field level, all tried (in parallel on the CPU). The field's fit
                    // at a level is the same for every predictor: fit once per level, then code the
                    // predictors with it.
                    let ps: &[u32] = if prev2.is_some() { &[1, 2, 3] } else { &[1] };
                    let fits: Vec<Option<Vec<[f64; 3]>>> = (0..=FIELD_LEVELS)
                        .into_par_iter()
                        .map(|field| (field > 0).then(|| field_fit(prev, orig, field)))
                        .collect();
                    let code = |key: usize, signs: bool, hint: LaneHint| {
                        let (p, field) = (key as u32 % 4, key as u32 / 4);
                        let mut m = models.predict.clone();
                        let e = PredictEnc {
                            orig,
                            r2: ctx.lattice.r2,
                            predictor: p,
                            field,
                            field_fit: fits[field as usize].as_deref(),
                            signs,
                        };
                        let mut scratch = PredictScratch::default();
                        let (payload, rec) = encode_predict(prev, prev2, ctx.adj, step, e, &mut m, &mut scratch, hint);
                        (payload, rec, m, key)
                    };
                    // Which layouts to code first: from each candidate's last frame.
                    let lanes_min = crate::predict::lanes_min(prev.len());
                    let cands = (0..=FIELD_LEVELS)
                        .flat_map(|field| ps.iter().map(move |&p| (p + 4 * field) as usize))
                        .collect::<Vec<_>>()
                        .into_par_iter()
                        .map(|key| code(key, false, LaneHint::after(cand_len[key], lanes_min)))
                        .collect::<Vec<_>>();
                    // The smallest, ties to the first in (predictor, level) order; then the same
                    // with sign contexts, kept where it is SIGN_GAIN smaller (it decodes a little
                    // slower: `predict.rs`).
                    let mut lens = [0usize; 16];
                    for c in &cands {
                        lens[c.3] = c.0.len();
                    }
                    let best = cands.into_iter().min_by_key(|c| (c.0.len(), c.3 % 4, c.3 / 4)).unwrap();
                    if !try_signs {
                        return (best, lens, false);
                    }
                    let signed = code(best.3, true, LaneHint::after(best.0.len(), lanes_min));
                    let (n, b) = (signed.0.len(), best.0.len());
                    // Kept at SIGN_GAIN; tried again next frame from half that gain.
                    let promising = n * 2 * SIGN_GAIN.1 <= b * (SIGN_GAIN.0 + SIGN_GAIN.1);
                    (if n * SIGN_GAIN.1 <= b * SIGN_GAIN.0 { signed } else { best }, lens, promising)
                };
                let want_octree = matches!(self.mode, Mode::Best | Mode::Hybrid | Mode::Octree);
                let want_delta = matches!(self.mode, Mode::Best | Mode::Hybrid | Mode::Delta);
                let want_predict = self.mode == Mode::Best;
                // On the CPU the candidates run in parallel (each with its own backend); the choice
                // among them does not depend on it.
                let (octree, (delta, predict)) = if backend.name() == "cpu" {
                    let (mut b1, mut b2) = (CpuBackend::default(), CpuBackend::default());
                    let r = rayon::join(
                        || want_octree.then(|| run_octree(&mut b1)),
                        || (want_delta.then(|| run_delta(&mut b2)), want_predict.then(run_predict)),
                    );
                    backend.add_times(b1.times());
                    backend.add_times(b2.times());
                    r
                } else {
                    let o = want_octree.then(|| run_octree(backend));
                    (o, (want_delta.then(|| run_delta(backend)), want_predict.then(run_predict)))
                };
                // Every candidate's size for the next frame's hints, and when the sign trial runs
                // next.
                let predict = predict.map(|(pick, lens, promising)| {
                    for (k, &l) in lens.iter().enumerate() {
                        if l > 0 {
                            self.cand_len[k] = l;
                        }
                    }
                    self.sign_wait = match (try_signs, promising) {
                        (true, true) => 0,
                        (true, false) => SIGN_PROBE - 1,
                        (false, _) => self.sign_wait - 1,
                    };
                    pick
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
                match pick {
                    0 => {
                        let (payload, rec, m, _, _) = octree.unwrap();
                        self.models.octree = m;
                        stats.kind = Some(FrameKind::Octree);
                        stats.bytes = payload.len();
                        CodedFrame { kind: FrameKind::Octree, payload, stats, rec }
                    }
                    1 => {
                        let (payload, rec, m, _) = delta.unwrap();
                        self.models.delta = m;
                        stats.kind = Some(FrameKind::Delta);
                        stats.bytes = payload.len();
                        CodedFrame { kind: FrameKind::Delta, payload, stats, rec }
                    }
                    _ => {
                        let (payload, rec, m, p) = predict.unwrap();
                        self.models.predict = m;
                        stats.kind = Some(FrameKind::Predict);
                        stats.predictor = Some(p as u32);
                        stats.bytes = payload.len();
                        CodedFrame { kind: FrameKind::Predict, payload, stats, rec }
                    }
                }
            }
        };
        debug_assert!(frame.rec.iter().zip(orig).all(|(p, o)| crate::lattice::within(*p, *o, ctx.lattice.r2)));
        let rec = if self.keep { frame.rec.clone() } else { Vec::new() };
        let CodedFrame { kind, payload, stats, rec: r } = frame;
        self.prev2 = self.prev.replace(r);
        CodedFrame { kind, payload, stats, rec }
    }
}

/// A predictive frame with sign contexts is kept when it is at most `SIGN_GAIN.0 / SIGN_GAIN.1`
/// of the size without them.
const SIGN_GAIN: (usize, usize) = (98, 100);
/// Where the sign contexts did not pay, the trial waits this many frames (it costs a candidate's
/// coding, after the others).
const SIGN_PROBE: u32 = 8;

fn encode_interval_mode(
    ctx: &Ctx<'_>,
    mode: Mode,
    frames: &[Vec<[i32; 3]>],
    backend: &mut dyn Backend,
    tick: &(dyn Fn() + Sync),
) -> Vec<CodedFrame> {
    let mut coder = IntervalCoder::new(mode, ctx.opts.keep_reconstruction);
    frames
        .iter()
        .map(|f| {
            let c = coder.code(ctx, f, backend);
            tick();
            c
        })
        .collect()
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
