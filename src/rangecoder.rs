//! Adaptive binary range coder (the entropy coder under every stream).
//!
//! An LZMA-style carry-less range coder with 12-bit adaptive probabilities. Two small changes make it
//! cheap per frame, which matters when a frame costs a few dozen bytes:
//! - the always-zero first byte of the LZMA output is not written (the decoder assumes it), and
//! - the flush picks the value inside the final interval with the most trailing zero bytes and drops
//!   trailing zero bytes; the decoder reads past the end of its input as zeros.
//!
//! The decoder never panics and never loops on bad input: every read is bounds-checked, and running
//! past the end is counted ([`RangeDecoder::overrun`]) so callers can reject truncated payloads.
//!
//! Format constants (part of the bitstream, do not change without a version bump): `PROB_BITS = 12`,
//! `ADAPT_SHIFT = 5`, `TOP = 1 << 24`, initial probability one half.

/// Probability bits. Part of the format.
pub const PROB_BITS: u32 = 12;
const PROB_ONE: u32 = 1 << PROB_BITS;
/// Adaptation speed. Part of the format.
const ADAPT_SHIFT: u32 = 5;
const TOP: u32 = 1 << 24;

/// One adaptive binary context: the probability (out of 4096) that the next bit is 0.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Prob(u16);

impl Default for Prob {
    fn default() -> Self {
        Prob((PROB_ONE / 2) as u16)
    }
}

/// `floor(256 log2 x)` for `x >= 1`, in integers (so that encoder decisions built on it are the same
/// on every machine).
const fn log2_q8(x: u32) -> u32 {
    let ip = 31 - x.leading_zeros();
    // x normalised to [2^32, 2^33) in Q32, then one fraction bit per squaring.
    let mut m = (x as u128) << (32 - ip);
    let mut frac = 0u32;
    let mut i = 0;
    while i < 8 {
        m = (m * m) >> 32;
        frac <<= 1;
        if m >= 1 << 33 {
            m >>= 1;
            frac |= 1;
        }
        i += 1;
    }
    ip * 256 + frac
}

/// `COST[p] = 256 log2(4096 / p)`: the cost in 1/256 bits of an outcome of probability `p / 4096`.
static COST: [u16; PROB_ONE as usize + 1] = {
    let mut t = [0u16; PROB_ONE as usize + 1];
    let mut p = 1;
    while p <= PROB_ONE as usize {
        t[p] = (PROB_BITS * 256 - log2_q8(p as u32)) as u16;
        p += 1;
    }
    t[0] = u16::MAX;
    t
};

impl Prob {
    /// Encoder: the cost in 1/256 bits of coding `bit` in this context now (no update).
    #[inline]
    pub fn cost(&self, bit: bool) -> u32 {
        let p = self.0 as usize;
        COST[if bit { PROB_ONE as usize - p } else { p }] as u32
    }

    /// Adapts toward the bit just coded, given as a mask (all ones for 1), without a branch.
    #[inline(always)]
    fn update(&mut self, mask: u32) {
        let p = self.0 as u32;
        let up = p + ((PROB_ONE - p) >> ADAPT_SHIFT);
        let down = p - (p >> ADAPT_SHIFT);
        self.0 = ((up & !mask) | (down & mask)) as u16;
    }
}

/// Writes bits into a byte buffer.
#[derive(Clone, Debug)]
pub struct RangeEncoder {
    low: u64,
    range: u32,
    cache: u8,
    cache_size: u64,
    out: Vec<u8>,
    first: bool,
}

impl Default for RangeEncoder {
    fn default() -> Self {
        Self::new()
    }
}

impl RangeEncoder {
    pub fn new() -> Self {
        RangeEncoder { low: 0, range: u32::MAX, cache: 0, cache_size: 1, out: Vec::new(), first: true }
    }

    /// Out of line: it runs once per output byte, and inlined it would keep [`RangeEncoder::bit`]
    /// from being inlined into every coder.
    #[inline(never)]
    fn shift_low(&mut self) {
        if self.low < 0xFF00_0000 || self.low >= 1 << 32 {
            let carry = (self.low >> 32) as u8;
            let mut temp = self.cache;
            loop {
                let byte = temp.wrapping_add(carry);
                if self.first {
                    // The very first byte of an LZMA-style stream is always 0: not stored.
                    debug_assert_eq!(byte, 0);
                    self.first = false;
                } else {
                    self.out.push(byte);
                }
                temp = 0xFF;
                self.cache_size -= 1;
                if self.cache_size == 0 {
                    break;
                }
            }
            self.cache = ((self.low >> 24) & 0xFF) as u8;
        }
        self.cache_size += 1;
        self.low = (self.low & 0x00FF_FFFF) << 8;
    }

    /// Codes one bit with an adaptive context. Branch-free up to the renormalisation, like the
    /// decoder's (the bits an encoder codes are as unpredictable as the ones a decoder reads); one
    /// shift is always enough, as there.
    #[inline(always)]
    pub fn bit(&mut self, prob: &mut Prob, bit: bool) {
        let p = prob.0 as u32;
        let bound = (self.range >> PROB_BITS) * p;
        let mask = (bit as u32).wrapping_neg();
        self.low += (bound & mask) as u64;
        self.range = (bound & !mask) | ((self.range - bound) & mask);
        prob.update(mask);
        if self.range < TOP {
            self.range <<= 8;
            self.shift_low();
        }
        debug_assert!(self.range >= TOP);
    }

    /// Codes the low `nbits` bits of `value` with probability one half each (no context).
    pub fn bits(&mut self, value: u32, nbits: u32) {
        for i in (0..nbits).rev() {
            self.range >>= 1;
            if (value >> i) & 1 == 1 {
                self.low += self.range as u64;
            }
            while self.range < TOP {
                self.range <<= 8;
                self.shift_low();
            }
        }
    }

    /// Ends the stream and returns its bytes, at least `min_len` of them: zero bytes are appended
    /// where it is shorter, which decodes the same (a decoder reads past the end as zeros). The
    /// container's plausibility rules need it for streams that compress to almost nothing.
    pub fn finish_at_least(self, min_len: usize) -> Vec<u8> {
        let mut out = self.finish();
        if out.len() < min_len {
            out.resize(min_len, 0);
        }
        out
    }

    /// Ends the stream and returns its bytes.
    pub fn finish(mut self) -> Vec<u8> {
        // Any value in [low, low + range) decodes the same; take the one whose low 24 bits are zero
        // (range >= 2^24 guarantees there is one), so the last three bytes are zeros and can be dropped.
        let aligned = (self.low + 0x00FF_FFFF) & !0x00FF_FFFF;
        debug_assert!(aligned < self.low + self.range as u64);
        self.low = aligned;
        for _ in 0..5 {
            self.shift_low();
        }
        while self.out.last() == Some(&0) {
            self.out.pop();
        }
        self.out
    }
}

/// Reads bits written by [`RangeEncoder`].
#[derive(Clone, Debug)]
pub struct RangeDecoder<'a> {
    data: &'a [u8],
    pos: usize,
    range: u32,
    code: u32,
    overrun: usize,
}

impl<'a> RangeDecoder<'a> {
    pub fn new(data: &'a [u8]) -> Self {
        let mut d = RangeDecoder { data, pos: 0, range: u32::MAX, code: 0, overrun: 0 };
        for _ in 0..4 {
            d.code = (d.code << 8) | d.next_byte() as u32;
        }
        d
    }

    #[inline]
    fn next_byte(&mut self) -> u8 {
        if let Some(&b) = self.data.get(self.pos) {
            self.pos += 1;
            b
        } else {
            self.overrun += 1;
            0
        }
    }

    /// One shift is always enough: a decision leaves `range >= (2^24 >> PROB_BITS) * 31 >= 2^16`
    /// (probabilities stay within [31, 4065] under `ADAPT_SHIFT = 5`), and a raw bit `>= 2^23`,
    /// whatever the input bytes are; so this is an `if`, not a loop.
    #[inline]
    fn normalize(&mut self) {
        debug_assert!(self.range >= 1 << 16);
        if self.range < TOP {
            self.range <<= 8;
            self.code = (self.code << 8) | self.next_byte() as u32;
        }
    }

    #[inline]
    pub fn bit(&mut self, prob: &mut Prob) -> bool {
        // Branch-free: decoded bits are often unpredictable, and a mispredicted branch costs more
        // than computing both outcomes.
        let p = prob.0 as u32;
        let bound = (self.range >> PROB_BITS) * p;
        let bit = self.code >= bound;
        let mask = (bit as u32).wrapping_neg();
        self.code -= bound & mask;
        self.range = (bound & !mask) | ((self.range - bound) & mask);
        prob.update(mask);
        self.normalize();
        bit
    }

    pub fn bits(&mut self, nbits: u32) -> u32 {
        let mut v = 0u32;
        for _ in 0..nbits {
            self.range >>= 1;
            let b = if self.code >= self.range {
                self.code -= self.range;
                1
            } else {
                0
            };
            v = (v << 1) | b;
            self.normalize();
        }
        v
    }

    /// How many bytes were read past the end of the input (implicit zeros).
    #[cfg(test)]
    pub fn overrun(&self) -> usize {
        self.overrun
    }
}

/// Anything that can take coded bits: the real encoder, or a decoder replaying them. Coding tools
/// are written once against [`BitIo`] so encoder and decoder walk the same code path.
pub trait BitIo {
    /// Encoder: codes `bit`, returns it. Decoder: ignores `bit`, returns the decoded one.
    fn bit(&mut self, prob: &mut Prob, bit: bool) -> bool;
    /// Same for `nbits` raw bits.
    fn bits(&mut self, value: u32, nbits: u32) -> u32;
}

impl BitIo for RangeEncoder {
    #[inline]
    fn bit(&mut self, prob: &mut Prob, bit: bool) -> bool {
        RangeEncoder::bit(self, prob, bit);
        bit
    }
    #[inline]
    fn bits(&mut self, value: u32, nbits: u32) -> u32 {
        RangeEncoder::bits(self, value, nbits);
        value & ((1u64 << nbits) - 1) as u32
    }
}

impl BitIo for RangeDecoder<'_> {
    #[inline]
    fn bit(&mut self, prob: &mut Prob, _bit: bool) -> bool {
        RangeDecoder::bit(self, prob)
    }
    #[inline]
    fn bits(&mut self, _value: u32, nbits: u32) -> u32 {
        RangeDecoder::bits(self, nbits)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn round_trip_mixed_bits() {
        let mut seed = 12345u32;
        let mut rnd = || {
            seed ^= seed << 13;
            seed ^= seed >> 17;
            seed ^= seed << 5;
            seed
        };
        let items: Vec<(usize, bool, u32)> =
            (0..20000).map(|_| ((rnd() % 8) as usize, rnd() % 10 < 2, rnd())).collect();
        let mut probs = [Prob::default(); 8];
        let mut enc = RangeEncoder::new();
        for &(c, b, raw) in &items {
            enc.bit(&mut probs[c], b);
            if c == 0 {
                enc.bits(raw, 7);
            }
        }
        let bytes = enc.finish();
        let mut probs = [Prob::default(); 8];
        let mut dec = RangeDecoder::new(&bytes);
        for &(c, b, raw) in &items {
            assert_eq!(dec.bit(&mut probs[c]), b);
            if c == 0 {
                assert_eq!(dec.bits(7), raw & 127);
            }
        }
        assert!(dec.overrun() <= 8);
        // 20000 bits at p=0.2 carry ~0.72 bits each (adaptation costs a little more), plus 2500*7 raw bits.
        assert!(bytes.len() < (20000.0 * 0.80 / 8.0 + 2500.0 * 7.0 / 8.0) as usize, "{} bytes", bytes.len());
    }

    #[test]
    fn costs_are_log2_in_256ths() {
        for p in [1u32, 31, 100, 2048, 3000, 4065, 4096] {
            let want = 256.0 * (4096.0 / p as f64).log2();
            let got = COST[p as usize] as f64;
            assert!((got - want).abs() <= 1.0, "p {p}: {got} vs {want}");
        }
        let half = Prob::default();
        assert_eq!(half.cost(false), 256);
        assert_eq!(half.cost(true), 256);
    }

    #[test]
    fn zero_padding_decodes_the_same() {
        let bits: Vec<bool> = (0..3000).map(|i| i % 7 == 0 || i % 11 == 0).collect();
        let code = |min_len: usize| {
            let mut p = Prob::default();
            let mut enc = RangeEncoder::new();
            for &b in &bits {
                enc.bit(&mut p, b);
            }
            enc.finish_at_least(min_len)
        };
        let plain = code(0);
        let padded = code(plain.len() + 100);
        assert_eq!(padded.len(), plain.len() + 100);
        assert_eq!(&padded[..plain.len()], &plain[..]);
        let mut p = Prob::default();
        let mut dec = RangeDecoder::new(&padded);
        assert!(bits.iter().all(|&b| dec.bit(&mut p) == b));
    }

    #[test]
    fn empty_stream_is_empty() {
        assert!(RangeEncoder::new().finish().is_empty());
        let mut enc = RangeEncoder::new();
        let mut p = Prob::default();
        enc.bit(&mut p, false);
        assert!(enc.finish().len() <= 1);
    }

    #[test]
    fn garbage_never_panics() {
        for len in 0..64 {
            let data: Vec<u8> = (0..len).map(|i| (i * 37 + 11) as u8).collect();
            let mut dec = RangeDecoder::new(&data);
            let mut p = Prob::default();
            for _ in 0..1000 {
                dec.bit(&mut p);
                dec.bits(13);
            }
        }
    }
}
