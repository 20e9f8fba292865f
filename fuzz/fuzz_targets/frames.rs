//! The frame decoders (intra, octree, delta, predictive) on mutated real streams: decoding returns
//! frames or errors, never panics; strict and keep-going decoding agree; seeking agrees with
//! sequential decoding.
#![no_main]

use hymesh::internals::crc;
use hymesh::Decoder;
use libfuzzer_sys::fuzz_target;

/// Work limit (vertex-frames decoded per input), so a forged header asking for many large frames
/// costs time in proportion, not a timeout.
const BUDGET: usize = 1 << 21;

/// Rewrites every checksum (header, triangle block, each frame, index) to match the bytes, so that
/// mutated payloads reach the frame decoders instead of failing their checksums. The frames are
/// walked in order from the end of the triangle block by their length words, as far as they go;
/// from version 9 each frame's checksum is bound to its number and to the stream tag (key frames)
/// or the previous frame's checksum (docs/FORMAT.md, *Bound checksums*), and is recomputed so.
fn repair_checksums(b: &mut [u8]) {
    if b.len() < 12 {
        return;
    }
    let version = u16::from_le_bytes([b[8], b[9]]);
    let hl = u16::from_le_bytes([b[10], b[11]]) as usize;
    let h_end = 12 + hl;
    if b.len() < h_end + 12 {
        return;
    }
    let c = crc(&b[..h_end]);
    b[h_end..h_end + 4].copy_from_slice(&c.to_le_bytes());
    let tl = u32::from_le_bytes(b[h_end + 4..h_end + 8].try_into().unwrap()) as usize;
    let t0 = h_end + 12;
    let Some(t_end) = t0.checked_add(tl).filter(|&e| e <= b.len()) else { return };
    let tri_crc = crc(&b[t0..t_end]);
    b[h_end + 8..h_end + 12].copy_from_slice(&tri_crc.to_le_bytes());
    let fields = &b[12..h_end];
    let frame_count = fields.get(4..8).map_or(0, |c| u32::from_le_bytes(c.try_into().unwrap()));
    // The stream tag: the header fields with the frame count as zeros, then the triangle checksum.
    let mut tagged = fields.to_vec();
    if tagged.len() >= 8 {
        tagged[4..8].fill(0);
    }
    tagged.extend_from_slice(&tri_crc.to_le_bytes());
    let tag = crc(&tagged);
    let (mut pos, mut prev) = (t_end, 0u32);
    for f in 0..frame_count {
        let start = pos;
        let mut word = 0u64;
        let mut ok = false;
        for i in 0..10 {
            let Some(&x) = b.get(pos) else { return };
            pos += 1;
            word |= ((x & 0x7F) as u64) << (7 * i);
            if x & 0x80 == 0 {
                ok = true;
                break;
            }
        }
        let len = (word >> 2) as usize;
        let Some(end) = pos.checked_add(4).and_then(|p| p.checked_add(len)).filter(|&e| ok && e <= b.len()) else {
            return;
        };
        let mut m = Vec::with_capacity(8 + (pos - start) + len);
        if version >= 9 {
            let link = if word & 3 == 0 { tag } else { prev };
            m.extend_from_slice(&link.to_le_bytes());
            m.extend_from_slice(&f.to_le_bytes());
        }
        m.extend_from_slice(&b[start..pos]);
        m.extend_from_slice(&b[pos + 4..end]);
        let c = crc(&m);
        b[pos..pos + 4].copy_from_slice(&c.to_le_bytes());
        prev = c;
        pos = end;
    }
    // The index: count and entries, then its checksum, just before the 12-byte trailer.
    let n = b.len();
    if n >= 20 {
        let at = u64::from_le_bytes(b[n - 12..n - 4].try_into().unwrap());
        if at.checked_add(8).is_some_and(|e| e <= (n - 12) as u64) {
            let at = at as usize;
            let c = crc(&b[at..n - 16]);
            b[n - 16..n - 12].copy_from_slice(&c.to_le_bytes());
        }
    }
}

fuzz_target!(|data: &[u8]| {
    let intact = check(data);
    let mut repaired = data.to_vec();
    repair_checksums(&mut repaired);
    if intact {
        // The repair computes checksums as the format does: on an intact stream it changes nothing.
        assert!(repaired == data, "checksum repair changes an intact stream");
    }
    if repaired != data {
        check(&repaired);
    }
});

/// Returns whether strict decoding succeeded (within the work limit).
fn check(data: &[u8]) -> bool {
    let Ok(mut dec) = Decoder::new_tolerant(data.to_vec()) else { return false };
    let (v, n) = (dec.vertex_count(), dec.frame_count());
    if v.saturating_mul(n) > BUDGET {
        // Decode what the budget allows, frame by frame.
        for f in 0..(BUDGET / v.max(1)).min(n) {
            let _ = dec.decode_frame(f);
        }
        return false;
    }
    let (frames, lost) = dec.decode_all_keep_going();
    assert_eq!(frames.len(), n);
    let lost_count: usize = lost.iter().map(|l| l.frames.len()).sum();
    assert_eq!(lost_count, frames.iter().filter(|f| f.is_none()).count());
    for w in lost.windows(2) {
        assert!(w[0].frames.end <= w[1].frames.start, "lost ranges overlap: {lost:?}");
    }
    for p in frames.iter().flatten() {
        assert_eq!(p.len(), v);
    }
    // Seek to a frame chosen by the data and compare with the sequential decode.
    let f = data.iter().fold(0usize, |a, &b| a.wrapping_mul(31).wrapping_add(b as usize)) % n;
    match (dec.decode_frame(f), &frames[f]) {
        (Ok(p), Some(q)) => assert!(p == *q, "frame {f}: seeking and sequential decoding differ"),
        (Ok(_), None) => panic!("frame {f} decodes by seeking but was reported lost"),
        (Err(_), Some(_)) => panic!("frame {f} decoded sequentially but not by seeking"),
        (Err(_), None) => {}
    }
    // The strict decoder: succeeds exactly when nothing is damaged, with the same frames.
    match Decoder::new(data.to_vec()).and_then(|mut d| d.decode_all()) {
        Ok(anim) => {
            assert!(lost.is_empty() && dec.damage().is_empty());
            for (a, b) in anim.frames.iter().zip(&frames) {
                assert!(Some(a) == b.as_ref());
            }
            true
        }
        Err(_) => {
            assert!(!lost.is_empty() || !dec.damage().is_empty(), "strict decode fails on an intact stream");
            false
        }
    }
}
