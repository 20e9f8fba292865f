//! Decoding off the UI thread. A worker thread owns its own [`hymesh::Decoder`] and keeps a small
//! cache of decoded frames around the playhead: the wanted frame first, then the frames after it
//! (wrapping when looping), a few behind for stepping back. Frames in sequence decode
//! incrementally; a jump uses [`hymesh::Decoder::decode_frame`], which seeks from the nearest key
//! frame. Normals are computed here too, so the UI thread only uploads.

use std::collections::{BTreeMap, BTreeSet};
use std::ops::Range;
use std::sync::{Arc, Condvar, Mutex, MutexGuard};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use hymesh::{Decoder, FrameKind};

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
    /// Frames decoded, counting every frame a seek decoded on its way (snapshot builds excluded).
    pub frames: usize,
    pub seconds: f64,
    /// Decodes that did not continue from the previous frame (seeks).
    pub seeks: usize,
    /// Frames decoded for the last frame asked for (1 in sequence, more after a seek).
    pub last_frames: usize,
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

/// Decoder snapshots for seeking: decoders parked on frames spaced through the stream, each able to
/// continue from its frame, so that a seek decodes from the nearest one before it instead of from
/// the key frame. `hymesh::Decoder` cannot be cloned, so a snapshot is a whole decoder (its own copy
/// of the stream, triangle list, adjacency and state), brought to its frame by decoding from the key
/// frame before it while the worker has nothing else to do.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct SnapshotOptions {
    /// Frames between snapshots (widened when the budget does not hold that many).
    pub spacing: usize,
    /// Most memory the parked decoders may hold, by [`snapshot_cost`].
    pub budget_bytes: usize,
    /// Most memory for decoded frames kept whole (12 bytes a vertex each): the worker fills it in
    /// stream order while idle, and a seek to a kept frame decodes nothing. When it holds the whole
    /// stream, no snapshots are built.
    pub frame_store_bytes: usize,
}

impl Default for SnapshotOptions {
    fn default() -> Self {
        SnapshotOptions { spacing: 16, budget_bytes: 256 << 20, frame_store_bytes: 256 << 20 }
    }
}

/// Bytes per vertex a parked decoder is taken to hold besides its copy of the stream: the decoded
/// state's positions (two frames of 3 × i32), the adjacency and the predictor tables built from it.
/// An estimate from the decoder's documented ~70 bytes a vertex for triangles and adjacency, plus
/// the state; the budget is only as exact as this.
pub const SNAPSHOT_BYTES_PER_VERTEX: usize = 160;

/// The memory one snapshot is counted as: the stream's bytes plus [`SNAPSHOT_BYTES_PER_VERTEX`].
pub fn snapshot_cost(stream_len: usize, vertex_count: usize) -> usize {
    stream_len + vertex_count * SNAPSHOT_BYTES_PER_VERTEX
}

/// Where snapshots go: every `spacing` frames after each key frame (a key frame needs none: decoding
/// starts there anyway), not on lost frames, at most `max_count` of them; the spacing doubles until
/// they fit. Returns the frames and the spacing used.
pub fn snapshot_points(
    keys: &[usize],
    frame_count: usize,
    lost: &[Range<usize>],
    spacing: usize,
    max_count: usize,
) -> (Vec<usize>, usize) {
    let mut spacing = spacing.max(1);
    loop {
        let mut points = Vec::new();
        for (i, &k) in keys.iter().enumerate() {
            let end = keys.get(i + 1).copied().unwrap_or(frame_count).min(frame_count);
            points.extend((k + spacing..end).step_by(spacing).filter(|f| !in_ranges(lost, *f)));
        }
        if points.len() <= max_count || spacing >= frame_count.max(1) {
            if points.len() > max_count {
                points.clear();
            }
            return (points, spacing);
        }
        spacing *= 2;
    }
}

/// Whether `f` lies in one of `ranges`.
pub fn in_ranges(ranges: &[Range<usize>], f: usize) -> bool {
    ranges.iter().any(|r| r.contains(&f))
}

/// Adds `r` to the sorted, disjoint `ranges`, merging what overlaps or touches it.
pub fn add_range(ranges: &mut Vec<Range<usize>>, r: Range<usize>) {
    if r.is_empty() {
        return;
    }
    ranges.push(r);
    ranges.sort_by_key(|r| r.start);
    let mut merged: Vec<Range<usize>> = Vec::with_capacity(ranges.len());
    for r in ranges.drain(..) {
        match merged.last_mut() {
            Some(m) if r.start <= m.end => m.end = m.end.max(r.end),
            _ => merged.push(r),
        }
    }
    *ranges = merged;
}

/// The frames lost to damage that the stream's structure and checksums show without decoding
/// ([`Decoder::check_frame`], what `hymesh verify` reports): each damaged frame and the frames after
/// it up to the next key frame, which depend on it.
pub fn lost_frames(decoder: &Decoder) -> Vec<Range<usize>> {
    let keys = key_frames(decoder);
    let n = decoder.frame_count();
    let mut lost = Vec::new();
    let mut f = 0;
    while f < n {
        if decoder.check_frame(f).is_err() {
            let end = next_key_after(&keys, f).unwrap_or(n);
            add_range(&mut lost, f..end);
            f = end;
        } else {
            f += 1;
        }
    }
    lost
}

fn key_frames(decoder: &Decoder) -> Vec<usize> {
    let mut keys: Vec<usize> =
        decoder.frames().iter().enumerate().filter(|(_, e)| e.kind == FrameKind::Key).map(|(i, _)| i).collect();
    if keys.first() != Some(&0) {
        keys.insert(0, 0);
    }
    keys
}

fn next_key_after(keys: &[usize], f: usize) -> Option<usize> {
    keys.iter().copied().find(|&k| k > f)
}

fn key_at_or_before(keys: &[usize], f: usize) -> usize {
    let i = keys.partition_point(|&k| k <= f);
    if i == 0 {
        0
    } else {
        keys[i - 1]
    }
}

struct Shared {
    want: usize,
    looping: bool,
    window: Window,
    cache: BTreeMap<usize, Arc<DecodedFrame>>,
    errors: BTreeMap<usize, String>,
    /// Frames lost to damage: found on opening, and grown by frames that fail to decode.
    lost: Vec<Range<usize>>,
    /// Frames with a parked decoder.
    snapshots: BTreeSet<usize>,
    /// Where snapshots go (empty without snapshots).
    snapshot_points: Vec<usize>,
    /// Decoded frames kept whole.
    stored: usize,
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
    /// Starts the worker on `decoder`, without snapshots; `notify` is called when the frame last
    /// asked for with [`FrameSource::request`] is decoded or fails (the app asks egui for a repaint
    /// there). Frames read ahead do not call it: playback repaints on its own clock when it reaches
    /// them, and an extra repaint per read-ahead frame costs a whole redraw on a software rasterizer.
    pub fn spawn(decoder: Decoder, window: Window, notify: Box<dyn Fn() + Send>) -> FrameSource {
        FrameSource::start(decoder, None, window, notify)
    }

    /// [`FrameSource::spawn`] with decoder snapshots for seeking; `bytes` is the stream `decoder`
    /// was made from (each snapshot decoder is made from a copy, with [`Decoder::new_tolerant`]).
    pub fn with_snapshots(
        decoder: Decoder,
        bytes: Vec<u8>,
        window: Window,
        opts: SnapshotOptions,
        notify: Box<dyn Fn() + Send>,
    ) -> FrameSource {
        FrameSource::start(decoder, Some((bytes, opts)), window, notify)
    }

    fn start(
        decoder: Decoder,
        snapshots: Option<(Vec<u8>, SnapshotOptions)>,
        window: Window,
        notify: Box<dyn Fn() + Send>,
    ) -> FrameSource {
        let frame_count = decoder.frame_count();
        let lost = lost_frames(&decoder);
        // Each lost range's first frame carries the decoder's word on why.
        let errors =
            lost.iter().filter_map(|r| decoder.check_frame(r.start).err().map(|e| (r.start, e.to_string()))).collect();
        let points = match &snapshots {
            Some((bytes, o)) => {
                let max = o.budget_bytes / snapshot_cost(bytes.len(), decoder.vertex_count()).max(1);
                snapshot_points(&key_frames(&decoder), frame_count, &lost, o.spacing, max).0
            }
            None => Vec::new(),
        };
        let shared = Arc::new((
            Mutex::new(Shared {
                want: 0,
                looping: true,
                window,
                cache: BTreeMap::new(),
                errors,
                lost,
                snapshots: BTreeSet::new(),
                snapshot_points: points,
                stored: 0,
                stats: DecodeStats::default(),
                quit: false,
            }),
            Condvar::new(),
        ));
        let s2 = Arc::clone(&shared);
        let store_max = match &snapshots {
            Some((_, o)) => o.frame_store_bytes / (12 * decoder.vertex_count()).max(1),
            None => 0,
        };
        let bytes = snapshots.map(|s| s.0);
        let thread = std::thread::Builder::new()
            .name("hymesh-decode".into())
            .spawn(move || Worker::new(decoder, bytes, store_max).run(s2, notify))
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

    /// Requests `frame` and blocks until it is decoded or failed (or lost), or `timeout` passes.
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
                if in_ranges(&s.lost, frame) {
                    return Err(lost_message(&s, frame));
                }
            }
            if Instant::now() >= deadline {
                return Err(format!("frame {frame} not decoded within {timeout:?}"));
            }
            std::thread::sleep(Duration::from_millis(1));
        }
    }

    /// Why `frame` cannot be shown: the decoder's error for it, or the damaged frame it depends on.
    pub fn error(&self, frame: usize) -> Option<String> {
        let s = lock(&self.shared.0);
        if let Some(e) = s.errors.get(&frame) {
            return Some(e.clone());
        }
        in_ranges(&s.lost, frame).then(|| lost_message(&s, frame))
    }

    /// The first decoding error seen, if any: (frame, message).
    pub fn first_error(&self) -> Option<(usize, String)> {
        lock(&self.shared.0).errors.iter().next().map(|(f, e)| (*f, e.clone()))
    }

    /// Frames lost to damage, sorted and disjoint.
    pub fn lost(&self) -> Vec<Range<usize>> {
        lock(&self.shared.0).lost.clone()
    }

    pub fn stats(&self) -> DecodeStats {
        lock(&self.shared.0).stats
    }

    /// Frames now in the cache.
    pub fn cached(&self) -> BTreeSet<usize> {
        lock(&self.shared.0).cache.keys().copied().collect()
    }

    /// How many decoded frames are kept whole (seeks to them decode nothing).
    pub fn stored(&self) -> usize {
        lock(&self.shared.0).stored
    }

    /// Frames with a parked snapshot decoder, and the frames meant to have one.
    pub fn snapshots(&self) -> (BTreeSet<usize>, Vec<usize>) {
        let s = lock(&self.shared.0);
        (s.snapshots.clone(), s.snapshot_points.clone())
    }
}

fn lost_message(s: &Shared, frame: usize) -> String {
    let r = s.lost.iter().find(|r| r.contains(&frame));
    let start = r.map_or(frame, |r| r.start);
    match s.errors.get(&start) {
        Some(e) if start == frame => e.clone(),
        Some(e) => format!("lost: it depends on damaged frame {start} ({e})"),
        None if start == frame => format!("frame {frame} is damaged (its checksum or place in the file)"),
        None => format!("lost: it depends on damaged frame {start}"),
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

/// Frames a snapshot builder decodes before it looks for wanted frames again.
const BUILD_CHUNK: usize = 4;

/// A decoder on its way to a snapshot frame.
struct Builder {
    decoder: Decoder,
    /// The last frame it decoded.
    at: Option<usize>,
    target: usize,
}

struct Worker {
    decoder: Decoder,
    /// The last frame `decoder` decoded (its state continues from there).
    at: Option<usize>,
    keys: Vec<usize>,
    triangles: Vec<[u32; 3]>,
    frame_count: usize,
    bytes: Option<Vec<u8>>,
    parked: BTreeMap<usize, Decoder>,
    builder: Option<Builder>,
    /// Snapshot frames that failed to build.
    failed: BTreeSet<usize>,
    /// Decoded frames kept whole, at most `store_max` of them.
    store: BTreeMap<usize, Arc<Vec<[f32; 3]>>>,
    store_max: usize,
    /// The decoder filling the store in stream order, and the next frame it decodes.
    filler: Option<(Decoder, usize)>,
    fill_done: bool,
}

enum Job {
    Frame(usize),
    Build(usize),
    /// Fill the frame store, skipping these lost frames.
    Fill(Vec<Range<usize>>),
}

impl Worker {
    fn new(decoder: Decoder, bytes: Option<Vec<u8>>, store_max: usize) -> Worker {
        Worker {
            keys: key_frames(&decoder),
            triangles: decoder.triangles().to_vec(),
            frame_count: decoder.frame_count(),
            decoder,
            at: None,
            bytes,
            parked: BTreeMap::new(),
            builder: None,
            failed: BTreeSet::new(),
            store: BTreeMap::new(),
            store_max,
            filler: None,
            fill_done: store_max == 0,
        }
    }

    /// Keeps frame `f`'s positions when the store has room.
    fn remember(&mut self, f: usize, p: &Arc<Vec<[f32; 3]>>) {
        if self.store.len() < self.store_max {
            self.store.entry(f).or_insert_with(|| Arc::clone(p));
        }
    }

    /// Whether every frame not lost is in the store.
    fn all_stored(&self, lost: &[Range<usize>]) -> bool {
        let lost: usize = lost.iter().map(|r| r.len()).sum();
        self.store.len() + lost >= self.frame_count
    }

    /// Decodes up to [`BUILD_CHUNK`] frames in stream order into the store.
    fn fill(&mut self, lost: &[Range<usize>]) {
        if self.filler.is_none() {
            match self.bytes.as_ref().map(|b| Decoder::new_tolerant(b.clone())) {
                Some(Ok(d)) => self.filler = Some((d, 0)),
                _ => {
                    self.fill_done = true;
                    return;
                }
            }
        }
        for _ in 0..BUILD_CHUNK {
            let (dec, next) = self.filler.as_mut().expect("filler");
            let f = *next;
            if f >= self.frame_count || self.store.len() >= self.store_max {
                self.fill_done = true;
                self.filler = None;
                return;
            }
            if in_ranges(lost, f) {
                *next = next_key_after(&self.keys, f).unwrap_or(self.frame_count);
                continue;
            }
            match dec.decode_frame(f) {
                Ok(p) => {
                    *next = f + 1;
                    self.remember(f, &Arc::new(p));
                }
                Err(_) => *next = next_key_after(&self.keys, f).unwrap_or(self.frame_count),
            }
        }
    }

    /// Frames `decoder` decodes to reach `frame` from `at`.
    fn cost(&self, at: Option<usize>, frame: usize) -> usize {
        let key = key_at_or_before(&self.keys, frame);
        match at {
            Some(a) if a < frame && a >= key => frame - a,
            _ => frame - key + 1,
        }
    }

    /// Decodes `frame`, from the nearest of the decoder's position, a parked snapshot and the key
    /// frame. Returns the positions (or the error), the frames decoded, and whether it was a seek.
    fn decode(&mut self, frame: usize, points: &[usize]) -> (hymesh::Result<Arc<Vec<[f32; 3]>>>, usize, bool) {
        if let Some(p) = self.store.get(&frame) {
            return (Ok(Arc::clone(p)), 0, false);
        }
        let key = key_at_or_before(&self.keys, frame);
        let mut cost = self.cost(self.at, frame);
        if let Some((&k, _)) = self.parked.range(key..frame).next_back() {
            if frame - k < cost {
                let snap = self.parked.remove(&k).expect("parked");
                let old = std::mem::replace(&mut self.decoder, snap);
                // The decoder it replaces is kept as a snapshot when it sits on a snapshot frame.
                if let Some(a) = self.at.filter(|a| points.binary_search(a).is_ok() && !self.parked.contains_key(a)) {
                    self.parked.insert(a, old);
                }
                self.at = Some(k);
                cost = frame - k;
            }
        }
        let seek = self.at.is_none_or(|a| a + 1 != frame);
        let res = self.decoder.decode_frame(frame).map(Arc::new);
        self.at = res.is_ok().then_some(frame);
        if let Ok(p) = &res {
            self.remember(frame, p);
        }
        (res, cost, seek)
    }

    /// The next snapshot to build: the missing one nearest the playhead.
    fn next_build(&self, s: &Shared) -> Option<usize> {
        self.bytes.as_ref()?;
        if self.all_stored(&s.lost) {
            return None;
        }
        if let Some(b) = &self.builder {
            return Some(b.target);
        }
        s.snapshot_points
            .iter()
            .copied()
            .filter(|p| !self.parked.contains_key(p) && !self.failed.contains(p) && !in_ranges(&s.lost, *p))
            .min_by_key(|&p| p.abs_diff(s.want))
    }

    /// Advances the snapshot builder by up to [`BUILD_CHUNK`] frames towards `target`; parks it there.
    fn build(&mut self, target: usize) -> Result<bool, ()> {
        if self.builder.as_ref().is_none_or(|b| b.target != target) {
            let bytes = self.bytes.as_ref().expect("snapshots have the stream").clone();
            let decoder = Decoder::new_tolerant(bytes).map_err(|_| ())?;
            self.builder = Some(Builder { decoder, at: None, target });
        }
        let mut b = self.builder.as_mut().expect("builder");
        let key = key_at_or_before(&self.keys, target);
        for _ in 0..BUILD_CHUNK {
            let next = b.at.map_or(key, |a| a + 1);
            let Ok(p) = b.decoder.decode_frame(next) else {
                self.builder = None;
                return Err(());
            };
            b.at = Some(next);
            if next == target {
                let b = self.builder.take().expect("builder");
                self.parked.insert(target, b.decoder);
                self.remember(next, &Arc::new(p));
                return Ok(true);
            }
            self.remember(next, &Arc::new(p));
            b = self.builder.as_mut().expect("builder");
        }
        Ok(false)
    }

    fn run(mut self, shared: Arc<(Mutex<Shared>, Condvar)>, notify: Box<dyn Fn() + Send>) {
        let (m, cv) = &*shared;
        let n = self.frame_count;
        loop {
            let (job, points) = {
                let mut s = lock(m);
                loop {
                    if s.quit {
                        return;
                    }
                    let wanted = wanted_frames(s.want, n, s.looping, s.window);
                    s.cache.retain(|f, _| wanted.contains(f));
                    let missing = wanted
                        .iter()
                        .find(|&&f| !s.cache.contains_key(&f) && !s.errors.contains_key(&f) && !in_ranges(&s.lost, f));
                    if let Some(&f) = missing {
                        break (Job::Frame(f), s.snapshot_points.clone());
                    }
                    if !self.fill_done {
                        break (Job::Fill(s.lost.clone()), Vec::new());
                    }
                    if let Some(t) = self.next_build(&s) {
                        break (Job::Build(t), Vec::new());
                    }
                    s = cv.wait(s).unwrap_or_else(|e| e.into_inner());
                }
            };
            let frame = match job {
                Job::Frame(f) => f,
                Job::Fill(lost) => {
                    self.fill(&lost);
                    lock(m).stored = self.store.len();
                    continue;
                }
                Job::Build(t) => {
                    let r = self.build(t);
                    let mut s = lock(m);
                    s.stored = self.store.len();
                    match r {
                        Ok(true) => {
                            s.snapshots.insert(t);
                        }
                        Ok(false) => {}
                        Err(()) => {
                            self.failed.insert(t);
                        }
                    }
                    continue;
                }
            };
            let t0 = Instant::now();
            let (res, cost, seek) = self.decode(frame, &points);
            let dt = t0.elapsed().as_secs_f64();
            let done = res.map(|positions| {
                let normals = vertex_normals(&positions, &self.triangles);
                DecodedFrame { index: frame, positions, normals: Arc::new(normals), decode_seconds: dt }
            });
            let wanted_now = {
                let mut s = lock(m);
                s.snapshots = self.parked.keys().copied().collect();
                s.stored = self.store.len();
                match done {
                    Ok(f) => {
                        s.stats.frames += cost;
                        if cost > 0 {
                            s.stats.seconds += dt;
                        }
                        s.stats.seeks += seek as usize;
                        s.stats.last_frames = cost;
                        s.cache.insert(frame, Arc::new(f));
                    }
                    Err(e) => {
                        s.errors.insert(frame, e.to_string());
                        let end = next_key_after(&self.keys, frame).unwrap_or(n);
                        add_range(&mut s.lost, frame..end);
                    }
                }
                s.want == frame
            };
            if wanted_now {
                notify();
            }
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
    fn a_seek_counts_every_frame_it_decodes() {
        // One key frame: reaching frame 30 from nothing decodes frames 0 to 30.
        let (_, bytes) = stream(40, 0);
        let src = FrameSource::spawn(Decoder::new(bytes).unwrap(), Window { ahead: 0, behind: 0 }, Box::new(|| {}));
        src.wait_for(30, false, Duration::from_secs(20)).unwrap();
        let st = src.stats();
        assert_eq!((st.frames, st.last_frames, st.seeks), (31, 31, 1), "{st:?}");
        // The next frame continues: one more.
        src.wait_for(31, false, Duration::from_secs(20)).unwrap();
        assert_eq!((src.stats().frames, src.stats().last_frames), (32, 1));
    }

    #[test]
    fn snapshots_bound_every_seek() {
        let (_, bytes) = stream(200, 0);
        let mut reference = Decoder::new(bytes.clone()).unwrap();
        // No frame store: the snapshots alone bound the seeks.
        let opts = SnapshotOptions { spacing: 16, budget_bytes: 64 << 20, frame_store_bytes: 0 };
        let src = FrameSource::with_snapshots(
            Decoder::new(bytes.clone()).unwrap(),
            bytes,
            Window { ahead: 0, behind: 0 },
            opts,
            Box::new(|| {}),
        );
        let (_, points) = src.snapshots();
        assert_eq!(points, (16..200).step_by(16).collect::<Vec<_>>());
        let deadline = Instant::now() + Duration::from_secs(60);
        while src.snapshots().0.len() < points.len() {
            assert!(Instant::now() < deadline, "snapshots not built: {:?}", src.snapshots().0);
            std::thread::sleep(Duration::from_millis(5));
        }
        // Backward and forward jumps: each decodes at most `spacing` frames, and the frames are the
        // sequential decoder's, bit for bit.
        for f in [190usize, 3, 150, 17, 199, 40, 0, 120, 64] {
            let got = src.wait_for(f, false, Duration::from_secs(20)).unwrap();
            assert_eq!(*got.positions, reference.decode_frame(f).unwrap(), "frame {f}");
            let st = src.stats();
            assert!(st.last_frames <= 16, "frame {f} took {} frames", st.last_frames);
        }
        // A snapshot a seek used is rebuilt while the worker is idle, and bounds the next seek there.
        let deadline = Instant::now() + Duration::from_secs(60);
        while src.snapshots().0.len() < points.len() {
            assert!(Instant::now() < deadline, "snapshots not rebuilt: {:?}", src.snapshots().0);
            std::thread::sleep(Duration::from_millis(5));
        }
        src.wait_for(191, false, Duration::from_secs(20)).unwrap();
        assert!(src.stats().last_frames <= 16);
    }

    #[test]
    fn the_frame_store_makes_seeks_free() {
        let (_, bytes) = stream(120, 0);
        let mut reference = Decoder::new(bytes.clone()).unwrap();
        let src = FrameSource::with_snapshots(
            Decoder::new(bytes.clone()).unwrap(),
            bytes,
            Window { ahead: 0, behind: 0 },
            SnapshotOptions::default(),
            Box::new(|| {}),
        );
        let deadline = Instant::now() + Duration::from_secs(60);
        while src.stored() < 120 {
            assert!(Instant::now() < deadline, "store filled to {}", src.stored());
            std::thread::sleep(Duration::from_millis(5));
        }
        for f in [119usize, 0, 77, 5, 118] {
            let got = src.wait_for(f, false, Duration::from_secs(20)).unwrap();
            assert_eq!(*got.positions, reference.decode_frame(f).unwrap());
            assert_eq!(src.stats().last_frames, 0, "frame {f} was decoded again");
        }
        // With everything kept, no snapshot decoders are built.
        assert!(src.snapshots().0.is_empty());
    }

    #[test]
    fn snapshot_points_fit_the_budget() {
        let (p, s) = snapshot_points(&[0, 100], 150, &[], 16, 100);
        assert_eq!(s, 16);
        assert_eq!(p, vec![16, 32, 48, 64, 80, 96, 116, 132, 148]);
        // Room for 4: the spacing doubles until they fit.
        let (p, s) = snapshot_points(&[0], 200, &[], 16, 4);
        assert_eq!((s, p.len()), (64, 3));
        // None on lost frames, none at all without room.
        let lost: Vec<Range<usize>> = std::iter::once(30..50).collect();
        let (p, _) = snapshot_points(&[0], 100, &lost, 16, 100);
        assert_eq!(p, vec![16, 64, 80, 96]);
        assert!(snapshot_points(&[0], 100, &[], 16, 0).0.is_empty());
        assert!(snapshot_cost(1000, 10) > 1000);
    }

    #[test]
    fn lost_frames_are_known_without_decoding_and_skipped() {
        let (_, mut bytes) = stream(20, 5);
        let dec = Decoder::new(bytes.clone()).unwrap();
        let e = dec.frames()[6];
        bytes[e.offset as usize] ^= 0x55;
        let dec = Decoder::new_tolerant(bytes).unwrap();
        // Frame 6 is damaged; 7 to 9 depend on it; key frame 10 starts afresh.
        assert_eq!(lost_frames(&dec), vec![6..10]);
        let src = FrameSource::spawn(dec, Window { ahead: 0, behind: 0 }, Box::new(|| {}));
        assert_eq!(src.lost(), vec![6..10]);
        // A lost frame answers at once, naming the damage, and is never decoded.
        let err = src.wait_for(8, false, Duration::from_secs(20)).unwrap_err();
        assert!(err.contains("damaged frame 6"), "{err}");
        assert_eq!(src.stats().frames, 0);
        assert!(src.wait_for(11, false, Duration::from_secs(20)).is_ok());
        assert_eq!(src.stats().frames, 2, "frames 10 and 11 only");
    }

    #[test]
    fn ranges_merge() {
        let mut r = vec![];
        add_range(&mut r, 5..8);
        add_range(&mut r, 1..2);
        add_range(&mut r, 8..10);
        add_range(&mut r, 3..3);
        assert_eq!(r, vec![1..2, 5..10]);
        assert!(in_ranges(&r, 9) && !in_ranges(&r, 10));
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
