//! Round trip: an arbitrary small animation, encoded on the CPU, must decode bit-exactly to the
//! encoder's reconstruction, within the guaranteed bound of the original (or the encoder must refuse
//! it with an error that says why).
#![no_main]

use hymesh::{Animation, Decoder, Device, EncodeOptions, Encoder, Error, Mode, Threshold};
use libfuzzer_sys::fuzz_target;

struct Bytes<'a>(&'a [u8]);

impl Bytes<'_> {
    fn u8(&mut self) -> u8 {
        match self.0.split_first() {
            Some((&b, rest)) => {
                self.0 = rest;
                b
            }
            None => 0,
        }
    }
    fn i16(&mut self) -> i16 {
        i16::from_le_bytes([self.u8(), self.u8()])
    }
}

fuzz_target!(|data: &[u8]| {
    let mut b = Bytes(data);
    let v = 1 + (b.u8() % 64) as usize;
    let f = 1 + (b.u8() % 8) as usize;
    // Coordinates: 16-bit integers times a power of two from 2^-16 to 2^15, so magnitudes from tiny
    // to large; each frame is a small perturbation of the last or a jump.
    let scale = 2f32.powi((b.u8() % 32) as i32 - 16);
    let mode = [Mode::Best, Mode::Hybrid, Mode::Octree, Mode::Delta][(b.u8() % 4) as usize];
    let kfi = (b.u8() % 4) as u32;
    let t_sel = b.u8();
    let mut frames: Vec<Vec<[f32; 3]>> = Vec::with_capacity(f);
    for fi in 0..f {
        let jump = b.u8() % 8 == 0;
        let fr = (0..v)
            .map(|vi| {
                let d = [b.i16(), b.i16(), b.i16()].map(|x| x as f32 * scale);
                if fi == 0 || jump {
                    d
                } else {
                    let p = frames[fi - 1][vi];
                    [p[0] + d[0] / 64.0, p[1] + d[1] / 64.0, p[2] + d[2] / 64.0]
                }
            })
            .collect();
        frames.push(fr);
    }
    let ntri = (b.u8() % 96) as usize;
    let tris: Vec<[u32; 3]> = (0..ntri).map(|_| [b.u8(), b.u8(), b.u8()].map(|x| (x as usize % v) as u32)).collect();
    let Ok(anim) = Animation::new(tris, frames) else { return };
    let threshold = if t_sel & 1 == 0 {
        Threshold::Percent(0.01 * (1 + (t_sel >> 1) as u32) as f64)
    } else {
        Threshold::Absolute(scale as f64 * 2f64.powi((t_sel >> 1) as i32 % 20 - 4))
    };
    let mut opts = EncodeOptions::new(threshold);
    opts.device = Device::Cpu;
    opts.mode = mode;
    opts.keyframe_interval = kfi;
    opts.keep_reconstruction = true;
    let enc = match Encoder::new(opts).encode(&anim) {
        Ok(e) => e,
        // Refusals the encoder documents: a bound float32 cannot honour, data too spread for the
        // lattice, a percentage of a zero extent.
        Err(Error::ThresholdTooFine { .. } | Error::RangeTooLarge { .. } | Error::InvalidThreshold(_)) => return,
        Err(e) => panic!("unexpected encoder error: {e}"),
    };
    let t = enc.stats.max_error;
    let recon = enc.reconstruction.expect("kept");
    let decoded = Decoder::new(enc.bytes).expect("own stream parses").decode_all().expect("own stream decodes");
    assert_eq!(decoded.frames.len(), anim.frames.len());
    assert!(decoded.frames == recon, "decoder output differs from the encoder's reconstruction");
    for (fi, (o, d)) in anim.frames.iter().zip(&decoded.frames).enumerate() {
        for (vi, (p, q)) in o.iter().zip(d).enumerate() {
            let e = (0..3).map(|a| (p[a] as f64 - q[a] as f64).powi(2)).sum::<f64>().sqrt();
            assert!(e <= t, "frame {fi} vertex {vi}: error {e} above the bound {t}");
        }
    }
    assert_eq!(decoded.triangles, anim.triangles);
});
