//! The streaming API: frames in one at a time, memory bounded, output identical to the batch encoder;
//! frames out one at a time with seeking.

use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::atomic::{AtomicUsize, Ordering};

use hymesh::synthetic::{tube_frame, tube_shape, tube_triangles};
use hymesh::{Animation, Decoder, Device, EncodeOptions, Encoder, Mode, StreamEncoder, Threshold};

/// Counts live heap bytes and their peak.
struct Counting;
static LIVE: AtomicUsize = AtomicUsize::new(0);
static PEAK: AtomicUsize = AtomicUsize::new(0);

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, l: Layout) -> *mut u8 {
        let p = unsafe { System.alloc(l) };
        if !p.is_null() {
            let now = LIVE.fetch_add(l.size(), Ordering::Relaxed) + l.size();
            PEAK.fetch_max(now, Ordering::Relaxed);
        }
        p
    }
    unsafe fn dealloc(&self, p: *mut u8, l: Layout) {
        unsafe { System.dealloc(p, l) };
        LIVE.fetch_sub(l.size(), Ordering::Relaxed);
    }
}

#[global_allocator]
static A: Counting = Counting;

/// The heap counters are global: the tests of this file take turns, so that one test's allocations
/// never count in another's peak.
static SERIAL: std::sync::Mutex<()> = std::sync::Mutex::new(());

fn serial() -> std::sync::MutexGuard<'static, ()> {
    SERIAL.lock().unwrap_or_else(|e| e.into_inner())
}

fn opts(mode: Mode, kfi: u32, limit: f64) -> EncodeOptions {
    let mut o = EncodeOptions::new(Threshold::Absolute(0.002));
    o.device = Device::Cpu;
    o.mode = mode;
    o.keyframe_interval = kfi;
    o.magnitude_limit = Some(limit);
    o
}

#[test]
fn stream_equals_batch() {
    let _turn = serial();
    let (r, s) = tube_shape(3000);
    let tris = tube_triangles(r, s);
    let frames: Vec<Vec<[f32; 3]>> = (0..25).map(|f| tube_frame(r, s, f as f32 / 24.0)).collect();
    let anim = Animation::new(tris.clone(), frames.clone()).unwrap();
    for (mode, kfi) in [(Mode::Best, 0), (Mode::Best, 7), (Mode::Hybrid, 10), (Mode::Delta, 0)] {
        let o = opts(mode, kfi, 10.0);
        let batch = Encoder::new(o.clone()).encode(&anim).unwrap().bytes;
        let mut enc = StreamEncoder::new(std::io::Cursor::new(Vec::new()), &tris, &frames[0], o).unwrap();
        for f in &frames[1..] {
            enc.push_frame(f).unwrap();
        }
        let (out, stats) = enc.finish().unwrap();
        assert_eq!(stats.frames.len(), 25);
        assert!(out.into_inner() == batch, "{mode:?} interval {kfi}: stream differs from batch");
    }
}

#[test]
fn stream_rejects_bad_frames() {
    let _turn = serial();
    let (r, s) = tube_shape(200);
    let tris = tube_triangles(r, s);
    let f0 = tube_frame(r, s, 0.0);
    let mut enc = StreamEncoder::new(std::io::Cursor::new(Vec::new()), &tris, &f0, opts(Mode::Best, 0, 10.0)).unwrap();
    let e = enc.push_frame(&f0[1..]).unwrap_err().to_string();
    assert!(e.contains("frame 1 has"), "{e}");
    let mut far = f0.clone();
    far[3][1] = 1e4;
    let e = enc.push_frame(&far).unwrap_err().to_string();
    assert!(e.contains("magnitude limit"), "{e}");
    let mut nan = f0.clone();
    nan[5][2] = f32::NAN;
    let e = enc.push_frame(&nan).unwrap_err().to_string();
    assert!(e.contains("vertex 5"), "{e}");
    // The stream is still usable after rejected frames.
    enc.push_frame(&f0).unwrap();
    let (out, _) = enc.finish().unwrap();
    assert_eq!(Decoder::new(out.into_inner()).unwrap().frame_count(), 2);
}

/// Streams `frames` frames of a 20k-vertex tube into a file; returns the peak heap and the file.
fn stream_to_file(frames: usize, dir: &std::path::Path) -> (usize, Vec<u8>) {
    let (r, s) = tube_shape(20_000);
    let tris = tube_triangles(r, s);
    let f0 = tube_frame(r, s, 0.0);
    let path = dir.join(format!("long-{frames}.hym"));
    let file = std::io::BufWriter::new(std::fs::File::create(&path).unwrap());
    let base = LIVE.load(Ordering::Relaxed);
    PEAK.store(base, Ordering::Relaxed);
    let mut enc = StreamEncoder::new(file, &tris, &f0, opts(Mode::Best, 30, 10.0)).unwrap();
    for f in 1..frames {
        enc.push_frame(&tube_frame(r, s, f as f32 / 60.0)).unwrap();
    }
    drop(enc.finish().unwrap());
    let peak = PEAK.load(Ordering::Relaxed) - base;
    (peak, std::fs::read(&path).unwrap())
}

/// A long sequence streamed through encoder and decoder keeps memory bounded: the peak heap does not
/// grow with the sequence's length and stays within a few key-frame intervals.
#[test]
fn streaming_memory_is_bounded() {
    let _turn = serial();
    let dir = tempfile::tempdir().unwrap();
    let (r, s) = tube_shape(20_000);
    let v = r * s;
    let frame_bytes = v * 12;
    let (short_peak, _) = stream_to_file(60, dir.path());
    let frames = 300;
    let (peak, bytes) = stream_to_file(frames, dir.path());
    eprintln!(
        "encode: {v} vertices x {frames} frames ({} MB raw), output {} KB, peak heap {} KB = {:.1} frames \
         (60 frames: {} KB)",
        (frames * frame_bytes) >> 20,
        bytes.len() >> 10,
        peak >> 10,
        peak as f64 / frame_bytes as f64,
        short_peak >> 10
    );
    assert!(peak <= short_peak + short_peak / 5, "peak grows with length: {peak} vs {short_peak}");
    // Best mode compares whole key-frame intervals (30 frames here) coded two ways: a few intervals' worth.
    assert!(peak < 4 * 30 * frame_bytes, "peak {peak} bytes = {} frames", peak / frame_bytes);

    // Decode frame by frame, with seeks.
    let base = LIVE.load(Ordering::Relaxed);
    PEAK.store(base, Ordering::Relaxed);
    let bytes_len = bytes.len();
    let mut dec = Decoder::new(bytes).unwrap();
    let mut checksum = 0f64;
    for f in (0..frames).chain([250, 10, 299, 0]) {
        let fr = dec.decode_frame(f).unwrap();
        checksum += fr[f % v][0] as f64;
    }
    let peak = PEAK.load(Ordering::Relaxed) - base;
    eprintln!(
        "decode: {} KB stream held by the decoder; peak heap while decoding {} KB = {:.1} frames (checksum {checksum})",
        bytes_len >> 10,
        peak >> 10,
        peak as f64 / frame_bytes as f64
    );
    // What the decoder holds is per vertex, not per frame of the sequence: the triangles and two
    // adjacencies (the mesh's, with its fixed-size neighbour slots and key-frame parallelograms, and,
    // with twins, the welded one), the last two frames, the predictive coder's buffers (per-vertex
    // motion, velocities, the spare frame) and the frame it returns; while the stream opens, the
    // triangle decoder's open edges: about 23 frames' worth of 12-byte vertices here.
    assert!(peak < 24 * frame_bytes, "decoder peak {peak} bytes");
}
