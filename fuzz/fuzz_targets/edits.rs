//! Structure-aware damage to real streams: the input is an edit script over one of the streams in
//! `fuzz/streams/` (and any folders in `HYMESH_FUZZ_STREAMS`, separated by `:`). The script moves,
//! drops, duplicates and swaps whole frames, inserts, deletes and flips bytes, and splices the
//! stream with another one at frame boundaries or anywhere, without ever recomputing a checksum:
//! the damage that changing a length, losing a frame or joining two files does.
//!
//! The invariants, against the undamaged stream's decode (made once, at start-up):
//! - `Decoder::new_tolerant` + `decode_all_keep_going` never labels a wrong frame intact: every
//!   frame it returns as `Some` is bit-identical to the undamaged decode of that frame number;
//! - strict `Decoder::new` + `decode_all` either fails or returns exactly the undamaged frames and
//!   triangles.
//!
//! Streams of a format version before `BINDS_FRAMES` do not bind a frame to its number and stream,
//! so they cannot meet the first invariant under moves and splices; for them only the absence of
//! panics is checked, unless `HYMESH_EDITS_ALL_VERSIONS=1` (which shows the old formats' failure).
#![no_main]

use std::path::PathBuf;
use std::sync::OnceLock;

use hymesh::Decoder;
use libfuzzer_sys::fuzz_target;

/// The first format version whose frame checksums bind each frame to its number and stream.
const BINDS_FRAMES: u16 = 9;

/// Most edits per script (each costs a copy of the stream).
const MAX_EDITS: usize = 16;

type Frame = Vec<[f32; 3]>;

/// A stream cut into its pieces: header and triangle block, each frame's bytes, index and trailer.
#[derive(Clone)]
struct Pieces {
    head: Vec<u8>,
    frames: Vec<Vec<u8>>,
    tail: Vec<u8>,
}

impl Pieces {
    fn join(&self) -> Vec<u8> {
        let mut out = self.head.clone();
        for f in &self.frames {
            out.extend_from_slice(f);
        }
        out.extend_from_slice(&self.tail);
        out
    }
}

struct Stream {
    name: String,
    version: u16,
    pieces: Pieces,
    decoded: Vec<Frame>,
    triangles: Vec<[u32; 3]>,
}

fn load(path: &std::path::Path) -> Option<Stream> {
    let bytes = std::fs::read(path).ok()?;
    let mut dec = Decoder::new(bytes.clone()).ok()?;
    let entries = dec.frames().to_vec();
    let version = dec.header().version;
    let anim = dec.decode_all().ok()?;
    let first = entries.first()?.start as usize;
    let mut frames = Vec::with_capacity(entries.len());
    let mut end = first;
    for e in &entries {
        assert_eq!(e.start as usize, end, "{}: frames not contiguous", path.display());
        end = e.offset as usize + e.len as usize;
        frames.push(bytes[e.start as usize..end].to_vec());
    }
    let pieces = Pieces { head: bytes[..first].to_vec(), frames, tail: bytes[end..].to_vec() };
    assert!(pieces.join() == bytes);
    Some(Stream {
        name: path.file_name()?.to_string_lossy().into_owned(),
        version,
        pieces,
        decoded: anim.frames,
        triangles: anim.triangles,
    })
}

fn streams() -> &'static [Stream] {
    static S: OnceLock<Vec<Stream>> = OnceLock::new();
    S.get_or_init(|| {
        let mut dirs = vec![PathBuf::from(concat!(env!("CARGO_MANIFEST_DIR"), "/streams"))];
        if let Ok(extra) = std::env::var("HYMESH_FUZZ_STREAMS") {
            dirs.extend(extra.split(':').filter(|s| !s.is_empty()).map(PathBuf::from));
        }
        let mut out = Vec::new();
        for d in dirs {
            let mut files: Vec<PathBuf> =
                std::fs::read_dir(&d).map(|r| r.filter_map(|e| e.ok().map(|e| e.path())).collect()).unwrap_or_default();
            files.retain(|p| p.extension().is_some_and(|x| x == "hym"));
            files.sort();
            for f in files {
                match load(&f) {
                    Some(s) => out.push(s),
                    None => eprintln!("edits: {} is not an intact stream; skipped", f.display()),
                }
            }
        }
        assert!(!out.is_empty(), "edits: no streams (fuzz/streams/*.hym, HYMESH_FUZZ_STREAMS)");
        eprintln!(
            "edits: {} streams: {}",
            out.len(),
            out.iter()
                .map(|s| format!("{} (v{}, {} frames)", s.name, s.version, s.decoded.len()))
                .collect::<Vec<_>>()
                .join(", ")
        );
        out
    })
}

fn all_versions() -> bool {
    static A: OnceLock<bool> = OnceLock::new();
    *A.get_or_init(|| std::env::var("HYMESH_EDITS_ALL_VERSIONS").is_ok_and(|v| v == "1"))
}

struct Script<'a>(&'a [u8]);

impl Script<'_> {
    fn u8(&mut self) -> Option<u8> {
        let (&b, rest) = self.0.split_first()?;
        self.0 = rest;
        Some(b)
    }
    fn u16(&mut self) -> Option<usize> {
        Some(u16::from_le_bytes([self.u8()?, self.u8()?]) as usize)
    }
    /// An index below `n` (`n > 0`).
    fn pick(&mut self, n: usize) -> Option<usize> {
        Some(self.u16()? % n)
    }
}

/// One piece of a stream by number: 0 the head, 1..=F the frames, F + 1 the tail.
fn piece(p: &mut Pieces, i: usize) -> &mut Vec<u8> {
    let f = p.frames.len();
    match i {
        0 => &mut p.head,
        i if i <= f => &mut p.frames[i - 1],
        _ => &mut p.tail,
    }
}

/// Applies the script; returns the damaged stream and a description of the edits.
fn apply(s: &mut Script, base: &Pieces, all: &[Stream]) -> (Pieces, Vec<String>) {
    let mut p = base.clone();
    let mut log = Vec::new();
    while log.len() < MAX_EDITS {
        let Some(op) = s.u8() else { break };
        let n = p.frames.len();
        let done = (|| -> Option<String> {
            match op % 9 {
                0 if n > 0 => {
                    let i = s.pick(n)?;
                    p.frames.remove(i);
                    Some(format!("drop frame {i}"))
                }
                1 if n > 0 => {
                    let (i, j) = (s.pick(n)?, s.pick(n + 1)?);
                    let f = p.frames[i].clone();
                    p.frames.insert(j, f);
                    Some(format!("duplicate frame {i} to {j}"))
                }
                2 if n > 0 => {
                    let (i, j) = (s.pick(n)?, s.pick(n)?);
                    let f = p.frames.remove(i);
                    p.frames.insert(j, f);
                    Some(format!("move frame {i} to {j}"))
                }
                3 if n > 0 => {
                    let (i, j) = (s.pick(n)?, s.pick(n)?);
                    p.frames.swap(i, j);
                    Some(format!("swap frames {i} and {j}"))
                }
                4 => {
                    let k = s.pick(n + 2)?;
                    let (len, at, value) = (1 + s.u8()? as usize % 16, s.u16()?, s.u8()?);
                    let b = piece(&mut p, k);
                    let at = at % (b.len() + 1);
                    b.splice(at..at, std::iter::repeat_n(value, len));
                    Some(format!("insert {len} × {value:#04x} at byte {at} of piece {k}"))
                }
                5 => {
                    let k = s.pick(n + 2)?;
                    let (len, at) = (1 + s.u8()? as usize % 16, s.u16()?);
                    let b = piece(&mut p, k);
                    if b.is_empty() {
                        return None;
                    }
                    let at = at % b.len();
                    let end = (at + len).min(b.len());
                    b.drain(at..end);
                    Some(format!("delete bytes {at}..{end} of piece {k}"))
                }
                6 => {
                    let k = s.pick(n + 2)?;
                    let (at, x) = (s.u16()?, s.u8()?.max(1));
                    let b = piece(&mut p, k);
                    if b.is_empty() {
                        return None;
                    }
                    let at = at % b.len();
                    b[at] ^= x;
                    Some(format!("xor byte {at} of piece {k} with {x:#04x}"))
                }
                // Splice at frame boundaries: our frames before i, then another stream's frames from
                // j and its tail.
                7 => {
                    let o = &all[s.pick(all.len())?];
                    let (i, j) = (s.pick(n + 1)?, s.pick(o.pieces.frames.len() + 1)?);
                    p.frames.truncate(i);
                    p.frames.extend_from_slice(&o.pieces.frames[j..]);
                    p.tail = o.pieces.tail.clone();
                    Some(format!("splice: frames ..{i}, then {}'s frames {j}.. and tail", o.name))
                }
                // Splice anywhere after the head: our bytes up to a point in frame i (or the tail),
                // then another stream's bytes from a point in its frame j (or its tail).
                8 => {
                    let o = &all[s.pick(all.len())?];
                    let m = o.pieces.frames.len();
                    let (i, a, j, b) = (s.pick(n + 1)?, s.u16()?, s.pick(m + 1)?, s.u16()?);
                    let mut q = o.pieces.clone();
                    let ours = piece(&mut p, i + 1).clone();
                    let theirs = piece(&mut q, j + 1).clone();
                    let (a, b) = (a % (ours.len() + 1), b % (theirs.len() + 1));
                    let mut joined = ours[..a].to_vec();
                    joined.extend_from_slice(&theirs[b..]);
                    p.frames.truncate(i);
                    p.frames.push(joined);
                    if j < m {
                        p.frames.extend_from_slice(&q.frames[j + 1..]);
                        p.tail = q.tail;
                    } else {
                        p.tail = Vec::new();
                    }
                    Some(format!(
                        "splice: bytes ..{a} of piece {}, then {}'s bytes {b}.. of piece {}",
                        i + 1,
                        o.name,
                        j + 1
                    ))
                }
                _ => None,
            }
        })();
        match done {
            Some(d) => log.push(d),
            None => break,
        }
    }
    (p, log)
}

fuzz_target!(|data: &[u8]| {
    let all = streams();
    let mut s = Script(data);
    let Some(pick) = s.u8() else { return };
    let base = &all[pick as usize % all.len()];
    let (damaged, log) = apply(&mut s, &base.pieces, all);
    let bytes = damaged.join();
    let check = base.version >= BINDS_FRAMES || all_versions();
    let what = || format!("{} after {:?}", base.name, log);

    if let Ok(mut dec) = Decoder::new_tolerant(bytes.clone()) {
        let (frames, lost) = dec.decode_all_keep_going();
        assert_eq!(frames.len(), dec.frame_count());
        if check {
            for (f, got) in frames.iter().enumerate() {
                if let Some(got) = got {
                    assert!(
                        base.decoded.get(f) == Some(got),
                        "{}: keep-going labels frame {f} intact, but it is not the undamaged frame {f} \
                         ({} frames intact of {}, {} lost ranges)",
                        what(),
                        frames.iter().flatten().count(),
                        frames.len(),
                        lost.len()
                    );
                }
            }
            if bytes == base.pieces.join() {
                assert!(lost.is_empty(), "{}: the undamaged stream loses frames", what());
            }
        }
    }
    if let Ok(anim) = Decoder::new(bytes.clone()).and_then(|mut d| d.decode_all()) {
        if check {
            assert!(
                anim.frames == base.decoded && anim.triangles == base.triangles,
                "{}: strict decoding accepts the damaged stream ({} frames) with frames that differ",
                what(),
                anim.frames.len()
            );
        }
    }
});
