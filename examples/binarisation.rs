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

use hymesh::internals::{BitIo, IntModel, Prob, RangeDecoder, RangeEncoder, SmallTree};
use std::time::Instant;

/// A way to code one residual (encoder: pass it; decoder: anything, the decoded one comes back).
trait Binarisation: Default {
    fn code<B: BitIo>(&mut self, io: &mut B, value: i32) -> i32;
}

/// The format's, as a predictive frame's lanes code it (sign context 0).
impl Binarisation for IntModel {
    #[inline(always)]
    fn code<B: BitIo>(&mut self, io: &mut B, value: i32) -> i32 {
        self.code_in_inline(io, value, 0)
    }
}

/// A 16-symbol bit tree (the project's [`SmallTree`] of 4 bits) whose symbol 15 escapes to an
/// [`IntModel`] of the magnitude beyond ±7.
#[derive(Default)]
struct Tree {
    nodes: SmallTree<4>,
    escape: IntModel,
}

impl Tree {
    /// Codes symbol `sym` (15: `value` beyond ±7, then its excess) and returns the decoded symbol
    /// and, for an escape, the decoded value.
    #[inline(always)]
    fn symbol<B: BitIo>(&mut self, io: &mut B, sym: usize, value: i32) -> (usize, i32) {
        let s = self.nodes.code(io, sym as u32) as usize;
        if s < 15 {
            return (s, 0);
        }
        let e = self.escape.code(io, if value > 0 { value - 7 } else { value + 7 });
        (s, if e > 0 { e + 7 } else { e - 7 })
    }
}

/// Symbol `s` (below 15) of [`Tree`] as a residual.
const VALUE: [i32; 15] = [0, 1, -1, 2, -2, 3, -3, 4, -4, 5, -5, 6, -6, 7, -7];

/// Symbols 0 … 14: 0, +1, -1, …, +7, -7.
impl Binarisation for Tree {
    #[inline(always)]
    fn code<B: BitIo>(&mut self, io: &mut B, value: i32) -> i32 {
        let sym = match value.unsigned_abs() {
            0 => 0,
            m @ 1..=7 => 2 * m as usize - (value > 0) as usize,
            _ => 15,
        };
        match self.symbol(io, sym, value) {
            (15, v) => v,
            // A lookup, not a branch on the symbol.
            (s, _) => VALUE[s],
        }
    }
}

/// The zero flag first (most residuals are zero at most thresholds), then the tree of the nonzero
/// ones: symbols 0 … 13 are +1, -1, …, +7, -7 (14 unused).
#[derive(Default)]
struct ZeroTree {
    zero: Prob,
    tree: Tree,
}

impl Binarisation for ZeroTree {
    #[inline(always)]
    fn code<B: BitIo>(&mut self, io: &mut B, value: i32) -> i32 {
        if io.bit(&mut self.zero, value == 0) {
            return 0;
        }
        let sym = match value.unsigned_abs() {
            m @ 1..=7 => 2 * (m as usize - 1) + (value < 0) as usize,
            _ => 15,
        };
        match self.tree.symbol(io, sym, value) {
            (15, v) => v,
            (s, _) => {
                let m = (s / 2 + 1) as i32;
                if s & 1 == 1 {
                    -m
                } else {
                    m
                }
            }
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

/// Codes `vals` with `M` in three lanes (axis `a` in lane `a`).
fn encode<M: Binarisation>(vals: &[[i32; 3]]) -> [Vec<u8>; 3] {
    let mut enc: [RangeEncoder; 3] = std::array::from_fn(|_| RangeEncoder::new());
    let mut m: [M; 3] = Default::default();
    for v in vals {
        for a in 0..3 {
            m[a].code(&mut enc[a], v[a]);
        }
    }
    enc.map(RangeEncoder::finish)
}

/// Decodes `n` vertices' residuals from three lanes, the three axes of a vertex in turn; returns
/// their sum.
#[inline(never)]
fn decode<M: Binarisation>(bytes: &[Vec<u8>; 3], n: usize) -> i64 {
    let mut d = bytes.each_ref().map(|b| RangeDecoder::new(b));
    let mut m: [M; 3] = Default::default();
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
    let bytes = [encode::<IntModel>(vals), encode::<Tree>(vals), encode::<ZeroTree>(vals)];
    let decoders: [DecodeFn; 3] = [decode::<IntModel>, decode::<Tree>, decode::<ZeroTree>];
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
