//! The container and decoder on good and bad bytes: seeking, truncation, corruption.

mod common;

use common::{animate, grid, Motion};
use hymesh::{Decoder, Device, EncodeOptions, Encoder, FrameKind, Mode, Threshold};

fn sample(kfi: u32) -> (hymesh::Animation, Vec<u8>) {
    let (base, tris) = grid(7, 5);
    let anim = animate(&base, &tris, 9, Motion::Bend, 1.0, 0.0, 5);
    let mut o = EncodeOptions::new(Threshold::Percent(0.5));
    o.keyframe_interval = kfi;
    o.device = Device::Cpu;
    (anim.clone(), Encoder::new(o).encode(&anim).unwrap().bytes)
}

#[test]
fn key_frames_and_seeking() {
    let (_, bytes) = sample(4);
    let mut dec = Decoder::new(bytes.clone()).unwrap();
    let kinds: Vec<FrameKind> = dec.frames().iter().map(|e| e.kind).collect();
    for (f, k) in kinds.iter().enumerate() {
        assert_eq!(*k == FrameKind::Key, f % 4 == 0, "frame {f} is {k:?}");
    }
    assert_eq!(dec.key_frame_before(7), 4);
    let all = dec.decode_all().unwrap();
    let mut dec = Decoder::new(bytes).unwrap();
    for f in [8, 3, 5, 0, 7, 6, 6, 2] {
        assert_eq!(dec.decode_frame(f).unwrap(), all.frames[f], "frame {f}");
    }
    assert!(dec.decode_frame(9).is_err());
}

#[test]
fn header_read_alone() {
    // The header without the rest: the decoder's counts, before anything is allocated by them.
    let (anim, bytes) = sample(3);
    let h = hymesh::Header::read(&bytes).unwrap();
    assert_eq!(&h, Decoder::new(bytes.clone()).unwrap().header());
    assert_eq!((h.vertex_count as usize, h.frame_count as usize), (anim.vertex_count(), anim.frame_count()));
    assert_eq!(h.triangle_count as usize, anim.triangles.len());
    // It checks what it reads: a cut header, a flipped bit, a count the bytes cannot hold.
    assert!(hymesh::Header::read(&bytes[..20]).is_err());
    let mut flipped = bytes.clone();
    flipped[14] ^= 1;
    assert!(hymesh::Header::read(&flipped).unwrap_err().to_string().contains("checksum"));
    let mut huge = bytes.clone();
    huge[12..16].copy_from_slice(&(1u32 << 26).to_le_bytes());
    reseal_header(&mut huge);
    let e = hymesh::Header::read(&huge).unwrap_err().to_string();
    assert!(e.contains("67108864 vertices"), "{e}");
}

#[test]
fn every_truncated_prefix_fails_cleanly() {
    let (_, bytes) = sample(3);
    for n in 0..bytes.len() {
        let r = Decoder::new(bytes[..n].to_vec()).and_then(|mut d| d.decode_all());
        assert!(r.is_err(), "prefix of {n} of {} bytes decoded", bytes.len());
    }
    let mut longer = bytes.clone();
    longer.push(0);
    assert!(Decoder::new(longer).is_err(), "trailing byte accepted");
}

#[test]
fn every_single_bit_flip_is_detected() {
    let (_, bytes) = sample(0);
    for i in 0..bytes.len() * 8 {
        let mut b = bytes.clone();
        b[i / 8] ^= 1 << (i % 8);
        let r = Decoder::new(b).and_then(|mut d| d.decode_all());
        assert!(r.is_err(), "flip of bit {i} (byte {}) went unnoticed", i / 8);
    }
}

#[test]
fn errors_say_where() {
    let (_, bytes) = sample(0);
    let dec = Decoder::new(bytes.clone()).unwrap();
    let f3 = dec.frames()[3];
    let mut b = bytes.clone();
    b[f3.offset as usize] ^= 0x10;
    let e = Decoder::new(b).unwrap().decode_all().unwrap_err().to_string();
    assert!(e.contains("frame 3") && e.contains("checksum"), "{e}");
    let e = Decoder::new(b"not a mesh at all".to_vec()).err().unwrap().to_string();
    assert!(e.contains("bad magic"), "{e}");
}

#[test]
fn absurd_header_counts_fail_fast() {
    let (_, bytes) = sample(0);
    // vertex count lives right after magic (8), version (2) and header length (2).
    for (field, value) in [(12usize, u32::MAX), (12, 1 << 26), (16, u32::MAX), (16, 1 << 24), (20, u32::MAX)] {
        let mut b = bytes.clone();
        b[field..field + 4].copy_from_slice(&value.to_le_bytes());
        // Fix the header checksum so the counts themselves are what is judged.
        let hl = u16::from_le_bytes([b[10], b[11]]) as usize;
        let c = hymesh::internals::crc(&b[..12 + hl]);
        b[12 + hl..16 + hl].copy_from_slice(&c.to_le_bytes());
        let t = std::time::Instant::now();
        let r = Decoder::new(b).and_then(|mut d| d.decode_all());
        assert!(r.is_err(), "field {field} = {value} accepted");
        assert!(t.elapsed().as_secs() < 5);
    }
}

#[test]
fn modes_are_recorded() {
    let (base, tris) = grid(10, 10);
    let anim = animate(&base, &tris, 6, Motion::Twist, 1.0, 0.0, 9);
    for (mode, kind) in [(Mode::Octree, FrameKind::Octree), (Mode::Delta, FrameKind::Delta)] {
        let mut o = EncodeOptions::new(Threshold::Percent(1.0));
        o.mode = mode;
        o.device = Device::Cpu;
        let enc = Encoder::new(o).encode(&anim).unwrap();
        let dec = Decoder::new(enc.bytes).unwrap();
        assert!(dec.frames()[1..].iter().all(|e| e.kind == kind));
        for (s, e) in enc.stats.frames.iter().zip(dec.frames()) {
            assert_eq!(s.bytes, e.len as usize);
        }
    }
}

#[test]
fn parallel_and_sequential_encodes_are_identical() {
    let (base, tris) = grid(16, 12);
    let anim = animate(&base, &tris, 23, Motion::Twist, 1.0, 0.0, 8);
    for mode in [Mode::Best, Mode::Hybrid] {
        let mut o = EncodeOptions::new(Threshold::Percent(0.3));
        o.keyframe_interval = 5;
        o.mode = mode;
        o.device = Device::Cpu;
        let one = rayon::ThreadPoolBuilder::new().num_threads(1).build().unwrap();
        let seq = one.install(|| Encoder::new(o.clone()).encode(&anim).unwrap().bytes);
        let four = rayon::ThreadPoolBuilder::new().num_threads(4).build().unwrap();
        let par = four.install(|| Encoder::new(o.clone()).encode(&anim).unwrap().bytes);
        assert!(seq == par, "{mode:?}: parallel encode differs from sequential");
    }
}

/// `bytes` with its format version set to `version` and the header checksum recomputed.
fn with_version(bytes: &[u8], version: u16) -> Vec<u8> {
    let mut b = bytes.to_vec();
    b[8..10].copy_from_slice(&version.to_le_bytes());
    reseal_header(&mut b);
    b
}

/// Recomputes the header checksum of a stream whose header was edited.
fn reseal_header(b: &mut [u8]) {
    let hl = u16::from_le_bytes([b[10], b[11]]) as usize;
    let c = hymesh::internals::crc(&b[..12 + hl]);
    b[12 + hl..16 + hl].copy_from_slice(&c.to_le_bytes());
}

/// FNV-1a over the decoded float32 bits.
fn digest(frames: &[Vec<[f32; 3]>]) -> u64 {
    frames
        .iter()
        .flatten()
        .flatten()
        .fold(0xcbf2_9ce4_8422_2325u64, |h, x| (h ^ x.to_bits() as u64).wrapping_mul(0x100_0000_01b3))
}

/// Streams written by the last version-5 build (a3f768b), in `tests/data`, and the digest of what
/// that build decoded from them: a later build must decode the same bits. They cover every frame
/// kind, three-lane predictive frames, key-frame intervals and a real mesh's triangle list.
const FORMAT5: [(&str, u64); 5] = [
    ("lanes-v5.hym", 0x8d48_aca8_0cbd_b792),
    ("bend-v5.hym", 0x8896_656a_595d_1f82),
    ("octree-v5.hym", 0xe209_8437_bc4b_42ac),
    ("delta-v5.hym", 0xd408_2bbd_0ae8_164b),
    ("fox-walk-0.1-v5.hym", 0xabda_d9ab_5104_30ae),
];

/// The same for version 6, written by the last version-6 build (68e2e64) from the version-5
/// fixtures' decoded animations (fox-walk from `samples/fox-walk`), with the same options.
const FORMAT6: [(&str, u64); 5] = [
    ("lanes-v6.hym", 0x3877_ec4b_6b28_0602),
    ("bend-v6.hym", 0x02d0_0e41_d54e_c257),
    ("octree-v6.hym", 0xbf54_cadf_46cf_d7e8),
    ("delta-v6.hym", 0x7a50_8933_8b02_245e),
    ("fox-walk-0.1-v6.hym", 0xabda_d9ab_5104_30ae),
];

/// The same for version 7, written by the last version-7 build (d9318c4) from the same animations
/// with the same options. fox-walk's predictive frames are 189 to 275 bytes: one lane in version 7,
/// three lanes in version 8 (from 145 bytes for 290 vertices).
const FORMAT7: [(&str, u64); 5] = [
    ("lanes-v7.hym", 0x28e0_3c34_3d4f_5fc1),
    ("bend-v7.hym", 0x0805_debe_2ffa_cef0),
    ("octree-v7.hym", 0xf3d9_e79c_3e0e_2268),
    ("delta-v7.hym", 0x464e_d91f_d55d_0694),
    ("fox-walk-0.1-v7.hym", 0xabda_d9ab_5104_30ae),
];

fn fixture(name: &str) -> Vec<u8> {
    let p = format!("{}/tests/data/{name}", env!("CARGO_MANIFEST_DIR"));
    std::fs::read(&p).unwrap_or_else(|e| panic!("{p}: {e}"))
}

#[test]
fn format_versions_read_and_refused() {
    let fixtures = FORMAT5.into_iter().map(|f| (5, f)).chain(FORMAT6.into_iter().map(|f| (6, f)));
    for (version, (name, want)) in fixtures.chain(FORMAT7.into_iter().map(|f| (7, f))) {
        let bytes = fixture(name);
        let mut dec = Decoder::new(bytes.clone()).unwrap();
        assert_eq!(dec.header().version, version, "{name}");
        let out = dec.decode_all().unwrap();
        assert_eq!(digest(&out.frames), want, "{name} decodes to other bits than version {version}'s decoder wrote");
        // Its frames are all under LANES_MIN bytes: as version 3 (where every predictive frame is
        // one lane) it is the same stream. Its triangles' candidates all lie among the newest 64
        // open edges, so as version 4 (where they were looked for among all) it is the same too.
        if name == "bend-v5.hym" {
            assert!(dec.frames().iter().all(|e| (e.len as usize) < hymesh::internals::LANES_MIN));
            for old in [3u16, 4] {
                let mut dec = Decoder::new(with_version(&bytes, old)).unwrap();
                assert_eq!(dec.header().version, old);
                assert_eq!(dec.triangles(), out.triangles.as_slice());
                assert_eq!(digest(&dec.decode_all().unwrap().frames), want, "{name} as version {old}");
            }
        }
    }
    // This build writes version 9 (8 with checksums bound to their frames), whose predictive frames are in three lanes from half a byte a
    // vertex (at least 128 bytes; 1,024 before for every mesh): fox-walk's (290 vertices), encoded
    // again, are. Read as version 7 (one lane under 1,024 bytes), or as 6 or 5 (no sign-context
    // bit; 5 also another range coder), the same bytes are other decisions.
    let mut src = Decoder::new(fixture("fox-walk-0.1-v7.hym")).unwrap();
    let anim = hymesh::Animation::new(src.triangles().to_vec(), src.decode_all().unwrap().frames).unwrap();
    let mut o = EncodeOptions::new(Threshold::Percent(0.1));
    o.device = Device::Cpu;
    let bytes = Encoder::new(o).encode(&anim).unwrap().bytes;
    let mut dec = Decoder::new(bytes.clone()).unwrap();
    assert_eq!(dec.header().version, 9);
    let lanes_min = hymesh::internals::lanes_min(290);
    assert_eq!(lanes_min, 145);
    let predict: Vec<usize> =
        dec.frames().iter().filter(|e| e.kind == FrameKind::Predict).map(|e| e.len as usize).collect();
    assert!(predict.len() > 10 && predict.iter().all(|&l| (lanes_min..1024).contains(&l)), "{predict:?}");
    let out = dec.decode_all().unwrap();
    assert!(common::max_error(&anim, &out.frames).0 <= dec.header().max_error);
    for old in [5u16, 6, 7, 8] {
        let as_old = Decoder::new(with_version(&bytes, old)).and_then(|mut d| d.decode_all());
        assert!(as_old.map_or(true, |a| a.frames != out.frames), "read as version {old}");
    }
    for v in [1u16, 2, 10, 0xFFFF] {
        let e = Decoder::new(with_version(&bytes, v)).err().unwrap().to_string();
        assert!(e.contains(&format!("format version {v}")) && e.contains("versions 3 to 9"), "{e}");
    }
}

#[test]
fn large_predictive_frames_are_in_three_lanes() {
    // 2,500 vertices of noisy motion at a fine bound: predictive frames of several kilobytes.
    let (base, tris) = grid(50, 50);
    let anim = animate(&base, &tris, 4, Motion::Noise, 1.0, 0.0, 11);
    let mut o = EncodeOptions::new(Threshold::Percent(0.02));
    o.device = Device::Cpu;
    o.keep_reconstruction = true;
    let enc = Encoder::new(o).encode(&anim).unwrap();
    let mut dec = Decoder::new(enc.bytes.clone()).unwrap();
    let lanes =
        dec.frames().iter().filter(|e| e.kind == FrameKind::Predict && e.len as usize >= hymesh::internals::LANES_MIN);
    assert!(lanes.count() >= 2, "{:?}", dec.frames());
    let out = dec.decode_all().unwrap();
    let recon = enc.reconstruction.unwrap();
    for (a, b) in recon.iter().zip(&out.frames) {
        assert!(a.iter().zip(b).all(|(p, q)| p.map(f32::to_bits) == q.map(f32::to_bits)));
    }
    // Read as version 3 (one lane, and the 32-bit range coder), the same bytes are other
    // decisions: never the same frames (nor, mostly, the same triangles).
    let as_v3 = Decoder::new(with_version(&enc.bytes, 3)).and_then(|mut d| d.decode_all());
    assert!(as_v3.map_or(true, |a| a.frames != out.frames));
    // A damaged lane length is a clear error, not a panic.
    let f = dec.frames()[1];
    let mut b = enc.bytes.clone();
    b[f.offset as usize] = 0xFF;
    b[f.offset as usize + 1] = 0x7F;
    let (frames, lost) = Decoder::new_tolerant(b).unwrap().decode_all_keep_going();
    assert!(frames[0].is_some() && lost.len() == 1 && lost[0].frames.start == 1, "{lost:?}");
}
