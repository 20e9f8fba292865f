//! Probe for a format change: how fast the residual binarisation decodes, the format's
//! [`IntModel`] (zero flag, sign, Elias-gamma class in unary, two modelled mantissa bits, raw bits)
//! against a 16-symbol adaptive bit tree (0, ±1 … ±7, escape to an `IntModel`: four decisions a
//! residual and no branch but the escape's) and against the zero flag followed by such a tree of
//! the nonzero residuals, three range coders decoded side by side as a predictive frame's three
//! lanes are. Residuals are drawn from two-sided geometric distributions (`P(k) ∝ θ^|k|`, 2.5 to 4.3
//! bits a residual) and from magnitude histograms measured on real files ([`MEASURED`]). Each row
//! checks that every decode gives what was coded, and gives bits per residual and the best of 30
//! decodes per vertex.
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

/// The zero flag first (most residuals are zero at most thresholds), then a 16-symbol bit tree of
/// the nonzero ones (±1 … ±7, one unused, escape to an [`IntModel`] beyond).
#[derive(Clone, Default)]
struct ZeroTree {
    zero: Prob,
    tree: Tree,
}

impl ZeroTree {
    #[inline(always)]
    fn code<B: BitIo>(&mut self, io: &mut B, value: i32) -> i32 {
        if io.bit(&mut self.zero, value == 0) {
            return 0;
        }
        let sym = match value.unsigned_abs() {
            m @ 1..=7 => 2 * (m as usize - 1) + (value < 0) as usize,
            _ => 15,
        };
        let mut node = 1usize;
        for k in (0..4).rev() {
            node = 2 * node + io.bit(&mut self.tree.nodes[node], (sym >> k) & 1 == 1) as usize;
        }
        let s = node - 16;
        if s < 14 {
            let m = (s / 2 + 1) as i32;
            return if s & 1 == 1 { -m } else { m };
        }
        let e = self.tree.escape.code(io, if value > 0 { value - 7 } else { value + 7 });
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

/// A residual whose magnitude has the distribution `hist` over 0 … 14 and 15 on (the last bin's
/// magnitudes 15 + a geometric run of ratio 0.8), with a random sign.
fn sample_hist(rnd: &mut u64, hist: &[f64; 16]) -> i32 {
    let mut u = uniform(rnd) * hist.iter().sum::<f64>();
    let mut m = 15;
    for (k, &p) in hist.iter().enumerate() {
        if u < p {
            m = k as i32;
            break;
        }
        u -= p;
    }
    if m == 15 {
        m += (uniform(rnd).ln() / 0.8f64.ln()).floor() as i32;
    }
    if m > 0 && uniform(rnd) < 0.5 {
        -m
    } else {
        m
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

#[inline(never)]
fn decode_zero_tree(bytes: &[Vec<u8>; 3], n: usize) -> i64 {
    let mut d = bytes.each_ref().map(|b| RangeDecoder::new(b));
    let mut m: [ZeroTree; 3] = Default::default();
    let mut sum = 0i64;
    for _ in 0..n {
        let ([d0, d1, d2], [m0, m1, m2]) = (&mut d, &mut m);
        sum += m0.code(d0, 0) as i64 + m1.code(d1, 0) as i64 + m2.code(d2, 0) as i64;
    }
    sum
}

/// Magnitude histograms of the predictive frames' residuals (|r| = 0 … 14, 15 on), counted over
/// every inter-frame residual of `hymesh encode ... --device cpu` files at cec3cd1 by a throwaway
/// counter in the decoder's loop (not in the codec).
const MEASURED: [(&str, [f64; 16]); 4] = [
    (
        "fox-walk 0.05 %",
        [
            0.432, 0.271, 0.093, 0.055, 0.030, 0.024, 0.015, 0.014, 0.011, 0.006, 0.008, 0.006, 0.006, 0.003, 0.003,
            0.022,
        ],
    ),
    (
        "fox-walk 0.25 %",
        [0.691, 0.221, 0.051, 0.019, 0.007, 0.005, 0.003, 0.001, 0.001, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0],
    ),
    (
        "chicken 0.05 %",
        [
            0.770, 0.146, 0.027, 0.013, 0.009, 0.005, 0.004, 0.003, 0.003, 0.002, 0.002, 0.001, 0.001, 0.001, 0.001,
            0.011,
        ],
    ),
    (
        "cesium-man 0.05 %",
        [0.793, 0.166, 0.022, 0.008, 0.004, 0.002, 0.001, 0.001, 0.001, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0],
    ),
];

/// Decodes `n` vertices' residuals from three lanes; returns their sum.
type DecodeFn = fn(&[Vec<u8>; 3], usize) -> i64;

/// Codes `vals` three ways, decodes each 30 times, and prints sizes and the best times.
fn compare(label: &str, vals: &[[i32; 3]]) {
    let n = vals.len();
    let want: i64 = vals.iter().flatten().map(|&x| x as i64).sum();
    let mut enc: [[RangeEncoder; 3]; 3] = std::array::from_fn(|_| std::array::from_fn(|_| RangeEncoder::new()));
    let mut mi: [IntModel; 3] = Default::default();
    let mut mt: [Tree; 3] = Default::default();
    let mut mz: [ZeroTree; 3] = Default::default();
    for v in vals {
        for a in 0..3 {
            mi[a].code_in(&mut enc[0][a], v[a], 0);
            mt[a].code(&mut enc[1][a], v[a]);
            mz[a].code(&mut enc[2][a], v[a]);
        }
    }
    let bytes = enc.map(|e| e.map(|x| x.finish()));
    let decoders: [DecodeFn; 3] = [decode_int, decode_tree, decode_zero_tree];
    let mut best = [f64::INFINITY; 3];
    for _ in 0..30 {
        for k in 0..3 {
            let t = Instant::now();
            let sum = decoders[k](&bytes[k], n);
            best[k] = best[k].min(t.elapsed().as_secs_f64());
            assert_eq!(sum, want, "a decode differs from what was coded");
        }
    }
    let share = |f: fn(i32) -> bool| vals.iter().flatten().filter(|&&x| f(x)).count() as f64 / (3 * n) as f64;
    let bits = |b: &[Vec<u8>; 3]| b.iter().map(Vec::len).sum::<usize>() as f64 * 8.0 / (3 * n) as f64;
    let ns = |t: f64| t * 1e9 / n as f64;
    let pct = |t: f64| (t / best[0] - 1.0) * 100.0;
    println!(
        "{label}: zero {:.2}, beyond ±7 {:.3}; IntModel {:.2} bits a residual, {:.1} ns a vertex; tree {:.2} bits, \
         {:.1} ns ({:+.0} %); zero flag + tree {:.2} bits, {:.1} ns ({:+.0} %)",
        share(|x| x == 0),
        share(|x| x.abs() > 7),
        bits(&bytes[0]),
        ns(best[0]),
        bits(&bytes[1]),
        ns(best[1]),
        pct(best[1]),
        bits(&bytes[2]),
        ns(best[2]),
        pct(best[2]),
    );
}

fn main() {
    let n = 100_000;
    println!("{n} vertices, three residuals each, three lanes; best of 30 decodes");
    for theta in [0.4, 0.55, 0.65, 0.75] {
        let mut rnd = 9u64;
        let vals: Vec<[i32; 3]> = (0..n).map(|_| std::array::from_fn(|_| sample(&mut rnd, theta))).collect();
        compare(&format!("theta {theta:.2}"), &vals);
    }
    for (name, hist) in &MEASURED {
        let mut rnd = 9u64;
        let vals: Vec<[i32; 3]> = (0..n).map(|_| std::array::from_fn(|_| sample_hist(&mut rnd, hist))).collect();
        compare(name, &vals);
    }
}
