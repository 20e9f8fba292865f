//! CPU twin of `shaders/delta_check.wgsl`: the delta coder's per-vertex check of every candidate
//! quantization at once.
//!
//! For bit depth `q` the step of axis `a` is `max(1, ceil(range_a / 2^q))` (eq. 1-2 of the paper on
//! the lattice); a vertex fails candidate `q` if its dequantized delta misses the bound. Returns the
//! bit mask of failing candidates `q` in `0..32`.

use crate::mesh::lattice::within;

/// The step of one axis at bit depth `q`.
#[inline]
pub fn delta_step(range: u32, q: u32) -> u32 {
    let levels = 1u64 << q;
    (((range as u64) + levels - 1) >> q).max(1) as u32
}

/// Quantizes one delta component: `round((d - min) / step)`.
#[inline]
pub fn delta_quantize(d: i32, min: i32, step: u32) -> u32 {
    let off = d.wrapping_sub(min) as u32;
    (off + step / 2) / step
}

/// Bit `q` of the result is set when some vertex misses the bound at bit depth `q`.
pub fn delta_check(prev: &[[i32; 3]], orig: &[[i32; 3]], min: [i32; 3], range: [u32; 3], r2: u32) -> u32 {
    let mut fail = 0u32;
    for (p, o) in prev.iter().zip(orig) {
        for q in 0..32u32 {
            if fail & (1 << q) != 0 {
                continue;
            }
            let mut rec = [0i32; 3];
            for a in 0..3 {
                let step = delta_step(range[a], q);
                let d = o[a].wrapping_sub(p[a]);
                let x = delta_quantize(d, min[a], step);
                rec[a] = p[a].wrapping_add(min[a]).wrapping_add((x * step) as i32);
            }
            if !within(rec, *o, r2) {
                fail |= 1 << q;
            }
        }
    }
    fail
}
