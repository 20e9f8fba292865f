//! CPU twin of `shaders/octree_check.wgsl`: the per-vertex check of the octree coder.
//!
//! Each vertex of a cell is predicted from its cell's quantized corner vectors by exact integer
//! trilinear interpolation at its position in the reconstructed previous frame; the prediction is
//! tested against the guarantee's integer predicate. A cell fails if any of its vertices fails.

use super::{local_coords, trilerp, CellGeom};
use crate::mesh::lattice::within;

/// Predicts every vertex of `cell` into `pred[start..start+len]` (in `order`'s arrangement) and
/// returns whether all of them meet the bound.
pub fn octree_check(
    cell: &CellGeom,
    vectors: &[[i32; 3]; 8],
    order: &[u32],
    prev: &[[i32; 3]],
    orig: &[[i32; 3]],
    r2: u32,
    pred: &mut [[i32; 3]],
) -> bool {
    let mut ok = true;
    let range = cell.start as usize..(cell.start + cell.len) as usize;
    for (slot, &vi) in pred[range.clone()].iter_mut().zip(&order[range]) {
        let p = prev[vi as usize];
        let m = trilerp(vectors, local_coords(p, cell));
        let q = [p[0] + m[0], p[1] + m[1], p[2] + m[2]];
        *slot = q;
        ok &= within(q, orig[vi as usize], r2);
    }
    ok
}
