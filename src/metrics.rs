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
    let mut s = ErrorStats::default();
    let mut sq = 0f64;
    let mut dev = 0f64;
    let mut n = 0usize;
    for (f, (of, df)) in original.frames.iter().zip(&decoded.frames).enumerate() {
        let mut c = [0f64; 3];
        for p in of {
            for a in 0..3 {
                c[a] += p[a] as f64;
            }
        }
        let inv = 1.0 / of.len().max(1) as f64;
        let c = c.map(|x| x * inv);
        for (v, (o, d)) in of.iter().zip(df).enumerate() {
            let e: f64 = (0..3).map(|a| (d[a] as f64 - o[a] as f64).powi(2)).sum();
            if e.sqrt() > s.max_error {
                s.max_error = e.sqrt();
                s.max_at = (f, v);
            }
            sq += e;
            dev += (0..3).map(|a| (o[a] as f64 - c[a]).powi(2)).sum::<f64>();
            n += 1;
        }
    }
    s.rms_error = (sq / n.max(1) as f64).sqrt();
    s.kg_error = if dev > 0.0 { 100.0 * (sq / dev).sqrt() } else { 0.0 };
    s
}
