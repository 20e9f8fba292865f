//! Error measures between an original animation and its decoded version.

use crate::animation::Animation;

/// Distortion of a decoded animation against its original.
#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Serialize)]
pub struct ErrorStats {
    /// Largest Euclidean distance of any vertex in any frame.
    pub max_error: f64,
    /// Frame and vertex where it occurs.
    pub max_at: (usize, usize),
    /// Root mean square of the per-vertex Euclidean distances.
    pub rms_error: f64,
    /// Karni-Gotsman error: 100 * ||A - A'|| / ||A - E(A)||, with E(A) the per-frame centroid.
    pub kg_error: f64,
}

/// Per-frame maximum and RMS error.
pub fn frame_errors(orig: &[[f32; 3]], dec: &[[f32; 3]]) -> (f64, f64) {
    let mut mx = 0f64;
    let mut sum = 0f64;
    for (o, d) in orig.iter().zip(dec) {
        let e: f64 = (0..3).map(|a| (d[a] as f64 - o[a] as f64).powi(2)).sum();
        mx = mx.max(e);
        sum += e;
    }
    (mx.sqrt(), (sum / orig.len().max(1) as f64).sqrt())
}

/// Compares `decoded` to `original` (same shape required).
pub fn compare(original: &Animation, decoded: &Animation) -> ErrorStats {
    let mut acc = ErrorAccumulator::default();
    for (f, (of, df)) in original.frames.iter().zip(&decoded.frames).enumerate() {
        acc.add_frame(f, of, df);
    }
    acc.finish()
}

/// [`compare`] a frame at a time, for animations too long to hold decoded.
///
/// ```
/// let mut acc = hymesh::metrics::ErrorAccumulator::default();
/// acc.add_frame(0, &[[0.0, 0.0, 0.0], [1.0, 0.0, 0.0]], &[[0.0, 0.0, 0.5], [1.0, 0.0, 0.0]]);
/// let e = acc.finish();
/// assert_eq!((e.max_error, e.max_at), (0.5, (0, 0)));
/// ```
#[derive(Clone, Debug, Default)]
pub struct ErrorAccumulator {
    stats: ErrorStats,
    sq: f64,
    dev: f64,
    n: usize,
}

impl ErrorAccumulator {
    /// Adds frame `frame` (its number, for [`ErrorStats::max_at`]) of the original and the decoded.
    pub fn add_frame(&mut self, frame: usize, original: &[[f32; 3]], decoded: &[[f32; 3]]) {
        let mut c = [0f64; 3];
        for p in original {
            for a in 0..3 {
                c[a] += p[a] as f64;
            }
        }
        let inv = 1.0 / original.len().max(1) as f64;
        let c = c.map(|x| x * inv);
        for (v, (o, d)) in original.iter().zip(decoded).enumerate() {
            let e: f64 = (0..3).map(|a| (d[a] as f64 - o[a] as f64).powi(2)).sum();
            if e.sqrt() > self.stats.max_error {
                self.stats.max_error = e.sqrt();
                self.stats.max_at = (frame, v);
            }
            self.sq += e;
            self.dev += (0..3).map(|a| (o[a] as f64 - c[a]).powi(2)).sum::<f64>();
            self.n += 1;
        }
    }

    /// The measures over every frame added.
    pub fn finish(&self) -> ErrorStats {
        let mut s = self.stats;
        s.rms_error = (self.sq / self.n.max(1) as f64).sqrt();
        s.kg_error = if self.dev > 0.0 { 100.0 * (self.sq / self.dev).sqrt() } else { 0.0 };
        s
    }
}
