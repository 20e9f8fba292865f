//! Decoding off the UI thread. A worker thread owns its own [`hymesh::Decoder`] and keeps a small
//! cache of decoded frames around the playhead: the wanted frame first, then the frames after it
//! (wrapping when looping), a few behind for stepping back. Frames in sequence decode
//! incrementally; a jump uses [`hymesh::Decoder::decode_frame`], which seeks from the nearest key
//! frame. Normals are computed here too, so the UI thread only uploads.

use std::collections::{BTreeMap, BTreeSet};
use std::sync::{Arc, Condvar, Mutex, MutexGuard};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use hymesh::Decoder;

use crate::mesh::vertex_normals;

/// One decoded frame, ready to draw.
#[derive(Debug)]
pub struct DecodedFrame {
    pub index: usize,
    pub positions: Arc<Vec<[f32; 3]>>,
    pub normals: Arc<Vec<[f32; 3]>>,
    /// Seconds `decode_frame` took for it (including any seek from a key frame).
    pub decode_seconds: f64,
}

/// Running totals of the worker's decoding.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct DecodeStats {
    pub frames: usize,
    pub seconds: f64,
    /// Decodes that did not continue from the previous frame (seeks).
    pub seeks: usize,
}

impl DecodeStats {
    pub fn frames_per_second(&self) -> f64 {
        if self.seconds > 0.0 {
            self.frames as f64 / self.seconds
        } else {
            0.0
        }
    }
}

/// How many frames the cache holds ahead of and behind the playhead.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Window {
    pub ahead: usize,
    pub behind: usize,
}

impl Default for Window {
    fn default() -> Self {
        Window { ahead: 24, behind: 4 }
    }
}

/// The frames to have decoded for playhead `want`, in the order to decode them.
pub fn wanted_frames(want: usize, frame_count: usize, looping: bool, w: Window) -> Vec<usize> {
    if frame_count == 0 {
        return Vec::new();
    }
    let want = want.min(frame_count - 1);
    let ahead = w.ahead.min(frame_count - 1);
    let mut v: Vec<usize> =
        (0..=ahead)
            .filter_map(|d| {
                if looping {
                    Some((want + d) % frame_count)
                } else {
                    (want + d < frame_count).then_some(want + d)
                }
            })
            .collect();
    for d in 1..=w.behind {
        let f = if looping {
            Some((want + frame_count * (d / frame_count + 1) - d) % frame_count)
        } else {
            want.checked_sub(d)
        };
        if let Some(f) = f {
            if !v.contains(&f) {
                v.push(f);
            }
        }
    }
    v
}

struct Shared {
    want: usize,
    looping: bool,
    window: Window,
    cache: BTreeMap<usize, Arc<DecodedFrame>>,
    errors: BTreeMap<usize, String>,
    stats: DecodeStats,
    quit: bool,
}

/// The decoding thread and its cache.
pub struct FrameSource {
    shared: Arc<(Mutex<Shared>, Condvar)>,
    frame_count: usize,
    thread: Option<JoinHandle<()>>,
}

fn lock(m: &Mutex<Shared>) -> MutexGuard<'_, Shared> {
    m.lock().unwrap_or_else(|e| e.into_inner())
}

impl FrameSource {
    /// Starts the worker on `decoder`; `notify` is called when the frame last asked for with
    /// [`FrameSource::request`] is decoded or fails (the app asks egui for a repaint there). Frames
    /// read ahead do not call it: playback repaints on its own clock when it reaches them, and an
    /// extra repaint per read-ahead frame costs a whole redraw on a software rasterizer.
    pub fn spawn(decoder: Decoder, window: Window, notify: Box<dyn Fn() + Send>) -> FrameSource {
        let frame_count = decoder.frame_count();
        let shared = Arc::new((
            Mutex::new(Shared {
                want: 0,
                looping: true,
                window,
                cache: BTreeMap::new(),
                errors: BTreeMap::new(),
                stats: DecodeStats::default(),
                quit: false,
            }),
            Condvar::new(),
        ));
        let s2 = Arc::clone(&shared);
        let thread = std::thread::Builder::new()
            .name("hymesh-decode".into())
            .spawn(move || worker(decoder, s2, notify))
            .expect("spawn decoding thread");
        FrameSource { shared, frame_count, thread: Some(thread) }
    }

    pub fn frame_count(&self) -> usize {
        self.frame_count
    }

    /// Tells the worker where the playhead is.
    pub fn request(&self, frame: usize, looping: bool) {
        let (m, cv) = &*self.shared;
        let mut s = lock(m);
        let frame = frame.min(self.frame_count.saturating_sub(1));
        if s.want != frame || s.looping != looping {
            s.want = frame;
            s.looping = looping;
            cv.notify_all();
        }
    }

    /// The frame if it is decoded.
    pub fn get(&self, frame: usize) -> Option<Arc<DecodedFrame>> {
        lock(&self.shared.0).cache.get(&frame).cloned()
    }

    /// The decoded frame nearest before `frame` (for showing something while it decodes).
    pub fn nearest_before(&self, frame: usize) -> Option<Arc<DecodedFrame>> {
        lock(&self.shared.0).cache.range(..=frame).next_back().map(|(_, f)| Arc::clone(f))
    }

    /// Requests `frame` and blocks until it is decoded or failed, or `timeout` passes.
    pub fn wait_for(&self, frame: usize, looping: bool, timeout: Duration) -> Result<Arc<DecodedFrame>, String> {
        self.request(frame, looping);
        let deadline = Instant::now() + timeout;
        let (m, _) = &*self.shared;
        loop {
            {
                let s = lock(m);
                if let Some(f) = s.cache.get(&frame) {
                    return Ok(Arc::clone(f));
                }
                if let Some(e) = s.errors.get(&frame) {
                    return Err(e.clone());
                }
            }
            if Instant::now() >= deadline {
                return Err(format!("frame {frame} not decoded within {timeout:?}"));
            }
            std::thread::sleep(Duration::from_millis(2));
        }
    }

    /// The decoder's error for `frame`, if decoding it failed.
    pub fn error(&self, frame: usize) -> Option<String> {
        lock(&self.shared.0).errors.get(&frame).cloned()
    }

    /// The first decoding error seen, if any: (frame, message).
    pub fn first_error(&self) -> Option<(usize, String)> {
        lock(&self.shared.0).errors.iter().next().map(|(f, e)| (*f, e.clone()))
    }

    pub fn stats(&self) -> DecodeStats {
        lock(&self.shared.0).stats
    }

    /// Frames now in the cache.
    pub fn cached(&self) -> BTreeSet<usize> {
        lock(&self.shared.0).cache.keys().copied().collect()
    }
}

impl Drop for FrameSource {
    fn drop(&mut self) {
        {
            let (m, cv) = &*self.shared;
            lock(m).quit = true;
            cv.notify_all();
        }
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }
}

fn worker(mut decoder: Decoder, shared: Arc<(Mutex<Shared>, Condvar)>, notify: Box<dyn Fn() + Send>) {
    let (m, cv) = &*shared;
    let n = decoder.frame_count();
    let triangles = decoder.triangles().to_vec();
    let mut last: Option<usize> = None;
    loop {
        let frame = {
            let mut s = lock(m);
            loop {
                if s.quit {
                    return;
                }
                let wanted = wanted_frames(s.want, n, s.looping, s.window);
                s.cache.retain(|f, _| wanted.contains(f));
                if let Some(&f) = wanted.iter().find(|f| !s.cache.contains_key(f) && !s.errors.contains_key(f)) {
                    break f;
                }
                s = cv.wait(s).unwrap_or_else(|e| e.into_inner());
            }
        };
        let t0 = Instant::now();
        let res = decoder.decode_frame(frame);
        let dt = t0.elapsed().as_secs_f64();
        let seek = last.is_none_or(|l| l + 1 != frame);
        last = if res.is_ok() { Some(frame) } else { None };
        let done = res.map(|positions| {
            let normals = vertex_normals(&positions, &triangles);
            DecodedFrame {
                index: frame,
                positions: Arc::new(positions),
                normals: Arc::new(normals),
                decode_seconds: dt,
            }
        });
        let wanted_now = {
            let mut s = lock(m);
            match done {
                Ok(f) => {
                    s.stats.frames += 1;
                    s.stats.seconds += dt;
                    s.stats.seeks += seek as usize;
                    s.cache.insert(frame, Arc::new(f));
                }
                Err(e) => {
                    s.errors.insert(frame, e.to_string());
                }
            }
            s.want == frame
        };
        if wanted_now {
            notify();
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use hymesh::{Animation, Device, EncodeOptions, Encoder, Threshold};

    fn stream(frames: usize, key_interval: u32) -> (Animation, Vec<u8>) {
        let fr: Vec<Vec<[f32; 3]>> = (0..frames)
            .map(|f| {
                let t = f as f32 * 0.1;
                vec![[t.sin(), 0.0, 0.0], [1.0, t.cos(), 0.0], [0.0, 1.0, t * 0.1], [1.0, 1.0, 0.5]]
            })
            .collect();
        let anim = Animation::new(vec![[0, 1, 2], [1, 3, 2]], fr).unwrap();
        let mut opts = EncodeOptions::new(Threshold::Absolute(0.001));
        opts.device = Device::Cpu;
        opts.keyframe_interval = key_interval;
        let enc = Encoder::new(opts).encode(&anim).unwrap();
        (anim, enc.bytes)
    }

    #[test]
    fn window_order_and_wrapping() {
        let w = Window { ahead: 3, behind: 2 };
        assert_eq!(wanted_frames(5, 100, true, w), vec![5, 6, 7, 8, 4, 3]);
        assert_eq!(wanted_frames(98, 100, true, w), vec![98, 99, 0, 1, 97, 96]);
        assert_eq!(wanted_frames(98, 100, false, w), vec![98, 99, 97, 96]);
        assert_eq!(wanted_frames(0, 100, true, w), vec![0, 1, 2, 3, 99, 98]);
        assert_eq!(wanted_frames(0, 100, false, w), vec![0, 1, 2, 3]);
        // Tiny streams: no duplicates.
        assert_eq!(wanted_frames(1, 3, true, w), vec![1, 2, 0]);
        assert!(wanted_frames(0, 0, true, w).is_empty());
        assert_eq!(wanted_frames(500, 10, false, w), vec![9, 8, 7]);
    }

    #[test]
    fn worker_decodes_what_the_decoder_decodes_and_keeps_ahead() {
        let (_, bytes) = stream(40, 8);
        let mut reference = Decoder::new(bytes.clone()).unwrap();
        let src = FrameSource::spawn(Decoder::new(bytes).unwrap(), Window { ahead: 5, behind: 1 }, Box::new(|| {}));
        // Seeks in any order give the sequential decoder's frames, bit for bit.
        for f in [0usize, 17, 3, 39, 38, 25] {
            let got = src.wait_for(f, false, Duration::from_secs(20)).unwrap();
            assert_eq!(got.index, f);
            assert_eq!(*got.positions, reference.decode_frame(f).unwrap());
            assert_eq!(got.normals.len(), 4);
        }
        // After settling on frame 10, the frames ahead get decoded without being asked for.
        src.wait_for(10, false, Duration::from_secs(20)).unwrap();
        let deadline = Instant::now() + Duration::from_secs(20);
        while (10..=15).any(|f| src.get(f).is_none()) {
            assert!(Instant::now() < deadline, "cache did not fill ahead: {:?}", src.cached());
            std::thread::sleep(Duration::from_millis(5));
        }
        // And frames outside the window were evicted.
        let c = src.cached();
        assert!(c.iter().all(|f| (9..=15).contains(f)), "cache holds {c:?}");
        let st = src.stats();
        assert!(st.frames >= 12 && st.seconds > 0.0 && st.seeks >= 5, "{st:?}");
        assert!(src.nearest_before(12).is_some_and(|f| f.index == 12));
    }

    #[test]
    fn a_damaged_frame_reports_the_decoders_error() {
        let (_, mut bytes) = stream(20, 0);
        let dec = Decoder::new(bytes.clone()).unwrap();
        let e = dec.frames()[6];
        // Flip a byte inside frame 6's payload: its checksum fails when it is decoded.
        bytes[e.offset as usize] ^= 0x55;
        let src = FrameSource::spawn(Decoder::new(bytes).unwrap(), Window { ahead: 2, behind: 0 }, Box::new(|| {}));
        assert!(src.wait_for(5, false, Duration::from_secs(20)).is_ok());
        let err = src.wait_for(6, false, Duration::from_secs(20)).unwrap_err();
        assert!(err.contains("frame 6") && err.contains("checksum"), "{err}");
        assert_eq!(src.error(6).as_deref(), Some(err.as_str()));
        assert_eq!(src.first_error().map(|e| e.0), Some(6));
    }
}
