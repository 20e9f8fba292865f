//! The decoder: the truth the encoder predicts from. Safe on any bytes: every malformed, truncated
//! or damaged stream gives an [`Error`] that says what is wrong and where.

use std::path::Path;

use crate::animation::{Adjacency, Animation};
use crate::connectivity::{code_triangles, NearWalk};
use crate::container::{self, crc, Damage, FrameEntry, FrameKind, Header, Layout, LostRange, Recovery};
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
        let layout = container::parse(&bytes)?;
        Decoder::with_layout(bytes, layout, Recovery::default())
    }

    /// Parses a possibly damaged stream, for recovery: only a damaged header or triangle list is an
    /// error. Frames whose length word is damaged cannot be located; they and the frames depending
    /// on them up to the next key frame are lost, which [`Decoder::decode_frame`] reports when asked
    /// for one of them. The key-frame index (which has its own checksum) lets parsing resume at the
    /// next key frame; without it (a truncated file, a damaged index) every frame after the damage
    /// is lost. [`Decoder::damage`] lists what was found. On an intact stream this is [`Decoder::new`].
    pub fn new_tolerant(bytes: Vec<u8>) -> Result<Decoder> {
        let (layout, recovery) = container::parse_tolerant(&bytes)?;
        Decoder::with_layout(bytes, layout, recovery)
    }

    /// Reads a possibly damaged `.hym` file (see [`Decoder::new_tolerant`]).
    pub fn open_tolerant(path: &Path) -> Result<Decoder> {
        let bytes = std::fs::read(path).map_err(|e| Error::io(path, e))?;
        Decoder::new_tolerant(bytes)
    }

    fn with_layout(bytes: Vec<u8>, layout: Layout, recovery: Recovery) -> Result<Decoder> {
        let h = &layout.header;
        let tb = &bytes[layout.triangles_offset as usize..][..layout.triangles_len as usize];
        if crc(tb) != layout.triangles_crc {
            return Err(Error::corrupt(layout.triangles_offset, None, "triangle block checksum mismatch"));
        }
        let walk = if h.version >= 5 { NearWalk::Capped } else { NearWalk::Uncapped };
        let (tc, vc) = (h.triangle_count as usize, h.vertex_count as usize);
        let triangles = if h.version >= 6 {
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
        let bytes = std::fs::read(path).map_err(|e| Error::io(path, e))?;
        Decoder::new(bytes)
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
        let e = self.layout.frames[frame];
        let payload = &self.bytes[e.offset as usize..][..e.len as usize];
        let word = &self.bytes[e.start as usize..e.offset as usize - 4];
        if container::frame_crc(word, payload) != e.crc {
            return Err(Error::corrupt(e.offset, Some(frame), "frame checksum mismatch"));
        }
        Ok(())
    }

    /// Decodes frame `f` into the state (which must be at `f`, or `f` must be a key frame).
    fn step(&mut self, f: usize) -> Result<()> {
        if self.layout.header.version >= 6 {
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
        let payload = &self.bytes[e.offset as usize..][..e.len as usize];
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
                        let version = self.layout.header.version;
                        let lanes_min = match version {
                            3 => None,
                            4..=7 => Some(LANES_MIN),
                            _ => Some(lanes_min(s.prev.len())),
                        };
                        let signs = version >= 7;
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
        let n = self.frame_count();
        let mut frames: Vec<Option<Vec<[f32; 3]>>> = Vec::with_capacity(n.min(1 << 16));
        let mut lost = Vec::new();
        self.state = None;
        let mut f = 0;
        while f < n {
            match self.decode_frame(f) {
                Ok(p) => frames.push(Some(p)),
                Err(e) => {
                    let next = (f + 1..n).find(|&g| self.layout.frames[g].kind == FrameKind::Key).unwrap_or(n);
                    frames.resize_with(next, || None);
                    lost.push(LostRange { frames: f..next, cause: Damage::from(&e) });
                    f = next;
                    continue;
                }
            }
            f += 1;
        }
        (frames, lost)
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
