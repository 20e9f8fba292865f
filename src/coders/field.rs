//! A smooth motion field for the predictive coder: vectors on a regular grid of `(m+1)^3` nodes over
//! the root cube of the previous frame (`m = 2^(level-1)` cells per axis, corners shared between
//! neighbouring cells), least-squares fit to the frame's motion and trilinearly interpolated in
//! exact integers. It carries the smooth, large-scale part of the motion (rotations, bends), so the
//! neighbour-based prediction only has to carry what is local.

use crate::coders::octree::{root_cell, MAX_VECTOR};
#[cfg(test)]
use crate::compute::kernels::trilerp;
use crate::compute::kernels::{local_coords, CellEdges, CellGeom, FRAC_ONE};
use crate::entropy::intcoder::IntModel;
use crate::entropy::rangecoder::BitIo;

/// Largest field level; part of the format (level 0: no field).
pub const MAX_LEVEL: u32 = 3;
/// Raw bits of the level in a predictive frame's header; part of the format.
pub const LEVEL_BITS: u32 = 2;

/// Adaptive contexts of the field's vectors.
#[derive(Clone, Debug, Default)]
pub struct FieldModels {
    first: [IntModel; 3],
    diff: [IntModel; 3],
}

/// A decoded motion field.
pub struct Field {
    /// log2 of cells per axis.
    l: u32,
    root: CellGeom,
    /// Node vectors in lattice units, x fastest.
    nodes: Vec<[i32; 3]>,
    /// Per cell (x fastest), its four x-edges ready for [`Field::motion`].
    cells: Vec<CellEdges>,
}

fn shape(prev: &[[i32; 3]], level: u32) -> (CellGeom, u32) {
    let root = root_cell(prev);
    (root, (level - 1).min(root.h))
}

impl Field {
    fn new(l: u32, root: CellGeom, nodes: Vec<[i32; 3]>) -> Field {
        let mut f = Field { l, root, nodes, cells: Vec::new() };
        if !f.nodes.is_empty() {
            let m = f.m();
            f.cells = (0..m * m * m).map(|c| CellEdges::new(&f.corners([c % m, (c / m) % m, c / (m * m)]))).collect();
        }
        f
    }

    fn m(&self) -> usize {
        1 << self.l
    }

    /// The 8 node vectors of cell `c`, k = x | y<<1 | z<<2.
    fn corners(&self, c: [usize; 3]) -> [[i32; 3]; 8] {
        std::array::from_fn(|k| self.nodes[self.node(c[0] + (k & 1), c[1] + ((k >> 1) & 1), c[2] + ((k >> 2) & 1))])
    }

    /// The cell of `p` and `p`'s local coordinates in it (1/256ths).
    #[inline(always)]
    fn locate(&self, p: [i32; 3]) -> ([usize; 3], [i32; 3]) {
        let ch = self.root.h - self.l;
        let mut c = [0usize; 3];
        let mut o = [0i32; 3];
        for a in 0..3 {
            let off = p[a] - self.root.origin[a];
            c[a] = ((off >> ch) as usize).min(self.m() - 1);
            o[a] = self.root.origin[a] + ((c[a] as i32) << ch);
        }
        let cell = CellGeom { origin: o, h: ch, start: 0, len: 0, _pad: [0; 2] };
        (c, local_coords(p, &cell))
    }

    #[inline]
    fn node(&self, i: usize, j: usize, k: usize) -> usize {
        let n = self.m() + 1;
        (k * n + j) * n + i
    }

    /// The field's motion at previous-frame position `p` (lattice units): [`trilerp`] of the cell's
    /// corners, computed from the cell's precomputed edges (the same integers, about half the work).
    #[inline(always)]
    pub fn motion(&self, p: [i32; 3]) -> [i32; 3] {
        let (cell, u) = self.cell_of(p);
        cell.at(u)
    }

    /// The cell of `p` and `p`'s local coordinates in it: what [`Field::motion`] interpolates.
    #[inline(always)]
    fn cell_of(&self, p: [i32; 3]) -> (&CellEdges, [i32; 3]) {
        let (c, u) = self.locate(p);
        let m = self.m();
        (&self.cells[(c[2] * m + c[1]) * m + c[0]], u)
    }

    /// [`Field::motion`] at every position of `ps`, into `out` (cleared first). The same integers
    /// on every machine; where the CPU has SSE4.1 the loop is compiled for it (the interpolation's
    /// 32-bit vector multiplies are one instruction there, about six in SSE2), chosen at run time.
    pub fn motion_all(&self, ps: &[[i32; 3]], out: &mut Vec<[i32; 3]>) {
        out.clear();
        out.reserve(ps.len());
        #[cfg(target_arch = "x86_64")]
        if crate::compute::kernels::sse41() {
            // SAFETY: the CPU has the feature the function is compiled for.
            unsafe { self.motion_all_sse41(ps, out) };
            return;
        }
        out.extend(ps.iter().map(|&p| self.motion(p)));
    }

    /// [`Field::motion_all`]'s loop compiled for SSE4.1.
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "sse4.1")]
    unsafe fn motion_all_sse41(&self, ps: &[[i32; 3]], out: &mut Vec<[i32; 3]>) {
        out.extend(ps.iter().map(|&p| {
            let (cell, u) = self.cell_of(p);
            // SAFETY: this function runs only where the CPU has SSE4.1.
            unsafe { cell.at_sse41(u) }
        }));
    }

    /// The reference form of [`Field::motion`]: [`trilerp`] of the gathered corners.
    #[cfg(test)]
    fn motion_reference(&self, p: [i32; 3]) -> [i32; 3] {
        let (c, u) = self.locate(p);
        trilerp(&self.corners(c), u)
    }
}

/// Least-squares node vectors (lattice units, f64) of a level-`level` field over `prev -> orig`,
/// regularised toward the mean motion like the octree fit. CPU only, a fixed sequence of f64
/// operations: canonical.
pub fn fit(prev: &[[i32; 3]], orig: &[[i32; 3]], level: u32) -> Vec<[f64; 3]> {
    let (root, l) = shape(prev, level);
    let probe = Field { l, root, nodes: Vec::new(), cells: Vec::new() };
    let n = probe.m() + 1;
    let g = n * n * n;
    let mut a = vec![0f64; g * g];
    let mut b = vec![[0f64; 3]; g];
    let mut mean = [0f64; 3];
    for (p, o) in prev.iter().zip(orig) {
        let (c, u) = probe.locate(*p);
        let d = [0, 1, 2].map(|x| (o[x] as f64) - (p[x] as f64));
        let mut idx = [0usize; 8];
        let mut w = [0f64; 8];
        for k in 0..8 {
            idx[k] = probe.node(c[0] + (k & 1), c[1] + ((k >> 1) & 1), c[2] + ((k >> 2) & 1));
            let mut wk = 1f64;
            for x in 0..3 {
                let f = if (k >> x) & 1 == 1 { u[x] } else { FRAC_ONE - u[x] };
                wk *= f as f64 / FRAC_ONE as f64;
            }
            w[k] = wk;
        }
        for j in 0..8 {
            for k in 0..8 {
                a[idx[j] * g + idx[k]] += w[j] * w[k];
            }
            for x in 0..3 {
                b[idx[j]][x] += w[j] * d[x];
            }
        }
        for x in 0..3 {
            mean[x] += d[x];
        }
    }
    let cnt = prev.len().max(1) as f64;
    let mean = mean.map(|m| m / cnt);
    let trace: f64 = (0..g).map(|i| a[i * g + i]).sum();
    let lambda = 1e-3 * trace / g as f64 + 1e-9;
    for i in 0..g {
        a[i * g + i] += lambda;
        for x in 0..3 {
            b[i][x] += lambda * mean[x];
        }
    }
    // Cholesky in place (lower triangle). Nodes couple only with nodes of the same cells, whose
    // indices differ by at most `n*n + n + 1`: the matrix and its factor are banded, and the loops
    // skip the entries outside the band, which are exact zeros (the same values as a dense solve).
    let bw = n * n + n + 1;
    for i in 0..g {
        let lo = i.saturating_sub(bw);
        for j in lo..=i {
            let mut s = a[i * g + j];
            for k in lo.max(j.saturating_sub(bw))..j {
                s -= a[i * g + k] * a[j * g + k];
            }
            if i == j {
                if s <= 0.0 {
                    return vec![mean; g];
                }
                a[i * g + i] = s.sqrt();
            } else {
                a[i * g + j] = s / a[j * g + j];
            }
        }
    }
    let mut m = vec![[0f64; 3]; g];
    for x in 0..3 {
        let mut y = vec![0f64; g];
        for i in 0..g {
            let mut s = b[i][x];
            for k in i.saturating_sub(bw)..i {
                s -= a[i * g + k] * y[k];
            }
            y[i] = s / a[i * g + i];
        }
        for i in (0..g).rev() {
            let mut s = y[i];
            for k in i + 1..(i + bw + 1).min(g) {
                s -= a[k * g + i] * m[k][x];
            }
            m[i][x] = s / a[i * g + i];
        }
    }
    m
}

/// Encoder-side inputs of a field: the frame's snapped originals and, where the caller has them,
/// the node vectors [`fit`] gives at the field's level (the same for every predictor, so an
/// encoder trying several predictors fits once).
#[derive(Clone, Copy)]
pub struct FieldEnc<'a> {
    pub orig: &'a [[i32; 3]],
    pub fit: Option<&'a [[f64; 3]]>,
}

/// Codes a level-`level` field (level >= 1) with vectors quantized to `step`; returns it.
/// Encoder: pass its [`FieldEnc`]. Decoder: `None`.
pub fn code_field<B: BitIo>(
    io: &mut B,
    prev: &[[i32; 3]],
    level: u32,
    step: i32,
    enc: Option<FieldEnc<'_>>,
    models: &mut FieldModels,
) -> Result<Field, String> {
    let (root, l) = shape(prev, level);
    let n = (1usize << l) + 1;
    let g = n * n * n;
    let q: Vec<[i32; 3]> = match enc {
        Some(FieldEnc { orig: o, fit: given }) => {
            let lim = (MAX_VECTOR / step) as f64;
            let fitted;
            let vectors = match given {
                Some(v) => v,
                None => {
                    fitted = fit(prev, o, level);
                    &fitted[..]
                }
            };
            assert_eq!(vectors.len(), g, "node vectors of another field level");
            vectors.iter().map(|v| v.map(|x| (x / step as f64).round().clamp(-lim, lim) as i32)).collect()
        }
        None => vec![[0; 3]; g],
    };
    let lim = (MAX_VECTOR / step) as i64;
    let mut nodes = Vec::with_capacity(g);
    let mut last = [0i64; 3];
    for (i, want) in q.iter().enumerate() {
        let mut v = [0i32; 3];
        for a in 0..3 {
            let x = if i == 0 {
                models.first[a].code(io, want[a]) as i64
            } else {
                last[a] + models.diff[a].code(io, (want[a] as i64 - last[a]) as i32) as i64
            };
            if x.abs() > lim {
                return Err(format!("field vector {x} out of range"));
            }
            last[a] = x;
            v[a] = (x * step as i64) as i32;
        }
        nodes.push(v);
    }
    Ok(Field::new(l, root, nodes))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn motion_equals_trilerp_of_the_corners() {
        let mut seed = 0x2545_f491u32;
        let mut rnd = move || {
            seed ^= seed << 13;
            seed ^= seed >> 17;
            seed ^= seed << 5;
            seed
        };
        for level in 1..=MAX_LEVEL {
            for scale in [3u32, 1 << 12, 1 << 21] {
                let prev: Vec<[i32; 3]> =
                    (0..300).map(|_| [0, 1, 2].map(|_| (rnd() % (1 << 20)) as i32 - (1 << 19))).collect();
                let (root, l) = shape(&prev, level);
                let n = (1usize << l) + 1;
                let nodes: Vec<[i32; 3]> =
                    (0..n * n * n).map(|_| [0, 1, 2].map(|_| (rnd() % (2 * scale)) as i32 - scale as i32)).collect();
                let f = Field::new(l, root, nodes);
                for p in &prev {
                    assert_eq!(f.motion(*p), f.motion_reference(*p), "level {level} scale {scale} at {p:?}");
                }
                // The batch form, in SSE4.1 where the CPU has it and portable, gives the same vectors.
                let one: Vec<[i32; 3]> = prev.iter().map(|&p| f.motion(p)).collect();
                for portable in [false, true] {
                    crate::compute::kernels::set_portable(portable);
                    let mut all = Vec::new();
                    f.motion_all(&prev, &mut all);
                    assert_eq!(all, one, "level {level} scale {scale} portable {portable}");
                }
                crate::compute::kernels::set_portable(false);
            }
        }
    }
}
