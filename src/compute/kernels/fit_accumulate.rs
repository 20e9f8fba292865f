//! CPU twin of `shaders/fit_accumulate.wgsl`: the normal equations of each cell's least-squares fit.
//!
//! For the vertices of a cell, with trilinear weights `w_k` (16-bit fixed point) and displacements
//! `d = O - P_prev` (lattice units, clamped to 16 bits), accumulates exactly
//! `A[j][k] = sum w_j w_k` (upper triangle), `b[k][a] = sum w_k d_a`, `sum d_a` and the count.
//! Integer sums are order-independent, so every device gets the same numbers.

use super::{local_coords, CellGeom, FRAC_ONE};

/// Number of accumulated values per cell: 36 (A, upper triangle) + 24 (b) + 3 (sum d) + 1 (count).
pub const SUMS: usize = 64;
/// Largest displacement magnitude used by the fit (larger ones are clamped).
pub const D_CLAMP: i32 = 32767;

/// Index of `A[j][k]` (j <= k) in the sums.
#[inline]
pub fn a_index(j: usize, k: usize) -> usize {
    debug_assert!(j <= k && k < 8);
    j * 8 - j * (j + 1) / 2 + k
}

/// The 8 trilinear weights of local coordinates `u`, scaled to `[0, 65535]`.
#[inline]
pub fn weights16(u: [i32; 3]) -> [u32; 8] {
    let mut w = [0u32; 8];
    for (k, wk) in w.iter_mut().enumerate() {
        let mut p = 1u32;
        for (a, &ua) in u.iter().enumerate() {
            let f = if (k >> a) & 1 == 1 { ua } else { FRAC_ONE - ua };
            p *= f as u32;
        }
        *wk = (p >> 8).min(65535);
    }
    w
}

/// Value `t` (0..64) of one vertex's contribution, as the shader computes it: a signed 64-bit term.
#[inline]
pub fn term(t: usize, w: &[u32; 8], d: [i32; 3]) -> i64 {
    if t < 36 {
        // Row-major upper triangle.
        let mut idx = t;
        let mut j = 0;
        while idx >= 8 - j {
            idx -= 8 - j;
            j += 1;
        }
        let k = j + idx;
        (w[j] as u64 * w[k] as u64) as i64
    } else if t < 60 {
        let k = (t - 36) / 3;
        let a = (t - 36) % 3;
        w[k] as i64 * d[a] as i64
    } else if t < 63 {
        d[t - 60] as i64
    } else {
        1
    }
}

/// Accumulates the sums of one cell (`fit_accumulate` in the shader, one workgroup per chunk).
pub fn fit_accumulate(cell: &CellGeom, order: &[u32], prev: &[[i32; 3]], orig: &[[i32; 3]]) -> [i64; SUMS] {
    let mut sums = [0i64; SUMS];
    for &vi in &order[cell.start as usize..(cell.start + cell.len) as usize] {
        let p = prev[vi as usize];
        let o = orig[vi as usize];
        let u = local_coords(p, cell);
        let w = weights16(u);
        let d = [
            (o[0] - p[0]).clamp(-D_CLAMP, D_CLAMP),
            (o[1] - p[1]).clamp(-D_CLAMP, D_CLAMP),
            (o[2] - p[2]).clamp(-D_CLAMP, D_CLAMP),
        ];
        // `term(t, ..)` for every t, in its order: the upper triangle row by row, then `b`, `d`, 1.
        let mut t = 0;
        for j in 0..8 {
            for k in j..8 {
                sums[t] = sums[t].wrapping_add((w[j] as u64 * w[k] as u64) as i64);
                t += 1;
            }
        }
        for k in 0..8 {
            for a in 0..3 {
                sums[36 + 3 * k + a] = sums[36 + 3 * k + a].wrapping_add(w[k] as i64 * d[a] as i64);
            }
        }
        for a in 0..3 {
            sums[60 + a] = sums[60 + a].wrapping_add(d[a] as i64);
        }
        sums[63] = sums[63].wrapping_add(1);
    }
    sums
}

/// Solves the regularised normal equations of one cell for its 8 corner vectors (lattice units).
///
/// This runs on the CPU for both paths (f64, a fixed sequence of operations), so it is canonical:
/// `(A + l I) m = b + l t`, with `t` the mean displacement and `l = 1e-3 trace(A) / 8`, pulls the
/// directions the vertices do not constrain (fewer than 8, coplanar) toward the mean translation.
pub fn solve(sums: &[i64; SUMS]) -> [[f64; 3]; 8] {
    let n = sums[63];
    if n <= 0 {
        return [[0.0; 3]; 8];
    }
    let s2 = 65536.0f64 * 65536.0;
    let mut a = [[0f64; 8]; 8];
    for j in 0..8 {
        for k in j..8 {
            let v = sums[a_index(j, k)] as f64 / s2;
            a[j][k] = v;
            a[k][j] = v;
        }
    }
    let t = [sums[60] as f64 / n as f64, sums[61] as f64 / n as f64, sums[62] as f64 / n as f64];
    let trace: f64 = (0..8).map(|i| a[i][i]).sum();
    let lambda = 1e-3 * trace / 8.0 + 1e-12;
    let mut rhs = [[0f64; 3]; 8];
    for k in 0..8 {
        a[k][k] += lambda;
        for ax in 0..3 {
            rhs[k][ax] = sums[36 + k * 3 + ax] as f64 / 65536.0 + lambda * t[ax];
        }
    }
    // Cholesky A = L L^T.
    let mut l = [[0f64; 8]; 8];
    for i in 0..8 {
        for j in 0..=i {
            let mut s = a[i][j];
            for k in 0..j {
                s -= l[i][k] * l[j][k];
            }
            if i == j {
                if s <= 0.0 {
                    // Numerically singular despite regularisation: fall back to the translation.
                    return [t; 8];
                }
                l[i][i] = s.sqrt();
            } else {
                l[i][j] = s / l[j][j];
            }
        }
    }
    let mut m = [[0f64; 3]; 8];
    for ax in 0..3 {
        let mut y = [0f64; 8];
        for i in 0..8 {
            let mut s = rhs[i][ax];
            for k in 0..i {
                s -= l[i][k] * y[k];
            }
            y[i] = s / l[i][i];
        }
        for i in (0..8).rev() {
            let mut s = y[i];
            for k in i + 1..8 {
                s -= l[k][i] * m[k][ax];
            }
            m[i][ax] = s / l[i][i];
        }
    }
    m
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_index_is_dense() {
        let mut seen = [false; 36];
        for j in 0..8 {
            for k in j..8 {
                assert!(!seen[a_index(j, k)]);
                seen[a_index(j, k)] = true;
                let w: [u32; 8] = std::array::from_fn(|i| i as u32 + 1);
                assert_eq!(term(a_index(j, k), &w, [0; 3]), ((j + 1) * (k + 1)) as i64);
            }
        }
    }

    #[test]
    fn sums_are_the_terms() {
        // Random vertices in a cell, displacements past the clamp included.
        let cell = CellGeom { origin: [-100, 40, 7], h: 9, start: 3, len: 40, _pad: [0; 2] };
        let mut lcg = crate::test_rng::lcg(3);
        let mut rnd = move |m: u64| lcg(m) as i32;
        let prev: Vec<[i32; 3]> = (0..50).map(|_| [0, 1, 2].map(|a| cell.origin[a] + rnd(512))).collect();
        let orig: Vec<[i32; 3]> = prev.iter().map(|p| p.map(|x| x + rnd(80_000) - 40_000)).collect();
        let order: Vec<u32> = (0..50).rev().collect();
        let mut want = [0i64; SUMS];
        for &vi in &order[3..43] {
            let (p, o) = (prev[vi as usize], orig[vi as usize]);
            let w = weights16(local_coords(p, &cell));
            let d = [0, 1, 2].map(|a| (o[a] - p[a]).clamp(-D_CLAMP, D_CLAMP));
            for (t, s) in want.iter_mut().enumerate() {
                *s = s.wrapping_add(term(t, &w, d));
            }
        }
        assert_eq!(fit_accumulate(&cell, &order, &prev, &orig), want);
    }

    #[test]
    fn recovers_an_affine_motion() {
        // Vertices on a 5^3 grid in a cell of edge 256; motion d = (x/4, -y/8, 3) is trilinear.
        let cell = CellGeom { origin: [0; 3], h: 8, start: 0, len: 125, _pad: [0; 2] };
        let mut prev = vec![];
        let mut orig = vec![];
        for x in 0..5 {
            for y in 0..5 {
                for z in 0..5 {
                    let p = [x * 63, y * 63, z * 63];
                    prev.push(p);
                    orig.push([p[0] + p[0] / 4, p[1] - p[1] / 8, p[2] + 3]);
                }
            }
        }
        let order: Vec<u32> = (0..125).collect();
        let m = solve(&fit_accumulate(&cell, &order, &prev, &orig));
        // corner 1 = (+x): motion x/4 at x=256 -> 64
        assert!((m[1][0] - 64.0).abs() < 1.0, "{:?}", m[1]);
        assert!((m[2][1] + 32.0).abs() < 1.0, "{:?}", m[2]);
        assert!((m[7][2] - 3.0).abs() < 0.5, "{:?}", m[7]);
    }

    #[test]
    fn single_vertex_gives_its_translation() {
        let cell = CellGeom { origin: [0; 3], h: 4, start: 0, len: 1, _pad: [0; 2] };
        let m = solve(&fit_accumulate(&cell, &[0], &[[3, 5, 7]], &[[13, -5, 7]]));
        for c in m {
            assert!((c[0] - 10.0).abs() < 1e-6 && (c[1] + 10.0).abs() < 1e-6 && c[2].abs() < 1e-6);
        }
    }
}
