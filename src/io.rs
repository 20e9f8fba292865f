//! Reading and writing the files users have: Point Cache 2 (+ OBJ for the triangles), OBJ, and
//! folders of per-frame OBJ files. Output files are written whole or not at all.
//!
//! OBJ is parsed here rather than with `tobj`: tobj renumbers vertices in order of first use by a
//! face (and drops unused ones), which would break the vertex correspondence with a PC2 cache, whose
//! points are in the OBJ's `v` order. `tests/io.rs` cross-checks this reader against tobj.

use std::fs;
use std::io::Write;
use std::path::{Path, PathBuf};

use crate::animation::Animation;
use crate::error::{Error, Result};

const PC2_MAGIC: &[u8; 12] = b"POINTCACHE2\0";

/// A mesh read from OBJ: positions in file order and fan-triangulated faces.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct ObjMesh {
    pub positions: Vec<[f32; 3]>,
    pub triangles: Vec<[u32; 3]>,
}

fn read_file(path: &Path) -> Result<Vec<u8>> {
    fs::read(path).map_err(|e| Error::io(path, e))
}

/// Parses OBJ text: `v` lines (positions, in order) and `f` lines (polygons, fan-triangulated;
/// `v`, `v/vt`, `v//vn`, `v/vt/vn` and negative indices accepted). Other lines are ignored.
pub fn parse_obj(text: &str, path: &Path) -> Result<ObjMesh> {
    let mut m = ObjMesh::default();
    let mut poly: Vec<u32> = Vec::new();
    for (ln, line) in text.lines().enumerate() {
        let line = line.trim();
        let mut it = line.split_ascii_whitespace();
        match it.next() {
            Some("v") => {
                let mut p = [0f32; 3];
                for (a, slot) in p.iter_mut().enumerate() {
                    let tok = it.next().ok_or_else(|| {
                        Error::bad_input(path, format!("line {}: vertex has {a} coordinates, expected 3", ln + 1))
                    })?;
                    *slot = tok
                        .parse::<f32>()
                        .map_err(|_| Error::bad_input(path, format!("line {}: bad coordinate {tok:?}", ln + 1)))?;
                    if !slot.is_finite() {
                        return Err(Error::bad_input(path, format!("line {}: non-finite coordinate {tok:?}", ln + 1)));
                    }
                }
                m.positions.push(p);
            }
            Some("f") => {
                poly.clear();
                for tok in it {
                    let first = tok.split('/').next().unwrap_or("");
                    let idx: i64 = first
                        .parse()
                        .map_err(|_| Error::bad_input(path, format!("line {}: bad face index {tok:?}", ln + 1)))?;
                    let n = m.positions.len() as i64;
                    let zero_based = if idx > 0 { idx - 1 } else { n + idx };
                    if idx == 0 || zero_based < 0 || zero_based >= n {
                        return Err(Error::bad_input(
                            path,
                            format!("line {}: face index {idx} outside the {n} vertices defined so far", ln + 1),
                        ));
                    }
                    poly.push(zero_based as u32);
                }
                if poly.len() < 3 {
                    return Err(Error::bad_input(path, format!("line {}: face with {} vertices", ln + 1, poly.len())));
                }
                for i in 1..poly.len() - 1 {
                    m.triangles.push([poly[0], poly[i], poly[i + 1]]);
                }
            }
            _ => {}
        }
    }
    if m.positions.is_empty() {
        return Err(Error::bad_input(path, "no vertices (`v` lines)"));
    }
    Ok(m)
}

/// Reads an OBJ file.
pub fn read_obj(path: &Path) -> Result<ObjMesh> {
    let bytes = read_file(path)?;
    let text = String::from_utf8_lossy(&bytes);
    parse_obj(&text, path)
}

/// The contents of a PC2 file: frames, start frame, sample rate (seconds per frame).
pub type Pc2 = (Vec<Vec<[f32; 3]>>, f32, f32);

/// Parses a Point Cache 2 file.
pub fn parse_pc2(bytes: &[u8], path: &Path) -> Result<Pc2> {
    if bytes.len() < 32 || &bytes[..12] != PC2_MAGIC {
        return Err(Error::bad_input(path, "not a Point Cache 2 file (expected signature POINTCACHE2)"));
    }
    let i32_at = |o: usize| i32::from_le_bytes(bytes[o..o + 4].try_into().unwrap());
    let f32_at = |o: usize| f32::from_le_bytes(bytes[o..o + 4].try_into().unwrap());
    let version = i32_at(12);
    if version != 1 {
        return Err(Error::bad_input(path, format!("PC2 version {version}, expected 1")));
    }
    let points = i32_at(16);
    let start = f32_at(20);
    let rate = f32_at(24);
    let samples = i32_at(28);
    if points <= 0 || samples <= 0 {
        return Err(Error::bad_input(path, format!("PC2 header: {points} points, {samples} samples")));
    }
    // Checked: a forged header's product can wrap u64 and pass a plain comparison.
    let need =
        (points as u64).checked_mul(samples as u64).and_then(|n| n.checked_mul(12)).and_then(|n| n.checked_add(32));
    if need.is_none_or(|need| (bytes.len() as u64) < need) {
        let need = need.map_or("more than 2^64".to_string(), |n| n.to_string());
        return Err(Error::bad_input(
            path,
            format!(
                "PC2 truncated: header promises {samples} frames of {points} points ({need} bytes), file has {}",
                bytes.len()
            ),
        ));
    }
    let (p, s) = (points as usize, samples as usize);
    let mut frames = Vec::with_capacity(s);
    let mut off = 32;
    for f in 0..s {
        let mut fr = Vec::with_capacity(p);
        for i in 0..p {
            let q = [f32_at(off), f32_at(off + 4), f32_at(off + 8)];
            // Named here, with the file, rather than later by `Animation::validate`.
            if !q.iter().all(|c| c.is_finite()) {
                return Err(Error::bad_input(
                    path,
                    format!("frame {f}, point {i} (byte {off}): non-finite coordinate ({}, {}, {})", q[0], q[1], q[2]),
                ));
            }
            fr.push(q);
            off += 12;
        }
        frames.push(fr);
    }
    Ok((frames, start, rate))
}

/// Serialises frames as Point Cache 2.
pub fn pc2_bytes(frames: &[Vec<[f32; 3]>], start_frame: f32, sample_rate: f32) -> Vec<u8> {
    let v = frames.first().map_or(0, Vec::len);
    let mut out = Vec::with_capacity(32 + frames.len() * v * 12);
    out.extend_from_slice(PC2_MAGIC);
    out.extend_from_slice(&1i32.to_le_bytes());
    out.extend_from_slice(&(v as i32).to_le_bytes());
    out.extend_from_slice(&start_frame.to_le_bytes());
    out.extend_from_slice(&sample_rate.to_le_bytes());
    out.extend_from_slice(&(frames.len() as i32).to_le_bytes());
    for f in frames {
        for p in f {
            for c in p {
                out.extend_from_slice(&c.to_le_bytes());
            }
        }
    }
    out
}

/// Serialises one frame as OBJ text (positions with full float32 precision, 1-based faces).
pub fn obj_text(positions: &[[f32; 3]], triangles: &[[u32; 3]]) -> String {
    use std::fmt::Write as _;
    let mut s = String::with_capacity(positions.len() * 36 + triangles.len() * 24);
    s.push_str("# written by hymesh\n");
    for p in positions {
        // `{:?}` prints the shortest string that reads back as the same f32.
        let _ = writeln!(s, "v {:?} {:?} {:?}", p[0], p[1], p[2]);
    }
    for t in triangles {
        let _ = writeln!(s, "f {} {} {}", t[0] + 1, t[1] + 1, t[2] + 1);
    }
    s
}

/// An output file written whole or not at all: the bytes go to a temporary file beside `path`
/// (`.NAME.hymesh-PID.tmp`), renamed over `path` by [`AtomicFile::commit`]; dropped uncommitted, it
/// removes the temporary file. Temporary files that an interrupted run left (its process gone)
/// are removed when the next one writes the same output. An existing `path` that is not a regular
/// file (a FIFO, `/dev/null`, a terminal) is written in place instead, never replaced; a folder is
/// an error.
pub struct AtomicFile {
    path: PathBuf,
    /// The temporary file, or `None` when writing in place.
    tmp: Option<PathBuf>,
    file: std::io::BufWriter<fs::File>,
}

impl AtomicFile {
    /// Starts writing `path`.
    pub fn create(path: &Path) -> Result<AtomicFile> {
        check_output(path)?;
        if fs::metadata(path).is_ok_and(|m| !m.is_file()) {
            let f = fs::OpenOptions::new().write(true).open(path).map_err(|e| Error::io(path, e))?;
            return Ok(AtomicFile { path: path.to_path_buf(), tmp: None, file: std::io::BufWriter::new(f) });
        }
        let (dir, name) = split_path(path);
        remove_stale(&dir, &format!(".{name}.hymesh-"), ".tmp");
        let tmp = dir.join(format!(".{name}.hymesh-{}.tmp", std::process::id()));
        let f = fs::File::create(&tmp).map_err(|e| Error::io(path, e))?;
        Ok(AtomicFile { path: path.to_path_buf(), tmp: Some(tmp), file: std::io::BufWriter::new(f) })
    }

    /// The file being written (buffered).
    pub fn writer(&mut self) -> &mut impl Write {
        &mut self.file
    }

    /// Appends bytes.
    pub fn write_all(&mut self, bytes: &[u8]) -> Result<()> {
        self.file.write_all(bytes).map_err(|e| Error::io(&self.path, e))
    }

    /// Flushes the temporary file to disk and renames it over the output. Nothing else writes
    /// the output until this.
    pub fn commit(mut self) -> Result<()> {
        let res = self.file.flush().and_then(|_| match &self.tmp {
            Some(tmp) => self.file.get_ref().sync_all().and_then(|_| fs::rename(tmp, &self.path)),
            None => Ok(()),
        });
        res.map_err(|e| Error::io(&self.path, e))?;
        self.tmp = None;
        Ok(())
    }
}

impl Drop for AtomicFile {
    fn drop(&mut self) {
        if let Some(tmp) = &self.tmp {
            let _ = fs::remove_file(tmp);
        }
    }
}

/// Refuses an output path that names a folder (which a rename would fail on half-way through a
/// multi-file output).
pub fn check_output(path: &Path) -> Result<()> {
    if path.is_dir() {
        return Err(Error::bad_input(path, "is a folder, expected a file to write"));
    }
    Ok(())
}

fn split_path(path: &Path) -> (PathBuf, String) {
    let dir = match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d.to_path_buf(),
        _ => PathBuf::from("."),
    };
    (dir, path.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default())
}

/// Removes `PREFIX<pid>SUFFIX` entries of `dir` whose process is gone (Linux: no `/proc/<pid>`).
fn remove_stale(dir: &Path, prefix: &str, suffix: &str) {
    if !Path::new("/proc/self").exists() {
        return;
    }
    let Ok(entries) = fs::read_dir(dir) else { return };
    for e in entries.flatten() {
        let name = e.file_name().to_string_lossy().into_owned();
        let pid = name.strip_prefix(prefix).and_then(|r| r.strip_suffix(suffix)).and_then(|p| p.parse::<u32>().ok());
        if pid.is_some_and(|p| p != std::process::id() && !Path::new(&format!("/proc/{p}")).exists()) {
            let _ = fs::remove_dir_all(e.path()).or_else(|_| fs::remove_file(e.path()));
        }
    }
}

/// Writes `bytes` to `path` whole or not at all ([`AtomicFile`]).
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<()> {
    let mut f = AtomicFile::create(path)?;
    f.write_all(bytes)?;
    f.commit()
}

/// A PC2 file written a frame at a time (with its OBJ of frame 0 beside it, `path` with extension
/// `.obj`), both committed together by [`Pc2Writer::finish`] and neither before.
pub struct Pc2Writer {
    pc2: AtomicFile,
    obj: AtomicFile,
    vertices: usize,
    frames: usize,
    written: usize,
}

impl Pc2Writer {
    /// Starts `path` for `frames` frames of `vertices` vertices.
    pub fn create(
        path: &Path,
        vertices: usize,
        frames: usize,
        start_frame: f32,
        sample_rate: f32,
    ) -> Result<Pc2Writer> {
        let obj_path = path.with_extension("obj");
        check_output(&obj_path)?;
        let (Ok(v), Ok(n)) = (i32::try_from(vertices), i32::try_from(frames)) else {
            return Err(Error::bad_input(path, "more vertices or frames than PC2 can hold (2^31)"));
        };
        let mut pc2 = AtomicFile::create(path)?;
        let obj = AtomicFile::create(&obj_path)?;
        let mut head = Vec::with_capacity(32);
        head.extend_from_slice(PC2_MAGIC);
        head.extend_from_slice(&1i32.to_le_bytes());
        head.extend_from_slice(&v.to_le_bytes());
        head.extend_from_slice(&start_frame.to_le_bytes());
        head.extend_from_slice(&sample_rate.to_le_bytes());
        head.extend_from_slice(&n.to_le_bytes());
        pc2.write_all(&head)?;
        Ok(Pc2Writer { pc2, obj, vertices, frames, written: 0 })
    }

    /// Appends the next frame; with frame 0 also writes the OBJ (its positions and `triangles`).
    pub fn frame(&mut self, positions: &[[f32; 3]], triangles: &[[u32; 3]]) -> Result<()> {
        if positions.len() != self.vertices || self.written >= self.frames {
            return Err(Error::InvalidAnimation(format!(
                "PC2 frame {} of {} vertices, expected {} frames of {}",
                self.written,
                positions.len(),
                self.frames,
                self.vertices
            )));
        }
        if self.written == 0 {
            self.obj.write_all(obj_text(positions, triangles).as_bytes())?;
        }
        let mut buf = Vec::with_capacity(positions.len() * 12);
        for p in positions {
            for c in p {
                buf.extend_from_slice(&c.to_le_bytes());
            }
        }
        self.written += 1;
        self.pc2.write_all(&buf)
    }

    /// Commits both files once every frame is written.
    pub fn finish(self) -> Result<()> {
        if self.written != self.frames {
            return Err(Error::InvalidAnimation(format!("PC2 of {} frames got {}", self.frames, self.written)));
        }
        self.pc2.commit()?;
        self.obj.commit()
    }
}

/// A folder of per-frame OBJ files (`frame_NNNN.obj`) written a frame at a time into a staging
/// folder inside it and moved into place by [`ObjFolderWriter::finish`], so that a failure leaves
/// the folder as it was.
pub struct ObjFolderWriter {
    dir: PathBuf,
    stage: PathBuf,
    digits: usize,
    /// Frame numbers written, and those to remove (lost frames of a recovered stream).
    written: Vec<usize>,
    absent: Vec<usize>,
    done: bool,
}

impl ObjFolderWriter {
    /// Starts a folder for `frames` frames; refuses it if a frame's file name is taken by a folder.
    pub fn create(dir: &Path, frames: usize) -> Result<ObjFolderWriter> {
        fs::create_dir_all(dir).map_err(|e| Error::io(dir, e))?;
        let digits = (frames.max(1) - 1).to_string().len().max(4);
        let name = |i: usize| dir.join(format!("frame_{i:0digits$}.obj"));
        // A directory under a frame's name would make the moves fail half-way.
        if let Some(i) = (0..frames).find(|&i| name(i).is_dir()) {
            return Err(Error::bad_input(name(i), "is a folder, where decode would write frame file"));
        }
        remove_stale(dir, ".hymesh-", ".tmp");
        let stage = dir.join(format!(".hymesh-{}.tmp", std::process::id()));
        let _ = fs::remove_dir_all(&stage);
        fs::create_dir(&stage).map_err(|e| Error::io(&stage, e))?;
        Ok(ObjFolderWriter {
            dir: dir.to_path_buf(),
            stage,
            digits,
            written: Vec::new(),
            absent: Vec::new(),
            done: false,
        })
    }

    fn name(&self, i: usize) -> String {
        format!("frame_{i:0digits$}.obj", digits = self.digits)
    }

    /// Writes frame `i` (`None`: a lost frame, which gets no file; an old file under its name is
    /// removed at the end, so the folder never holds a stale file that looks like it).
    pub fn frame(&mut self, i: usize, positions: Option<&[[f32; 3]]>, triangles: &[[u32; 3]]) -> Result<()> {
        match positions {
            Some(p) => {
                let path = self.stage.join(self.name(i));
                fs::write(&path, obj_text(p, triangles)).map_err(|e| Error::io(&path, e))?;
                self.written.push(i);
            }
            None => self.absent.push(i),
        }
        Ok(())
    }

    /// Moves every written frame into the folder and removes the lost frames' old files.
    pub fn finish(mut self) -> Result<()> {
        for &i in &self.written {
            let (from, to) = (self.stage.join(self.name(i)), self.dir.join(self.name(i)));
            fs::rename(&from, &to).map_err(|e| Error::io(&to, e))?;
        }
        for &i in &self.absent {
            let p = self.dir.join(self.name(i));
            match fs::remove_file(&p) {
                Err(e) if e.kind() != std::io::ErrorKind::NotFound => return Err(Error::io(&p, e)),
                _ => {}
            }
        }
        self.done = true;
        let _ = fs::remove_dir_all(&self.stage);
        Ok(())
    }
}

impl Drop for ObjFolderWriter {
    fn drop(&mut self) {
        if !self.done {
            let _ = fs::remove_dir_all(&self.stage);
        }
    }
}

/// Sort key for natural order: `frame_2` before `frame_10`.
fn natural_key(s: &str) -> Vec<(u8, u128, String)> {
    let mut key = Vec::new();
    let mut chars = s.chars().peekable();
    while let Some(&c) = chars.peek() {
        if c.is_ascii_digit() {
            let mut n = String::new();
            while let Some(&d) = chars.peek().filter(|d| d.is_ascii_digit()) {
                n.push(d);
                chars.next();
            }
            key.push((0, n.parse::<u128>().unwrap_or(u128::MAX), n));
        } else {
            let mut t = String::new();
            while let Some(&d) = chars.peek().filter(|d| !d.is_ascii_digit()) {
                t.push(d);
                chars.next();
            }
            key.push((1, 0, t));
        }
    }
    key
}

/// The `.obj` files of a folder in natural order.
pub fn obj_folder_files(dir: &Path) -> Result<Vec<PathBuf>> {
    let mut files: Vec<PathBuf> = fs::read_dir(dir)
        .map_err(|e| Error::io(dir, e))?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.is_file() && p.extension().is_some_and(|x| x.eq_ignore_ascii_case("obj")))
        .collect();
    files.sort_by_cached_key(|p| natural_key(&p.file_name().unwrap_or_default().to_string_lossy()));
    if files.is_empty() {
        return Err(Error::bad_input(dir, "folder holds no .obj files"));
    }
    Ok(files)
}

/// Reads a folder of per-frame OBJ files (natural order). Every frame must have frame 0's vertex
/// count and triangle list; the error names the first frame that differs.
pub fn read_obj_folder(dir: &Path) -> Result<Animation> {
    let files = obj_folder_files(dir)?;
    let first = read_obj(&files[0])?;
    let mut frames = vec![first.positions];
    for (i, f) in files.iter().enumerate().skip(1) {
        let m = read_obj(f)?;
        if m.positions.len() != frames[0].len() {
            return Err(Error::bad_input(
                f,
                format!(
                    "frame {i}: {} vertices, but {} (frame 0) has {}",
                    m.positions.len(),
                    files[0].display(),
                    frames[0].len()
                ),
            ));
        }
        if m.triangles != first.triangles {
            return Err(Error::bad_input(
                f,
                format!("frame {i}: triangle list differs from {} (frame 0)", files[0].display()),
            ));
        }
        frames.push(m.positions);
    }
    let a = Animation { triangles: first.triangles, frames, frame_rate: None, start_frame: None };
    Ok(a)
}

/// Reads an animation: a `.pc2` (with `mesh`, or `NAME.obj` beside it, for the triangles), a folder
/// of OBJ files, or a single `.obj` (one frame).
pub fn read_animation(input: &Path, mesh: Option<&Path>) -> Result<Animation> {
    if input.is_dir() {
        return read_obj_folder(input);
    }
    let ext = input.extension().map(|e| e.to_string_lossy().to_ascii_lowercase()).unwrap_or_default();
    match ext.as_str() {
        "pc2" => {
            let bytes = read_file(input)?;
            let (frames, start, rate) = parse_pc2(&bytes, input)?;
            let mesh_path = mesh.map(Path::to_path_buf).unwrap_or_else(|| input.with_extension("obj"));
            let obj = if mesh_path.exists() || mesh.is_some() {
                read_obj(&mesh_path)?
            } else {
                return Err(Error::bad_input(
                    input,
                    format!("no triangle list: {} does not exist (give one with --mesh FILE.obj)", mesh_path.display()),
                ));
            };
            if obj.positions.len() != frames[0].len() {
                return Err(Error::bad_input(
                    &mesh_path,
                    format!(
                        "{} vertices, but the cache {} has {} points",
                        obj.positions.len(),
                        input.display(),
                        frames[0].len()
                    ),
                ));
            }
            let mut a = Animation { triangles: obj.triangles, frames, frame_rate: None, start_frame: Some(start) };
            if rate.is_finite() && rate > 0.0 {
                a.frame_rate = Some(1.0 / rate);
            }
            Ok(a)
        }
        "obj" => {
            let m = read_obj(input)?;
            Ok(Animation { triangles: m.triangles, frames: vec![m.positions], frame_rate: None, start_frame: None })
        }
        // glTF / GLB: animation 0 (or the rest pose) at the default frame rate; see `crate::gltf`.
        "gltf" | "glb" => crate::gltf::read_gltf(input, None, crate::gltf::DEFAULT_FPS),
        _ => Err(Error::bad_input(
            input,
            "unknown input type: expected a .pc2 file, an .obj file, a .gltf / .glb file or a folder of .obj files",
        )),
    }
}

/// Writes frames as `path` (.pc2) plus the triangle list as OBJ beside it (frame 0's positions),
/// both or neither.
pub fn write_pc2(path: &Path, anim: &Animation) -> Result<()> {
    let rate = anim.frame_rate.map_or(1.0, |r| 1.0 / r);
    let mut w = Pc2Writer::create(path, anim.vertex_count(), anim.frames.len(), anim.start_frame.unwrap_or(0.0), rate)?;
    for f in &anim.frames {
        w.frame(f, &anim.triangles)?;
    }
    w.finish()
}

/// Writes every frame as `dir/frame_NNNN.obj`, all or none.
pub fn write_obj_folder(dir: &Path, anim: &Animation) -> Result<()> {
    let frames: Vec<Option<Vec<[f32; 3]>>> = anim.frames.iter().cloned().map(Some).collect();
    write_obj_frames(dir, &anim.triangles, &frames)
}

/// Writes the frames that are present as `dir/frame_NNNN.obj`, numbered by frame as
/// [`write_obj_folder`] numbers them, for a partly recovered stream: an absent (lost) frame gets no
/// file, and a `frame_NNNN.obj` already there under a lost frame's name is removed, so the folder
/// never holds a stale file that looks like the lost frame.
pub fn write_obj_frames(dir: &Path, triangles: &[[u32; 3]], frames: &[Option<Vec<[f32; 3]>>]) -> Result<()> {
    let mut w = ObjFolderWriter::create(dir, frames.len())?;
    for (i, f) in frames.iter().enumerate() {
        w.frame(i, f.as_deref(), triangles)?;
    }
    w.finish()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn obj_fan_and_negative_indices() {
        let m =
            parse_obj("v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nf 1/1 2/2 3/3 4/4\nf -1 -2 -3\n", Path::new("t")).unwrap();
        assert_eq!(m.triangles, vec![[0, 1, 2], [0, 2, 3], [3, 2, 1]]);
        assert!(parse_obj("v 0 0 0\nf 1 2 3\n", Path::new("t")).is_err());
        assert!(parse_obj("v 0 nan 0\n", Path::new("t")).is_err());
        assert!(parse_obj("# nothing\n", Path::new("t")).is_err());
    }

    #[test]
    fn pc2_round_trip_and_truncation() {
        let frames = vec![vec![[1.0, 2.0, 3.0], [4.0, 5.0, 6.5]]; 3];
        let b = pc2_bytes(&frames, 0.0, 1.0);
        assert_eq!(parse_pc2(&b, Path::new("t")).unwrap().0, frames);
        for cut in [0, 10, 31, b.len() - 1] {
            assert!(parse_pc2(&b[..cut], Path::new("t")).is_err());
        }
    }

    #[test]
    fn natural_order() {
        let mut v = vec!["f_10.obj", "f_2.obj", "f_1.obj"];
        v.sort_by_cached_key(|s| natural_key(s));
        assert_eq!(v, ["f_1.obj", "f_2.obj", "f_10.obj"]);
    }
}
