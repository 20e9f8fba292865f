//! The integer lattice every coder works on, and the integer test that carries the guarantee.
//!
//! Positions are snapped once to a fine lattice (`unit = T / 32`). From then on every coder, on
//! every device, predicts, reconstructs and checks in exact integer arithmetic, so the bitstream is
//! decided by one canonical computation. The decoder writes `f32(origin + P * unit)` (computed in
//! f64, then rounded once).
//!
//! The guarantee is carried by one integer predicate: `|P - O|^2 <= r2` in lattice units, where `O`
//! is the original snapped to the lattice. `r2` is chosen so that this implies a true Euclidean error
//! of at most `T` for the float32 value the decoder writes:
//!
//! `|out - x| <= |out - (origin + P u)| + |P - O| u + |origin + O u - x|`
//! `          <= sqrt(3)/2 ulp32 + sqrt(r2) u + sqrt(3)/2 u (1 + 1e-9) <= T`.

use crate::api::error::{Error, Result};

/// Lattice units per threshold `T`. Part of the format (through the stored `unit`).
pub const UNITS_PER_T: f64 = 32.0;
/// Largest lattice coordinate magnitude accepted, so every integer stays far from i32 overflow.
pub const MAX_COORD: i64 = 1 << 28;

/// The lattice of one encoded sequence.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Lattice {
    pub origin: [f64; 3],
    pub unit: f64,
    /// Largest allowed squared lattice distance between a reconstruction and its snapped original.
    pub r2: u32,
}

/// Half an ULP of f32 at magnitude `m`, an upper bound on the rounding error of `m as f32`.
fn f32_half_ulp(m: f64) -> f64 {
    if m <= 0.0 {
        return f64::from(f32::MIN_POSITIVE) * 0.5;
    }
    let e = m.log2().floor() as i32;
    2f64.powi(e - 24).max(f64::from(f32::MIN_POSITIVE) * 0.5) * 1.000001
}

impl Lattice {
    /// Builds the lattice for threshold `t` over data whose coordinates have magnitude at most
    /// `max_abs`, anchored at `origin`. Fails when `t` is finer than float32 can honour.
    pub fn new(t: f64, origin: [f64; 3], max_abs: f64) -> Result<Lattice> {
        if !(t.is_finite() && t > 0.0) {
            return Err(Error::InvalidThreshold(format!("max error must be a positive finite distance, got {t}")));
        }
        let unit = t / UNITS_PER_T;
        let out_mag = max_abs + t;
        let f32_err = 3f64.sqrt() * f32_half_ulp(out_mag);
        let snap_err = 3f64.sqrt() * 0.5 * unit * (1.0 + 1e-9) + out_mag * 1e-12;
        let budget = t - f32_err - snap_err;
        let r = budget / unit;
        // Coordinates lie within 2 max_abs of the origin (a frame-0 corner): keep them in range.
        let span_units = 2.0 * max_abs / unit;
        // Demand a useful budget: at least 8 lattice units of radius (a quarter of T).
        if !(r >= 8.0) || span_units >= MAX_COORD as f64 {
            let min_t = (f32_err / 0.7).max(2.0 * max_abs * UNITS_PER_T / MAX_COORD as f64 * 1.01);
            return Err(Error::ThresholdTooFine { max_error: t, magnitude: max_abs, min_max_error: min_t });
        }
        let r2 = ((r * r) * (1.0 - 1e-9)).floor() as u32;
        Ok(Lattice { origin, unit, r2 })
    }

    /// Snaps a float position to the lattice. Fails on coordinates too far from the origin.
    pub fn snap(&self, p: [f32; 3]) -> Option<[i32; 3]> {
        let mut q = [0i32; 3];
        for a in 0..3 {
            let v = ((p[a] as f64 - self.origin[a]) / self.unit).round();
            if !(v.abs() < MAX_COORD as f64) {
                return None;
            }
            q[a] = v as i32;
        }
        Some(q)
    }

    /// The float32 position the decoder writes for lattice point `q`.
    #[inline]
    pub fn to_f32(&self, q: [i32; 3]) -> [f32; 3] {
        [
            (self.origin[0] + q[0] as f64 * self.unit) as f32,
            (self.origin[1] + q[1] as f64 * self.unit) as f32,
            (self.origin[2] + q[2] as f64 * self.unit) as f32,
        ]
    }

    /// [`Lattice::to_f32`] of every point: the same values, four points at a time (a shape the
    /// compiler turns into vector instructions).
    pub fn to_f32_all(&self, q: &[[i32; 3]]) -> Vec<[f32; 3]> {
        let mut out = Vec::with_capacity(q.len());
        let o: [f64; 12] = std::array::from_fn(|i| self.origin[i % 3]);
        let mut chunks = q.chunks_exact(4);
        for c in &mut chunks {
            let mut x = [0f32; 12];
            for i in 0..12 {
                x[i] = (o[i] + c[i / 3][i % 3] as f64 * self.unit) as f32;
            }
            out.extend_from_slice(&[[x[0], x[1], x[2]], [x[3], x[4], x[5]], [x[6], x[7], x[8]], [x[9], x[10], x[11]]]);
        }
        out.extend(chunks.remainder().iter().map(|&p| self.to_f32(p)));
        out
    }

    /// Largest odd step `s` of a per-axis uniform quantizer whose worst error `3 ((s-1)/2)^2` fits
    /// `r2`: the step of key frames and residuals.
    pub fn intra_step(&self) -> i32 {
        let k = ((self.r2 as f64 / 3.0).sqrt().floor() as i64).max(0);
        // Fix up any float rounding of the square root.
        let mut k = k;
        while 3 * k * k > self.r2 as i64 {
            k -= 1;
        }
        while 3 * (k + 1) * (k + 1) <= self.r2 as i64 {
            k += 1;
        }
        (2 * k + 1) as i32
    }
}

/// The integer predicate of the guarantee: is `p` within `sqrt(r2)` lattice units of `o`?
/// Identical to `within()` in `shaders/common.wgsl`.
#[inline]
pub fn within(p: [i32; 3], o: [i32; 3], r2: u32) -> bool {
    let mut s = 0u32;
    for a in 0..3 {
        let d = p[a].wrapping_sub(o[a]);
        if d.unsigned_abs() > 32767 {
            return false;
        }
        s += (d * d) as u32;
    }
    s <= r2
}

/// Rounds `n / d` to the nearest integer, halves toward +infinity (`d > 0`).
#[inline]
pub fn round_div(n: i64, d: i64) -> i64 {
    (n + d / 2).div_euclid(d)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn to_f32_all_is_to_f32() {
        let l = Lattice::new(0.003, [1.5, -2.25, 1e3], 10.0).unwrap();
        let q: Vec<[i32; 3]> = (0..11).map(|i| [i * 977 - 5000, -i * 31, (i * i * 12345) % 99991]).collect();
        for n in 0..q.len() {
            let all = l.to_f32_all(&q[..n]);
            assert_eq!(all.len(), n);
            for (a, p) in all.iter().zip(&q) {
                assert_eq!(a.map(f32::to_bits), l.to_f32(*p).map(f32::to_bits));
            }
        }
    }

    #[test]
    fn budget_and_step() {
        let l = Lattice::new(1.0, [0.0; 3], 10.0).unwrap();
        assert!(l.r2 >= 900 && l.r2 <= 1024, "r2 = {}", l.r2);
        let s = l.intra_step();
        let k = (s - 1) / 2;
        assert!(3 * k * k <= l.r2 as i32 && 3 * (k + 1) * (k + 1) > l.r2 as i32);
    }

    #[test]
    fn refuses_thresholds_below_float_resolution() {
        assert!(matches!(Lattice::new(1e-6, [0.0; 3], 1e6), Err(Error::ThresholdTooFine { .. })));
        assert!(Lattice::new(1e-6, [0.0; 3], 1.0).is_ok());
        assert!(matches!(Lattice::new(0.0, [0.0; 3], 1.0), Err(Error::InvalidThreshold(_))));
        assert!(matches!(Lattice::new(f64::NAN, [0.0; 3], 1.0), Err(Error::InvalidThreshold(_))));
    }

    #[test]
    fn predicate_implies_float_bound() {
        // Worst case points: snapped originals at the edge of the ball.
        let t = 0.01;
        let l = Lattice::new(t, [100.0, -3.0, 7.5], 120.0).unwrap();
        let x = [101.234_57f32, -2.999_9, 7.777_7];
        let o = l.snap(x).unwrap();
        let r = (l.r2 as f64).sqrt() as i32;
        for p in [[o[0] + r, o[1], o[2]], [o[0], o[1] - r, o[2]]] {
            assert!(within(p, o, l.r2));
            let out = l.to_f32(p);
            let d: f64 = (0..3).map(|a| (out[a] as f64 - x[a] as f64).powi(2)).sum::<f64>().sqrt();
            assert!(d <= t, "{d} > {t}");
        }
    }
}
