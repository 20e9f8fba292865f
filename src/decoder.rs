//! The decoder: the truth the encoder predicts from. Safe on any bytes: every malformed, truncated
//! or damaged stream gives an [`Error`] that says what is wrong and where.

use std::path::Path;

use crate::animation::{Adjacency, Animation};
use crate::connectivity::code_triangles;
use crate::container::{self, crc, FrameEntry, FrameKind, Header, Layout};
use crate::delta::{code_delta, DeltaModels};
use crate::error::{Error, Result};
use crate::intra::{code_intra, IntraModels};
use crate::lattice::Lattice;
use crate::octree::{code_octree, OctreeModels};
use crate::rangecoder::RangeDecoder;

struct State {
    next: usize,
    prev: Vec<[i32; 3]>,
    octree: OctreeModels,
    delta: DeltaModels,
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
}

impl Decoder {
    /// Parses a stream held in memory.
    pub fn new(bytes: Vec<u8>) -> Result<Decoder> {
        let layout = container::parse(&bytes)?;
        let h = &layout.header;
        let tb = &bytes[layout.triangles_offset as usize..][..layout.triangles_len as usize];
        if crc(tb) != layout.triangles_crc {
            return Err(Error::corrupt(
                layout.triangles_offset,
                None,
                "triangle block checksum mismatch",
            ));
        }
        let mut rd = RangeDecoder::new(tb);
        let triangles = code_triangles(
            &mut rd,
            h.triangle_count as usize,
            h.vertex_count as usize,
            None,
        )
        .map_err(|m| Error::corrupt(layout.triangles_offset, None, m))?;
        let adj = Adjacency::new(h.vertex_count as usize, &triangles);
        let lattice = Lattice {
            origin: h.lattice_origin,
            unit: h.lattice_unit,
            r2: h.lattice_r2,
        };
        Ok(Decoder {
            bytes,
            layout,
            triangles,
            adj,
            lattice,
            state: None,
        })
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
    /// Kind, position and size of every frame.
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
        (0..=f)
            .rev()
            .find(|&i| self.layout.frames[i].kind == FrameKind::Key)
            .unwrap_or(0)
    }

    /// Decodes frame `frame`, continuing from the last decoded frame when it is the next one and
    /// seeking from the nearest key frame otherwise.
    pub fn decode_frame(&mut self, frame: usize) -> Result<Vec<[f32; 3]>> {
        if frame >= self.frame_count() {
            return Err(Error::OutOfRange(format!(
                "frame {frame} requested, stream has {}",
                self.frame_count()
            )));
        }
        let sequential = self.state.as_ref().is_some_and(|s| s.next == frame);
        if !sequential {
            let key = self.key_frame_before(frame);
            let resume = self
                .state
                .as_ref()
                .is_some_and(|s| s.next > key && s.next <= frame);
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
        Ok(prev.iter().map(|&q| self.lattice.to_f32(q)).collect())
    }

    /// Decodes frame `f` into the state (which must be at `f`, or `f` must be a key frame).
    fn step(&mut self, f: usize) -> Result<()> {
        let e = self.layout.frames[f];
        let payload = &self.bytes[e.offset as usize..][..e.len as usize];
        let word = &self.bytes[e.start as usize..e.offset as usize - 4];
        if container::frame_crc(word, payload) != e.crc {
            self.state = None;
            return Err(Error::corrupt(e.offset, Some(f), "frame checksum mismatch"));
        }
        let mut rd = RangeDecoder::new(payload);
        let v = self.vertex_count();
        let res = match e.kind {
            FrameKind::Key => {
                let mut intra = IntraModels::default();
                let step = self.lattice.intra_step();
                code_intra(&mut rd, &self.adj, v, step, None, &mut intra).map(|rec| State {
                    next: f + 1,
                    prev: rec,
                    octree: OctreeModels::default(),
                    delta: DeltaModels::default(),
                })
            }
            kind => {
                let mut s = self.state.take().ok_or_else(|| {
                    Error::corrupt(e.offset, Some(f), "inter frame without a preceding frame")
                })?;
                let rec = if kind == FrameKind::Octree {
                    code_octree(&mut rd, &s.prev, None, &mut s.octree).map(|r| r.0)
                } else {
                    code_delta(&mut rd, &s.prev, None, &mut s.delta)
                };
                rec.map(|rec| State {
                    next: f + 1,
                    prev: rec,
                    ..s
                })
            }
        };
        match res {
            Ok(s) => {
                self.state = Some(s);
                Ok(())
            }
            Err(m) => {
                self.state = None;
                Err(Error::corrupt(e.offset, Some(f), m))
            }
        }
    }

    /// Decodes every frame.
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
