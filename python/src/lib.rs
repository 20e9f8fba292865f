//! `hymesh._native`: the Rust half of the Python package. It takes and returns flat buffers (the
//! pure-Python layer in `pysrc/hymesh` shapes them into numpy arrays and checks their dtypes), and
//! releases the GIL around every encode and decode.

use std::fs::File;
use std::io::{BufWriter, Cursor, Seek, SeekFrom, Write};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::{Mutex, MutexGuard};

use hymesh::{io, metrics, Animation, Device, EncodeOptions, Encoder, FrameKind, Mode, Threshold};
use pyo3::buffer::PyBuffer;
use pyo3::exceptions::PyRuntimeError;
use pyo3::prelude::*;
use pyo3::types::{PyByteArray, PyBytes, PyDict};

/// The Python exception for a library error: `HymeshIOError` (an `OSError`) for files,
/// `HymeshValueError` (a `ValueError`) for bad input and damaged streams, `HymeshError` otherwise.
/// The classes live in `hymesh._errors` so that they can subclass two built-in exceptions.
fn to_py(py: Python<'_>, e: hymesh::Error) -> PyErr {
    let message = e.to_string();
    let (class, errno, filename) = match &e {
        hymesh::Error::Io { path, source } => {
            ("HymeshIOError", source.raw_os_error(), Some(path.display().to_string()))
        }
        hymesh::Error::Device(_) => ("HymeshError", None, None),
        _ => ("HymeshValueError", None, None),
    };
    raise(py, class, message, errno, filename)
}

/// Builds one of `hymesh._errors`' exceptions; a failure to import them (which would mean a broken
/// install) still gives an exception with the message, never a crash.
fn raise(py: Python<'_>, class: &str, message: String, errno: Option<i32>, filename: Option<String>) -> PyErr {
    let made = (|| -> PyResult<PyErr> {
        let cls = py.import("hymesh._errors")?.getattr(class)?;
        let obj =
            if class == "HymeshIOError" { cls.call1((&message, errno, filename))? } else { cls.call1((&message,))? };
        Ok(PyErr::from_value(obj))
    })();
    made.unwrap_or_else(|err| PyRuntimeError::new_err(format!("{message} (and hymesh._errors failed: {err})")))
}

fn value_error(py: Python<'_>, message: impl Into<String>) -> PyErr {
    raise(py, "HymeshValueError", message.into(), None, None)
}

/// Encoder settings from the keyword arguments every encode entry point shares.
fn options(
    py: Python<'_>,
    max_error: Option<f64>,
    max_error_pct: Option<f64>,
    keyframe_interval: u32,
    mode: &str,
) -> PyResult<EncodeOptions> {
    let t = match (max_error, max_error_pct) {
        (Some(t), None) => Threshold::Absolute(t),
        (None, Some(p)) => Threshold::Percent(p),
        (Some(_), Some(_)) => return Err(value_error(py, "give max_error or max_error_pct, not both")),
        (None, None) => {
            return Err(value_error(py, "a threshold is required: give max_error (data units) or max_error_pct"))
        }
    };
    let mut opts = EncodeOptions::new(t);
    opts.mode = match mode {
        "best" => Mode::Best,
        "hybrid" => Mode::Hybrid,
        "octree" => Mode::Octree,
        "delta" => Mode::Delta,
        other => {
            return Err(value_error(
                py,
                format!("unknown mode {other:?}: expected \"best\", \"hybrid\", \"octree\" or \"delta\""),
            ))
        }
    };
    opts.keyframe_interval = keyframe_interval;
    // The package is built without the GPU backend (its output would be the same bytes).
    opts.device = Device::Cpu;
    Ok(opts)
}

/// `frames` frames of `vertices` points from a flat float32 buffer.
fn frames_from(py: Python<'_>, buf: &PyBuffer<f32>, frames: usize, vertices: usize) -> PyResult<Vec<Vec<[f32; 3]>>> {
    let flat = buf.to_vec(py)?;
    if Some(flat.len()) != frames.checked_mul(vertices).and_then(|n| n.checked_mul(3)) {
        return Err(value_error(
            py,
            format!("positions buffer holds {} floats, expected {frames} x {vertices} x 3", flat.len()),
        ));
    }
    if vertices == 0 {
        return Ok(vec![Vec::new(); frames]);
    }
    Ok(flat.chunks_exact(vertices * 3).map(points).collect())
}

fn points(flat: &[f32]) -> Vec<[f32; 3]> {
    flat.chunks_exact(3).map(|c| [c[0], c[1], c[2]]).collect()
}

fn triangles_from(py: Python<'_>, buf: &PyBuffer<u32>) -> PyResult<Vec<[u32; 3]>> {
    let flat = buf.to_vec(py)?;
    if !flat.len().is_multiple_of(3) {
        return Err(value_error(py, format!("triangle buffer holds {} indices, not a multiple of 3", flat.len())));
    }
    Ok(flat.chunks_exact(3).map(|c| [c[0], c[1], c[2]]).collect())
}

/// Native-endian float32 bytes of `frames`, as a `bytearray` (numpy views it without copying).
fn f32_bytes<'py>(py: Python<'py>, frames: &[&[[f32; 3]]]) -> PyResult<Bound<'py, PyByteArray>> {
    let n: usize = frames.iter().map(|f| f.len() * 12).sum();
    PyByteArray::new_with(py, n, |out| {
        let mut i = 0;
        for p in frames.iter().flat_map(|f| f.iter()).flatten() {
            out[i..i + 4].copy_from_slice(&p.to_ne_bytes());
            i += 4;
        }
        Ok(())
    })
}

fn u32_bytes<'py>(py: Python<'py>, tris: &[[u32; 3]]) -> PyResult<Bound<'py, PyByteArray>> {
    PyByteArray::new_with(py, tris.len() * 12, |out| {
        for (i, v) in tris.iter().flatten().enumerate() {
            out[4 * i..4 * i + 4].copy_from_slice(&v.to_ne_bytes());
        }
        Ok(())
    })
}

fn lock<'a, T>(py: Python<'_>, m: &'a Mutex<T>) -> PyResult<MutexGuard<'a, T>> {
    m.lock()
        .map_err(|_| raise(py, "HymeshError", "an earlier call panicked while using this object".into(), None, None))
}

/// Encodes an animation held in flat buffers; returns the stream.
#[pyfunction]
#[pyo3(signature = (positions, frames, vertices, triangles, max_error=None, max_error_pct=None, keyframe_interval=0, mode="best", frame_rate=None, start_frame=None))]
#[allow(clippy::too_many_arguments)]
fn encode<'py>(
    py: Python<'py>,
    positions: PyBuffer<f32>,
    frames: usize,
    vertices: usize,
    triangles: PyBuffer<u32>,
    max_error: Option<f64>,
    max_error_pct: Option<f64>,
    keyframe_interval: u32,
    mode: &str,
    frame_rate: Option<f32>,
    start_frame: Option<f32>,
) -> PyResult<Bound<'py, PyBytes>> {
    let opts = options(py, max_error, max_error_pct, keyframe_interval, mode)?;
    if let Some(r) = frame_rate.filter(|r| !(r.is_finite() && *r > 0.0)) {
        return Err(value_error(py, format!("frame_rate must be positive and finite, got {r}")));
    }
    if let Some(s) = start_frame.filter(|s| !s.is_finite()) {
        return Err(value_error(py, format!("start_frame must be finite, got {s}")));
    }
    let mut anim = Animation::new(triangles_from(py, &triangles)?, frames_from(py, &positions, frames, vertices)?)
        .map_err(|e| to_py(py, e))?;
    anim.frame_rate = frame_rate;
    anim.start_frame = start_frame;
    let enc = py.detach(|| Encoder::new(opts).encode(&anim)).map_err(|e| to_py(py, e))?;
    Ok(PyBytes::new(py, &enc.bytes))
}

/// An input as the CLI's `encode` reads it: glTF with the chosen animation and frame rate,
/// everything else through `hymesh::io::read_animation`.
fn read_input(
    input: &Path,
    mesh: Option<&Path>,
    animation: Option<&str>,
    fps: Option<f32>,
) -> hymesh::Result<Animation> {
    let ext = input.extension().map(|e| e.to_string_lossy().to_ascii_lowercase()).unwrap_or_default();
    if !input.is_dir() && (ext == "gltf" || ext == "glb") {
        return hymesh::gltf::read_gltf(input, animation, fps.unwrap_or(hymesh::gltf::DEFAULT_FPS));
    }
    io::read_animation(input, mesh)
}

fn same_file(a: &Path, b: &Path) -> bool {
    match (a.canonicalize(), b.canonicalize()) {
        (Ok(x), Ok(y)) => x == y,
        _ => false,
    }
}

/// Reads `input`, encodes it and writes `output` atomically; returns the summary row.
#[pyfunction]
#[pyo3(signature = (input, output, max_error=None, max_error_pct=None, keyframe_interval=0, mode="best", mesh=None, animation=None, fps=None))]
#[allow(clippy::too_many_arguments)]
fn encode_file<'py>(
    py: Python<'py>,
    input: PathBuf,
    output: PathBuf,
    max_error: Option<f64>,
    max_error_pct: Option<f64>,
    keyframe_interval: u32,
    mode: &str,
    mesh: Option<PathBuf>,
    animation: Option<String>,
    fps: Option<f32>,
) -> PyResult<Bound<'py, PyDict>> {
    let mut opts = options(py, max_error, max_error_pct, keyframe_interval, mode)?;
    opts.keep_reconstruction = true;
    let mesh_path = mesh.clone().unwrap_or_else(|| input.with_extension("obj"));
    if same_file(&input, &output) || same_file(&mesh_path, &output) {
        return Err(value_error(py, format!("refusing to overwrite the input {} with the output", output.display())));
    }
    // As the CLI: an output inside an input folder of OBJ frames would become one of its frames.
    let parent = output.parent().filter(|p| !p.as_os_str().is_empty()).unwrap_or(Path::new("."));
    if input.is_dir() && same_file(&input, parent) {
        return Err(value_error(
            py,
            format!(
                "refusing to write {} inside the input folder {} (it holds the input's frames)",
                output.display(),
                input.display()
            ),
        ));
    }
    let row = py
        .detach(|| -> hymesh::Result<_> {
            let anim = read_input(&input, mesh.as_deref(), animation.as_deref(), fps)?;
            let t0 = std::time::Instant::now();
            let enc = Encoder::new(opts).encode(&anim)?;
            let secs = t0.elapsed().as_secs_f64();
            io::write_atomic(&output, &enc.bytes)?;
            let recon = Animation { frames: enc.reconstruction.clone().unwrap_or_default(), ..Animation::default() };
            let measured = metrics::compare(&anim, &recon).max_error;
            Ok((anim.vertex_count(), anim.frame_count(), anim.triangles.len(), enc, measured, secs))
        })
        .map_err(|e| to_py(py, e))?;
    let (v, f, t, enc, measured, secs) = row;
    let n = |k: FrameKind| enc.stats.frames.iter().filter(|s| s.kind == Some(k)).count();
    let d = PyDict::new(py);
    d.set_item("input", input.display().to_string())?;
    d.set_item("output", output.display().to_string())?;
    d.set_item("vertices", v)?;
    d.set_item("frames", f)?;
    d.set_item("triangles", t)?;
    d.set_item("max_error", enc.stats.max_error)?;
    d.set_item("measured_max_error", measured)?;
    d.set_item("bytes", enc.bytes.len())?;
    d.set_item("ratio", 12.0 * (v * f) as f64 / enc.bytes.len() as f64)?;
    d.set_item("bits_per_vertex_frame", enc.bytes.len() as f64 * 8.0 / (v * f) as f64)?;
    d.set_item("key_frames", n(FrameKind::Key))?;
    d.set_item("octree_frames", n(FrameKind::Octree))?;
    d.set_item("delta_frames", n(FrameKind::Delta))?;
    d.set_item("predict_frames", n(FrameKind::Predict))?;
    d.set_item("seconds", secs)?;
    Ok(d)
}

/// Reads an animation file: positions (f32 bytes), frames, vertices, triangles (u32 bytes),
/// frame rate and start frame.
#[pyfunction]
#[pyo3(signature = (path, mesh=None, animation=None, fps=None))]
#[allow(clippy::type_complexity)]
fn read_animation<'py>(
    py: Python<'py>,
    path: PathBuf,
    mesh: Option<PathBuf>,
    animation: Option<String>,
    fps: Option<f32>,
) -> PyResult<(Bound<'py, PyByteArray>, usize, usize, Bound<'py, PyByteArray>, Option<f32>, Option<f32>)> {
    let anim = py.detach(|| read_input(&path, mesh.as_deref(), animation.as_deref(), fps)).map_err(|e| to_py(py, e))?;
    let frames: Vec<&[[f32; 3]]> = anim.frames.iter().map(|f| f.as_slice()).collect();
    Ok((
        f32_bytes(py, &frames)?,
        anim.frame_count(),
        anim.vertex_count(),
        u32_bytes(py, &anim.triangles)?,
        anim.frame_rate,
        anim.start_frame,
    ))
}

/// A `.hym` stream open for decoding.
#[pyclass(module = "hymesh._native", frozen)]
struct Decoder {
    inner: Mutex<hymesh::Decoder>,
}

#[pymethods]
impl Decoder {
    /// Opens a file (`path` a str or path) or parses bytes (anything with the buffer protocol); a
    /// stream that would take more than `max_memory` bytes to decode is refused.
    #[staticmethod]
    #[pyo3(signature = (path, max_memory=None))]
    fn open(py: Python<'_>, path: PathBuf, max_memory: Option<u64>) -> PyResult<Decoder> {
        let opts = decode_options(max_memory);
        let d = py.detach(|| hymesh::Decoder::open_with(&path, &opts)).map_err(|e| to_py(py, e))?;
        Ok(Decoder { inner: Mutex::new(d) })
    }

    #[staticmethod]
    #[pyo3(signature = (data, max_memory=None))]
    fn from_bytes(py: Python<'_>, data: PyBuffer<u8>, max_memory: Option<u64>) -> PyResult<Decoder> {
        let bytes = data.to_vec(py)?;
        let opts = decode_options(max_memory);
        let d = py.detach(|| hymesh::Decoder::with_options(bytes, &opts)).map_err(|e| to_py(py, e))?;
        Ok(Decoder { inner: Mutex::new(d) })
    }

    /// Header fields and sizes as a dict.
    fn info<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let d = lock(py, &self.inner)?;
        let h = d.header();
        let out = PyDict::new(py);
        out.set_item("version", h.version)?;
        out.set_item("vertex_count", h.vertex_count)?;
        out.set_item("frame_count", h.frame_count)?;
        out.set_item("triangle_count", h.triangle_count)?;
        out.set_item("keyframe_interval", h.keyframe_interval)?;
        out.set_item("max_error", h.max_error)?;
        out.set_item("mode", h.mode.map(|m| m.name()))?;
        out.set_item("frame_rate", h.frame_rate)?;
        out.set_item("start_frame", h.start_frame)?;
        out.set_item("stream_bytes", d.stream_len())?;
        out.set_item("triangle_bytes", d.triangle_bytes())?;
        let kinds: Vec<&str> = d.frames().iter().map(|e| e.kind.name()).collect();
        out.set_item("frame_kinds", kinds)?;
        Ok(out)
    }

    fn triangles<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyByteArray>> {
        let d = lock(py, &self.inner)?;
        u32_bytes(py, d.triangles())
    }

    /// Frame `index` as f32 bytes (sequential reads continue from the previous frame).
    fn frame<'py>(&self, py: Python<'py>, index: usize) -> PyResult<Bound<'py, PyByteArray>> {
        let f = py
            .detach(|| match self.inner.lock() {
                Ok(mut d) => Ok(d.decode_frame(index)),
                Err(_) => Err(()),
            })
            .map_err(|_| raise(py, "HymeshError", "an earlier call panicked while decoding".into(), None, None))?
            .map_err(|e| to_py(py, e))?;
        f32_bytes(py, &[&f])
    }

    /// Every frame, as f32 bytes frame after frame.
    fn decode_all<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyByteArray>> {
        let a = py
            .detach(|| match self.inner.lock() {
                Ok(mut d) => Ok(d.decode_all()),
                Err(_) => Err(()),
            })
            .map_err(|_| raise(py, "HymeshError", "an earlier call panicked while decoding".into(), None, None))?
            .map_err(|e| to_py(py, e))?;
        let frames: Vec<&[[f32; 3]]> = a.frames.iter().map(|f| f.as_slice()).collect();
        f32_bytes(py, &frames)
    }
}

/// Where a stream encoder writes: a file (through a temporary name, renamed when finished) or memory.
enum Sink {
    File(BufWriter<File>),
    Memory(Cursor<Vec<u8>>),
}

impl Write for Sink {
    fn write(&mut self, b: &[u8]) -> std::io::Result<usize> {
        match self {
            Sink::File(f) => f.write(b),
            Sink::Memory(m) => m.write(b),
        }
    }
    fn flush(&mut self) -> std::io::Result<()> {
        match self {
            Sink::File(f) => f.flush(),
            Sink::Memory(m) => m.flush(),
        }
    }
}

impl Seek for Sink {
    fn seek(&mut self, pos: SeekFrom) -> std::io::Result<u64> {
        match self {
            Sink::File(f) => f.seek(pos),
            Sink::Memory(m) => m.seek(pos),
        }
    }
}

struct Streaming {
    enc: Option<hymesh::StreamEncoder<Sink>>,
    /// (temporary, final) paths of a file output.
    paths: Option<(PathBuf, PathBuf)>,
}

impl Drop for Streaming {
    /// An encoder dropped before `finish` (an exception, a lost reference) removes its temporary
    /// file: the destination is written whole or not at all.
    fn drop(&mut self) {
        if let Some((tmp, _)) = &self.paths {
            self.enc = None;
            let _ = std::fs::remove_file(tmp);
        }
    }
}

static STREAM_SEQ: AtomicU64 = AtomicU64::new(0);

/// Frame-at-a-time encoder; holds one key-frame interval at most (see `hymesh::StreamEncoder`).
#[pyclass(module = "hymesh._native", frozen)]
struct StreamEncoder {
    state: Mutex<Streaming>,
}

#[pymethods]
impl StreamEncoder {
    #[new]
    #[pyo3(signature = (path, triangles, first_frame, vertices, max_error=None, max_error_pct=None, keyframe_interval=0, mode="best", magnitude_limit=None))]
    #[allow(clippy::too_many_arguments)]
    fn new(
        py: Python<'_>,
        path: Option<PathBuf>,
        triangles: PyBuffer<u32>,
        first_frame: PyBuffer<f32>,
        vertices: usize,
        max_error: Option<f64>,
        max_error_pct: Option<f64>,
        keyframe_interval: u32,
        mode: &str,
        magnitude_limit: Option<f64>,
    ) -> PyResult<StreamEncoder> {
        let mut opts = options(py, max_error, max_error_pct, keyframe_interval, mode)?;
        opts.magnitude_limit = magnitude_limit;
        let tris = triangles_from(py, &triangles)?;
        let first = frames_from(py, &first_frame, 1, vertices)?.remove(0);
        let (sink, paths) = match path {
            Some(p) => {
                let dir = match p.parent() {
                    Some(d) if !d.as_os_str().is_empty() => d.to_path_buf(),
                    _ => PathBuf::from("."),
                };
                let name = p.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
                let seq = STREAM_SEQ.fetch_add(1, Ordering::Relaxed);
                let tmp = dir.join(format!(".{name}.tmp-{}-{seq}", std::process::id()));
                let f =
                    File::create(&tmp).map_err(|e| to_py(py, hymesh::Error::Io { path: tmp.clone(), source: e }))?;
                (Sink::File(BufWriter::new(f)), Some((tmp, p)))
            }
            None => (Sink::Memory(Cursor::new(Vec::new())), None),
        };
        // The temporary file is removed by `Streaming`'s drop if the encoder cannot start.
        let mut state = Streaming { enc: None, paths };
        state.enc =
            Some(py.detach(|| hymesh::StreamEncoder::new(sink, &tris, &first, opts)).map_err(|e| to_py(py, e))?);
        Ok(StreamEncoder { state: Mutex::new(state) })
    }

    fn push_frame(&self, py: Python<'_>, frame: PyBuffer<f32>, vertices: usize) -> PyResult<()> {
        let f = frames_from(py, &frame, 1, vertices)?.remove(0);
        let r = py.detach(|| {
            let mut s = self.state.lock().map_err(|_| None)?;
            match s.enc.as_mut() {
                Some(enc) => enc.push_frame(&f).map_err(Some),
                None => Err(None),
            }
        });
        r.map_err(|e| match e {
            Some(e) => to_py(py, e),
            None => raise(py, "HymeshError", "the stream encoder is already finished or closed".into(), None, None),
        })
    }

    fn frames(&self, py: Python<'_>) -> PyResult<usize> {
        Ok(lock(py, &self.state)?.enc.as_ref().map_or(0, |e| e.frames()))
    }

    /// Codes what is left and completes the output (renaming the file into place); returns the
    /// stream's bytes for an in-memory encoder and None for a file.
    fn finish<'py>(&self, py: Python<'py>) -> PyResult<Option<Bound<'py, PyBytes>>> {
        let r = py.detach(|| -> Result<Option<Vec<u8>>, Option<hymesh::Error>> {
            let mut s = self.state.lock().map_err(|_| None)?;
            let enc = s.enc.take().ok_or(None)?;
            let (sink, _stats) = enc.finish().map_err(Some)?;
            match sink {
                Sink::Memory(m) => Ok(Some(m.into_inner())),
                Sink::File(w) => {
                    let (tmp, dest) = s.paths.clone().expect("a file sink has paths");
                    let io = |e: std::io::Error| Some(hymesh::Error::Io { path: dest.clone(), source: e });
                    let f = w.into_inner().map_err(|e| io(e.into_error()))?;
                    f.sync_all().map_err(io)?;
                    drop(f);
                    std::fs::rename(&tmp, &dest).map_err(io)?;
                    s.paths = None;
                    Ok(None)
                }
            }
        });
        match r {
            Ok(bytes) => Ok(bytes.map(|b| PyBytes::new(py, &b))),
            Err(Some(e)) => Err(to_py(py, e)),
            Err(None) => {
                Err(raise(py, "HymeshError", "the stream encoder is already finished or closed".into(), None, None))
            }
        }
    }

    /// Abandons the stream: nothing is written (a file output's temporary file is removed).
    fn abort(&self, py: Python<'_>) -> PyResult<()> {
        let mut s = lock(py, &self.state)?;
        s.enc = None;
        if let Some((tmp, _)) = s.paths.take() {
            let _ = std::fs::remove_file(tmp);
        }
        Ok(())
    }
}

/// `verify`: the stream from a path or from bytes; the original from a path (read as the CLI's
/// `--original`) or from flat positions. Returns `hymesh::verify`'s report as JSON text, the
/// document `hymesh verify --json` prints.
#[pyfunction]
#[pyo3(signature = (path=None, data=None, original=None, mesh=None, positions=None, frames=0, vertices=0, animation=None, fps=None, max_memory=None))]
#[allow(clippy::too_many_arguments)]
fn verify(
    py: Python<'_>,
    path: Option<PathBuf>,
    data: Option<PyBuffer<u8>>,
    original: Option<PathBuf>,
    mesh: Option<PathBuf>,
    positions: Option<PyBuffer<f32>>,
    frames: usize,
    vertices: usize,
    animation: Option<String>,
    fps: Option<f32>,
    max_memory: Option<u64>,
) -> PyResult<String> {
    let bytes = data.map(|d| d.to_vec(py)).transpose()?;
    let given = positions.map(|p| frames_from(py, &p, frames, vertices)).transpose()?;
    let opts = decode_options(max_memory).tolerant(true);
    let report = py
        .detach(|| -> hymesh::Result<hymesh::VerifyReport> {
            let orig = match (original, given) {
                (Some(o), _) => Some(read_input(&o, mesh.as_deref(), animation.as_deref(), fps)?),
                (None, Some(fr)) => Some(Animation { frames: fr, ..Animation::default() }),
                (None, None) => None,
            };
            let mut dec = match (path, bytes) {
                (Some(p), _) => hymesh::Decoder::open_with(&p, &opts)?,
                (None, Some(b)) => hymesh::Decoder::with_options(b, &opts)?,
                (None, None) => return Err(hymesh::Error::InvalidAnimation("verify needs a stream".into())),
            };
            hymesh::verify(&mut dec, orig.as_ref())
        })
        .map_err(|e| to_py(py, e))?;
    serde_json::to_string(&report).map_err(|e| raise(py, "HymeshError", format!("report: {e}"), None, None))
}

/// The library's decode options with an optional memory limit (bytes; the library's default otherwise).
fn decode_options(max_memory: Option<u64>) -> hymesh::DecodeOptions {
    hymesh::DecodeOptions::new().max_memory(max_memory.unwrap_or(hymesh::DEFAULT_MAX_MEMORY))
}

#[pymodule]
fn _native(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(encode, m)?)?;
    m.add_function(wrap_pyfunction!(encode_file, m)?)?;
    m.add_function(wrap_pyfunction!(read_animation, m)?)?;
    m.add_function(wrap_pyfunction!(verify, m)?)?;
    m.add_class::<Decoder>()?;
    m.add_class::<StreamEncoder>()?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    Ok(())
}
