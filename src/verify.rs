//! Checking a stream: every frame's checksum and decode and, against the animation it was encoded
//! from, the error. One summary of sizes serves `encode`, `info` and `verify`.

use std::time::Instant;

use crate::animation::Animation;
use crate::container::LostRange;
use crate::decoder::Decoder;
use crate::error::{Error, Result};
use crate::metrics::ErrorAccumulator;

/// A stream's size against the raw float32 positions it stands for.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
#[non_exhaustive]
pub struct Sizes {
    /// The whole stream.
    pub bytes: usize,
    /// The compressed triangle list.
    pub triangle_bytes: usize,
    /// `12 · V · F` ÷ `bytes`.
    pub ratio: f64,
    /// `12 · V · F` ÷ the bytes other than the triangle list (the paper's definition).
    pub ratio_positions: f64,
    /// `8 · bytes` ÷ `V · F`.
    pub bits_per_vertex_frame: f64,
}

impl Sizes {
    /// The sizes of a stream of `bytes` bytes (`triangle_bytes` of them the triangle list) over
    /// `vertices` vertices and `frames` frames.
    ///
    /// ```
    /// let s = hymesh::Sizes::new(1000, 10, 12_000, 2_000);
    /// assert_eq!((s.ratio, s.ratio_positions, s.bits_per_vertex_frame), (10.0, 12.0, 9.6));
    /// ```
    pub fn new(vertices: usize, frames: usize, bytes: usize, triangle_bytes: usize) -> Sizes {
        let raw = 12.0 * vertices as f64 * frames as f64;
        Sizes {
            bytes,
            triangle_bytes,
            ratio: raw / bytes.max(1) as f64,
            ratio_positions: raw / bytes.saturating_sub(triangle_bytes).max(1) as f64,
            bits_per_vertex_frame: bytes as f64 * 8.0 / (vertices * frames).max(1) as f64,
        }
    }

    /// The sizes of the stream a decoder holds.
    pub fn of(dec: &Decoder) -> Sizes {
        Sizes::new(dec.vertex_count(), dec.frame_count(), dec.stream_len(), dec.triangle_bytes())
    }
}

/// A run of frames a damaged stream lost, for reports.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct LostFrames {
    pub first: usize,
    pub last: usize,
    pub count: usize,
    /// Why the first is lost.
    pub cause: String,
    /// Where (byte offset).
    pub offset: u64,
}

impl LostFrames {
    fn new(l: &LostRange) -> LostFrames {
        LostFrames {
            first: l.frames.start,
            last: l.frames.end - 1,
            count: l.frames.len(),
            cause: l.cause.to_string(),
            offset: l.cause.offset,
        }
    }

    /// One line: "lost frames A-B: cause".
    pub fn line(&self) -> String {
        let which = if self.count == 1 {
            format!("frame {}", self.first)
        } else {
            format!("frames {}-{}", self.first, self.last)
        };
        format!("lost {which}: {}", self.cause)
    }
}

/// What a tolerant decode found wrong: the lost frames, and damage that lost none (a damaged index,
/// bytes out of place).
#[derive(Clone, Debug, Default, PartialEq, serde::Serialize)]
pub struct DamageReport {
    pub lost_frames: Vec<LostFrames>,
    pub damage: Vec<String>,
}

impl DamageReport {
    /// The report of a decode by `dec` that lost `lost`.
    pub fn new(dec: &Decoder, lost: &[LostRange]) -> DamageReport {
        let damage =
            dec.damage().iter().filter(|d| !lost.iter().any(|l| l.cause == **d)).map(|d| d.to_string()).collect();
        DamageReport { lost_frames: lost.iter().map(LostFrames::new).collect(), damage }
    }
    /// Whether anything is wrong.
    pub fn damaged(&self) -> bool {
        !self.lost_frames.is_empty() || !self.damage.is_empty()
    }
    /// The frames lost in all.
    pub fn lost_count(&self) -> usize {
        self.lost_frames.iter().map(|l| l.count).sum()
    }
    /// One line per lost range and per other damage.
    pub fn lines(&self) -> Vec<String> {
        let mut v: Vec<String> = self.lost_frames.iter().map(LostFrames::line).collect();
        v.extend(self.damage.iter().map(|d| format!("damage (no frame lost by it): {d}")));
        v
    }
}

/// The error of the intact frames against the original.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct ErrorReport {
    pub max_error: f64,
    pub max_error_over_bound: f64,
    pub max_at_frame: usize,
    pub max_at_vertex: usize,
    pub rms_error: f64,
    pub kg_error: f64,
}

/// What [`verify`] found.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
#[non_exhaustive]
pub struct VerifyReport {
    pub frames: usize,
    pub intact_frames: usize,
    #[serde(flatten)]
    pub damage: DamageReport,
    /// Located frames whose checksum fails (a lost range's later frames are checked too).
    pub checksum_failures: Vec<usize>,
    pub damaged: bool,
    /// The stream's guaranteed bound `T`.
    pub bound: f64,
    #[serde(flatten)]
    pub sizes: Sizes,
    pub decode_seconds: f64,
    pub decode_vertex_frames_per_second: f64,
    /// Against the original, when one was given: measured on the intact frames.
    #[serde(flatten)]
    pub error: Option<ErrorReport>,
    /// Nothing damaged and the bound held.
    pub ok: bool,
}

/// Decodes every frame of `dec` (best opened with [`crate::DecodeOptions::tolerant`]), one at a
/// time, checks every checksum and, with `original`, measures the error of the intact frames.
/// Memory: one decoded frame at a time.
///
/// ```
/// # use hymesh::{Animation, Decoder, Device, EncodeOptions, Encoder, Threshold};
/// let frames = (0..4).map(|f| vec![[f as f32, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]]).collect();
/// let anim = Animation::new(vec![[0, 1, 2]], frames)?;
/// let bytes = Encoder::new(EncodeOptions::new(Threshold::Absolute(0.01)).device(Device::Cpu)).encode(&anim)?.bytes;
/// let report = hymesh::verify(&mut Decoder::new_tolerant(bytes)?, Some(&anim))?;
/// assert!(report.ok && report.error.unwrap().max_error <= 0.01);
/// # Ok::<(), hymesh::Error>(())
/// ```
pub fn verify(dec: &mut Decoder, original: Option<&Animation>) -> Result<VerifyReport> {
    let (v, f) = (dec.vertex_count(), dec.frame_count());
    if let Some(orig) = original {
        if v != orig.vertex_count() || f != orig.frame_count() {
            return Err(Error::InvalidAnimation(format!(
                "stream has {v} vertices x {f} frames, original has {} x {}",
                orig.vertex_count(),
                orig.frame_count()
            )));
        }
    }
    let mut acc = ErrorAccumulator::default();
    let mut intact = 0usize;
    let t0 = Instant::now();
    let lost = dec.for_each_keep_going(|i, p| {
        if let Some(p) = p {
            intact += 1;
            if let Some(o) = original {
                acc.add_frame(i, &o.frames[i], p);
            }
        }
        Ok(())
    })?;
    let decode_seconds = t0.elapsed().as_secs_f64();
    let checksum_failures: Vec<usize> = (0..f).filter(|&i| dec.located(i) && dec.check_frame(i).is_err()).collect();
    let damage = DamageReport::new(dec, &lost);
    let bound = dec.header().max_error;
    let error = original.map(|_| {
        let e = acc.finish();
        ErrorReport {
            max_error: e.max_error,
            max_error_over_bound: e.max_error / bound,
            max_at_frame: e.max_at.0,
            max_at_vertex: e.max_at.1,
            rms_error: e.rms_error,
            kg_error: e.kg_error,
        }
    });
    let bound_ok = error.is_none_or(|e| e.max_error <= bound);
    let damaged = damage.damaged();
    Ok(VerifyReport {
        frames: f,
        intact_frames: intact,
        ok: bound_ok && !damaged && checksum_failures.is_empty(),
        damage,
        checksum_failures,
        damaged,
        bound,
        sizes: Sizes::of(dec),
        decode_seconds,
        decode_vertex_frames_per_second: (intact * v) as f64 / decode_seconds.max(1e-12),
        error,
    })
}
