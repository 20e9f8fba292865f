//! The `.hym` container: header, triangle list, frames with length and checksum, key-frame index.
//! docs/FORMAT.md describes every field; this file is its implementation.
//!
//! Parsing never panics and never trusts a size field before checking it against the bytes present.

use crate::error::{Error, Result};

/// First 8 bytes of every `.hym` file.
pub const MAGIC: [u8; 8] = [0x89, b'H', b'Y', b'M', b'\r', b'\n', 0x1A, b'\n'];
/// Format version written by this build. 8: a predictive frame is in three lanes from half a byte
/// a vertex ([`crate::predict::lanes_min`]: at least 128 bytes, at most 1,024). 7 (still read: the
/// same from 1,024 bytes for every mesh): a predictive frame's header has a bit that codes its
/// residuals' signs in the context of the previous vertex's residual (`predict.rs`). 6 (still read:
/// the same without the bit): every stream's range coder has a 64-bit range,
/// renormalised 32 bits at a time (`rangecoder.rs`). 5 (still read: the same with a 32-bit range,
/// renormalised a byte at a time): the triangle block looks for a third vertex's
/// candidates among the newest 64 open edges at its edge's ends (`connectivity::NearWalk`). 4 (still
/// read: the same but among all of them): predictive frames of at least
/// [`crate::predict::LANES_MIN`] (1,024) bytes are in three lanes. 3 (still read: the same but every
/// predictive frame in one lane): the triangle block is coded against all open edges
/// (`connectivity.rs`). 2 (not read): predictive frames weld twins, give twins their own context and
/// have the smoothed-velocity predictor. 1: a development format.
pub const VERSION: u16 = 8;
/// The oldest version this build reads.
pub const OLDEST_READ: u16 = 3;
/// The fewest bytes a triangle block of `triangle_count` triangles may have (see `parse_head`).
pub fn min_triangle_block(triangle_count: usize) -> usize {
    triangle_count.div_ceil(256).saturating_sub(8)
}

/// The fewest bytes a key frame's payload over `vertex_count` vertices may have (see `parse_frame`).
pub fn min_key_payload(vertex_count: usize) -> usize {
    vertex_count.saturating_sub(1024).div_ceil(256)
}

/// Last 4 bytes of every `.hym` file.
pub const TRAILER_MAGIC: [u8; 4] = *b"HYMI";
/// Limits on counts (checked before any allocation they size).
pub const MAX_VERTICES: u32 = 1 << 26;
pub const MAX_FRAMES: u32 = 1 << 24;
pub const MAX_TRIANGLES: u32 = 1 << 27;
const HEADER_LEN: usize = 78;

/// How a frame is coded.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum FrameKind {
    /// Intra coded; resets prediction and adaptive models (a seek point).
    Key,
    /// Octree motion coder.
    Octree,
    /// Delta coder.
    Delta,
    /// Space-time predictive coder (`predict.rs`).
    Predict,
}

impl FrameKind {
    fn to_bits(self) -> u64 {
        match self {
            FrameKind::Key => 0,
            FrameKind::Octree => 1,
            FrameKind::Delta => 2,
            FrameKind::Predict => 3,
        }
    }
    fn from_bits(b: u64) -> Option<Self> {
        match b {
            0 => Some(FrameKind::Key),
            1 => Some(FrameKind::Octree),
            2 => Some(FrameKind::Delta),
            3 => Some(FrameKind::Predict),
            _ => None,
        }
    }
    pub fn name(self) -> &'static str {
        match self {
            FrameKind::Key => "key",
            FrameKind::Octree => "octree",
            FrameKind::Delta => "delta",
            FrameKind::Predict => "predict",
        }
    }
}

/// The fixed header of a stream.
#[derive(Clone, Debug, PartialEq)]
pub struct Header {
    /// Format version of the stream: [`VERSION`] for every stream this build writes; it also reads
    /// versions from [`OLDEST_READ`] on (`docs/FORMAT.md`).
    pub version: u16,
    pub vertex_count: u32,
    pub frame_count: u32,
    pub triangle_count: u32,
    /// Key frame every this many frames (0: frame 0 only).
    pub keyframe_interval: u32,
    /// The guaranteed maximum Euclidean error, in the data's units.
    pub max_error: f64,
    /// Largest extent of frame 0's bounding box (for percentages).
    pub extent: f64,
    pub lattice_origin: [f64; 3],
    pub lattice_unit: f64,
    pub lattice_r2: u32,
    /// Encoder mode that wrote the stream (informational): 0 hybrid, 1 octree, 2 delta, 3 best.
    pub mode: u8,
    pub frame_rate: Option<f32>,
    pub start_frame: Option<f32>,
}

impl Header {
    /// Reads and checks a stream's header (magic, version, checksum, counts against the bytes
    /// present) without decoding anything or allocating by its counts. A caller that takes
    /// streams of untrusted size reads this first: opening a stream ([`crate::Decoder::new`])
    /// allocates about 70 bytes a vertex, decoding about as much again plus 12 a vertex for each
    /// frame it returns, and millions of vertices that barely move fit in a few kilobytes.
    ///
    /// ```
    /// # let anim = hymesh::Animation::new(vec![[0, 1, 2]], vec![vec![[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]]]).unwrap();
    /// # let mut opts = hymesh::EncodeOptions::new(hymesh::Threshold::Percent(1.0));
    /// # opts.device = hymesh::Device::Cpu;
    /// # let bytes = hymesh::Encoder::new(opts).encode(&anim).unwrap().bytes;
    /// let header = hymesh::Header::read(&bytes)?;
    /// if header.vertex_count > 1_000_000 {
    ///     return Err(format!("{} vertices: more than this service decodes", header.vertex_count).into());
    /// }
    /// let decoded = hymesh::Decoder::new(bytes)?.decode_all()?;
    /// # Ok::<(), Box<dyn std::error::Error>>(())
    /// ```
    pub fn read(bytes: &[u8]) -> Result<Header> {
        parse_head(bytes).map(|(h, _, _)| h)
    }
}

/// Where one frame lies in the file.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct FrameEntry {
    pub kind: FrameKind,
    /// Offset of the frame's payload.
    pub offset: u64,
    pub len: u32,
    /// Checksum over the frame's length-and-kind field and payload.
    pub crc: u32,
    /// Offset of the frame's length-and-kind field.
    pub start: u64,
}

/// A parsed stream: header, the triangle block, and the frame table.
#[derive(Clone, Debug)]
pub struct Layout {
    pub header: Header,
    pub triangles_offset: u64,
    pub triangles_len: u32,
    pub triangles_crc: u32,
    pub frames: Vec<FrameEntry>,
    /// Key frames listed by the index: `(frame, offset of its length field)`.
    pub index: Vec<(u32, u64)>,
}

pub fn crc(bytes: &[u8]) -> u32 {
    crc32fast::hash(bytes)
}

/// Checksum of a frame: covers its length-and-kind field as well as its payload.
pub fn frame_crc(word: &[u8], payload: &[u8]) -> u32 {
    let mut h = crc32fast::Hasher::new();
    h.update(word);
    h.update(payload);
    h.finalize()
}

/// Appends `v` as a LEB128 varint (frame words here, lane lengths in `predict.rs`).
pub(crate) fn put_varint(out: &mut Vec<u8>, mut v: u64) {
    while v >= 0x80 {
        out.push((v as u8) | 0x80);
        v >>= 7;
    }
    out.push(v as u8);
}

/// Why [`read_varint`] found no varint.
#[derive(Debug, PartialEq, Eq)]
pub(crate) enum VarintError {
    /// The bytes end inside it.
    Truncated,
    /// Still continued after `max_bytes` bytes.
    TooLong,
}

/// Reads a LEB128 varint of at most `max_bytes` (<= 10) bytes at `*pos`, advancing `*pos` past the
/// bytes read.
pub(crate) fn read_varint(bytes: &[u8], pos: &mut usize, max_bytes: u32) -> std::result::Result<u64, VarintError> {
    let mut v = 0u64;
    for i in 0..max_bytes {
        let &b = bytes.get(*pos).ok_or(VarintError::Truncated)?;
        *pos += 1;
        v |= ((b & 0x7F) as u64) << (7 * i);
        if b & 0x80 == 0 {
            return Ok(v);
        }
    }
    Err(VarintError::TooLong)
}

/// Serialises the fixed header (magic through header checksum).
pub fn header_bytes(h: &Header) -> Vec<u8> {
    let mut out = Vec::with_capacity(16 + HEADER_LEN);
    out.extend_from_slice(&MAGIC);
    // Written as this build's version whatever `h.version` says: it writes no other layout.
    out.extend_from_slice(&VERSION.to_le_bytes());
    out.extend_from_slice(&(HEADER_LEN as u16).to_le_bytes());
    let start = out.len();
    out.extend_from_slice(&h.vertex_count.to_le_bytes());
    out.extend_from_slice(&h.frame_count.to_le_bytes());
    out.extend_from_slice(&h.triangle_count.to_le_bytes());
    out.extend_from_slice(&h.keyframe_interval.to_le_bytes());
    out.extend_from_slice(&h.max_error.to_le_bytes());
    out.extend_from_slice(&h.extent.to_le_bytes());
    for o in h.lattice_origin {
        out.extend_from_slice(&o.to_le_bytes());
    }
    out.extend_from_slice(&h.lattice_unit.to_le_bytes());
    out.extend_from_slice(&h.lattice_r2.to_le_bytes());
    out.push(h.mode);
    out.push(h.frame_rate.is_some() as u8 | ((h.start_frame.is_some() as u8) << 1));
    out.extend_from_slice(&h.frame_rate.unwrap_or(0.0).to_le_bytes());
    out.extend_from_slice(&h.start_frame.unwrap_or(0.0).to_le_bytes());
    debug_assert_eq!(out.len() - start, HEADER_LEN);
    let c = crc(&out);
    out.extend_from_slice(&c.to_le_bytes());
    out
}

/// Writes a stream piece by piece into any `Write` (a `Vec<u8>`, a file), tracking offsets for the
/// index. The frame count may be left open in the header and patched at the end
/// ([`Writer::finish_patching`]) when the output can seek.
pub struct Writer<W: std::io::Write> {
    out: W,
    pos: u64,
    header: Header,
    index: Vec<(u32, u64)>,
    frames: u32,
    scratch: Vec<u8>,
}

impl<W: std::io::Write> Writer<W> {
    pub fn new(mut out: W, h: &Header, triangles: &[u8]) -> std::io::Result<Writer<W>> {
        let mut head = header_bytes(h);
        head.extend_from_slice(&(triangles.len() as u32).to_le_bytes());
        head.extend_from_slice(&crc(triangles).to_le_bytes());
        out.write_all(&head)?;
        out.write_all(triangles)?;
        let pos = (head.len() + triangles.len()) as u64;
        Ok(Writer { out, pos, header: h.clone(), index: Vec::new(), frames: 0, scratch: Vec::new() })
    }

    /// Appends one frame.
    pub fn frame(&mut self, kind: FrameKind, payload: &[u8]) -> std::io::Result<()> {
        if kind == FrameKind::Key {
            self.index.push((self.frames, self.pos));
        }
        self.scratch.clear();
        put_varint(&mut self.scratch, ((payload.len() as u64) << 2) | kind.to_bits());
        let c = frame_crc(&self.scratch, payload);
        self.scratch.extend_from_slice(&c.to_le_bytes());
        self.out.write_all(&self.scratch)?;
        self.out.write_all(payload)?;
        self.pos += (self.scratch.len() + payload.len()) as u64;
        self.frames += 1;
        Ok(())
    }

    /// Appends the index and trailer; returns the output.
    pub fn finish(mut self) -> std::io::Result<W> {
        let mut tail = Vec::with_capacity(16 + self.index.len() * 12);
        tail.extend_from_slice(&(self.index.len() as u32).to_le_bytes());
        for &(f, o) in &self.index {
            tail.extend_from_slice(&f.to_le_bytes());
            tail.extend_from_slice(&o.to_le_bytes());
        }
        let c = crc(&tail);
        tail.extend_from_slice(&c.to_le_bytes());
        tail.extend_from_slice(&self.pos.to_le_bytes());
        tail.extend_from_slice(&TRAILER_MAGIC);
        self.out.write_all(&tail)?;
        self.out.flush()?;
        Ok(self.out)
    }
}

impl<W: std::io::Write + std::io::Seek> Writer<W> {
    /// Like [`Writer::finish`], then rewrites the header with the number of frames written.
    pub fn finish_patching(self) -> std::io::Result<W> {
        let mut h = self.header.clone();
        h.frame_count = self.frames;
        let mut out = self.finish()?;
        let end = out.stream_position()?;
        out.seek(std::io::SeekFrom::Start(0))?;
        out.write_all(&header_bytes(&h))?;
        out.seek(std::io::SeekFrom::Start(end))?;
        out.flush()?;
        Ok(out)
    }
}

struct Cursor<'a> {
    b: &'a [u8],
    pos: usize,
}

impl<'a> Cursor<'a> {
    fn truncated(&self, n: usize, what: &str) -> Error {
        Error::corrupt(
            self.pos as u64,
            None,
            format!("truncated: {what} needs {n} bytes, {} left", self.b.len() - self.pos),
        )
    }
    fn take(&mut self, n: usize, what: &str) -> Result<&'a [u8]> {
        if self.b.len() - self.pos < n {
            return Err(self.truncated(n, what));
        }
        let s = &self.b[self.pos..self.pos + n];
        self.pos += n;
        Ok(s)
    }
    fn u16(&mut self, w: &str) -> Result<u16> {
        Ok(u16::from_le_bytes(self.take(2, w)?.try_into().unwrap()))
    }
    fn u32(&mut self, w: &str) -> Result<u32> {
        Ok(u32::from_le_bytes(self.take(4, w)?.try_into().unwrap()))
    }
    fn u64(&mut self, w: &str) -> Result<u64> {
        Ok(u64::from_le_bytes(self.take(8, w)?.try_into().unwrap()))
    }
    fn f64(&mut self, w: &str) -> Result<f64> {
        Ok(f64::from_le_bytes(self.take(8, w)?.try_into().unwrap()))
    }
    fn f32(&mut self, w: &str) -> Result<f32> {
        Ok(f32::from_le_bytes(self.take(4, w)?.try_into().unwrap()))
    }
    fn varint(&mut self, w: &str) -> Result<u64> {
        let start = self.pos;
        read_varint(self.b, &mut self.pos, 10).map_err(|e| match e {
            VarintError::Truncated => self.truncated(1, w),
            VarintError::TooLong => Error::corrupt(start as u64, None, format!("{w}: varint longer than 10 bytes")),
        })
    }
}

/// Where the triangle block lies: offset, length, checksum.
type TriangleBlock = (u64, u32, u32);

/// Parses the header and locates the triangle block; returns a cursor at frame 0.
fn parse_head(bytes: &[u8]) -> Result<(Header, TriangleBlock, Cursor<'_>)> {
    let mut c = Cursor { b: bytes, pos: 0 };
    let magic = c.take(8, "magic")?;
    if magic != MAGIC {
        return Err(Error::corrupt(0, None, "not a hymesh stream (bad magic)"));
    }
    let version = c.u16("version")?;
    if !(OLDEST_READ..=VERSION).contains(&version) {
        return Err(Error::Unsupported(format!(
            "format version {version}; this build reads versions {OLDEST_READ} to {VERSION}"
        )));
    }
    let hlen = c.u16("header length")? as usize;
    if hlen < HEADER_LEN {
        return Err(Error::corrupt(10, None, format!("header length {hlen}, expected at least {HEADER_LEN}")));
    }
    let hstart = c.pos;
    let hb = c.take(hlen, "header")?;
    let stored = c.u32("header checksum")?;
    if crc(&bytes[..hstart + hlen]) != stored {
        return Err(Error::corrupt(hstart as u64, None, "header checksum mismatch"));
    }
    let mut h = Cursor { b: hb, pos: 0 };
    let vertex_count = h.u32("")?;
    let frame_count = h.u32("")?;
    let triangle_count = h.u32("")?;
    let keyframe_interval = h.u32("")?;
    let max_error = h.f64("")?;
    let extent = h.f64("")?;
    let lattice_origin = [h.f64("")?, h.f64("")?, h.f64("")?];
    let lattice_unit = h.f64("")?;
    let lattice_r2 = h.u32("")?;
    let mode = h.take(1, "")?[0];
    let flags = h.take(1, "")?[0];
    let fr = h.f32("")?;
    let sf = h.f32("")?;
    let header = Header {
        version,
        vertex_count,
        frame_count,
        triangle_count,
        keyframe_interval,
        max_error,
        extent,
        lattice_origin,
        lattice_unit,
        lattice_r2,
        mode,
        frame_rate: (flags & 1 != 0).then_some(fr),
        start_frame: (flags & 2 != 0).then_some(sf),
    };
    let bad = |m: String| Err(Error::corrupt(hstart as u64, None, m));
    if vertex_count == 0 || vertex_count > MAX_VERTICES {
        return bad(format!("vertex count {vertex_count} outside 1..={MAX_VERTICES}"));
    }
    if frame_count == 0 || frame_count > MAX_FRAMES {
        return bad(format!("frame count {frame_count} outside 1..={MAX_FRAMES}"));
    }
    if triangle_count > MAX_TRIANGLES {
        return bad(format!("triangle count {triangle_count} above {MAX_TRIANGLES}"));
    }
    if !(max_error.is_finite() && max_error > 0.0 && lattice_unit.is_finite() && lattice_unit > 0.0)
        || lattice_origin.iter().any(|o| !o.is_finite())
    {
        return bad("threshold or lattice is not finite and positive".into());
    }
    // Every frame costs at least 5 bytes (length, checksum): reject counts the file cannot hold.
    let rest = (bytes.len() - c.pos) as u64;
    if frame_count as u64 * 5 > rest {
        return bad(format!("header claims {frame_count} frames, but only {rest} bytes follow"));
    }
    // Frame 0 is a key frame, which needs a byte per 256 vertices (see `parse_frame`). Checked here
    // too, so that a decoder that cannot locate frame 0 (`parse_tolerant`) still never sizes its
    // vertex arrays by an unchecked count.
    if vertex_count as u64 > rest * 256 + 1024 {
        return bad(format!("header claims {vertex_count} vertices, but only {rest} bytes follow"));
    }
    let triangles_len = c.u32("triangle block length")?;
    let triangles_crc = c.u32("triangle block checksum")?;
    let triangles_offset = c.pos as u64;
    c.take(triangles_len as usize, "triangle block")?;
    // At most 256 triangles per byte (plus slack): a bound on the work a forged header can ask
    // for. The encoder pads a block that compresses below it with zero bytes (which decode alike).
    if (triangles_len as usize) < min_triangle_block(triangle_count as usize) {
        return Err(Error::corrupt(
            triangles_offset,
            None,
            format!("header claims {triangle_count} triangles, block holds {triangles_len} bytes"),
        ));
    }
    Ok((header, (triangles_offset, triangles_len, triangles_crc), c))
}

/// Reads frame `f`'s length-and-kind word and checksum at the cursor and steps over its payload.
fn parse_frame(c: &mut Cursor<'_>, f: usize, vertex_count: u32) -> Result<FrameEntry> {
    let at = c.pos as u64;
    let word = c.varint("frame length").map_err(|e| with_frame(e, f))?;
    let kind = FrameKind::from_bits(word & 3)
        .ok_or_else(|| Error::corrupt(at, Some(f), format!("unknown frame kind {}", word & 3)))?;
    if f == 0 && kind != FrameKind::Key {
        return Err(Error::corrupt(at, Some(0), "frame 0 is not a key frame"));
    }
    let len = word >> 2;
    if len > u32::MAX as u64 {
        return Err(Error::corrupt(at, Some(f), format!("frame length {len} too large")));
    }
    let crc = c.u32("frame checksum").map_err(|e| with_frame(e, f))?;
    let offset = c.pos as u64;
    c.take(len as usize, "frame payload").map_err(|e| with_frame(e, f))?;
    if kind == FrameKind::Key && (len as usize) < min_key_payload(vertex_count as usize) {
        return Err(Error::corrupt(
            at,
            Some(f),
            format!("key frame of {len} bytes cannot hold {vertex_count} vertices"),
        ));
    }
    Ok(FrameEntry { kind, offset, len: len as u32, crc, start: at })
}

/// Parses the header, triangle block location and frame table of a stream. Frame payloads are
/// located, not checked: their checksums are verified when decoded. Any damage to the structure
/// (a length word, the index, the trailer) is an error; [`parse_tolerant`] recovers from it.
pub fn parse(bytes: &[u8]) -> Result<Layout> {
    let (header, (triangles_offset, triangles_len, triangles_crc), mut c) = parse_head(bytes)?;
    let frame_count = header.frame_count;
    let mut frames = Vec::with_capacity(frame_count as usize);
    for f in 0..frame_count as usize {
        frames.push(parse_frame(&mut c, f, header.vertex_count)?);
    }
    // Index and trailer.
    let index_at = c.pos as u64;
    let n = c.u32("index count")?;
    if n > frame_count {
        return Err(Error::corrupt(index_at, None, format!("index lists {n} key frames of {frame_count} frames")));
    }
    let mut index = Vec::with_capacity(n as usize);
    for _ in 0..n {
        index.push((c.u32("index entry")?, c.u64("index entry")?));
    }
    let icrc = c.u32("index checksum")?;
    if crc(&bytes[index_at as usize..c.pos - 4]) != icrc {
        return Err(Error::corrupt(index_at, None, "index checksum mismatch"));
    }
    let pointer = c.u64("trailer")?;
    let tm = c.take(4, "trailer magic")?;
    if tm != TRAILER_MAGIC || pointer != index_at {
        return Err(Error::corrupt(c.pos as u64 - 12, None, "bad trailer"));
    }
    if c.pos != bytes.len() {
        return Err(Error::corrupt(
            c.pos as u64,
            None,
            format!("{} unexpected bytes after the trailer", bytes.len() - c.pos),
        ));
    }
    let keys: Vec<(u32, u64)> =
        frames.iter().enumerate().filter(|(_, e)| e.kind == FrameKind::Key).map(|(i, e)| (i as u32, e.start)).collect();
    if keys != index {
        return Err(Error::corrupt(index_at, None, "key-frame index disagrees with the frames"));
    }
    Ok(Layout { header, triangles_offset, triangles_len, triangles_crc, frames, index })
}

fn with_frame(e: Error, f: usize) -> Error {
    match e {
        Error::Corrupt { offset, message, .. } => Error::Corrupt { offset, frame: Some(f), message },
        e => e,
    }
}

/// Something wrong in a stream: where (byte offset, and the frame when there is one) and what.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Damage {
    pub offset: u64,
    pub frame: Option<usize>,
    pub message: String,
}

impl Damage {
    /// The same thing as an [`Error::Corrupt`].
    pub fn to_error(&self) -> Error {
        Error::corrupt(self.offset, self.frame, self.message.clone())
    }
}

impl From<&Error> for Damage {
    fn from(e: &Error) -> Damage {
        match e {
            Error::Corrupt { offset, frame, message } => {
                Damage { offset: *offset, frame: *frame, message: message.clone() }
            }
            e => Damage { offset: 0, frame: None, message: e.to_string() },
        }
    }
}

impl std::fmt::Display for Damage {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        self.to_error().fmt(f)
    }
}

/// A run of frames that cannot be decoded: the first is damaged (or cannot be located), the others
/// depend on it; `frames.end` is the next key frame (or the frame count).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct LostRange {
    pub frames: std::ops::Range<usize>,
    /// Why `frames.start` is lost.
    pub cause: Damage,
}

/// What [`parse_tolerant`] found wrong with a stream besides what [`Layout`] describes.
#[derive(Clone, Debug, Default)]
pub struct Recovery {
    /// Frames whose place in the file is unknown (their entries in [`Layout::frames`] are
    /// placeholders), sorted and disjoint.
    pub unlocated: Vec<LostRange>,
    /// Every damage found in the structure, in file order; empty for an intact stream.
    pub damage: Vec<Damage>,
}

/// Reads the key-frame index through the trailer, checking its checksum and that it is plausible
/// (frame 0 first at `frames_start`, frames and offsets increasing, offsets before the index).
/// Returns the entries and the index's offset.
fn read_index(bytes: &[u8], frames_start: usize, frame_count: u32) -> Result<(Vec<(u32, u64)>, usize)> {
    let len = bytes.len();
    if len < frames_start + 20 || bytes[len - 4..] != TRAILER_MAGIC {
        return Err(Error::corrupt(len.saturating_sub(12) as u64, None, "no trailer (truncated or damaged end)"));
    }
    let pointer = u64::from_le_bytes(bytes[len - 12..len - 4].try_into().unwrap());
    let bad = |m: &str| Error::corrupt(pointer.min(len as u64), None, m.to_string());
    if pointer < frames_start as u64 || pointer > (len - 20) as u64 {
        return Err(bad("trailer points outside the file"));
    }
    let at = pointer as usize;
    let n = u32::from_le_bytes(bytes[at..at + 4].try_into().unwrap());
    if n == 0 || n > frame_count || at as u64 + 8 + 12 * n as u64 != (len - 12) as u64 {
        return Err(bad("index size disagrees with the trailer"));
    }
    let mut c = Cursor { b: &bytes[..len - 12], pos: at + 4 };
    let mut index = Vec::with_capacity(n as usize);
    for _ in 0..n {
        index.push((c.u32("index entry")?, c.u64("index entry")?));
    }
    if crc(&bytes[at..c.pos]) != c.u32("index checksum")? {
        return Err(bad("index checksum mismatch"));
    }
    let ordered = index.windows(2).all(|w| w[0].0 < w[1].0 && w[0].1 < w[1].1);
    if index[0] != (0, frames_start as u64)
        || !ordered
        || index[n as usize - 1].0 >= frame_count
        || index[n as usize - 1].1 >= pointer
    {
        return Err(bad("key-frame index is inconsistent"));
    }
    Ok((index, at))
}

/// Like [`parse`], but recovers from damage after the header and the triangle block, so that every
/// frame outside the damaged key-frame intervals can still be decoded:
///
/// - the index (found through the trailer, with its own checksum) gives every key frame's offset,
///   so each key-frame interval is parsed on its own: a damaged length word loses the frames from
///   it to the next key frame, nothing else;
/// - without a usable index (truncated file, damaged index or trailer) the frames are parsed in
///   order, and a damaged length word loses every frame after it.
///
/// Frames that cannot be located get placeholder entries (`start`, `offset` and `len` 0; kind
/// `Key` where the index lists a key frame, else `Delta`) and are listed in
/// `Recovery::unlocated`. A damaged header or an unreadable triangle list is still an error:
/// nothing can be decoded without them.
pub fn parse_tolerant(bytes: &[u8]) -> Result<(Layout, Recovery)> {
    let (header, (triangles_offset, triangles_len, triangles_crc), c) = parse_head(bytes)?;
    let (n, v) = (header.frame_count as usize, header.vertex_count);
    let frames_start = c.pos;
    let mut rec = Recovery::default();
    let placeholder = |kind| FrameEntry { kind, offset: 0, len: 0, crc: 0, start: 0 };
    let mut frames = Vec::with_capacity(n);
    let index = read_index(bytes, frames_start, header.frame_count);
    // Key-frame intervals: (first frame, end frame, start offset, end offset if known).
    let intervals: Vec<(usize, usize, usize, Option<usize>)> = match &index {
        Ok((idx, index_at)) => (0..idx.len())
            .map(|i| {
                let (k, o) = idx[i];
                let (end, end_off) = idx.get(i + 1).map_or((n, *index_at), |&(k, o)| (k as usize, o as usize));
                (k as usize, end, o as usize, Some(end_off))
            })
            .collect(),
        Err(e) => {
            rec.damage.push(e.into());
            vec![(0, n, frames_start, None)]
        }
    };
    for (first, end, start, end_off) in intervals {
        let mut c = Cursor { b: &bytes[..end_off.unwrap_or(bytes.len())], pos: start };
        let mut complete = true;
        for f in first..end {
            let r = parse_frame(&mut c, f, v).and_then(|e| {
                // With an index, the kinds must be the ones it implies.
                if end_off.is_some() && (e.kind == FrameKind::Key) != (f == first) {
                    let what = if f == first {
                        "not a key frame, but the index lists it"
                    } else {
                        "a key frame the index does not list"
                    };
                    return Err(Error::corrupt(e.start, Some(f), format!("frame {f} is {what}")));
                }
                Ok(e)
            });
            match r {
                Ok(e) => frames.push(e),
                Err(e) => {
                    let cause = Damage::from(&e);
                    rec.damage.push(cause.clone());
                    rec.unlocated.push(LostRange { frames: f..end, cause });
                    let kinds = (f..end).map(|g| if g == first { FrameKind::Key } else { FrameKind::Delta });
                    frames.extend(kinds.map(placeholder));
                    complete = false;
                    break;
                }
            }
        }
        if let Some(e) = end_off.filter(|&e| complete && c.pos != e) {
            rec.damage.push(Damage {
                offset: c.pos as u64,
                frame: Some(end - 1),
                message: format!(
                    "frames {first}..{end} end at byte {}, the index puts what follows at byte {e}",
                    c.pos
                ),
            });
        }
    }
    let index = index.map(|i| i.0).unwrap_or_default();
    Ok((Layout { header, triangles_offset, triangles_len, triangles_crc, frames, index }, rec))
}
