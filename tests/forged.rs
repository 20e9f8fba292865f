//! Damage that moves bytes and forged files: a tolerant decode never labels a wrong frame intact,
//! strict decoding never accepts a frame out of place, and forged sizes are refused or decoded in
//! bounded memory.
#![allow(clippy::needless_range_loop)]

mod common;

use std::path::PathBuf;
use std::process::Command;
use std::sync::OnceLock;

use common::{animate, grid, Motion};
use hymesh::{DecodeOptions, Decoder, Device, EncodeOptions, Encoder, Error, Threshold};
use proptest::prelude::*;

fn hymesh() -> Command {
    Command::new(env!("CARGO_BIN_EXE_hymesh"))
}

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// A real stream and its intact decode.
struct Stream {
    bytes: Vec<u8>,
    frames: Vec<Vec<[f32; 3]>>,
}

impl Stream {
    fn new(bytes: Vec<u8>) -> Stream {
        let frames = Decoder::new(bytes.clone()).unwrap().decode_all().unwrap().frames;
        Stream { bytes, frames }
    }
    /// Byte spans (start, end) of every frame.
    fn spans(&self) -> Vec<(usize, usize)> {
        let dec = Decoder::new(self.bytes.clone()).unwrap();
        dec.frames().iter().map(|e| (e.start as usize, (e.offset + e.len as u64) as usize)).collect()
    }
}

fn encode(anim: &hymesh::Animation, pct: f64, kfi: u32) -> Vec<u8> {
    let o = EncodeOptions::new(Threshold::Percent(pct)).keyframe_interval(kfi).device(Device::Cpu);
    Encoder::new(o).encode(anim).unwrap().bytes
}

/// The bundled fox walk at key-frame intervals 5 and 3, and a generated bending grid (another
/// stream to splice in).
fn streams() -> &'static [Stream; 3] {
    static S: OnceLock<[Stream; 3]> = OnceLock::new();
    S.get_or_init(|| {
        let fox = hymesh::io::read_animation(&root().join("samples/fox-walk"), None).unwrap();
        let (base, tris) = grid(9, 7);
        let bend = animate(&base, &tris, 24, Motion::Bend, 1.0, 0.0, 5);
        [Stream::new(encode(&fox, 1.0, 5)), Stream::new(encode(&fox, 0.25, 3)), Stream::new(encode(&bend, 0.5, 4))]
    })
}

/// One edit of a stream's bytes.
#[derive(Clone, Debug)]
enum Edit {
    Insert {
        at: usize,
        bytes: Vec<u8>,
    },
    Delete {
        at: usize,
        len: usize,
    },
    Drop {
        frame: usize,
    },
    Duplicate {
        frame: usize,
        to: usize,
    },
    Swap {
        a: usize,
        b: usize,
    },
    Move {
        frame: usize,
        to: usize,
    },
    /// This stream up to `at`, then another stream from `from`.
    Splice {
        at: usize,
        other: usize,
        from: usize,
    },
}

fn apply(bytes: &[u8], spans: &[(usize, usize)], edit: &Edit) -> Vec<u8> {
    let n = spans.len();
    // Spans of the original, clamped to these bytes (a second edit sees moved bytes).
    let span = |f: usize| {
        let (s, e) = spans[f % n];
        (s.min(bytes.len()), e.min(bytes.len()))
    };
    let clamp = |x: usize| x % (bytes.len() + 1);
    let mut b = bytes.to_vec();
    match edit {
        Edit::Insert { at, bytes: ins } => {
            let at = clamp(*at);
            b.splice(at..at, ins.iter().copied());
        }
        Edit::Delete { at, len } => {
            let at = clamp(*at);
            b.drain(at..(at + len).min(b.len()));
        }
        Edit::Drop { frame } => {
            let (s, e) = span(*frame);
            b.drain(s..e);
        }
        Edit::Duplicate { frame, to } => {
            let (s, e) = span(*frame);
            let copy = bytes[s..e].to_vec();
            let at = span(*to).0;
            b.splice(at..at, copy);
        }
        Edit::Swap { a, b: c } => {
            let (x, y) = (span(*a.min(c)), span(*a.max(c)));
            if x.1 <= y.0 {
                let mut out = bytes[..x.0].to_vec();
                out.extend_from_slice(&bytes[y.0..y.1]);
                out.extend_from_slice(&bytes[x.1..y.0]);
                out.extend_from_slice(&bytes[x.0..x.1]);
                out.extend_from_slice(&bytes[y.1..]);
                b = out;
            }
        }
        Edit::Move { frame, to } => {
            let (s, e) = span(*frame);
            let moved: Vec<u8> = b.drain(s..e).collect();
            let at = span(*to).0.min(b.len());
            b.splice(at..at, moved);
        }
        Edit::Splice { at, other, from } => {
            let o = &streams()[*other % 3].bytes;
            b.truncate(clamp(*at));
            b.extend_from_slice(&o[from % o.len()..]);
        }
    }
    b
}

fn edit() -> impl Strategy<Value = Edit> {
    prop_oneof![
        (any::<usize>(), prop::collection::vec(any::<u8>(), 1..9)).prop_map(|(at, bytes)| Edit::Insert { at, bytes }),
        (any::<usize>(), 1usize..40).prop_map(|(at, len)| Edit::Delete { at, len }),
        any::<usize>().prop_map(|frame| Edit::Drop { frame }),
        (any::<usize>(), any::<usize>()).prop_map(|(frame, to)| Edit::Duplicate { frame, to }),
        (any::<usize>(), any::<usize>()).prop_map(|(a, b)| Edit::Swap { a, b }),
        (any::<usize>(), any::<usize>()).prop_map(|(frame, to)| Edit::Move { frame, to }),
        (any::<usize>(), any::<usize>(), any::<usize>()).prop_map(|(at, other, from)| Edit::Splice { at, other, from }),
    ]
}

/// The invariant: every frame a tolerant decode returns is the original's frame of that number,
/// and a strict decode either fails or returns exactly the original frames.
fn check(damaged: Vec<u8>, reference: &[Vec<[f32; 3]>]) -> Result<(), TestCaseError> {
    if let Ok(mut dec) = Decoder::new_tolerant(damaged.clone()) {
        let (frames, lost) = dec.decode_all_keep_going();
        prop_assert_eq!(frames.len(), dec.frame_count());
        for (f, got) in frames.iter().enumerate() {
            if let Some(p) = got {
                prop_assert!(f < reference.len() && *p == reference[f], "frame {} labelled intact but wrong", f);
            } else {
                prop_assert!(lost.iter().any(|l| l.frames.contains(&f)), "frame {} missing but not lost", f);
            }
        }
    }
    if let Ok(a) = Decoder::new(damaged).and_then(|mut d| d.decode_all()) {
        prop_assert!(a.frames == reference, "strict decode accepted a damaged stream with other frames");
    }
    Ok(())
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 300, ..ProptestConfig::default() })]

    #[test]
    fn keep_going_never_labels_a_wrong_frame_intact(which in 0usize..3, edits in prop::collection::vec(edit(), 1..3)) {
        let s = &streams()[which];
        let mut b = s.bytes.clone();
        for e in &edits {
            // Frame spans of the original: after a first edit they are only approximately right,
            // which makes the second edit another kind of damage.
            b = apply(&b, &s.spans(), e);
        }
        check(b, &s.frames)?;
    }
}

/// The issue's repros on the bundled sample: a dropped, a duplicated and two swapped frames.
#[test]
fn dropped_duplicated_and_swapped_frames_are_never_intact_in_the_wrong_place() {
    let s = &streams()[0];
    let spans = s.spans();
    let cases = [
        Edit::Drop { frame: 7 },
        Edit::Duplicate { frame: 7, to: 8 },
        Edit::Swap { a: 2, b: 3 },
        Edit::Move { frame: 12, to: 16 },
    ];
    for e in cases {
        let b = apply(&s.bytes, &spans, &e);
        // Strictly: refused.
        assert!(Decoder::new(b.clone()).and_then(|mut d| d.decode_all()).is_err(), "{e:?} accepted");
        let mut dec = Decoder::new_tolerant(b).unwrap();
        let (frames, lost) = dec.decode_all_keep_going();
        assert!(!lost.is_empty(), "{e:?}: nothing lost");
        let intact = frames.iter().filter(|f| f.is_some()).count();
        for (f, p) in frames.iter().enumerate() {
            if let Some(p) = p {
                assert_eq!(p, &s.frames[f], "{e:?}: frame {f}");
            }
        }
        // Only the damaged key-frame interval is lost (every 5th frame is a key frame).
        assert!(intact >= 22 - 10, "{e:?}: {intact} intact");
    }
    // Swapping frames 2 and 3 loses their interval, nothing else.
    let b = apply(&s.bytes, &spans, &Edit::Swap { a: 2, b: 3 });
    let lost: Vec<_> =
        Decoder::new_tolerant(b).unwrap().decode_all_keep_going().1.into_iter().map(|l| l.frames).collect();
    assert_eq!(lost, vec![2..5]);
}

/// A byte inserted or deleted anywhere among the frames loses at most the key-frame interval it
/// hits (the forward scan finds the next key frame), and labels nothing wrong.
#[test]
fn every_inserted_or_deleted_byte_loses_at_most_its_interval() {
    let s = &streams()[0];
    let spans = s.spans();
    let (first, last) = (spans[0].0, spans[spans.len() - 1].1);
    for at in first..last {
        let f = spans.iter().position(|&(a, e)| a <= at && at < e).unwrap();
        for b in [apply(&s.bytes, &spans, &Edit::Insert { at, bytes: vec![0] }), {
            let mut b = s.bytes.clone();
            b.remove(at);
            b
        }] {
            let mut dec = Decoder::new_tolerant(b).unwrap();
            let (frames, lost) = dec.decode_all_keep_going();
            for (g, p) in frames.iter().enumerate() {
                if let Some(p) = p {
                    assert_eq!(p, &s.frames[g], "byte {at}: frame {g}");
                }
            }
            let key = f / 5 * 5;
            assert!(
                lost.iter().all(|l| l.frames.start >= key.saturating_sub(5) && l.frames.end <= key + 5),
                "byte {at}: {lost:?}"
            );
        }
    }
}

/// The header, triangle block and coded frames (kind, coded stream without a key frame's prefix)
/// of a real stream.
type Pieces = (hymesh::Header, Vec<u8>, Vec<(hymesh::FrameKind, Vec<u8>)>);

fn pieces(bytes: &[u8]) -> Pieces {
    let l = hymesh::internals::parse(bytes).unwrap();
    let tri = bytes[l.triangles_offset as usize..][..l.triangles_len as usize].to_vec();
    let frames = (0..l.frames.len())
        .map(|f| {
            let e = l.frames[f];
            let skip = if e.kind == hymesh::FrameKind::Key { hymesh::internals::KEY_PREFIX_LEN } else { 0 };
            (e.kind, bytes[e.offset as usize + skip..(e.offset + e.len as u64) as usize].to_vec())
        })
        .collect();
    (l.header, tri, frames)
}

/// A valid stream of these pieces (every checksum right).
fn assemble(h: &hymesh::Header, tri: &[u8], frames: impl Iterator<Item = (hymesh::FrameKind, Vec<u8>)>) -> Vec<u8> {
    let mut w = hymesh::internals::Writer::new(Vec::new(), h, tri).unwrap();
    for (k, p) in frames {
        w.frame(k, &p).unwrap();
    }
    w.finish().unwrap()
}

/// A stream that claims `frames` frames of `vertices` vertices at one point, built from a real
/// two-frame encode whose inter frame is repeated: a few bytes a frame, each decoding to
/// `vertices` positions.
fn forge_long(vertices: usize, frames: u32) -> Vec<u8> {
    let anim = hymesh::Animation::new(vec![], vec![vec![[1.0f32, 2.0, 3.0]; vertices]; 2]).unwrap();
    let o = EncodeOptions::new(Threshold::Absolute(0.01)).device(Device::Cpu);
    let (mut h, tri, fr) = pieces(&Encoder::new(o).encode(&anim).unwrap().bytes);
    h.frame_count = frames;
    let (key, inter) = (fr[0].clone(), fr[1].clone());
    assemble(&h, &tri, std::iter::once(key).chain((1..frames).map(|_| inter.clone())))
}

/// Runs hymesh with its address space capped at `limit_mb` (so growing past it is an allocation
/// failure, which aborts: a non-zero, non-2 exit).
fn run_capped(limit_mb: u64, args: &[&str]) -> std::process::Output {
    let cmd = format!("ulimit -v {}; exec \"$0\" \"$@\"", limit_mb * 1024);
    Command::new("sh")
        .arg("-c")
        .arg(cmd)
        .arg(env!("CARGO_BIN_EXE_hymesh"))
        .args(args)
        .env("MALLOC_ARENA_MAX", "2")
        .output()
        .unwrap()
}

#[test]
fn a_long_forged_stream_decodes_and_verifies_in_bounded_memory() {
    // 2^17 vertices x 400 frames: 630 MB of positions if every frame were kept, from a file of a few
    // kilobytes. Decoded a frame at a time it needs a few tens of megabytes.
    let bytes = forge_long(1 << 17, 400);
    assert!(bytes.len() < 64 << 10, "{} bytes", bytes.len());
    let dir = tempfile::tempdir().unwrap();
    let hym = dir.path().join("long.hym");
    std::fs::write(&hym, &bytes).unwrap();
    let hym_s = hym.to_str().unwrap();
    for args in [vec!["verify", hym_s], vec!["decode", hym_s, "-o", dir.path().join("long.pc2").to_str().unwrap()]] {
        let out = run_capped(400, &args);
        assert_eq!(out.status.code(), Some(0), "{args:?}: {}", String::from_utf8_lossy(&out.stderr));
    }
    let pc2 = std::fs::metadata(dir.path().join("long.pc2")).unwrap().len();
    assert_eq!(pc2, 32 + 400 * 12 * (1 << 17));
}

#[test]
fn a_small_stream_claiming_millions_of_vertices_is_refused_before_allocating() {
    // A real stream of 2^20 vertices at one point, its key frame padded with zeros (which decode
    // the same) to the byte per 256 vertices that 2^26 vertices need: a 262 KB file.
    let anim_bytes = {
        let anim = hymesh::Animation::new(vec![], vec![vec![[1.0f32, 2.0, 3.0]; 1 << 20]]).unwrap();
        let o = EncodeOptions::new(Threshold::Absolute(0.01)).device(Device::Cpu);
        Encoder::new(o).encode(&anim).unwrap().bytes
    };
    let (mut h, tri, mut fr) = pieces(&anim_bytes);
    h.vertex_count = 1 << 26;
    fr[0].1.resize(((1 << 26) - 1024) / 256 + 1, 0);
    let forged = assemble(&h, &tri, fr.into_iter());
    assert!(forged.len() < 300 << 10);
    let h = hymesh::Header::read(&forged).unwrap();
    assert_eq!(h.vertex_count, 1 << 26);
    match Decoder::new(forged.clone()) {
        Err(Error::MemoryLimit { needed, limit, .. }) => assert!(needed > limit && limit == hymesh::DEFAULT_MAX_MEMORY),
        Err(e) => panic!("refused for another reason: {e}"),
        Ok(_) => panic!("opened"),
    }
    assert!(matches!(Decoder::new_tolerant(forged.clone()), Err(Error::MemoryLimit { .. })));
    // A lower limit refuses the honest stream too, and a raised one opens it.
    let small = DecodeOptions::new().max_memory(16 << 20);
    assert!(matches!(Decoder::with_options(anim_bytes.clone(), &small), Err(Error::MemoryLimit { .. })));
    assert!(Decoder::with_options(anim_bytes, &DecodeOptions::new().max_memory(1 << 30)).is_ok());
    // Every command refuses it with the message and exit 2, within 300 MB of address space.
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("forged.hym");
    std::fs::write(&p, &forged).unwrap();
    let ps = p.to_str().unwrap();
    let out_pc2 = dir.path().join("o.pc2");
    let out_s = out_pc2.to_str().unwrap();
    for args in [
        vec!["info", ps],
        vec!["verify", ps],
        vec!["decode", ps, "-o", out_s],
        vec!["decode", ps, "-o", out_s, "--keep-going"],
    ] {
        let out = run_capped(300, &args);
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{args:?}: {err}");
        assert!(err.contains("--max-memory") && err.contains("67108864 vertices"), "{args:?}: {err}");
    }
    assert!(!out_pc2.exists());
}

#[test]
fn a_pc2_header_whose_size_wraps_is_refused() {
    let dir = tempfile::tempdir().unwrap();
    let pc2 = dir.path().join("ovf.pc2");
    let mut b = b"POINTCACHE2\0".to_vec();
    for v in [1i32, 718524582] {
        b.extend_from_slice(&v.to_le_bytes());
    }
    b.extend_from_slice(&0f32.to_le_bytes());
    b.extend_from_slice(&1f32.to_le_bytes());
    b.extend_from_slice(&2139423913i32.to_le_bytes());
    b.resize(b.len() + 788, 0);
    std::fs::write(&pc2, &b).unwrap();
    std::fs::write(dir.path().join("ovf.obj"), "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n").unwrap();
    let e = hymesh::io::parse_pc2(&b, &pc2).unwrap_err().to_string();
    assert!(e.contains("truncated") && e.contains("more than 2^64"), "{e}");
    let out = run_capped(300, &["encode", pc2.to_str().unwrap(), "-o", "/dev/null", "--max-error", "0.1"]);
    assert_eq!(out.status.code(), Some(2), "{}", String::from_utf8_lossy(&out.stderr));
    let good = dir.path().join("good.hym");
    std::fs::write(&good, &streams()[0].bytes).unwrap();
    let out = run_capped(300, &["verify", good.to_str().unwrap(), "--original", pc2.to_str().unwrap()]);
    assert_eq!(out.status.code(), Some(2), "{}", String::from_utf8_lossy(&out.stderr));
}

#[test]
fn a_lattice_beyond_float32_is_refused() {
    let mut b = streams()[0].bytes.clone();
    let hl = u16::from_le_bytes([b[10], b[11]]) as usize;
    // The lattice origin's x (header fields: 4 counts, max error, extent, then the origin).
    b[12 + 32..12 + 40].copy_from_slice(&1e300f64.to_le_bytes());
    let c = hymesh::internals::crc(&b[..12 + hl]);
    b[12 + hl..16 + hl].copy_from_slice(&c.to_le_bytes());
    let e = Decoder::new(b.clone()).err().expect("refused").to_string();
    assert!(e.contains("float32"), "{e}");
    assert!(Decoder::new_tolerant(b).is_err());
}

fn status(cmd: &mut Command) -> (Option<i32>, String) {
    let out = cmd.output().unwrap();
    (out.status.code(), String::from_utf8_lossy(&out.stderr).into_owned())
}

#[test]
fn outputs_never_destroy_inputs_or_special_files() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    // An OBJ folder input: an output inside it is refused and the frame kept.
    let fr = d.join("fr");
    std::fs::create_dir(&fr).unwrap();
    let src = hymesh::io::obj_folder_files(&root().join("samples/fox-walk")).unwrap();
    for f in 0..3 {
        std::fs::copy(&src[f], fr.join(format!("frame_{f}.obj"))).unwrap();
    }
    let before = std::fs::read(fr.join("frame_1.obj")).unwrap();
    let (code, err) = status(hymesh().arg("encode").arg(&fr).arg("-o").arg(fr.join("frame_1.obj")).args([
        "--max-error-pct",
        "1",
        "--device",
        "cpu",
    ]));
    assert_eq!(code, Some(2), "{err}");
    assert!(err.contains("input"), "{err}");
    assert_eq!(std::fs::read(fr.join("frame_1.obj")).unwrap(), before);
    // /dev/null is written in place, not replaced by a regular file.
    let (code, err) =
        status(hymesh().arg("encode").arg(&fr).args(["-o", "/dev/null", "--max-error-pct", "1", "--device", "cpu"]));
    assert_eq!(code, Some(0), "{err}");
    use std::os::unix::fs::FileTypeExt;
    assert!(std::fs::metadata("/dev/null").unwrap().file_type().is_char_device());
    // decode -o NAME.obj is refused (it would write the PC2, then the mesh, over one file).
    let hym = d.join("fox.hym");
    std::fs::write(&hym, &streams()[0].bytes).unwrap();
    let (code, err) = status(hymesh().arg("decode").arg(&hym).arg("-o").arg(d.join("out.obj")));
    assert_eq!(code, Some(2), "{err}");
    assert!(!d.join("out.obj").exists());
    // A stream named in.obj decoded to -o in.pc2 would overwrite itself with the mesh.
    let disguised = d.join("in.obj");
    std::fs::write(&disguised, &streams()[0].bytes).unwrap();
    let (code, err) = status(hymesh().arg("decode").arg(&disguised).arg("-o").arg(d.join("in.pc2")));
    assert_eq!(code, Some(2), "{err}");
    assert_eq!(std::fs::read(&disguised).unwrap(), streams()[0].bytes);
    assert!(!d.join("in.pc2").exists());
    // out.obj a folder: nothing written, out.pc2 included.
    std::fs::create_dir(d.join("out.obj")).unwrap();
    let (code, err) = status(hymesh().arg("decode").arg(&hym).arg("-o").arg(d.join("out.pc2")));
    assert_eq!(code, Some(2), "{err}");
    assert!(!d.join("out.pc2").exists());
    // A folder output with a frame's name taken by a folder: no frame written.
    let od = d.join("od");
    std::fs::create_dir_all(od.join("frame_0005.obj")).unwrap();
    let (code, err) = status(hymesh().arg("decode").arg(&hym).arg("-o").arg(format!("{}/", od.display())));
    assert_eq!(code, Some(2), "{err}");
    assert_eq!(std::fs::read_dir(&od).unwrap().count(), 1, "only the folder that was there");
    // A temporary file an interrupted run left (its process gone) is removed by the next write.
    let stale = d.join(".again.hym.hymesh-4194303.tmp");
    std::fs::write(&stale, b"partial").unwrap();
    let (code, err) = status(hymesh().arg("encode").arg(&fr).arg("-o").arg(d.join("again.hym")).args([
        "--max-error-pct",
        "1",
        "--device",
        "cpu",
    ]));
    assert_eq!(code, Some(0), "{err}");
    assert!(!stale.exists() && d.join("again.hym").exists());
}

#[test]
fn a_batch_with_clashing_names_creates_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let (a, b) = (dir.path().join("a"), dir.path().join("b"));
    for p in [&a, &b] {
        std::fs::create_dir(p).unwrap();
        let (base, tris) = grid(4, 4);
        common::write_pc2(p, "walk", &animate(&base, &tris, 3, Motion::Rigid, 1.0, 0.0, 1));
    }
    let out = dir.path().join("out");
    let (code, err) = status(
        hymesh()
            .arg("encode")
            .arg(a.join("walk.pc2"))
            .arg(b.join("walk.pc2"))
            .arg("-o")
            .arg(format!("{}/", out.display()))
            .args(["--max-error-pct", "1"]),
    );
    assert_eq!(code, Some(2), "{err}");
    assert!(err.contains("would both write"), "{err}");
    assert!(!out.exists());
}

#[test]
fn shards_split_a_batch_by_position() {
    let dir = tempfile::tempdir().unwrap();
    let mut list = String::new();
    for i in 0..5 {
        let (base, tris) = grid(4, 4);
        common::write_pc2(dir.path(), &format!("s{i}"), &animate(&base, &tris, 3, Motion::Rigid, 1.0, 0.0, i));
        list.push_str(&format!("s{i}.pc2\n"));
    }
    std::fs::write(dir.path().join("list.txt"), list).unwrap();
    let out = dir.path().join("out");
    for k in 0..2 {
        let (code, err) = status(
            hymesh()
                .args(["-q", "encode", "--list"])
                .arg(dir.path().join("list.txt"))
                .arg("--shard")
                .arg(format!("{k}/2"))
                .arg("-o")
                .arg(format!("{}/", out.display()))
                .args(["--max-error-pct", "1", "--device", "cpu"]),
        );
        assert_eq!(code, Some(0), "{err}");
        let mut names: Vec<String> =
            std::fs::read_dir(&out).unwrap().map(|e| e.unwrap().file_name().to_string_lossy().into_owned()).collect();
        names.sort();
        let want: Vec<String> = (0..5).filter(|i| i % 2 <= k).map(|i| format!("s{i}.hym")).collect();
        assert_eq!(names, want, "after shard {k}/2");
    }
    let (code, err) = status(hymesh().args(["encode", "x.pc2", "--shard", "2/2", "-o", "o/", "--max-error", "1"]));
    assert_eq!(code, Some(2));
    assert!(err.contains("K/N"), "{err}");
}

#[test]
fn gltf_buffers_stay_in_the_gltf_folder() {
    let dir = tempfile::tempdir().unwrap();
    let inner = dir.path().join("assets");
    std::fs::create_dir(&inner).unwrap();
    std::fs::write(dir.path().join("secret.bin"), [0u8; 64]).unwrap();
    for uri in ["../secret.bin", "/etc/hostname", "file:///etc/hostname", "sub/../../secret.bin"] {
        let gltf = format!(
            r#"{{"asset":{{"version":"2.0"}},"buffers":[{{"uri":"{uri}","byteLength":64}}],"scenes":[{{"nodes":[]}}],"scene":0}}"#
        );
        let p = inner.join("m.gltf");
        std::fs::write(&p, gltf).unwrap();
        let Err(e) = hymesh::gltf::read_gltf(&p, None, 30.0) else { panic!("{uri}: read") };
        let e = e.to_string();
        assert!(e.contains("outside the glTF's folder") || e.contains("unsupported URI"), "{uri}: {e}");
        assert!(!e.contains("64"), "{uri}: the error must not tell the other file's size: {e}");
    }
}

#[test]
fn old_streams_still_decode_with_recovery() {
    // Version 7 and older have no bound checksums: their tolerant parse trusts only what the index
    // and every checksum agree on. An intact old stream decodes fully either way.
    for name in ["fox-walk-0.1-v7.hym", "lanes-v6.hym", "bend-v5.hym"] {
        let bytes = std::fs::read(root().join("tests/data").join(name)).unwrap();
        let strict = Decoder::new(bytes.clone()).unwrap().decode_all().unwrap().frames;
        let (frames, lost) = Decoder::new_tolerant(bytes).unwrap().decode_all_keep_going();
        assert!(lost.is_empty(), "{name}");
        assert_eq!(frames.into_iter().map(Option::unwrap).collect::<Vec<_>>(), strict, "{name}");
    }
}
