//! The octree motion coder of the paper's section II (Zhang & Owen's octree method).
//!
//! A cube around the reconstructed previous frame is the root cell. Every cell carries 8 corner
//! motion vectors, fit by least squares to the motion of the vertices it encloses
//! (`fit_accumulate` + [`solve`]), quantized with step `vec_step`; a vertex's motion is the exact
//! integer trilinear interpolation of its cell's vectors at its position in the previous frame. A
//! cell whose prediction misses the bound for any vertex is split into its non-empty octants and fit
//! again (`octree_check`). A leaf that still misses the bound (at the depth limit, or a single vertex)
//! codes its vertices' residuals explicitly, so the guarantee is unconditional.
//!
//! Cell membership comes from the previous reconstruction, which the decoder has, so the tree costs
//! one split bit per non-empty cell above the depth limit. Cells are coded breadth first, children in
//! octant order `x | y<<1 | z<<2`.

use crate::compute::backend::Backend;
use crate::compute::kernels::fit_accumulate::solve;
use crate::compute::kernels::{local_coords, CellEdges, CellGeom};
use crate::entropy::intcoder::IntModel;
use crate::entropy::rangecoder::{BitIo, Prob};
use crate::mesh::lattice::round_div;

/// Largest corner-vector magnitude in lattice units (keeps the integer interpolation exact).
pub const MAX_VECTOR: i32 = 1 << 22;
/// Deepest tree the format allows.
pub const MAX_DEPTH_LIMIT: u32 = 24;

/// Adaptive contexts of the octree coder, kept across the frames of a key-frame interval.
#[derive(Clone, Debug)]
pub struct OctreeModels {
    split: [Prob; 64],
    resid_flag: [Prob; 2],
    vec_step: IntModel,
    base: [IntModel; 3],
    diff: [IntModel; 3],
    resid: [IntModel; 3],
}

impl Default for OctreeModels {
    fn default() -> Self {
        OctreeModels {
            split: [Prob::default(); 64],
            resid_flag: [Prob::default(); 2],
            vec_step: IntModel::default(),
            base: Default::default(),
            diff: Default::default(),
            resid: Default::default(),
        }
    }
}

/// Encoder-side inputs of one octree frame.
pub struct OctreeEnc<'a> {
    pub orig: &'a [[i32; 3]],
    pub r2: u32,
    /// Quantization step of corner vectors, lattice units.
    pub vec_step: i32,
    pub max_depth: u32,
    /// Step of explicit residuals (the intra step: meets the bound by itself).
    pub resid_step: i32,
    pub backend: &'a mut dyn Backend,
    /// Fits already computed for this frame, by cell (shared between trials of the frame).
    pub fit_cache: &'a mut FitCache,
}

/// Least-squares fits of one frame's cells, keyed by depth and minimum corner (which determine the
/// cell's cube, hence its vertices).
pub type FitCache = std::collections::HashMap<(u32, [i32; 3]), [[f64; 3]; 8]>;

/// Shape statistics of one coded octree frame.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct OctreeStats {
    pub cells: u32,
    pub leaves: u32,
    pub residual_leaves: u32,
    pub depth: u32,
}

/// The root cube around `prev`: minimum corner and log2 edge.
pub fn root_cell(prev: &[[i32; 3]]) -> CellGeom {
    let mut lo = [i32::MAX; 3];
    let mut hi = [i32::MIN; 3];
    for p in prev {
        for a in 0..3 {
            lo[a] = lo[a].min(p[a]);
            hi[a] = hi[a].max(p[a]);
        }
    }
    let ext = (0..3).map(|a| (hi[a] as i64 - lo[a] as i64) as u64).max().unwrap_or(0);
    let h = 64 - ext.leading_zeros();
    CellGeom { origin: lo, h, start: 0, len: prev.len() as u32, _pad: [0; 2] }
}

/// Splits `cell`'s vertices (`order[start..start+len]`) into its non-empty octants, appending their
/// vertex lists to `next_order` and the child cells to `next_cells`. `octants` is scratch space.
fn split_cell(
    cell: &CellGeom,
    order: &[u32],
    prev: &[[i32; 3]],
    next_order: &mut Vec<u32>,
    next_cells: &mut Vec<CellGeom>,
    octants: &mut Vec<u8>,
) {
    let h = cell.h - 1;
    let verts = &order[cell.start as usize..(cell.start + cell.len) as usize];
    // Each vertex's octant, once (the positions are a gather from the whole frame).
    octants.clear();
    let mut count = [0u32; 8];
    for &vi in verts {
        let p = prev[vi as usize];
        let mut k = 0;
        for a in 0..3 {
            k |= ((((p[a] - cell.origin[a]) >> h) & 1) as usize) << a;
        }
        count[k] += 1;
        octants.push(k as u8);
    }
    let base = next_order.len();
    let mut offs = [0usize; 8];
    let mut acc = base;
    for k in 0..8 {
        offs[k] = acc;
        acc += count[k] as usize;
    }
    next_order.resize(acc, 0);
    let mut fill = offs;
    for (&vi, &k) in verts.iter().zip(octants.iter()) {
        next_order[fill[k as usize]] = vi;
        fill[k as usize] += 1;
    }
    for k in 0..8 {
        if count[k] > 0 {
            let mut origin = cell.origin;
            for (a, o) in origin.iter_mut().enumerate() {
                if (k >> a) & 1 == 1 {
                    *o += 1 << h;
                }
            }
            next_cells.push(CellGeom { origin, h, start: offs[k] as u32, len: count[k], _pad: [0; 2] });
        }
    }
}

/// Quantizes a fit to `step`, clamped so the interpolation stays exact.
pub fn quantize_vectors(m: &[[f64; 3]; 8], step: i32) -> [[i32; 3]; 8] {
    let lim = (MAX_VECTOR / step) as f64;
    m.map(|c| c.map(|x| (x / step as f64).round().clamp(-lim, lim) as i32))
}

/// The encoder's decision for one cell.
#[derive(Clone, Copy)]
struct Decision {
    split: bool,
    residual: bool,
    q: [[i32; 3]; 8],
}

/// Codes one octree frame; returns the reconstruction and the tree's shape.
/// Encoder: pass `enc`. Decoder: pass `None`; bad input returns an error message.
pub fn code_octree<B: BitIo>(
    io: &mut B,
    prev: &[[i32; 3]],
    mut enc: Option<OctreeEnc<'_>>,
    models: &mut OctreeModels,
) -> Result<(Vec<[i32; 3]>, OctreeStats), String> {
    let vec_step = models.vec_step.code_unsigned(io, enc.as_ref().map_or(0, |e| e.vec_step as u32 - 1)) as i64 + 1;
    if vec_step > MAX_VECTOR as i64 {
        return Err(format!("vector step {vec_step} out of range"));
    }
    let vec_step = vec_step as i32;
    let max_depth = io.bits(enc.as_ref().map_or(0, |e| e.max_depth), 5);
    if max_depth > MAX_DEPTH_LIMIT {
        return Err(format!("depth limit {max_depth} above {MAX_DEPTH_LIMIT}"));
    }
    // Residual step: coded so the decoder does not need the lattice (it is the intra step).
    let resid_step = models.vec_step.code_unsigned(io, enc.as_ref().map_or(0, |e| e.resid_step as u32 - 1)) as i64 + 1;
    if resid_step > MAX_VECTOR as i64 {
        return Err(format!("residual step {resid_step} out of range"));
    }
    let resid_step = resid_step as i32;

    let n = prev.len();
    let mut rec = vec![[0i32; 3]; n];
    let mut stats = OctreeStats::default();
    let mut cells = vec![root_cell(prev)];
    let mut order: Vec<u32> = (0..n as u32).collect();
    let mut depth = 0u32;
    let mut octants = Vec::new();
    while !cells.is_empty() {
        stats.depth = depth;
        stats.cells += cells.len() as u32;
        // Encoder: fit and check the whole level at once. The decoder reads the decisions instead.
        let decisions: Option<Vec<Decision>> = match enc.as_mut() {
            Some(e) => Some({
                let missing: Vec<CellGeom> =
                    cells.iter().filter(|c| !e.fit_cache.contains_key(&(depth, c.origin))).copied().collect();
                if !missing.is_empty() {
                    let sums = e.backend.fit_level(&missing, &order, prev, e.orig);
                    for (c, s) in missing.iter().zip(&sums) {
                        e.fit_cache.insert((depth, c.origin), solve(s));
                    }
                }
                let q: Vec<[[i32; 3]; 8]> =
                    cells.iter().map(|c| quantize_vectors(&e.fit_cache[&(depth, c.origin)], vec_step)).collect();
                let lat: Vec<[[i32; 3]; 8]> = q.iter().map(|c| c.map(|v| v.map(|x| x * vec_step))).collect();
                let ok = e.backend.check_level(&cells, &lat, &order, prev, e.orig, e.r2);
                cells
                    .iter()
                    .zip(q)
                    .zip(ok)
                    .map(|((c, q), ok)| {
                        let can_split = depth < max_depth && c.h >= 1 && c.len > 1;
                        Decision { split: !ok && can_split, residual: !ok && !can_split, q }
                    })
                    .collect()
            }),
            None => None,
        };
        const READ: Decision = Decision { split: false, residual: false, q: [[0; 3]; 8] };
        let mut next_order = Vec::new();
        let mut next_cells = Vec::new();
        for (i, cell) in cells.iter().enumerate() {
            let d = decisions.as_ref().map_or(&READ, |v| &v[i]);
            let splittable = depth < max_depth && cell.h >= 1;
            let split = splittable && {
                let ctx = (depth.min(31) as usize) * 2 + (cell.len == 1) as usize;
                io.bit(&mut models.split[ctx], d.split)
            };
            if split {
                split_cell(cell, &order, prev, &mut next_order, &mut next_cells, &mut octants);
                continue;
            }
            stats.leaves += 1;
            // Corner vectors: corner 0, then the others as differences from it.
            let mut q = [[0i32; 3]; 8];
            let lim = MAX_VECTOR / vec_step;
            for a in 0..3 {
                q[0][a] = models.base[a].code(io, d.q[0][a]);
                if q[0][a].abs() > lim {
                    return Err(format!("corner vector {} out of range", q[0][a]));
                }
            }
            for k in 1..8 {
                for a in 0..3 {
                    let v = models.diff[a].code(io, d.q[k][a].wrapping_sub(d.q[0][a])) as i64 + q[0][a] as i64;
                    if v.abs() > lim as i64 {
                        return Err(format!("corner vector {v} out of range"));
                    }
                    q[k][a] = v as i32;
                }
            }
            let m = q.map(|c| c.map(|x| x * vec_step));
            let residual = io.bit(&mut models.resid_flag[(!splittable) as usize], d.residual);
            stats.residual_leaves += residual as u32;
            let edges = CellEdges::new(&m);
            for &vi in &order[cell.start as usize..(cell.start + cell.len) as usize] {
                let p = prev[vi as usize];
                let mv = edges.at(local_coords(p, cell));
                let mut r = [p[0] + mv[0], p[1] + mv[1], p[2] + mv[2]];
                if residual {
                    for a in 0..3 {
                        let want = enc.as_ref().map_or(0, |e| {
                            round_div(e.orig[vi as usize][a] as i64 - r[a] as i64, resid_step as i64) as i32
                        });
                        let x = models.resid[a].code(io, want) as i64 * resid_step as i64 + r[a] as i64;
                        if x.abs() > 1 << 29 {
                            return Err(format!("vertex {vi}: position out of range"));
                        }
                        r[a] = x as i32;
                    }
                }
                rec[vi as usize] = r;
            }
        }
        cells = next_cells;
        order = next_order;
        depth += 1;
    }
    Ok((rec, stats))
}
