//! The `.hym` container: header, triangle list, frames with length and checksum, key-frame index.
//! docs/FORMAT.md describes every field; this file is its implementation.
//!
//! Parsing never panics and never trusts a size field before checking it against the bytes present.

use crate::encoder::Mode;
use crate::error::{Error, Result};

/// First 8 bytes of every `.hym` file.
pub const MAGIC: [u8; 8] = [0x89, b'H', b'Y', b'M', b'\r', b'\n', 0x1A, b'\n'];
/// Format version written by this build; docs/FORMAT.md has the table of versions and what each
/// changed, and [`FormatFeatures::for_version`] is the one place that turns a version into features.
pub const VERSION: u16 = 9;
/// The oldest version this build reads.
pub const OLDEST_READ: u16 = 3;
/// The fewest bytes a triangle block of `triangle_count` triangles may have (see `parse_head`).
pub fn min_triangle_block(triangle_count: usize) -> usize {
    triangle_count.div_ceil(256).saturating_sub(8)
}

/// The fewest bytes a key frame's coded stream over `vertex_count` vertices may have (see
/// `parse_frame`); from version 9 the payload holds [`KEY_PREFIX_LEN`] bytes more.
pub fn min_key_payload(vertex_count: usize) -> usize {
    vertex_count.saturating_sub(1024).div_ceil(256)
}

/// From version 9, a key frame's payload starts with these 4 bytes and its frame number (u32), so
/// that a reader can find key frames by a forward scan when the index or a length is damaged.
pub const KEY_SYNC: [u8; 4] = [0xE5, b'H', b'K', 0x0F];
/// Bytes before the coded stream in a version-9 key frame's payload: [`KEY_SYNC`] and the number.
pub const KEY_PREFIX_LEN: usize = 8;

/// What a format version has: every version test of the reader goes through this.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct FormatFeatures {
    /// The 64-bit range coder (version 6 on); before it, the 32-bit one.
    pub wide_range_coder: bool,
    /// A third vertex's candidates among the newest 64 open edges (version 5 on); before it, all.
    pub capped_near_walk: bool,
    /// How predictive frames choose three lanes.
    pub lanes: LanesRule,
    /// Predictive frames carry the sign-context bit (version 7 on).
    pub sign_contexts: bool,
    /// Frame checksums bound to the frame's number, its predecessor and the stream, and key frames
    /// with a sync prefix (version 9 on).
    pub bound_checksums: bool,
}

/// When a predictive frame's payload is three lanes.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum LanesRule {
    /// Always one stream (version 3).
    Never,
    /// From 1,024 bytes (versions 4 to 7).
    Fixed,
    /// From half a byte a vertex, at least 128 and at most 1,024 bytes (version 8 on).
    PerVertex,
}

impl FormatFeatures {
    /// The features of format version `v` (any version this build reads).
    pub fn for_version(v: u16) -> FormatFeatures {
        FormatFeatures {
            wide_range_coder: v >= 6,
            capped_near_walk: v >= 5,
            lanes: match v {
                ..=3 => LanesRule::Never,
                4..=7 => LanesRule::Fixed,
                _ => LanesRule::PerVertex,
            },
            sign_contexts: v >= 7,
            bound_checksums: v >= 9,
        }
    }
}

/// Last 4 bytes of every `.hym` file.
pub const TRAILER_MAGIC: [u8; 4] = *b"HYMI";
/// Limits on counts (checked before any allocation they size).
pub const MAX_VERTICES: u32 = 1 << 26;
pub const MAX_FRAMES: u32 = 1 << 24;
pub const MAX_TRIANGLES: u32 = 1 << 27;
const HEADER_LEN: usize = 78;
/// Peak decoder memory per vertex and per triangle ([`Header::decode_memory`]), with headroom over
/// what `examples/memory.rs` measures.
const DECODE_BYTES_PER_VERTEX: u64 = 256;
const DECODE_BYTES_PER_TRIANGLE: u64 = 64;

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
    /// Encoder mode that wrote the stream (informational; `None` for a code this build does not
    /// know).
    pub mode: Option<Mode>,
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
        parse_head(bytes).map(|h| h.header)
    }

    /// An upper bound on the memory, in bytes, that opening and decoding this stream takes (frame
    /// by frame, as [`crate::Decoder::decode_frame`] and [`crate::Decoder::for_each_keep_going`]
    /// do), from its counts: what [`crate::DecodeOptions::max_memory`] is checked against.
    pub fn decode_memory(&self) -> u64 {
        DECODE_BYTES_PER_VERTEX * self.vertex_count as u64 + DECODE_BYTES_PER_TRIANGLE * self.triangle_count as u64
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
    /// What the stream's version has.
    pub features: FormatFeatures,
    /// The stream tag that version-9 frame checksums start from ([`stream_tag`]; 0 before).
    pub tag: u32,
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

/// The stream tag of version 9: CRC-32 of the header fields (every byte after the header length,
/// up to the header checksum) with the frame count's 4 bytes read as zeros (a streaming encoder
/// writes the count last), followed by the triangle block's checksum (u32 LE). Every key frame's
/// checksum starts from it, which binds frames to their stream.
pub fn stream_tag(header_fields: &[u8], triangles_crc: u32) -> u32 {
    let mut h = crc32fast::Hasher::new();
    h.update(&header_fields[..4.min(header_fields.len())]);
    h.update(&[0; 4]);
    h.update(header_fields.get(8..).unwrap_or_default());
    h.update(&triangles_crc.to_le_bytes());
    h.finalize()
}

/// Checksum of frame `frame` in version 9: CRC-32 of `link` (u32 LE: the stream tag for a key
/// frame, the previous frame's stored checksum otherwise), the frame number (u32 LE), the frame's
/// length-and-kind word and its payload. A frame out of place, or of another stream, fails it.
pub fn bound_frame_crc(link: u32, frame: u32, word: &[u8], payload: &[u8]) -> u32 {
    let mut h = crc32fast::Hasher::new();
    h.update(&link.to_le_bytes());
    h.update(&frame.to_le_bytes());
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
    out.push(h.mode.map_or(u8::MAX, Mode::code));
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
    /// [`stream_tag`] of this stream.
    tag: u32,
    /// The checksum of the last frame written (what the next inter frame's checksum starts from).
    last_crc: u32,
}

impl<W: std::io::Write> Writer<W> {
    pub fn new(mut out: W, h: &Header, triangles: &[u8]) -> std::io::Result<Writer<W>> {
        let mut head = header_bytes(h);
        let tag = stream_tag(&head[12..12 + HEADER_LEN], crc(triangles));
        head.extend_from_slice(&(triangles.len() as u32).to_le_bytes());
        head.extend_from_slice(&crc(triangles).to_le_bytes());
        out.write_all(&head)?;
        out.write_all(triangles)?;
        let pos = (head.len() + triangles.len()) as u64;
        let (index, scratch) = (Vec::new(), Vec::new());
        Ok(Writer { out, pos, header: h.clone(), index, frames: 0, scratch, tag, last_crc: 0 })
    }

    /// Appends one frame: `payload` is the coded stream (a key frame's sync prefix is added here).
    pub fn frame(&mut self, kind: FrameKind, payload: &[u8]) -> std::io::Result<()> {
        let f = self.frames;
        let mut prefix = [0u8; KEY_PREFIX_LEN];
        let prefix: &[u8] = if kind == FrameKind::Key {
            self.index.push((f, self.pos));
            prefix[..4].copy_from_slice(&KEY_SYNC);
            prefix[4..].copy_from_slice(&f.to_le_bytes());
            &prefix
        } else {
            &[]
        };
        self.scratch.clear();
        put_varint(&mut self.scratch, (((prefix.len() + payload.len()) as u64) << 2) | kind.to_bits());
        let link = if kind == FrameKind::Key { self.tag } else { self.last_crc };
        let mut h = crc32fast::Hasher::new();
        h.update(&link.to_le_bytes());
        h.update(&f.to_le_bytes());
        h.update(&self.scratch);
        h.update(prefix);
        h.update(payload);
        let c = h.finalize();
        self.last_crc = c;
        self.scratch.extend_from_slice(&c.to_le_bytes());
        self.scratch.extend_from_slice(prefix);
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

/// A stream's header, checked, with where its triangle block and frames lie.
struct Head<'a> {
    header: Header,
    features: FormatFeatures,
    tag: u32,
    triangles_offset: u64,
    triangles_len: u32,
    triangles_crc: u32,
    /// At frame 0.
    cursor: Cursor<'a>,
}

impl Head<'_> {
    fn layout(&self, frames: Vec<FrameEntry>, index: Vec<(u32, u64)>) -> Layout {
        Layout {
            header: self.header.clone(),
            features: self.features,
            tag: self.tag,
            triangles_offset: self.triangles_offset,
            triangles_len: self.triangles_len,
            triangles_crc: self.triangles_crc,
            frames,
            index,
        }
    }
}

/// The largest magnitude of a lattice coordinate (decoded positions are `i32`).
const LATTICE_REACH: f64 = 2_147_483_648.0;

/// Parses the header and locates the triangle block; the cursor is left at frame 0.
fn parse_head(bytes: &[u8]) -> Result<Head<'_>> {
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
    let mode = Mode::from_code(h.take(1, "")?[0]);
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
    // Every lattice point (an i32 per axis) must come out as a finite float32: a forged origin or
    // unit could otherwise decode to infinities that no check downstream would see.
    let reach = |o: f64| o.abs() + LATTICE_REACH * lattice_unit;
    if lattice_origin.iter().any(|&o| !(reach(o) <= f32::MAX as f64)) || !extent.is_finite() {
        return bad(format!(
            "lattice origin {lattice_origin:?} and unit {lattice_unit:e} reach beyond the float32 range"
        ));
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
    let features = FormatFeatures::for_version(version);
    let tag = if features.bound_checksums { stream_tag(hb, triangles_crc) } else { 0 };
    Ok(Head { header, features, tag, triangles_offset, triangles_len, triangles_crc, cursor: c })
}

/// Reads frame `f`'s length-and-kind word and checksum at the cursor and steps over its payload,
/// checking what its structure says (frame 0 a key frame, a key frame's size and, from version 9,
/// its sync prefix and number). The checksum is not checked here.
fn parse_frame(c: &mut Cursor<'_>, f: usize, vertex_count: u32, features: FormatFeatures) -> Result<FrameEntry> {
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
    let payload = c.take(len as usize, "frame payload").map_err(|e| with_frame(e, f))?;
    if kind == FrameKind::Key {
        let prefix = if features.bound_checksums { KEY_PREFIX_LEN } else { 0 };
        if (len as usize) < prefix + min_key_payload(vertex_count as usize) {
            return Err(Error::corrupt(
                at,
                Some(f),
                format!("key frame of {len} bytes cannot hold {vertex_count} vertices"),
            ));
        }
        if prefix > 0 {
            let number = u32::from_le_bytes(payload[4..8].try_into().unwrap());
            if payload[..4] != KEY_SYNC || number as usize != f {
                let what = if payload[..4] != KEY_SYNC {
                    "no key-frame sync".to_string()
                } else {
                    format!("the key frame says it is frame {number}")
                };
                return Err(Error::corrupt(offset, Some(f), format!("frame {f}: {what}")));
            }
        }
    }
    Ok(FrameEntry { kind, offset, len: len as u32, crc, start: at })
}

impl Layout {
    /// Whether frame `f`'s stored checksum matches its bytes (from version 9, also its number,
    /// its predecessor's checksum and the stream). `f` must be located.
    pub fn checksum_ok(&self, bytes: &[u8], f: usize) -> bool {
        let e = &self.frames[f];
        let (Some(word), Some(payload)) = (
            bytes.get(e.start as usize..(e.offset as usize).saturating_sub(4)),
            bytes.get(e.offset as usize..e.offset as usize + e.len as usize),
        ) else {
            return false;
        };
        if !self.features.bound_checksums {
            return frame_crc(word, payload) == e.crc;
        }
        let link = match (e.kind, f.checked_sub(1)) {
            (FrameKind::Key, _) | (_, None) => self.tag,
            (_, Some(p)) => self.frames[p].crc,
        };
        bound_frame_crc(link, f as u32, word, payload) == e.crc
    }

    /// Bytes before the coded stream in frame `f`'s payload (a version-9 key frame's prefix).
    pub fn coded_skip(&self, f: usize) -> usize {
        if self.features.bound_checksums && self.frames[f].kind == FrameKind::Key {
            KEY_PREFIX_LEN
        } else {
            0
        }
    }
}

/// Parses the header, triangle block location and frame table of a stream. Frame payloads are
/// located, not checked: their checksums are verified when decoded. Any damage to the structure
/// (a length word, the index, the trailer) is an error; [`parse_tolerant`] recovers from it.
pub fn parse(bytes: &[u8]) -> Result<Layout> {
    let mut head = parse_head(bytes)?;
    let (frame_count, features) = (head.header.frame_count, head.features);
    let mut frames = Vec::with_capacity(frame_count as usize);
    let c = &mut head.cursor;
    for f in 0..frame_count as usize {
        frames.push(parse_frame(c, f, head.header.vertex_count, features)?);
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
    Ok(head.layout(frames, index))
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
/// frame outside the damaged key-frame intervals can still be decoded, and never places a frame
/// where it does not belong:
///
/// - from version 9, every frame is located by a walk that checks each checksum (which binds a
///   frame to its number, its predecessor and the stream); after a frame that fails, a forward
///   scan finds the next key frame by its sync prefix and checksum, so neither a damaged length
///   nor a damaged index loses more than the frames up to the next key frame;
/// - before version 9, the index (found through the trailer, with its own checksum) gives every key
///   frame's offset, so each key-frame interval is parsed on its own; an interval whose frames do
///   not end exactly where the index puts the next one is lost whole (its frames may be out of
///   place). Without a usable index the frames are parsed in order and every frame after the first
///   whose checksum fails is lost.
///
/// Frames that cannot be located get placeholder entries (`start`, `offset` and `len` 0; kind
/// `Key` where the index lists a key frame, else `Delta`) and are listed in
/// `Recovery::unlocated`. A damaged header or an unreadable triangle list is still an error:
/// nothing can be decoded without them.
pub fn parse_tolerant(bytes: &[u8]) -> Result<(Layout, Recovery)> {
    let head = parse_head(bytes)?;
    let index = read_index(bytes, head.cursor.pos, head.header.frame_count);
    if head.features.bound_checksums {
        Ok(walk_bound(bytes, &head, index))
    } else {
        Ok(walk_intervals(bytes, &head, index))
    }
}

/// A frame-table entry for a frame that cannot be located.
fn placeholder(kind: FrameKind) -> FrameEntry {
    FrameEntry { kind, offset: 0, len: 0, crc: 0, start: 0 }
}

/// Version 9's tolerant parse: a checked walk with a forward scan for key frames after damage.
///
/// A frame is placed when its checksum (bound to its number, its predecessor and the stream)
/// matches, or when it parses and the next frame's checksum, which starts from this frame's stored
/// checksum and names the next number, matches: that proves its place and its length, so a frame
/// damaged in place stays located (and is lost when decoded, with the frames depending on it).
/// Anything else starts a scan for the next key frame placed the same way.
fn walk_bound(bytes: &[u8], head: &Head<'_>, index: Result<(Vec<(u32, u64)>, usize)>) -> (Layout, Recovery) {
    let n = head.header.frame_count as usize;
    let mut rec = Recovery::default();
    let end = match &index {
        Ok((_, index_at)) => *index_at,
        Err(e) => {
            rec.damage.push(e.into());
            bytes.len()
        }
    };
    let w = Walk { bytes: &bytes[..end], n, v: head.header.vertex_count, tag: head.tag, end_known: index.is_ok() };
    let mut frames: Vec<FrameEntry> = Vec::with_capacity(n.min(bytes.len() / 5 + 1));
    let mut pos = head.cursor.pos;
    let mut f = 0;
    while f < n {
        let link = frames.last().map_or(head.tag, |e| e.crc);
        match w.place(pos, f, link) {
            Ok(e) => {
                frames.push(e);
                pos = (e.offset + e.len as u64) as usize;
                f += 1;
            }
            Err(err) => {
                let cause = Damage::from(&err);
                rec.damage.push(cause.clone());
                let found = w.scan_key(pos + 1, f);
                let resume = found.as_ref().map_or(n, |(k, _)| *k);
                if resume > f {
                    rec.unlocated.push(LostRange { frames: f..resume, cause });
                    frames.extend((f..resume).map(|_| placeholder(FrameKind::Delta)));
                }
                let Some((k, e)) = found else { break };
                frames.push(e);
                pos = (e.offset + e.len as u64) as usize;
                f = k + 1;
            }
        }
    }
    let mut layout = head.layout(frames, Vec::new());
    if let Ok((idx, index_at)) = index {
        let keys: Vec<(u32, u64)> = (0..n)
            .filter(|&i| layout.frames[i].kind == FrameKind::Key && layout.frames[i].len > 0)
            .map(|i| (i as u32, layout.frames[i].start))
            .collect();
        if rec.unlocated.is_empty() && pos != index_at {
            rec.damage.push(Damage {
                offset: pos as u64,
                frame: Some(n - 1),
                message: format!("the frames end at byte {pos}, the index starts at byte {index_at}"),
            });
        } else if rec.unlocated.is_empty() && keys != idx {
            rec.damage.push(Damage {
                offset: index_at as u64,
                frame: None,
                message: "key-frame index disagrees with the frames".into(),
            });
        }
        layout.index = idx;
    }
    (layout, rec)
}

/// What [`walk_bound`] places frames by.
struct Walk<'a> {
    /// The bytes up to the index (or the end of the file without one).
    bytes: &'a [u8],
    n: usize,
    v: u32,
    tag: u32,
    /// Whether `bytes` ends where the index says the frames end.
    end_known: bool,
}

impl Walk<'_> {
    /// Frame `f` at `pos`, its checksum starting from `link`, if it can be placed there.
    fn place(&self, pos: usize, f: usize, link: u32) -> Result<FrameEntry> {
        let mut c = Cursor { b: self.bytes, pos };
        let e = parse_frame(&mut c, f, self.v, FormatFeatures::for_version(VERSION))?;
        let link = if e.kind == FrameKind::Key { self.tag } else { link };
        if self.checksum(&e, f, link) || self.confirmed(&e, f) {
            return Ok(e);
        }
        Err(Error::corrupt(e.offset, Some(f), "frame checksum mismatch, and the next frame does not follow it"))
    }

    fn checksum(&self, e: &FrameEntry, f: usize, link: u32) -> bool {
        let word = &self.bytes[e.start as usize..e.offset as usize - 4];
        let payload = &self.bytes[e.offset as usize..][..e.len as usize];
        bound_frame_crc(link, f as u32, word, payload) == e.crc
    }

    /// Whether the frame after `e` (frame `f`) is in place, its checksum starting from `e`'s:
    /// then `e`'s place and length are right even though its own checksum fails.
    fn confirmed(&self, e: &FrameEntry, f: usize) -> bool {
        let next = (e.offset + e.len as u64) as usize;
        if f + 1 == self.n {
            return self.end_known && next == self.bytes.len();
        }
        let mut c = Cursor { b: self.bytes, pos: next };
        let Ok(g) = parse_frame(&mut c, f + 1, self.v, FormatFeatures::for_version(VERSION)) else { return false };
        let link = if g.kind == FrameKind::Key { self.tag } else { e.crc };
        self.checksum(&g, f + 1, link)
    }

    /// The first key frame numbered `after` or later whose payload starts at or after `from`,
    /// found by its sync prefix and placed as [`Walk::place`] places frames.
    fn scan_key(&self, from: usize, after: usize) -> Option<(usize, FrameEntry)> {
        let b = self.bytes;
        let mut m = from;
        while m + KEY_PREFIX_LEN <= b.len() {
            m += b[m..].windows(4).position(|w| w == KEY_SYNC)?;
            let k = b.get(m + 4..m + 8).map(|x| u32::from_le_bytes(x.try_into().unwrap()) as usize)?;
            if (after..self.n).contains(&k) {
                // The payload starts at `m`: the checksum ends there, and the word before it.
                for wlen in 1..=10usize {
                    let Some(start) = m.checked_sub(4 + wlen).filter(|&s| s + 1 >= from) else { break };
                    let mut c = Cursor { b, pos: start };
                    let Ok(e) = parse_frame(&mut c, k, self.v, FormatFeatures::for_version(VERSION)) else { continue };
                    if e.kind == FrameKind::Key
                        && e.offset as usize == m
                        && (self.checksum(&e, k, self.tag) || self.confirmed(&e, k))
                    {
                        return Some((k, e));
                    }
                }
            }
            m += 1;
        }
        None
    }
}

/// The tolerant parse before version 9: key-frame intervals through the index.
fn walk_intervals(bytes: &[u8], head: &Head<'_>, index: Result<(Vec<(u32, u64)>, usize)>) -> (Layout, Recovery) {
    let (n, v, features) = (head.header.frame_count as usize, head.header.vertex_count, head.features);
    let frames_start = head.cursor.pos;
    let mut rec = Recovery::default();
    let mut frames = Vec::with_capacity(n);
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
        let from = frames.len();
        for f in first..end {
            let r = parse_frame(&mut c, f, v, features).and_then(|e| {
                // With an index, the kinds must be the ones it implies.
                if end_off.is_some() && (e.kind == FrameKind::Key) != (f == first) {
                    let what = if f == first {
                        "not a key frame, but the index lists it"
                    } else {
                        "a key frame the index does not list"
                    };
                    return Err(Error::corrupt(e.start, Some(f), format!("frame {f} is {what}")));
                }
                // Without an index nothing says where a frame starts but the lengths before it:
                // after a frame that fails its checksum, they cannot be trusted.
                let payload = &bytes[e.offset as usize..][..e.len as usize];
                if end_off.is_none() && frame_crc(&bytes[e.start as usize..e.offset as usize - 4], payload) != e.crc {
                    return Err(Error::corrupt(e.offset, Some(f), "frame checksum mismatch"));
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
            // The frames parsed, but end elsewhere than the index says: bytes were inserted, removed
            // or moved, and nothing says which of these frames are in their place.
            let cause = Damage {
                offset: c.pos as u64,
                frame: Some(first),
                message: format!(
                    "frames {first}..{end} end at byte {}, the index puts what follows at byte {e}",
                    c.pos
                ),
            };
            rec.damage.push(cause.clone());
            rec.unlocated.push(LostRange { frames: first..end, cause });
            for (g, slot) in frames[from..].iter_mut().enumerate() {
                *slot = placeholder(if g == 0 { FrameKind::Key } else { FrameKind::Delta });
            }
        }
    }
    let index = index.map(|i| i.0).unwrap_or_default();
    (head.layout(frames, index), rec)
}
