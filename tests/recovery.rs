//! Damaged streams: damage is contained to its key-frame interval, decoding resumes at the next key
//! frame with exactly the expected frames lost, and `decode --keep-going` / `verify` report it.
// Lists of lost frame ranges are compared as `vec![a..b]` on purpose.
#![allow(clippy::single_range_in_vec_init, clippy::needless_range_loop)]

mod common;

use std::path::Path;
use std::process::Command;

use common::{animate, grid, Motion};
use hymesh::{Decoder, Device, EncodeOptions, Encoder, FrameKind, Threshold};

const FRAMES: usize = 20;
const KFI: usize = 5;

/// A stream of 20 frames with key frames 0, 5, 10, 15, and its intact decode.
fn sample() -> (Vec<u8>, Vec<Vec<[f32; 3]>>) {
    let (base, tris) = grid(8, 6);
    let anim = animate(&base, &tris, FRAMES, Motion::Bend, 1.0, 0.0, 11);
    let mut o = EncodeOptions::new(Threshold::Percent(0.5));
    o.keyframe_interval = KFI as u32;
    o.device = Device::Cpu;
    let bytes = Encoder::new(o).encode(&anim).unwrap().bytes;
    let frames = Decoder::new(bytes.clone()).unwrap().decode_all().unwrap().frames;
    (bytes, frames)
}

fn next_key(f: usize) -> usize {
    ((f / KFI + 1) * KFI).min(FRAMES)
}

/// Decodes with `--keep-going` semantics; checks that every recovered frame is bit-exact and returns
/// the lost ranges.
fn recover(bytes: Vec<u8>, reference: &[Vec<[f32; 3]>]) -> Vec<std::ops::Range<usize>> {
    let mut dec = Decoder::new_tolerant(bytes).expect("opens");
    let (frames, lost) = dec.decode_all_keep_going();
    assert_eq!(frames.len(), reference.len());
    for (f, (got, want)) in frames.iter().zip(reference).enumerate() {
        let in_lost = lost.iter().any(|l| l.frames.contains(&f));
        match got {
            Some(p) => {
                assert!(!in_lost, "frame {f} both decoded and lost");
                assert_eq!(p, want, "frame {f} recovered with other positions");
            }
            None => assert!(in_lost, "frame {f} missing but not listed as lost"),
        }
    }
    lost.into_iter().map(|l| l.frames).collect()
}

/// Byte ranges of the stream: where frame data starts and the index begins.
fn frame_region(bytes: &[u8]) -> (usize, usize, Vec<(usize, usize)>) {
    let dec = Decoder::new(bytes.to_vec()).unwrap();
    let spans: Vec<(usize, usize)> =
        dec.frames().iter().map(|e| (e.start as usize, (e.offset + e.len as u64) as usize)).collect();
    (spans[0].0, spans.last().unwrap().1, spans)
}

#[test]
fn sample_has_the_expected_key_frames() {
    let (bytes, _) = sample();
    let dec = Decoder::new(bytes).unwrap();
    for (f, e) in dec.frames().iter().enumerate() {
        assert_eq!(e.kind == FrameKind::Key, f % KFI == 0, "frame {f}");
    }
}

#[test]
fn every_bit_flip_loses_exactly_its_key_frame_interval() {
    let (bytes, reference) = sample();
    let (first, index_at, spans) = frame_region(&bytes);
    let mut checked_words = 0;
    for i in 0..bytes.len() {
        let mut b = bytes.clone();
        b[i] ^= 1 << (i % 8);
        if i < first {
            // Header or triangle list: nothing can be decoded without them.
            assert!(Decoder::new_tolerant(b).is_err(), "flip in byte {i} (header or triangles) accepted");
            continue;
        }
        if i >= index_at {
            // Index or trailer: every frame is still there, and the damage is reported.
            let dec = Decoder::new_tolerant(b.clone()).unwrap();
            assert!(!dec.damage().is_empty(), "flip in byte {i} (index) not reported");
            assert_eq!(recover(b, &reference), Vec::<std::ops::Range<usize>>::new(), "byte {i}");
            continue;
        }
        let j = spans.iter().position(|&(s, e)| s <= i && i < e).unwrap();
        // The first bytes of a frame are its length-and-kind word.
        checked_words += (i < spans[j].0 + 2) as usize;
        let lost = recover(b, &reference);
        assert_eq!(lost, vec![j..next_key(j)], "flip in byte {i} (frame {j})");
    }
    assert!(checked_words >= FRAMES, "length words were not all covered");
}

#[test]
fn a_smashed_length_word_is_resynchronised_through_the_index() {
    let (bytes, reference) = sample();
    let (_, _, spans) = frame_region(&bytes);
    for j in [0, 3, 5, 7, 19] {
        let mut b = bytes.clone();
        // A word of all continuation bits: unreadable, and the frame cannot be stepped over.
        for k in 0..10 {
            b[spans[j].0 + k] = 0xFF;
        }
        let dec = Decoder::new_tolerant(b.clone()).unwrap();
        assert!(!dec.located(j) && dec.located(next_key(j).min(FRAMES - 1)) == (next_key(j) < FRAMES));
        assert!(Decoder::new(b.clone()).is_err(), "the strict parser must refuse it");
        assert_eq!(recover(b, &reference), vec![j..next_key(j)], "frame {j}");
    }
}

#[test]
fn a_flipped_byte_in_the_middle_recovers_every_other_interval() {
    let (bytes, reference) = sample();
    let mut b = bytes.clone();
    let mid = b.len() / 2;
    b[mid] ^= 0x5A;
    let lost = recover(b.clone(), &reference);
    assert_eq!(lost.len(), 1);
    let l = &lost[0];
    assert_eq!(l.end, next_key(l.start), "{l:?}");
    // Strict decoding stops with an error naming the frame.
    let e = Decoder::new(b).unwrap().decode_all().unwrap_err().to_string();
    assert!(e.contains(&format!("frame {}", l.start)), "{e}");
}

#[test]
fn several_damages_are_each_contained() {
    let (bytes, reference) = sample();
    let (_, _, spans) = frame_region(&bytes);
    let mut b = bytes.clone();
    b[spans[2].1 - 1] ^= 0x01; // frame 2's last payload byte
    b[spans[12].0] ^= 0x04; // frame 12's length word
    b[spans[15].1 - 2] ^= 0x80; // key frame 15's payload
    assert_eq!(recover(b, &reference), vec![2..5, 12..15, 15..20]);
}

#[test]
fn without_the_index_damage_loses_the_rest() {
    let (bytes, reference) = sample();
    let (_, index_at, spans) = frame_region(&bytes);
    let mut b = bytes.clone();
    b[index_at + 5] ^= 0x01; // an index entry: the index checksum fails
    let dec = Decoder::new_tolerant(b.clone()).unwrap();
    let d: Vec<String> = dec.damage().iter().map(|d| d.to_string()).collect();
    assert!(d.iter().any(|m| m.contains("index checksum")), "{d:?}");
    assert_eq!(recover(b.clone(), &reference), vec![]);
    // With the index gone, a damaged length word is stepped over by the forward scan for the next
    // key frame (its sync prefix and bound checksum), as it is with the index.
    b[spans[7].0] = 0xFF;
    b[spans[7].0 + 1] = 0xFF;
    assert_eq!(recover(b.clone(), &reference), vec![7..10]);
    // A damaged payload still can.
    let mut b = bytes.clone();
    b[index_at + 5] ^= 0x01;
    b[spans[7].1 - 1] ^= 0x01;
    assert_eq!(recover(b, &reference), vec![7..10]);
}

#[test]
fn every_truncated_prefix_keeps_its_complete_frames() {
    let (bytes, reference) = sample();
    let (first, _, spans) = frame_region(&bytes);
    for n in 0..bytes.len() {
        let prefix = bytes[..n].to_vec();
        match Decoder::new_tolerant(prefix.clone()) {
            Err(e) => {
                let e = e.to_string();
                assert!(n < first || e.contains("frames, but only"), "prefix {n}: {e}");
            }
            Ok(_) => {
                assert!(n >= first);
                let complete = spans.iter().take_while(|s| s.1 <= n).count();
                let want = if complete < FRAMES { vec![complete..FRAMES] } else { vec![] };
                assert_eq!(recover(prefix, &reference), want, "prefix of {n} bytes");
            }
        }
        assert!(Decoder::new(bytes[..n].to_vec()).and_then(|mut d| d.decode_all()).is_err());
    }
}

#[test]
fn seeking_around_a_lost_interval() {
    let (bytes, reference) = sample();
    let (_, _, spans) = frame_region(&bytes);
    let mut b = bytes.clone();
    b[spans[6].1 - 1] ^= 0x20;
    let mut dec = Decoder::new_tolerant(b).unwrap();
    assert!(dec.check_frame(6).unwrap_err().to_string().contains("checksum"));
    assert!(dec.check_frame(7).is_ok(), "frame 7's own checksum is fine");
    for f in [12, 8, 4, 6, 9, 10, 5, 0] {
        match dec.decode_frame(f) {
            Ok(p) => {
                assert!(!(6..10).contains(&f), "frame {f} depends on damaged frame 6");
                assert_eq!(p, reference[f], "frame {f}");
            }
            Err(e) => {
                assert!((6..10).contains(&f), "frame {f}: {e}");
                assert!(e.to_string().contains("frame 6"), "{e}");
            }
        }
    }
    // The strict decoder agrees on the intact stream.
    assert!(Decoder::new(bytes).unwrap().decode_all().is_ok());
}

// ---- the command line ----

fn hymesh() -> Command {
    Command::new(env!("CARGO_BIN_EXE_hymesh"))
}

fn pc2_frames(p: &Path) -> Vec<Vec<[f32; 3]>> {
    hymesh::io::parse_pc2(&std::fs::read(p).unwrap(), p).unwrap().0
}

#[test]
fn cli_decode_keep_going_and_verify() {
    let (bytes, reference) = sample();
    let (_, _, spans) = frame_region(&bytes);
    let dir = tempfile::tempdir().unwrap();
    let good = dir.path().join("good.hym");
    std::fs::write(&good, &bytes).unwrap();
    let mut b = bytes.clone();
    b[spans[7].0] ^= 0x08; // frame 7's length word: frames 7-9 lost
    let bad = dir.path().join("bad.hym");
    std::fs::write(&bad, &b).unwrap();

    // Without --keep-going: an error, and nothing written.
    let pc2 = dir.path().join("out.pc2");
    let out = hymesh().arg("decode").arg(&bad).arg("-o").arg(&pc2).output().unwrap();
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    // (Parsed in order, the damaged length word misplaces what follows: the error names where the
    // parse broke down, frame 7 or a later one.)
    assert!(err.contains("corrupt stream") && err.contains("--keep-going"), "{err}");
    assert!(!pc2.exists());

    // PC2: every frame present, lost ones hold the last intact frame before them.
    let out = hymesh().arg("decode").arg(&bad).arg("-o").arg(&pc2).args(["--keep-going", "--json"]).output().unwrap();
    assert_eq!(out.status.code(), Some(1), "{}", String::from_utf8_lossy(&out.stderr));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("lost frames 7-9"), "{err}");
    let j: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(j["intact_frames"], 17);
    assert_eq!(j["lost_frames"][0]["first"], 7);
    assert_eq!(j["lost_frames"][0]["last"], 9);
    let written = pc2_frames(&pc2);
    assert_eq!(written.len(), FRAMES);
    for f in 0..FRAMES {
        let want = if (7..10).contains(&f) { &reference[6] } else { &reference[f] };
        assert_eq!(&written[f], want, "frame {f}");
    }

    // OBJ folder: lost frames get no file, and a stale one under a lost frame's name is removed.
    let objdir = dir.path().join("objs");
    std::fs::create_dir(&objdir).unwrap();
    std::fs::write(objdir.join("frame_0008.obj"), "stale").unwrap();
    let out = hymesh()
        .arg("decode")
        .arg(&bad)
        .arg("-o")
        .arg(format!("{}/", objdir.display()))
        .arg("--keep-going")
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(1));
    for f in 0..FRAMES {
        let p = objdir.join(format!("frame_{f:04}.obj"));
        assert_eq!(p.exists(), !(7..10).contains(&f), "{}", p.display());
        if p.exists() {
            let m = hymesh::io::read_obj(&p).unwrap();
            assert_eq!(m.positions, reference[f]);
        }
    }

    // An intact stream: exit 0, nothing lost.
    let out = hymesh().arg("decode").arg(&good).arg("-o").arg(&pc2).args(["--keep-going", "--json"]).output().unwrap();
    assert_eq!(out.status.code(), Some(0));
    let j: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(j["lost_frames"].as_array().unwrap().len(), 0);
    assert_eq!(pc2_frames(&pc2), reference);

    // verify without --original.
    let out = hymesh().arg("verify").arg(&good).output().unwrap();
    assert_eq!(out.status.code(), Some(0));
    assert!(String::from_utf8_lossy(&out.stdout).starts_with("OK"));
    let out = hymesh().arg("verify").arg(&bad).output().unwrap();
    assert_eq!(out.status.code(), Some(1));
    let s = String::from_utf8_lossy(&out.stdout);
    // A damaged length word: frame 7 cannot be placed (its checksum fails, and the frame after it
    // does not follow it), so it is lost without a checksum of its own to report.
    assert!(s.contains("DAMAGED") && s.contains("lost frames 7-9"), "{s}");
    let out = hymesh().arg("verify").arg(&bad).arg("--json").output().unwrap();
    let j: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(j["ok"], false);
    assert_eq!(j["intact_frames"], 17);
    // Frames 7-9 are not placed (the scan resumes at key frame 10), so no located frame fails.
    assert_eq!(j["checksum_failures"], serde_json::json!([]));
    assert_eq!(j["lost_frames"][0]["count"], 3);

    // verify --original on the damaged stream: measured on the intact frames, still exit 1.
    let (base, tris) = grid(8, 6);
    let anim = animate(&base, &tris, FRAMES, Motion::Bend, 1.0, 0.0, 11);
    let orig = common::write_pc2(dir.path(), "orig", &anim);
    let out = hymesh().arg("verify").arg(&bad).arg("--original").arg(&orig).arg("--json").output().unwrap();
    assert_eq!(out.status.code(), Some(1));
    let j: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert!(j["max_error_over_bound"].as_f64().unwrap() <= 1.0);
    assert_eq!(j["damaged"], true);
    let out = hymesh().arg("verify").arg(&good).arg("--original").arg(&orig).output().unwrap();
    assert_eq!(out.status.code(), Some(0), "{}", String::from_utf8_lossy(&out.stdout));

    // Damage to the index alone: every frame written, exit 1, the damage named.
    let mut b = bytes.clone();
    let n = b.len();
    b[n - 20] ^= 0x01;
    std::fs::write(&bad, &b).unwrap();
    let out = hymesh().arg("decode").arg(&bad).arg("-o").arg(&pc2).arg("--keep-going").output().unwrap();
    assert_eq!(out.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&out.stderr).contains("index"));
    assert_eq!(pc2_frames(&pc2), reference);

    // Nothing decodable: an error, nothing written.
    let mut b = bytes.clone();
    let (first, _, _) = frame_region(&bytes);
    for x in &mut b[first..] {
        *x ^= 0xA5;
    }
    std::fs::write(&bad, &b).unwrap();
    let fresh = dir.path().join("fresh.pc2");
    let out = hymesh().arg("decode").arg(&bad).arg("-o").arg(&fresh).arg("--keep-going").output().unwrap();
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("no frame could be decoded"));
    assert!(!fresh.exists());
}
