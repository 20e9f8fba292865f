//! Probe for a format change: how fast the residual binarisation decodes, the format's
//! [`IntModel`] (zero flag, sign, Elias-gamma class in unary, two modelled mantissa bits, raw bits)
//! against a 16-symbol adaptive bit tree (0, ±1 … ±7, escape to an `IntModel`: four decisions a
//! residual and no branch but the escape's), three range coders decoded side by side as a
//! predictive frame's three lanes are. Residuals are drawn from two-sided geometric distributions
//! (`P(k) ∝ θ^|k|`) of 2.5 to 4.3 bits a residual (fox-walk at 0.05 % spends 10.7 bits a
//! vertex-frame over its whole file, under 3.6 a coordinate). Each row checks that both decode to
//! what was coded, and gives bits per residual and the best of 30 decodes per vertex.
//!
//! ```sh
//! cargo build --release --example binarisation && target/release/examples/binarisation
//! ```
//!
//! Not part of the format: the tree here is the candidate, with one context per node and none of
//! the format's residual and sign contexts.

use hymesh::internals::{BitIo, IntModel, Prob, RangeDecoder, RangeEncoder};
use std::time::Instant;

/// A 16-symbol bit tree over small residuals, escaping to an [`IntModel`] beyond ±7.
#[derive(Clone, Default)]
struct Tree {
    nodes: [Prob; 16],
    escape: IntModel,
}

/// Symbol `s` (below 15) as a residual.
const VALUE: [i32; 15] = [0, 1, -1, 2, -2, 3, -3, 4, -4, 5, -5, 6, -6, 7, -7];

impl Tree {
    #[inline(always)]
    fn code<B: BitIo>(&mut self, io: &mut B, value: i32) -> i32 {
        let sym = match value.unsigned_abs() {
            0 => 0,
            m @ 1..=7 => 2 * m as usize - (value > 0) as usize,
            _ => 15,
        };
        let mut node = 1usize;
        for k in (0..4).rev() {
            node = 2 * node + io.bit(&mut self.nodes[node], (sym >> k) & 1 == 1) as usize;
        }
        let s = node - 16;
        if s < 15 {
            return VALUE[s];
        }
        let e = self.escape.code(io, if value > 0 { value - 7 } else { value + 7 });
        if e > 0 {
            e + 7
        } else {
            e - 7
        }
    }
}

fn uniform(rnd: &mut u64) -> f64 {
    *rnd = rnd.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
    ((*rnd >> 11) as f64 + 0.5) / (1u64 << 53) as f64
}

/// A two-sided geometric residual: `P(k) ∝ θ^|k|`.
fn sample(rnd: &mut u64, theta: f64) -> i32 {
    if uniform(rnd) < (1.0 - theta) / (1.0 + theta) {
        return 0;
    }
    let k = 1 + (uniform(rnd).ln() / theta.ln()).floor() as i32;
    if uniform(rnd) < 0.5 {
        k
    } else {
        -k
    }
}

#[inline(never)]
fn decode_int(bytes: &[Vec<u8>; 3], n: usize) -> i64 {
    let mut d = bytes.each_ref().map(|b| RangeDecoder::new(b));
    let mut m: [IntModel; 3] = Default::default();
    let mut sum = 0i64;
    for _ in 0..n {
        let ([d0, d1, d2], [m0, m1, m2]) = (&mut d, &mut m);
        sum += m0.code_in_inline(d0, 0, 0) as i64
            + m1.code_in_inline(d1, 0, 0) as i64
            + m2.code_in_inline(d2, 0, 0) as i64;
    }
    sum
}

#[inline(never)]
fn decode_tree(bytes: &[Vec<u8>; 3], n: usize) -> i64 {
    let mut d = bytes.each_ref().map(|b| RangeDecoder::new(b));
    let mut m: [Tree; 3] = Default::default();
    let mut sum = 0i64;
    for _ in 0..n {
        let ([d0, d1, d2], [m0, m1, m2]) = (&mut d, &mut m);
        sum += m0.code(d0, 0) as i64 + m1.code(d1, 0) as i64 + m2.code(d2, 0) as i64;
    }
    sum
}

fn main() {
    let n = 100_000;
    println!("{n} vertices, three residuals each, three lanes; best of 30 decodes");
    for theta in [0.4, 0.55, 0.65, 0.75] {
        let mut rnd = 9u64;
        let vals: Vec<[i32; 3]> = (0..n).map(|_| std::array::from_fn(|_| sample(&mut rnd, theta))).collect();
        let want: i64 = vals.iter().flatten().map(|&x| x as i64).sum();
        let mut ei: [RangeEncoder; 3] = std::array::from_fn(|_| RangeEncoder::new());
        let mut et: [RangeEncoder; 3] = std::array::from_fn(|_| RangeEncoder::new());
        let mut mi: [IntModel; 3] = Default::default();
        let mut mt: [Tree; 3] = Default::default();
        for v in &vals {
            for a in 0..3 {
                mi[a].code_in(&mut ei[a], v[a], 0);
                mt[a].code(&mut et[a], v[a]);
            }
        }
        let (bi, bt) = (ei.map(|e| e.finish()), et.map(|e| e.finish()));
        let (mut ti, mut tt) = (f64::INFINITY, f64::INFINITY);
        for _ in 0..30 {
            let t = Instant::now();
            let si = decode_int(&bi, n);
            ti = ti.min(t.elapsed().as_secs_f64());
            let t = Instant::now();
            let st = decode_tree(&bt, n);
            tt = tt.min(t.elapsed().as_secs_f64());
            assert!(si == want && st == want, "a decode differs from what was coded");
        }
        let share = |f: fn(i32) -> bool| vals.iter().flatten().filter(|&&x| f(x)).count() as f64 / (3 * n) as f64;
        let bits = |b: &[Vec<u8>; 3]| b.iter().map(Vec::len).sum::<usize>() as f64 * 8.0 / (3 * n) as f64;
        println!(
            "theta {theta:.2}: zero {:.2}, beyond ±7 {:.3}; IntModel {:.2} bits a residual, {:.1} ns a vertex; tree {:.2} bits, {:.1} ns ({:+.0} %)",
            share(|x| x == 0),
            share(|x| x.abs() > 7),
            bits(&bi),
            ti * 1e9 / n as f64,
            bits(&bt),
            tt * 1e9 / n as f64,
            (tt / ti - 1.0) * 100.0
        );
    }
}
