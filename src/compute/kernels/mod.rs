//! CPU twins of the WGSL compute kernels in `shaders/`.
//!
//! Each file here has a shader of the same name and loops the way the shader does, so the two read
//! side by side. Every quantity is an exact integer, so the GPU and the CPU produce identical values
//! and the bitstream never depends on the device (`tests/gpu_parity.rs` checks it kernel by kernel).

pub mod delta_check;
pub mod fit_accumulate;
pub mod octree_check;

/// One octree cell of the level being processed: its cube and its vertices `order[start..start+len]`.
/// Keep in sync with `struct Cell` in `shaders/common.wgsl`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
#[cfg_attr(feature = "gpu", derive(bytemuck::Pod, bytemuck::Zeroable))]
#[repr(C)]
pub struct CellGeom {
    /// Lattice coordinates of the cube's minimum corner.
    pub origin: [i32; 3],
    /// log2 of the cube's edge in lattice units.
    pub h: u32,
    pub start: u32,
    pub len: u32,
    pub _pad: [u32; 2],
}

/// Fixed-point bits of a vertex's local coordinate in its cell. Part of the format.
pub const FRAC_BITS: u32 = 8;
pub const FRAC_ONE: i32 = 1 << FRAC_BITS;

/// Local coordinate of lattice offset `o` (0 <= o < 2^h) in 1/256ths, floor-rounded.
#[inline]
pub fn frac8(o: i32, h: u32) -> i32 {
    if h >= FRAC_BITS {
        o >> (h - FRAC_BITS)
    } else {
        o << (FRAC_BITS - h)
    }
}

/// `a + (b - a) * u / 256`, rounded, in integers. `|b - a| < 2^22` keeps it exact in i32.
#[inline]
pub fn lerp(a: i32, b: i32, u: i32) -> i32 {
    a + (((b - a) * u + (FRAC_ONE / 2)) >> FRAC_BITS)
}

/// Trilinear interpolation of the 8 corner vectors `m[k]` (k = x | y<<1 | z<<2) at local
/// coordinates `u`, one axis at a time, in exact integers.
#[inline]
pub fn trilerp(m: &[[i32; 3]; 8], u: [i32; 3]) -> [i32; 3] {
    let mut out = [0i32; 3];
    for a in 0..3 {
        let e00 = lerp(m[0][a], m[1][a], u[0]);
        let e10 = lerp(m[2][a], m[3][a], u[0]);
        let e01 = lerp(m[4][a], m[5][a], u[0]);
        let e11 = lerp(m[6][a], m[7][a], u[0]);
        let f0 = lerp(e00, e10, u[1]);
        let f1 = lerp(e01, e11, u[1]);
        out[a] = lerp(f0, f1, u[2]);
    }
    out
}

/// A cell's 8 corner vectors as its four x-edges (`j = y | z<<1`): each edge's start (the corner at
/// x = 0) and its difference (the corner at x = 1 minus it), with the three axes as lanes of four
/// (the fourth zero), so that each edge is one vector. [`CellEdges::at`] is [`trilerp`] with the
/// x-differences computed once per cell, and in vector form.
#[derive(Clone, Copy, Debug)]
pub struct CellEdges {
    lo: [[i32; 4]; 4],
    d: [[i32; 4]; 4],
}

impl CellEdges {
    /// The edges of corners `m` (every `|m[k][a]| <= 2^22`, as [`trilerp`] needs).
    #[inline]
    pub fn new(m: &[[i32; 3]; 8]) -> CellEdges {
        let mut e = CellEdges { lo: [[0; 4]; 4], d: [[0; 4]; 4] };
        for j in 0..4 {
            for a in 0..3 {
                e.lo[j][a] = m[2 * j][a];
                e.d[j][a] = m[2 * j + 1][a] - m[2 * j][a];
            }
        }
        e
    }

    /// [`trilerp`] of the corners at local coordinates `u`: the same integers.
    #[inline(always)]
    pub fn at(&self, u: [i32; 3]) -> [i32; 3] {
        let x: [[i32; 4]; 4] = std::array::from_fn(|j| lerp4(self.lo[j], self.d[j], u[0]));
        let f0 = lerp4(x[0], sub4(x[1], x[0]), u[1]);
        let f1 = lerp4(x[2], sub4(x[3], x[2]), u[1]);
        let out = lerp4(f0, sub4(f1, f0), u[2]);
        [out[0], out[1], out[2]]
    }
}

/// Whether the SSE4.1 copies of the per-vertex loops run ([`crate::coders::field::Field::motion_all`],
/// predictor 3's loop): the CPU has SSE4.1. They give the same integers as the portable ones, which
/// the unit tests check by switching them off ([`portable`]). Elsewhere than on x86-64 only the
/// portable copies exist.
#[cfg(target_arch = "x86_64")]
#[inline]
pub fn sse41() -> bool {
    #[cfg(test)]
    if portable() {
        return false;
    }
    std::arch::is_x86_feature_detected!("sse4.1")
}

#[cfg(test)]
thread_local! {
    /// Unit tests: run the portable copies even where the CPU has vector ones (SSE4.1 per-vertex
    /// loops, the triangle coder's SSE2 vertex list), on this thread ([`set_portable`]).
    static PORTABLE: std::cell::Cell<bool> = const { std::cell::Cell::new(false) };
}

/// Unit tests: whether this thread runs only the portable copies.
#[cfg(test)]
pub fn portable() -> bool {
    PORTABLE.with(|p| p.get())
}

/// Unit tests: run only the portable copies on this thread (`true`), or the fastest ones again.
#[cfg(test)]
pub fn set_portable(on: bool) {
    PORTABLE.with(|p| p.set(on));
}

#[cfg(target_arch = "x86_64")]
impl CellEdges {
    /// [`CellEdges::at`] in SSE4.1 vectors: each lerp of an edge is one 32-bit multiply over the
    /// four lanes (the fourth zero), the same integers.
    ///
    /// # Safety
    /// The CPU must have SSE4.1.
    #[target_feature(enable = "sse4.1")]
    #[inline]
    pub unsafe fn at_sse41(&self, u: [i32; 3]) -> [i32; 3] {
        use std::arch::x86_64::*;
        let half = _mm_set1_epi32(FRAC_ONE / 2);
        // a + ((d * u + 128) >> 8), lane by lane: `lerp4`.
        macro_rules! lerp {
            ($a:expr, $d:expr, $u:expr) => {
                _mm_add_epi32($a, _mm_srai_epi32::<{ FRAC_BITS as i32 }>(_mm_add_epi32(_mm_mullo_epi32($d, $u), half)))
            };
        }
        // SAFETY: each row is four i32, 16 bytes; unaligned loads and store.
        let ld = |r: &[i32; 4]| unsafe { _mm_loadu_si128(r.as_ptr().cast()) };
        let ux = _mm_set1_epi32(u[0]);
        let x: [__m128i; 4] = std::array::from_fn(|j| lerp!(ld(&self.lo[j]), ld(&self.d[j]), ux));
        let uy = _mm_set1_epi32(u[1]);
        let f0 = lerp!(x[0], _mm_sub_epi32(x[1], x[0]), uy);
        let f1 = lerp!(x[2], _mm_sub_epi32(x[3], x[2]), uy);
        let out = lerp!(f0, _mm_sub_epi32(f1, f0), _mm_set1_epi32(u[2]));
        let mut o = [0i32; 4];
        unsafe { _mm_storeu_si128(o.as_mut_ptr().cast(), out) };
        [o[0], o[1], o[2]]
    }
}

/// `lerp` with `b - a` given, lane by lane: `a + ((d * u + 128) >> 8)`, the same integers as
/// [`lerp`] (`|d| < 2^23` and `u <= 256`, so the product fits in 32 bits; written as a wrapping
/// product, which the compiler turns into vector multiplies on every x86-64).
#[inline(always)]
fn lerp4(a: [i32; 4], d: [i32; 4], u: i32) -> [i32; 4] {
    std::array::from_fn(|i| a[i] + ((d[i].wrapping_mul(u) + (FRAC_ONE / 2)) >> FRAC_BITS))
}

#[inline(always)]
fn sub4(a: [i32; 4], b: [i32; 4]) -> [i32; 4] {
    std::array::from_fn(|i| a[i] - b[i])
}

/// Local coordinates of vertex `p` in `cell`.
#[inline]
pub fn local_coords(p: [i32; 3], cell: &CellGeom) -> [i32; 3] {
    [frac8(p[0] - cell.origin[0], cell.h), frac8(p[1] - cell.origin[1], cell.h), frac8(p[2] - cell.origin[2], cell.h)]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cell_edges_are_trilerp() {
        let mut lcg = crate::test_rng::lcg(11);
        let mut rnd = move |m: i64| lcg(m as u64) as i64;
        let lim = 1i64 << 22;
        for i in 0..5000 {
            // Corners anywhere in range, or at its ends (the largest differences).
            let m: [[i32; 3]; 8] = std::array::from_fn(|_| {
                std::array::from_fn(|_| match i % 3 {
                    0 => (rnd(2 * lim + 1) - lim) as i32,
                    1 => {
                        if rnd(2) == 0 {
                            lim as i32
                        } else {
                            -lim as i32
                        }
                    }
                    _ => (rnd(21) - 10) as i32,
                })
            });
            let u: [i32; 3] =
                std::array::from_fn(|_| if rnd(4) == 0 { [0, 255][rnd(2) as usize] } else { rnd(256) as i32 });
            assert_eq!(CellEdges::new(&m).at(u), trilerp(&m, u), "corners {m:?} at {u:?}");
        }
    }
}
