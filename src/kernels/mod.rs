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

/// Local coordinates of vertex `p` in `cell`.
#[inline]
pub fn local_coords(p: [i32; 3], cell: &CellGeom) -> [i32; 3] {
    [frac8(p[0] - cell.origin[0], cell.h), frac8(p[1] - cell.origin[1], cell.h), frac8(p[2] - cell.origin[2], cell.h)]
}
