//! The decoder: the truth the encoder predicts from. Safe on any bytes: every malformed, truncated
//! or damaged stream gives an [`Error`] that says what is wrong and where.

use std::path::Path;

use crate::animation::{Adjacency, Animation};
use crate::connectivity::{code_triangles, NearWalk};
use crate::container::{self, crc, Damage, FrameEntry, FrameKind, Header, LanesRule, Layout, LostRange, Recovery};
use crate::delta::{code_delta, DeltaModels};
use crate::error::{Error, Result};
use crate::intra::{code_intra, IntraModels};
use crate::lattice::Lattice;
use crate::octree::{code_octree, OctreeModels};
use crate::predict::{code_twins, decode_predict, lanes_min, PredictModels, PredictScratch, LANES_MIN};
use crate::rangecoder::{RangeDecoder, RangeDecoder32, RangeDecoderOf};

struct State {
    next: usize,
    prev: Vec<[i32; 3]>,
    prev2: Option<Vec<[i32; 3]>>,
    octree: OctreeModels,
    delta: DeltaModels,
    predict: PredictModels,
    scratch: PredictScratch,
}

/// The memory a decoder may take unless told otherwise ([`DecodeOptions::max_memory`]): 4 GiB.
pub const DEFAULT_MAX_MEMORY: u64 = 4 << 30;

/// How a stream is opened: strictly or for recovery, and the most memory it may take.
///
/// ```
/// # let anim = hymesh::Animation::new(vec![[0, 1, 2]], vec![vec![[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]]]).unwrap();
/// # let bytes = hymesh::Encoder::new(hymesh::EncodeOptions::new(hymesh::Threshold::Percent(1.0)).device(hymesh::Device::Cpu)).encode(&anim).unwrap().bytes;
/// let opts = hymesh::DecodeOptions::new().tolerant(true).max_memory(256 << 20);
/// let dec = hymesh::Decoder::with_options(bytes, &opts)?;
/// assert_eq!(dec.frame_count(), 1);
/// # Ok::<(), hymesh::Error>(())
/// ```
#[derive(Clone, Debug, PartialEq, Eq)]
#[non_exhaustive]
pub struct DecodeOptions {
    /// Recover from damage ([`Decoder::new_tolerant`]) instead of refusing it ([`Decoder::new`]).
    pub tolerant: bool,
    /// The most memory the decoder may take, in bytes, as [`Header::decode_memory`] estimates it
    /// from the stream's counts; a stream that needs more is refused with
    /// [`Error::MemoryLimit`] before anything is allocated.
    pub max_memory: u64,
}

impl Default for DecodeOptions {
    fn default() -> Self {
        DecodeOptions { tolerant: false, max_memory: DEFAULT_MAX_MEMORY }
    }
}

impl DecodeOptions {
    /// Strict, with the default memory limit ([`DEFAULT_MAX_MEMORY`]).
    pub fn new() -> Self {
        Self::default()
    }
    /// Sets [`DecodeOptions::tolerant`].
    pub fn tolerant(mut self, on: bool) -> Self {
        self.tolerant = on;
        self
    }
    /// Sets [`DecodeOptions::max_memory`] (bytes).
    pub fn max_memory(mut self, bytes: u64) -> Self {
        self.max_memory = bytes;
        self
    }
}

/// Decodes `.hym` streams, sequentially or by seeking to any frame through the key-frame index.
///
/// ```no_run
/// let mut dec = hymesh::Decoder::open("walk.hym".as_ref())?;
/// println!("{} vertices, {} frames", dec.vertex_count(), dec.frame_count());
/// let last = dec.decode_frame(dec.frame_count() - 1)?; // seeks from the nearest key frame
/// # Ok::<(), hymesh::Error>(())
/// ```
pub struct Decoder {
    bytes: Vec<u8>,
    layout: Layout,
    triangles: Vec<[u32; 3]>,
    adj: Adjacency,
    lattice: Lattice,
    state: Option<State>,
    recovery: Recovery,
}

impl Decoder {
    /// Parses a stream held in memory. Any damage to its structure (header, triangle list, a frame's
    /// length word, the index, the trailer) is an error; frame payloads are checked when decoded.
    /// It allocates about 70 bytes a vertex (the triangle list and the adjacency the predictors
    /// read); [`Header::read`] gives the counts first, without allocating.
    pub fn new(bytes: Vec<u8>) -> Result<Decoder> {
        Decoder::with_options(bytes, &DecodeOptions::new())
    }

    /// Opens a stream held in memory as `opts` says: strictly or for recovery, within a memory
    /// limit.
    pub fn with_options(bytes: Vec<u8>, opts: &DecodeOptions) -> Result<Decoder> {
        let (layout, recovery) = if opts.tolerant {
            let head = Header::read(&bytes)?;
            check_memory(&head, opts.max_memory)?;
            container::parse_tolerant(&bytes)?
        } else {
            let head = Header::read(&bytes)?;
            check_memory(&head, opts.max_memory)?;
            (container::parse(&bytes)?, Recovery::default())
        };
        Decoder::with_layout(bytes, layout, recovery)
    }

    /// Reads a `.hym` file and opens it as `opts` says ([`Decoder::with_options`]).
    pub fn open_with(path: &Path, opts: &DecodeOptions) -> Result<Decoder> {
        let bytes = std::fs::read(path).map_err(|e| Error::io(path, e))?;
        Decoder::with_options(bytes, opts)
    }

    /// Parses a possibly damaged stream, for recovery: only a damaged header or triangle list is an
    /// error. Frames whose length word is damaged cannot be located; they and the frames depending
    /// on them up to the next key frame are lost, which [`Decoder::decode_frame`] reports when asked
    /// for one of them. The key-frame index (which has its own checksum) lets parsing resume at the
    /// next key frame; without it (a truncated file, a damaged index) every frame after the damage
    /// is lost. [`Decoder::damage`] lists what was found. On an intact stream this is [`Decoder::new`].
    pub fn new_tolerant(bytes: Vec<u8>) -> Result<Decoder> {
        Decoder::with_options(bytes, &DecodeOptions::new().tolerant(true))
    }

    /// Reads a possibly damaged `.hym` file (see [`Decoder::new_tolerant`]).
    pub fn open_tolerant(path: &Path) -> Result<Decoder> {
        let bytes = std::fs::read(path).map_err(|e| Error::io(path, e))?;
        Decoder::new_tolerant(bytes)
    }

    /// Opens a stream already parsed (its memory checked).
    fn with_layout(bytes: Vec<u8>, layout: Layout, recovery: Recovery) -> Result<Decoder> {
        let h = &layout.header;
        let tb = &bytes[layout.triangles_offset as usize..][..layout.triangles_len as usize];
        if crc(tb) != layout.triangles_crc {
            return Err(Error::corrupt(layout.triangles_offset, None, "triangle block checksum mismatch"));
        }
        let walk = if layout.features.capped_near_walk { NearWalk::Capped } else { NearWalk::Uncapped };
        let (tc, vc) = (h.triangle_count as usize, h.vertex_count as usize);
        let triangles = if layout.features.wide_range_coder {
            code_triangles(&mut RangeDecoder::new(tb), tc, vc, None, walk)
        } else {
            code_triangles(&mut RangeDecoder32::new(tb), tc, vc, None, walk)
        }
        .map_err(|m| Error::corrupt(layout.triangles_offset, None, m))?;
        let adj = Adjacency::new(h.vertex_count as usize, &triangles);
        let lattice = Lattice { origin: h.lattice_origin, unit: h.lattice_unit, r2: h.lattice_r2 };
        Ok(Decoder { bytes, layout, triangles, adj, lattice, state: None, recovery })
    }

    /// Reads and parses a `.hym` file.
    pub fn open(path: &Path) -> Result<Decoder> {
        Decoder::open_with(path, &DecodeOptions::new())
    }

    pub fn header(&self) -> &Header {
        &self.layout.header
    }
    pub fn vertex_count(&self) -> usize {
        self.layout.header.vertex_count as usize
    }
    pub fn frame_count(&self) -> usize {
        self.layout.header.frame_count as usize
    }
    pub fn triangles(&self) -> &[[u32; 3]] {
        &self.triangles
    }
    /// Kind, position and size of every frame. In a decoder from [`Decoder::new_tolerant`], a frame
    /// that could not be located ([`Decoder::located`] is false) has a placeholder entry: `start`,
    /// `offset` and `len` 0, kind `Key` where the index lists a key frame, else `Delta`.
    pub fn frames(&self) -> &[FrameEntry] {
        &self.layout.frames
    }
    /// Size of the whole stream in bytes.
    pub fn stream_len(&self) -> usize {
        self.bytes.len()
    }
    /// Bytes of the compressed triangle list.
    pub fn triangle_bytes(&self) -> usize {
        self.layout.triangles_len as usize
    }
    /// The key frame at or before `frame`: where decoding must start to reach it.
    pub fn key_frame_before(&self, frame: usize) -> usize {
        let f = frame.min(self.frame_count() - 1);
        (0..=f).rev().find(|&i| self.layout.frames[i].kind == FrameKind::Key).unwrap_or(0)
    }

    /// Decodes frame `frame`, continuing from the last decoded frame when it is the next one and
    /// seeking from the nearest key frame otherwise.
    pub fn decode_frame(&mut self, frame: usize) -> Result<Vec<[f32; 3]>> {
        if frame >= self.frame_count() {
            return Err(Error::OutOfRange(format!("frame {frame} requested, stream has {}", self.frame_count())));
        }
        let sequential = self.state.as_ref().is_some_and(|s| s.next == frame);
        if !sequential {
            let key = self.key_frame_before(frame);
            let resume = self.state.as_ref().is_some_and(|s| s.next > key && s.next <= frame);
            if !resume {
                self.state = None;
                self.step(key)?;
            }
        }
        while self.state.as_ref().map_or(0, |s| s.next) <= frame {
            let n = self.state.as_ref().map_or(0, |s| s.next);
            self.step(n)?;
        }
        let prev = &self.state.as_ref().expect("decoded").prev;
        Ok(self.lattice.to_f32_all(prev))
    }

    /// Damage found in the stream's structure when it was opened: always empty for a decoder from
    /// [`Decoder::new`] (which refuses damaged streams); for one from [`Decoder::new_tolerant`], a
    /// damaged index or trailer, bytes out of place, and the causes of frames that cannot be located.
    /// Damaged frame payloads are found by decoding (or [`Decoder::check_frame`]).
    pub fn damage(&self) -> &[Damage] {
        &self.recovery.damage
    }

    /// Whether frame `frame`'s place in the file is known (always, in a decoder from
    /// [`Decoder::new`]).
    pub fn located(&self, frame: usize) -> bool {
        frame < self.frame_count() && self.unlocated(frame).is_none()
    }

    /// The range of frames that could not be located holding `frame`, if any.
    fn unlocated(&self, frame: usize) -> Option<&LostRange> {
        let u = &self.recovery.unlocated;
        let i = u.partition_point(|r| r.frames.end <= frame);
        u.get(i).filter(|r| r.frames.start <= frame)
    }

    /// Checks frame `frame` without decoding it: that it is located and its checksum matches.
    pub fn check_frame(&self, frame: usize) -> Result<()> {
        if frame >= self.frame_count() {
            return Err(Error::OutOfRange(format!("frame {frame} requested, stream has {}", self.frame_count())));
        }
        if let Some(r) = self.unlocated(frame) {
            let c = &r.cause;
            let msg = if frame == r.frames.start {
                c.message.clone()
            } else {
                format!("cannot be located: the frames before it from frame {} on are damaged ({c})", r.frames.start)
            };
            return Err(Error::corrupt(c.offset, Some(frame), msg));
        }
        if !self.layout.checksum_ok(&self.bytes, frame) {
            let e = self.layout.frames[frame];
            return Err(Error::corrupt(e.offset, Some(frame), "frame checksum mismatch"));
        }
        Ok(())
    }

    /// Decodes frame `f` into the state (which must be at `f`, or `f` must be a key frame).
    fn step(&mut self, f: usize) -> Result<()> {
        if self.layout.features.wide_range_coder {
            self.step_with::<true>(f)
        } else {
            self.step_with::<false>(f)
        }
    }

    /// [`Decoder::step`] with the stream's range coder (`WIDE`: version 6 on).
    fn step_with<const WIDE: bool>(&mut self, f: usize) -> Result<()> {
        if let Err(err) = self.check_frame(f) {
            self.state = None;
            return Err(err);
        }
        let e = self.layout.frames[f];
        let payload = &self.bytes[e.offset as usize..][..e.len as usize][self.layout.coded_skip(f)..];
        let mut rd = RangeDecoderOf::<WIDE>::new(payload);
        let v = self.vertex_count();
        // An inter frame updates the state in place (it holds every adaptive model, kilobytes that
        // a move per frame would copy).
        let res = match e.kind {
            FrameKind::Key => {
                let mut intra = IntraModels::default();
                let step = self.lattice.intra_step();
                code_intra(&mut rd, &self.adj, v, step, None, &mut intra).map(|rec| {
                    self.state = Some(State {
                        next: f + 1,
                        predict: PredictModels::with_twins(code_twins(&mut rd, &rec, None), &self.adj),
                        prev: rec,
                        prev2: None,
                        octree: OctreeModels::default(),
                        delta: DeltaModels::default(),
                        scratch: PredictScratch::default(),
                    })
                })
            }
            kind => {
                let Some(s) = self.state.as_mut() else {
                    return Err(Error::corrupt(e.offset, Some(f), "inter frame without a preceding frame"));
                };
                let rec = match kind {
                    FrameKind::Octree => code_octree(&mut rd, &s.prev, None, &mut s.octree).map(|r| r.0),
                    FrameKind::Delta => code_delta(&mut rd, &s.prev, None, &mut s.delta),
                    _ => {
                        let step = self.lattice.intra_step();
                        let (p2, models, scratch) = (s.prev2.as_deref(), &mut s.predict, &mut s.scratch);
                        let features = self.layout.features;
                        let lanes_min = match features.lanes {
                            LanesRule::Never => None,
                            LanesRule::Fixed => Some(LANES_MIN),
                            LanesRule::PerVertex => Some(lanes_min(s.prev.len())),
                        };
                        let signs = features.sign_contexts;
                        decode_predict::<WIDE>(payload, lanes_min, signs, &s.prev, p2, &self.adj, step, models, scratch)
                    }
                };
                rec.map(|rec| {
                    let prev = std::mem::replace(&mut s.prev, rec);
                    if let Some(old) = s.prev2.replace(prev) {
                        s.scratch.spare = old;
                    }
                    s.next = f + 1;
                })
            }
        };
        res.map_err(|m| {
            self.state = None;
            Error::corrupt(e.offset, Some(f), m)
        })
    }

    /// Decodes every frame that can be decoded, for recovering damaged streams (best with a decoder
    /// from [`Decoder::new_tolerant`]). Returns one entry per frame, `None` for a lost frame, and the
    /// lost ranges in order: a frame that is damaged (checksum mismatch, undecodable payload, or
    /// not locatable) is lost together with the frames after it up to the next key frame, where
    /// decoding resumes. On an intact stream every entry is `Some` and the list is empty.
    ///
    /// ```
    /// # use hymesh::{Animation, Decoder, Device, EncodeOptions, Encoder, Threshold};
    /// # let frames = (0..8).map(|f| vec![[f as f32, 0.0, 0.0], [0.0, 1.0, f as f32], [0.0, 0.0, 1.0]]).collect();
    /// # let anim = Animation::new(vec![[0, 1, 2]], frames)?;
    /// let mut opts = EncodeOptions::new(Threshold::Absolute(0.01));
    /// opts.device = Device::Cpu;
    /// opts.keyframe_interval = 4; // key frames 0 and 4
    /// let mut bytes = Encoder::new(opts).encode(&anim)?.bytes;
    /// let f1 = Decoder::new(bytes.clone())?.frames()[1];
    /// bytes[f1.offset as usize] ^= 0x40; // damage frame 1's payload
    ///
    /// let (frames, lost) = Decoder::new_tolerant(bytes)?.decode_all_keep_going();
    /// assert_eq!(lost.len(), 1);
    /// assert_eq!(lost[0].frames, 1..4); // frame 1 and those depending on it
    /// assert!(frames[0].is_some() && frames[1..4].iter().all(Option::is_none));
    /// assert!(frames[4..].iter().all(Option::is_some)); // resumed at key frame 4
    /// # Ok::<(), hymesh::Error>(())
    /// ```
    #[allow(clippy::type_complexity)] // spelled out, it reads best in the docs
    pub fn decode_all_keep_going(&mut self) -> (Vec<Option<Vec<[f32; 3]>>>, Vec<LostRange>) {
        let mut frames: Vec<Option<Vec<[f32; 3]>>> = Vec::with_capacity(self.frame_count().min(1 << 16));
        let lost = self.for_each_keep_going(|_, p| {
            frames.push(p.map(<[_]>::to_vec));
            Ok(())
        });
        (frames, lost.unwrap_or_default())
    }

    /// [`Decoder::decode_all_keep_going`] one frame at a time, in bounded memory: `visit` gets every
    /// frame in order, `Some` with its positions when intact and `None` when lost, as soon as it is
    /// known. An error from `visit` stops the decode and is returned; otherwise the lost ranges.
    pub fn for_each_keep_going(
        &mut self,
        mut visit: impl FnMut(usize, Option<&[[f32; 3]]>) -> Result<()>,
    ) -> Result<Vec<LostRange>> {
        let n = self.frame_count();
        let mut lost = Vec::new();
        self.state = None;
        let mut f = 0;
        while f < n {
            match self.decode_frame(f) {
                Ok(p) => visit(f, Some(&p))?,
                Err(e) => {
                    let next = (f + 1..n).find(|&g| self.layout.frames[g].kind == FrameKind::Key).unwrap_or(n);
                    for g in f..next {
                        visit(g, None)?;
                    }
                    lost.push(LostRange { frames: f..next, cause: Damage::from(&e) });
                    f = next;
                    continue;
                }
            }
            f += 1;
        }
        Ok(lost)
    }

    /// Decodes every frame; the first damaged frame is an error.
    pub fn decode_all(&mut self) -> Result<Animation> {
        let mut frames = Vec::with_capacity(self.frame_count().min(1 << 16));
        for f in 0..self.frame_count() {
            frames.push(self.decode_frame(f)?);
        }
        let h = &self.layout.header;
        Ok(Animation {
            triangles: self.triangles.clone(),
            frames,
            frame_rate: h.frame_rate,
            start_frame: h.start_frame,
        })
    }
}

/// Refuses a stream whose counts need more memory than `limit` ([`Header::decode_memory`]).
fn check_memory(h: &Header, limit: u64) -> Result<()> {
    let needed = h.decode_memory();
    if needed > limit {
        return Err(Error::MemoryLimit {
            needed,
            limit,
            what: format!("{} vertices, {} triangles", h.vertex_count, h.triangle_count),
        });
    }
    Ok(())
}
