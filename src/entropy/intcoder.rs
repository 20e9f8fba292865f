//! Adaptive binarisation of integers on top of the range coder.
//!
//! A value is coded as: is-zero (adaptive), sign (adaptive, in one of three contexts the caller
//! picks), then the magnitude's Elias-gamma class in unary (one adaptive context per position), then
//! its two highest mantissa bits (adaptive, by class) and the rest raw. Callers pick among several
//! [`IntModel`]s to condition on context.
//!
//! Every function takes a [`BitIo`], so the encoder and the decoder run the same code: the encoder
//! passes the value and gets it back, the decoder passes anything and gets the decoded value.

use crate::entropy::rangecoder::{BitIo, Prob};

/// Largest magnitude class; values up to `2^(MAX_CLASS+1) - 1` are representable. Part of the format.
pub const MAX_CLASS: u32 = 30;
const CLASSES: usize = MAX_CLASS as usize + 1;
/// Sign contexts per model ([`IntModel::code_in`]). Part of the format.
pub const SIGN_CONTEXTS: usize = 3;

/// Adaptive model for one stream of integers.
#[derive(Clone, Debug)]
pub struct IntModel {
    zero: Prob,
    sign: [Prob; SIGN_CONTEXTS],
    class: [Prob; CLASSES],
    mant_hi: [Prob; CLASSES],
    mant_lo: [[Prob; 2]; CLASSES],
}

impl Default for IntModel {
    fn default() -> Self {
        IntModel {
            zero: Prob::default(),
            sign: [Prob::default(); SIGN_CONTEXTS],
            class: [Prob::default(); CLASSES],
            mant_hi: [Prob::default(); CLASSES],
            mant_lo: [[Prob::default(); 2]; CLASSES],
        }
    }
}

impl IntModel {
    /// Codes an unsigned magnitude `m >= 1` (class, then mantissa). The first two classes are
    /// spelled out (most values are 1 to 3), the rest follows.
    #[inline(always)]
    fn magnitude<B: BitIo>(&mut self, io: &mut B, m: u32) -> u32 {
        if !io.bit(&mut self.class[0], m >= 2) {
            1
        } else if !io.bit(&mut self.class[1], m >= 4) {
            2 | io.bit(&mut self.mant_hi[1], m & 1 == 1) as u32
        } else {
            self.magnitude_from_2(io, m)
        }
    }

    /// [`IntModel::magnitude`] from class 2 on (both class decisions below it coded as "more").
    /// Inline in every caller: out of line, a value of 4 or more takes the range coder's state
    /// through a call. The nonzero path that calls it stays out of line, which decodes faster
    /// (docs/PERFORMANCE.md has both measurements).
    #[inline(always)]
    fn magnitude_from_2<B: BitIo>(&mut self, io: &mut B, m: u32) -> u32 {
        let c_enc = 31 - m.max(1).leading_zeros();
        let mut c = 2u32;
        while c < MAX_CLASS {
            let more = io.bit(&mut self.class[c as usize], c < c_enc);
            if !more {
                break;
            }
            c += 1;
        }
        let ci = c as usize;
        // mantissa: c bits below the leading one.
        let hi = io.bit(&mut self.mant_hi[ci], (m >> (c - 1)) & 1 == 1) as u32;
        let lo = io.bit(&mut self.mant_lo[ci][hi as usize], (m >> (c - 2)) & 1 == 1) as u32;
        let v = ((2 | hi) << 1) | lo;
        if c >= 3 {
            (v << (c - 2)) | io.bits(m, c - 2)
        } else {
            v
        }
    }

    /// Codes a signed value in `[-(2^31 - 1), 2^31 - 1]`.
    #[inline(always)]
    pub fn code<B: BitIo>(&mut self, io: &mut B, value: i32) -> i32 {
        self.code_in(io, value, 0)
    }

    /// [`IntModel::code`] with the sign in context `sign` (below [`SIGN_CONTEXTS`]; `code` uses 0).
    #[inline(always)]
    pub fn code_in<B: BitIo>(&mut self, io: &mut B, value: i32, sign: usize) -> i32 {
        // The zero flag inline (the common case in every caller), the rest out of line.
        let is_zero = io.bit(&mut self.zero, value == 0);
        if is_zero {
            return 0;
        }
        self.nonzero(io, value, sign)
    }

    #[inline(never)]
    fn nonzero<B: BitIo>(&mut self, io: &mut B, value: i32, sign: usize) -> i32 {
        self.nonzero_inline(io, value, sign)
    }

    /// [`IntModel::code_in`] with the nonzero path inline too, for a caller that is out of line
    /// itself and codes several values in a row (the coder's state stays in registers across them).
    #[inline(always)]
    pub fn code_in_inline<B: BitIo>(&mut self, io: &mut B, value: i32, sign: usize) -> i32 {
        if io.bit(&mut self.zero, value == 0) {
            return 0;
        }
        self.nonzero_inline(io, value, sign)
    }

    #[inline(always)]
    fn nonzero_inline<B: BitIo>(&mut self, io: &mut B, value: i32, sign: usize) -> i32 {
        let neg = io.bit(&mut self.sign[sign], value < 0);
        let mag = self.magnitude(io, value.unsigned_abs()) as i64;
        (if neg { -mag } else { mag }) as i32
    }

    /// Encoder: the cost in 1/256 bits of coding `value` with the sign in context `sign`, with the
    /// model as it is now (no update).
    pub fn cost_in(&self, value: i32, sign: usize) -> u32 {
        let mut c = self.zero.cost(value == 0);
        if value == 0 {
            return c;
        }
        c += self.sign[sign].cost(value < 0);
        let m = value.unsigned_abs();
        let class = 31 - m.leading_zeros();
        for i in 0..class.min(MAX_CLASS) {
            c += self.class[i as usize].cost(true);
        }
        if class < MAX_CLASS {
            c += self.class[class as usize].cost(false);
        }
        if class >= 1 {
            let ci = class as usize;
            let hi = (m >> (class - 1)) & 1;
            c += self.mant_hi[ci].cost(hi == 1);
            if class >= 2 {
                c += self.mant_lo[ci][hi as usize].cost((m >> (class - 2)) & 1 == 1);
                c += 256 * (class - 2);
            }
        }
        c
    }

    /// Codes an unsigned value in `[0, 2^31 - 2]`.
    pub fn code_unsigned<B: BitIo>(&mut self, io: &mut B, value: u32) -> u32 {
        self.magnitude(io, value.wrapping_add(1)).wrapping_sub(1)
    }
}

/// An adaptive model over symbols of `bits` bits, coded most significant bit first with one context
/// per tree node for the top `MODELLED` bits, and raw bits below.
#[derive(Clone, Debug)]
pub struct BitTree {
    bits: u32,
    nodes: Vec<Prob>,
}

impl BitTree {
    /// Bits modelled adaptively at most; lower bits are raw. Part of the format.
    pub const MODELLED: u32 = 10;

    pub fn new(bits: u32) -> Self {
        let m = bits.min(Self::MODELLED);
        BitTree { bits, nodes: vec![Prob::default(); 1 << m] }
    }

    pub fn code<B: BitIo>(&mut self, io: &mut B, value: u32) -> u32 {
        let m = self.bits.min(Self::MODELLED);
        let raw = self.bits - m;
        let top = value >> raw;
        let mut node = 1usize;
        for i in (0..m).rev() {
            let b = io.bit(&mut self.nodes[node], (top >> i) & 1 == 1);
            node = (node << 1) | b as usize;
        }
        let top = (node - (1 << m)) as u32;
        if raw > 0 {
            let low = io.bits(value, raw);
            (top << raw) | low
        } else {
            top
        }
    }
}

/// [`BitTree`] of a fixed `BITS` (1 to 5, so every bit modelled), with its nodes inline and its
/// loop unrolled: the same decisions, so the same stream as `BitTree::new(BITS)`. For the triangle
/// coder's small indices, coded a few times a triangle.
#[derive(Clone, Debug)]
pub struct SmallTree<const BITS: usize> {
    nodes: [Prob; 32],
}

impl<const BITS: usize> Default for SmallTree<BITS> {
    fn default() -> Self {
        const { assert!(BITS >= 1 && BITS <= 5) };
        SmallTree { nodes: [Prob::default(); 32] }
    }
}

impl<const BITS: usize> SmallTree<BITS> {
    #[inline(always)]
    pub fn code<B: BitIo>(&mut self, io: &mut B, value: u32) -> u32 {
        // Nodes numbered from 1, as BitTree's.
        let mut node = 1usize;
        for i in (0..BITS).rev() {
            let p = &mut self.nodes[node & 31];
            let b = io.bit(p, (value >> i) & 1 == 1);
            node = (node << 1) | b as usize;
        }
        (node - (1 << BITS)) as u32
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::entropy::rangecoder::{RangeDecoder, RangeEncoder};

    #[test]
    fn integers_round_trip() {
        let values: Vec<i32> = [0, 1, -1, 2, -2, 3, 7, -8, 100, -1000, 65535, -65536, 1 << 20]
            .into_iter()
            .chain([i32::MAX, -i32::MAX, (1 << 30) + 12345])
            .chain((0..2000).map(|i| ((i * 7919) % 201) - 100))
            .collect();
        let mut m = [IntModel::default(), IntModel::default()];
        let mut enc = RangeEncoder::new();
        for (i, &v) in values.iter().enumerate() {
            m[i % 2].code(&mut enc, v);
            m[1].code_unsigned(&mut enc, v.unsigned_abs().min((1 << 31) - 2));
        }
        let bytes = enc.finish();
        let mut m = [IntModel::default(), IntModel::default()];
        let mut dec = RangeDecoder::new(&bytes);
        for (i, &v) in values.iter().enumerate() {
            assert_eq!(m[i % 2].code(&mut dec, 0), v);
            assert_eq!(m[1].code_unsigned(&mut dec, 0), v.unsigned_abs().min((1 << 31) - 2));
        }
    }

    #[test]
    fn cost_matches_the_coded_size() {
        // Coding many values whose cost the model predicts: the stream is as long as the costs say.
        let values: Vec<i32> = (0..5000).map(|i| [0, 0, 0, 1, -1, 0, 2, 0, -5, 0, 0, 37][i % 12]).collect();
        let mut m = IntModel::default();
        let mut enc = RangeEncoder::new();
        let mut predicted = 0u64;
        for &v in &values {
            predicted += m.cost_in(v, 0) as u64;
            m.code(&mut enc, v);
        }
        let bytes = enc.finish().len() as f64;
        let predicted = predicted as f64 / 256.0 / 8.0;
        assert!((bytes - predicted).abs() < 0.01 * predicted + 8.0, "{bytes} bytes, {predicted} predicted");
    }

    #[test]
    fn small_tree_codes_as_bit_tree() {
        fn check<const B: usize>() {
            let vals: Vec<u32> = (0..700u32).map(|i| i.wrapping_mul(2654435761) >> (32 - B)).collect();
            let (mut a, mut b) = (BitTree::new(B as u32), SmallTree::<B>::default());
            let (mut ea, mut eb) = (RangeEncoder::new(), RangeEncoder::new());
            for &v in &vals {
                a.code(&mut ea, v);
                b.code(&mut eb, v);
            }
            let bytes = ea.finish();
            assert_eq!(bytes, eb.finish(), "{B} bits");
            let mut t = SmallTree::<B>::default();
            let mut dec = RangeDecoder::new(&bytes);
            for &v in &vals {
                assert_eq!(t.code(&mut dec, 0), v);
            }
        }
        check::<1>();
        check::<3>();
        check::<5>();
    }

    #[test]
    fn bit_tree_round_trip() {
        for bits in [0u32, 1, 3, 10, 14, 20] {
            let mask = ((1u64 << bits) - 1) as u32;
            let vals: Vec<u32> = (0..500u32).map(|i| i.wrapping_mul(2654435761) & mask).collect();
            let mut t = BitTree::new(bits);
            let mut enc = RangeEncoder::new();
            for &v in &vals {
                t.code(&mut enc, v);
            }
            let bytes = enc.finish();
            let mut t = BitTree::new(bits);
            let mut dec = RangeDecoder::new(&bytes);
            for &v in &vals {
                assert_eq!(t.code(&mut dec, 0), v);
            }
        }
    }
}
