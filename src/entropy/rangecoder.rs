//! Adaptive binary range coder (the entropy coder under every stream).
//!
//! An LZMA-style carry-less range coder with 12-bit adaptive probabilities. Two small changes make it
//! cheap per frame, which matters when a frame costs a few dozen bytes:
//! - the always-zero first byte of the LZMA output is not written (the decoder assumes it), and
//! - the flush picks the value inside the final interval with the most trailing zero bytes and drops
//!   trailing zero bytes; the decoder reads past the end of its input as zeros.
//!
//! From format version 6 the range is 64 bits wide and renormalised 32 bits (four bytes) at a time
//! ([`RangeEncoder`], [`RangeDecoder`]); versions 3 to 5 used LZMA's 32-bit range renormalised a
//! byte at a time ([`RangeDecoder32`]). Both are one generic coder. The wide one refills a quarter as
//! often, and each refill is a branch no predictor gets right (docs/PERFORMANCE.md measures it); its
//! streams are about the same size, since the flush's search for trailing zeros makes up for the
//! wider window.
//!
//! The decoder never panics and never loops on bad input: every read is bounds-checked, and running
//! past the end is counted ([`RangeDecoderOf::overrun`]) so callers can reject truncated payloads.
//!
//! Format constants (part of the bitstream, do not change without a version bump): `PROB_BITS = 12`,
//! `ADAPT_SHIFT = 5`, initial probability one half; range 64 bits, `TOP = 1 << 32`, 32-bit refills
//! (version 6 on), or range 32 bits, `TOP = 1 << 24`, 8-bit refills (versions 3 to 5).

/// Probability bits. Part of the format.
pub const PROB_BITS: u32 = 12;
const PROB_ONE: u32 = 1 << PROB_BITS;
/// Adaptation speed. Part of the format.
const ADAPT_SHIFT: u32 = 5;
/// [`Prob::update`]'s `k` for a 0.
const UP_BIAS: i32 = (PROB_ONE - (1 << ADAPT_SHIFT) + 1) as i32;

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
    ///
    /// A 1 takes `p - (p >> s)`, a 0 `p + ((PROB_ONE - p) >> s)` (`s = ADAPT_SHIFT`): both are
    /// `p - ((p - k) >> s)`, an arithmetic shift, with `k` 0 for a 1 and `PROB_ONE - (2^s - 1)`
    /// for a 0, since `(PROB_ONE - p) >> s` rounds down what `(p - PROB_ONE) >> s` would round
    /// up, and adding `2^s - 1` before a shift that rounds down rounds up (tested for every
    /// probability). One shift and one select on every decision, where the two rules took two
    /// shifts and a blend.
    #[inline(always)]
    fn update(&mut self, mask: u32) {
        let p = self.0 as i32;
        let k = UP_BIAS & !(mask as i32);
        self.0 = (p - ((p - k) >> ADAPT_SHIFT)) as u16;
    }
}

/// The range coder of format version 6 on: a 64-bit range, renormalised 32 bits at a time (a
/// refill every 32 or so coded bits, a quarter as many as 8 at a time, each an unpredictable
/// branch).
pub type RangeEncoder = RangeEncoderOf<true>;
/// Reads [`RangeEncoder`]'s streams.
pub type RangeDecoder<'a> = RangeDecoderOf<'a, true>;
/// The range coder of format versions 3 to 5: a 32-bit range, renormalised 8 bits at a time (LZMA's).
pub type RangeDecoder32<'a> = RangeDecoderOf<'a, false>;
#[cfg(test)]
pub type RangeEncoder32 = RangeEncoderOf<false>;

/// Bits of the range (`WIDE`: 64, else 32), bits shifted in at a time (32, else 8), and the bound
/// below which the range is renormalised: `2^(window - shift)`.
const fn window(wide: bool) -> u32 {
    if wide {
        64
    } else {
        32
    }
}
const fn shift(wide: bool) -> u32 {
    if wide {
        32
    } else {
        8
    }
}
const fn top(wide: bool) -> u64 {
    1 << (window(wide) - shift(wide))
}

/// Writes bits into a byte buffer: [`RangeEncoder`] (`WIDE`), or the 32-bit coder of versions 3
/// to 5 (tests only).
#[derive(Clone, Debug)]
pub struct RangeEncoderOf<const WIDE: bool> {
    /// The interval's low end: `window` bits and a carry.
    low: u128,
    range: u64,
    cache: u8,
    cache_size: u64,
    out: Vec<u8>,
    first: bool,
}

impl<const WIDE: bool> Default for RangeEncoderOf<WIDE> {
    fn default() -> Self {
        Self::new()
    }
}

impl<const WIDE: bool> RangeEncoderOf<WIDE> {
    const W: u32 = window(WIDE);
    const TOP: u64 = top(WIDE);

    pub fn new() -> Self {
        let range = u64::MAX >> (64 - Self::W);
        RangeEncoderOf { low: 0, range, cache: 0, cache_size: 1, out: Vec::new(), first: true }
    }

    /// Moves the top byte of `low`'s window out (LZMA's carry-less scheme: a byte that a carry may
    /// still change waits in `cache`, followed by `cache_size - 1` bytes of 0xFF).
    fn shift_low(&mut self) {
        let w = Self::W;
        if self.low < 0xFF << (w - 8) || self.low >= 1 << w {
            let carry = (self.low >> w) as u8;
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
            self.cache = ((self.low >> (w - 8)) & 0xFF) as u8;
        }
        self.cache_size += 1;
        self.low = (self.low & ((1 << (w - 8)) - 1)) << 8;
    }

    /// Out of line: it runs once per renormalisation, and inlined it would keep
    /// [`RangeEncoderOf::bit`] from being inlined into every coder.
    #[inline(never)]
    fn renormalize(&mut self) {
        self.range <<= shift(WIDE);
        for _ in 0..shift(WIDE) / 8 {
            self.shift_low();
        }
    }

    /// Codes one bit with an adaptive context. Branch-free up to the renormalisation, like the
    /// decoder's (the bits an encoder codes are as unpredictable as the ones a decoder reads); one
    /// renormalisation is always enough, as there.
    #[inline(always)]
    pub fn bit(&mut self, prob: &mut Prob, bit: bool) {
        let p = prob.0 as u64;
        let bound = (self.range >> PROB_BITS) * p;
        let mask = (bit as u64).wrapping_neg();
        self.low += (bound & mask) as u128;
        self.range = (bound & !mask) | ((self.range - bound) & mask);
        prob.update(mask as u32);
        if self.range < Self::TOP {
            self.renormalize();
        }
        debug_assert!(self.range >= Self::TOP);
    }

    /// Codes the low `nbits` bits of `value` with probability one half each (no context).
    pub fn bits(&mut self, value: u32, nbits: u32) {
        for i in (0..nbits).rev() {
            self.range >>= 1;
            if (value >> i) & 1 == 1 {
                self.low += self.range as u128;
            }
            if self.range < Self::TOP {
                self.renormalize();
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
        // Any value in [low, low + range) decodes the same; take the one with the most trailing zero
        // bytes (one whose low `window - shift` bits are zero always lies inside, as the range is at
        // least TOP), and drop them.
        let end = self.low + self.range as u128;
        let mut k = Self::W;
        self.low = loop {
            let m = (1u128 << k) - 1;
            let aligned = (self.low + m) & !m;
            if aligned < end || k <= Self::W - shift(WIDE) {
                debug_assert!(aligned < end);
                break aligned;
            }
            k -= 8;
        };
        for _ in 0..Self::W / 8 + 1 {
            self.shift_low();
        }
        while self.out.last() == Some(&0) {
            self.out.pop();
        }
        self.out
    }
}

/// Reads bits written by [`RangeEncoderOf`] of the same width.
#[derive(Clone, Debug)]
pub struct RangeDecoderOf<'a, const WIDE: bool> {
    data: &'a [u8],
    pos: usize,
    range: u64,
    code: u64,
    overrun: usize,
}

impl<'a, const WIDE: bool> RangeDecoderOf<'a, WIDE> {
    const W: u32 = window(WIDE);
    const TOP: u64 = top(WIDE);
    const MASK: u64 = u64::MAX >> (64 - Self::W);

    pub fn new(data: &'a [u8]) -> Self {
        let mut d = RangeDecoderOf { data, pos: 0, range: Self::MASK, code: 0, overrun: 0 };
        for _ in 0..Self::W / shift(WIDE) {
            d.code = (d.code << shift(WIDE)) | d.next_unit();
        }
        d
    }

    /// The next `shift` bits of input, big-endian; past the end, zeros.
    #[inline]
    fn next_unit(&mut self) -> u64 {
        if WIDE {
            if let Some(w) = self.data.get(self.pos..self.pos + 4) {
                self.pos += 4;
                return u32::from_be_bytes([w[0], w[1], w[2], w[3]]) as u64;
            }
            self.last_word()
        } else {
            self.next_byte() as u64
        }
    }

    #[cold]
    #[inline(never)]
    fn last_word(&mut self) -> u64 {
        (0..4).fold(0, |w, _| (w << 8) | self.next_byte() as u64)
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

    /// One shift is always enough: a decision leaves `range >= (TOP >> PROB_BITS) * 31`
    /// (probabilities stay within [31, 4065] under `ADAPT_SHIFT = 5`), and a raw bit `>= TOP / 2`,
    /// whatever the input bytes are; so this is an `if`, not a loop.
    #[inline]
    fn normalize(&mut self) {
        debug_assert!(self.range >= (Self::TOP >> PROB_BITS) * 31);
        if self.range < Self::TOP {
            self.range <<= shift(WIDE);
            // The mask keeps a damaged stream's code inside the window, as a 32-bit register did.
            self.code = ((self.code << shift(WIDE)) | self.next_unit()) & Self::MASK;
        }
    }

    #[inline]
    pub fn bit(&mut self, prob: &mut Prob) -> bool {
        // Branch-free: decoded bits are often unpredictable, and a mispredicted branch costs more
        // than computing both outcomes.
        let p = prob.0 as u64;
        let bound = (self.range >> PROB_BITS) * p;
        let bit = self.code >= bound;
        let mask = (bit as u64).wrapping_neg();
        self.code -= bound & mask;
        self.range = (bound & !mask) | ((self.range - bound) & mask);
        prob.update(mask as u32);
        self.normalize();
        bit
    }

    /// Raw bits, branch-free like [`RangeDecoderOf::bit`]: a raw bit is a coin toss, so a branch
    /// on it mispredicts half the time.
    pub fn bits(&mut self, nbits: u32) -> u32 {
        let mut v = 0u32;
        for _ in 0..nbits {
            self.range >>= 1;
            let b = self.code >= self.range;
            self.code -= self.range & (b as u64).wrapping_neg();
            v = (v << 1) | b as u32;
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

impl<const WIDE: bool> BitIo for RangeEncoderOf<WIDE> {
    #[inline]
    fn bit(&mut self, prob: &mut Prob, bit: bool) -> bool {
        RangeEncoderOf::bit(self, prob, bit);
        bit
    }
    #[inline]
    fn bits(&mut self, value: u32, nbits: u32) -> u32 {
        RangeEncoderOf::bits(self, value, nbits);
        value & ((1u64 << nbits) - 1) as u32
    }
}

impl<const WIDE: bool> BitIo for RangeDecoderOf<'_, WIDE> {
    #[inline]
    fn bit(&mut self, prob: &mut Prob, _bit: bool) -> bool {
        RangeDecoderOf::bit(self, prob)
    }
    #[inline]
    fn bits(&mut self, _value: u32, nbits: u32) -> u32 {
        RangeDecoderOf::bits(self, nbits)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn update_is_the_two_rules() {
        // Every probability a context can hold (and the rest of 0..=PROB_ONE), both bits.
        for p in 0..=PROB_ONE {
            for bit in [false, true] {
                let mut prob = Prob(p as u16);
                prob.update((bit as u32).wrapping_neg());
                let want = if bit { p - (p >> ADAPT_SHIFT) } else { p + ((PROB_ONE - p) >> ADAPT_SHIFT) };
                assert_eq!(prob.0 as u32, want, "p {p}, bit {bit}");
            }
        }
    }

    /// Mixed adaptive and raw bits through the coder of one width; returns the stream's length.
    fn round_trip<const WIDE: bool>(items: &[(usize, bool, u32)]) -> usize {
        let mut probs = [Prob::default(); 8];
        let mut enc = RangeEncoderOf::<WIDE>::new();
        for &(c, b, raw) in items {
            enc.bit(&mut probs[c], b);
            if c == 0 {
                enc.bits(raw, 7);
            }
        }
        let bytes = enc.finish();
        let mut probs = [Prob::default(); 8];
        let mut dec = RangeDecoderOf::<WIDE>::new(&bytes);
        for &(c, b, raw) in items {
            assert_eq!(dec.bit(&mut probs[c]), b);
            if c == 0 {
                assert_eq!(dec.bits(7), raw & 127);
            }
        }
        assert!(dec.overrun() <= 8);
        bytes.len()
    }

    #[test]
    fn round_trip_mixed_bits() {
        let mut lcg = crate::test_rng::lcg(12345);
        let items: Vec<(usize, bool, u32)> =
            (0..20000).map(|_| (lcg(8) as usize, lcg(10) < 2, lcg(1 << 32) as u32)).collect();
        // 20000 bits at p=0.2 carry ~0.72 bits each (adaptation costs a little more), plus 2500*7 raw bits.
        let bound = (20000.0 * 0.80 / 8.0 + 2500.0 * 7.0 / 8.0) as usize;
        let (wide, narrow) = (round_trip::<true>(&items), round_trip::<false>(&items));
        assert!(wide < bound && narrow < bound, "{wide} and {narrow} bytes");
        // The same bits cost the same in either width, give or take the flush.
        assert!(wide.abs_diff(narrow) <= 4, "{wide} vs {narrow} bytes");
        // Short streams too: every length from none to a few refills.
        for n in 0..200 {
            round_trip::<true>(&items[..n]);
            round_trip::<false>(&items[..n]);
        }
    }

    #[test]
    fn the_widths_are_different_streams() {
        let bits: Vec<bool> = (0..500).map(|i| i % 3 == 0).collect();
        let mut p = Prob::default();
        let mut enc = RangeEncoder::new();
        for &b in &bits {
            enc.bit(&mut p, b);
        }
        let bytes = enc.finish();
        let mut p = Prob::default();
        let mut dec = RangeDecoder32::new(&bytes);
        assert!(bits.iter().any(|&b| dec.bit(&mut p) != b), "a wide stream read as narrow");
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

    fn zero_padding<const WIDE: bool>() {
        let bits: Vec<bool> = (0..3000).map(|i| i % 7 == 0 || i % 11 == 0).collect();
        let code = |min_len: usize| {
            let mut p = Prob::default();
            let mut enc = RangeEncoderOf::<WIDE>::new();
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
        let mut dec = RangeDecoderOf::<WIDE>::new(&padded);
        assert!(bits.iter().all(|&b| dec.bit(&mut p) == b));
    }

    #[test]
    fn zero_padding_decodes_the_same() {
        zero_padding::<true>();
        zero_padding::<false>();
    }

    #[test]
    fn empty_stream_is_empty() {
        assert!(RangeEncoder::new().finish().is_empty());
        assert!(RangeEncoder32::new().finish().is_empty());
        let mut enc = RangeEncoder::new();
        let mut p = Prob::default();
        enc.bit(&mut p, false);
        assert!(enc.finish().len() <= 1);
    }

    fn garbage<const WIDE: bool>() {
        for len in 0..64 {
            let data: Vec<u8> = (0..len).map(|i| (i * 37 + 11) as u8).chain([0xFF; 9]).collect();
            let mut dec = RangeDecoderOf::<WIDE>::new(&data);
            let mut p = Prob::default();
            for _ in 0..1000 {
                dec.bit(&mut p);
                dec.bits(13);
            }
        }
    }

    #[test]
    fn garbage_never_panics() {
        garbage::<true>();
        garbage::<false>();
    }
}
