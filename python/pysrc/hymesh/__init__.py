"""hymesh: an animated triangle mesh codec with a guaranteed maximum error.

Every vertex of every decoded frame, as the float32 the decoder returns, lies within the stream's
bound ``T`` of the original. The API mirrors the Rust crate's, with numpy arrays:

- positions are float32 arrays of shape ``(frames, vertices, 3)`` (one frame: ``(vertices, 3)``),
- triangles are integer arrays of shape ``(triangles, 3)`` holding vertex indices.

>>> import numpy as np, hymesh
>>> t = np.linspace(0, 1, 8, dtype=np.float32)[:, None, None]
>>> pos = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0]], np.float32) + t * [1, 0, 0]
>>> data = hymesh.encode(pos.astype(np.float32), [[0, 1, 2]], max_error=1e-3)
>>> back = hymesh.Decoder(data).decode_all()
>>> bool(np.linalg.norm(back - pos, axis=-1).max() <= 1e-3)
True

The encoder and decoder release the GIL: threads encoding different animations run in parallel.
There is no ``effort`` setting: the library has no effort levels yet.
"""

from __future__ import annotations

import json
import os
from typing import Any, Iterator, NamedTuple

import numpy as np
import numpy.typing as npt

from . import _native
from ._errors import HymeshError, HymeshIOError, HymeshValueError

__version__: str = _native.__version__

__all__ = [
    "Animation",
    "Decoder",
    "HymeshError",
    "HymeshIOError",
    "HymeshValueError",
    "MODES",
    "StreamEncoder",
    "encode",
    "encode_file",
    "read_animation",
    "verify",
]

#: The encoder's modes: which coders inter frames may use ("best" tries them all).
MODES = ("best", "hybrid", "octree", "delta")

PathLike = str | os.PathLike[str]
_U32_MAX = 2**32 - 1


def _float32(a: Any, what: str, ndim: int) -> np.ndarray:
    """`a` as a C-contiguous float32 array of `ndim` dimensions whose last has length 3."""
    try:
        arr = np.asarray(a)
    except Exception as e:  # ragged lists and the like
        raise HymeshValueError(f"{what}: not an array ({e})") from None
    if arr.dtype.kind not in "fiu":
        raise HymeshValueError(f"{what}: expected a float32 array, got dtype {arr.dtype}")
    if arr.ndim != ndim or arr.shape[-1] != 3:
        shape = "(frames, vertices, 3)" if ndim == 3 else "(vertices, 3)"
        raise HymeshValueError(f"{what}: expected shape {shape}, got {arr.shape}")
    return np.ascontiguousarray(arr, dtype=np.float32)


def _indices(a: Any) -> np.ndarray:
    """`a` as a C-contiguous uint32 array of shape (n, 3), refusing values uint32 cannot hold."""
    try:
        arr = np.asarray(a)
    except Exception as e:
        raise HymeshValueError(f"triangles: not an array ({e})") from None
    if arr.size == 0 and arr.dtype.kind == "f":
        arr = arr.astype(np.int64)  # np.asarray([]) is float64; an empty list is still no triangles
    if arr.dtype.kind not in "iu":
        raise HymeshValueError(f"triangles: expected an integer array, got dtype {arr.dtype}")
    if arr.ndim != 2 or arr.shape[1] != 3:
        raise HymeshValueError(f"triangles: expected shape (triangles, 3), got {arr.shape}")
    if arr.size and (int(arr.min()) < 0 or int(arr.max()) > _U32_MAX):
        bad = int(arr.min()) if int(arr.min()) < 0 else int(arr.max())
        raise HymeshValueError(f"triangles: vertex index {bad} out of range")
    return np.ascontiguousarray(arr, dtype=np.uint32)


def _byte_buffer(b: bytes | bytearray | memoryview) -> bytes | bytearray | memoryview:
    """A memoryview of another format or layout (of a float array, a slice with a step) as bytes."""
    if isinstance(b, memoryview) and (b.format not in ("B", "b", "c") or not b.c_contiguous):
        return b.tobytes()
    return b


def _memory(max_memory: int | None) -> int | None:
    if max_memory is None:
        return None
    if isinstance(max_memory, bool) or not isinstance(max_memory, (int, np.integer)) or max_memory < 0:
        raise HymeshValueError(f"max_memory: expected a number of bytes, got {max_memory!r}")
    return int(max_memory)


def _check_kwargs(keyframe_interval: int, mode: str) -> int:
    if isinstance(keyframe_interval, bool) or not isinstance(keyframe_interval, (int, np.integer)):
        raise HymeshValueError(f"keyframe_interval: expected an int, got {type(keyframe_interval).__name__}")
    if not 0 <= int(keyframe_interval) <= _U32_MAX:
        raise HymeshValueError(f"keyframe_interval: {keyframe_interval} is out of range (0 for frame 0 only)")
    if mode not in MODES:
        raise HymeshValueError(f"unknown mode {mode!r}: expected one of {', '.join(MODES)}")
    return int(keyframe_interval)


def _threshold(value: float | None, what: str) -> float | None:
    if value is None:
        return None
    try:
        return float(value)
    except (TypeError, ValueError):
        raise HymeshValueError(f"{what}: expected a number, got {value!r}") from None


def encode(
    positions: npt.ArrayLike,
    triangles: npt.ArrayLike,
    max_error: float | None = None,
    max_error_pct: float | None = None,
    keyframe_interval: int = 0,
    mode: str = "best",
    *,
    frame_rate: float | None = None,
    start_frame: float | None = None,
) -> bytes:
    """Encodes an animation into a ``.hym`` stream.

    Args:
        positions: float32 array of shape (frames, vertices, 3) (other real dtypes are converted
            to float32, and the bound holds against the converted values).
        triangles: integer array of shape (triangles, 3) of vertex indices.
        max_error: the guaranteed maximum Euclidean error per vertex, in the data's units.
        max_error_pct: the same as a percentage of the largest extent of frame 0's bounding box.
            Give exactly one of the two.
        keyframe_interval: a key frame (seek point) every this many frames; 0 for frame 0 only.
        mode: which coders inter frames may use: "best" (all, the smallest kept), "hybrid"
            (octree or delta), "octree" or "delta".
        frame_rate: frames per second, stored in the header (as a PC2 or glTF input's is).
        start_frame: the first frame's number, stored in the header (as a PC2 input's is).

    Returns:
        The stream, byte for byte what ``hymesh encode`` writes for the same input and options.

    Raises:
        HymeshValueError: bad arrays, options or threshold.
    """
    pos = _float32(positions, "positions", 3)
    tri = _indices(triangles)
    ki = _check_kwargs(keyframe_interval, mode)
    return _native.encode(
        pos,
        pos.shape[0],
        pos.shape[1],
        tri,
        _threshold(max_error, "max_error"),
        _threshold(max_error_pct, "max_error_pct"),
        ki,
        mode,
        _threshold(frame_rate, "frame_rate"),
        _threshold(start_frame, "start_frame"),
    )


def encode_file(
    input_path: PathLike,
    output_path: PathLike,
    max_error: float | None = None,
    max_error_pct: float | None = None,
    keyframe_interval: int = 0,
    mode: str = "best",
    *,
    mesh: PathLike | None = None,
    animation: str | None = None,
    fps: float | None = None,
) -> dict[str, Any]:
    """Encodes an animation file into ``output_path`` as ``hymesh encode INPUT -o OUTPUT`` does.

    The input is a ``.pc2`` (with ``mesh``, or ``NAME.obj`` beside it), a folder of OBJ frames, an
    ``.obj`` (one frame) or a ``.gltf`` / ``.glb`` (``animation`` by name or index, sampled at
    ``fps``, 30 by default). The output is written whole or not at all (through a temporary file
    renamed into place).

    Returns:
        The CLI's ``--json`` summary fields: input, output, vertices, frames, triangles,
        max_error (the bound), measured_max_error, bytes, ratio, bits_per_vertex_frame, the frame
        counts per coder (key_frames, octree_frames, delta_frames, predict_frames) and seconds.

    Raises:
        HymeshIOError: an input cannot be read or the output cannot be written.
        HymeshValueError: a malformed input, or bad options.
    """
    ki = _check_kwargs(keyframe_interval, mode)
    return _native.encode_file(
        os.fspath(input_path),
        os.fspath(output_path),
        _threshold(max_error, "max_error"),
        _threshold(max_error_pct, "max_error_pct"),
        ki,
        mode,
        None if mesh is None else os.fspath(mesh),
        None if animation is None else str(animation),
        None if fps is None else float(fps),
    )


class Animation(NamedTuple):
    """An animation as read from a file."""

    #: float32, shape (frames, vertices, 3).
    positions: np.ndarray
    #: uint32, shape (triangles, 3).
    triangles: np.ndarray
    #: Frames per second, when the file says.
    frame_rate: float | None
    #: The first frame's number, when the file says (PC2).
    start_frame: float | None


def read_animation(
    path: PathLike,
    mesh: PathLike | None = None,
    *,
    animation: str | None = None,
    fps: float | None = None,
) -> Animation:
    """Reads an animation: a ``.pc2`` (triangles from ``mesh`` or ``NAME.obj`` beside it), a folder
    of OBJ frames, a single ``.obj``, or a ``.gltf`` / ``.glb`` (skinning and morph targets baked;
    ``animation`` by name or index, default the first; sampled at ``fps``, default 30).

    Raises:
        HymeshIOError: the file cannot be read.
        HymeshValueError: it is malformed.
    """
    pos, f, v, tri, rate, start = _native.read_animation(
        os.fspath(path),
        None if mesh is None else os.fspath(mesh),
        None if animation is None else str(animation),
        None if fps is None else float(fps),
    )
    positions = np.frombuffer(pos, dtype=np.float32).reshape(f, v, 3)
    triangles = np.frombuffer(tri, dtype=np.uint32).reshape(-1, 3)
    return Animation(positions, triangles, rate, start)


class Decoder:
    """A ``.hym`` stream open for decoding, from a path or from bytes.

    Frames are decoded on demand: reading frame ``i + 1`` after frame ``i`` continues from it,
    any other frame is reached from the key frame before it. The decoder is also an iterator over
    its frames from the current position (see :meth:`seek`)::

        dec = hymesh.Decoder("walk.hym")
        dec.seek(10)
        for frame in dec:        # frames 10, 11, ... as (vertices, 3) float32 arrays
            ...

    ``max_memory`` (bytes; the library's default, 4 GiB, otherwise) refuses a stream whose counts
    would need more to decode, before anything is allocated: a small forged file can claim
    millions of vertices.

    Raises:
        HymeshIOError: the file cannot be read.
        HymeshValueError: the data is not a valid, undamaged stream, or needs more than ``max_memory``.
    """

    def __init__(self, source: PathLike | bytes | bytearray | memoryview, *, max_memory: int | None = None) -> None:
        limit = _memory(max_memory)
        if isinstance(source, (bytes, bytearray, memoryview)):
            self._native = _native.Decoder.from_bytes(_byte_buffer(source), limit)
        elif isinstance(source, (str, os.PathLike)):
            self._native = _native.Decoder.open(os.fspath(source), limit)
        else:
            raise HymeshValueError(f"Decoder: expected a path or bytes, got {type(source).__name__}")
        info = self._native.info()
        self._info: dict[str, Any] = info
        self._pos = 0
        self._triangles: np.ndarray | None = None

    @property
    def vertex_count(self) -> int:
        """Vertices per frame."""
        return int(self._info["vertex_count"])

    @property
    def frame_count(self) -> int:
        """Frames in the stream."""
        return int(self._info["frame_count"])

    @property
    def triangle_count(self) -> int:
        """Triangles of the mesh."""
        return int(self._info["triangle_count"])

    @property
    def max_error(self) -> float:
        """The stream's guaranteed bound (absolute, in the data's units)."""
        return float(self._info["max_error"])

    threshold = max_error

    @property
    def keyframe_interval(self) -> int:
        """The key-frame interval it was encoded with (0: frame 0 only)."""
        return int(self._info["keyframe_interval"])

    @property
    def frame_rate(self) -> float | None:
        """Frames per second, when the source said."""
        return self._info["frame_rate"]

    @property
    def start_frame(self) -> float | None:
        """The source's first frame number, when it said (PC2)."""
        return self._info["start_frame"]

    @property
    def stream_bytes(self) -> int:
        """The stream's size in bytes."""
        return int(self._info["stream_bytes"])

    @property
    def ratio(self) -> float:
        """Compression ratio against float32 positions (12 bytes per vertex per frame)."""
        return 12.0 * self.vertex_count * self.frame_count / self.stream_bytes

    @property
    def frame_kinds(self) -> list[str]:
        """How each frame was coded: "key", "octree", "delta" or "predict"."""
        return list(self._info["frame_kinds"])

    @property
    def info(self) -> dict[str, Any]:
        """The header fields and sizes as a dict (as ``hymesh info`` shows them)."""
        return dict(self._info)

    @property
    def triangles(self) -> np.ndarray:
        """The triangle list: uint32, shape (triangles, 3)."""
        if self._triangles is None:
            t = np.frombuffer(self._native.triangles(), dtype=np.uint32).reshape(-1, 3)
            t.flags.writeable = False
            self._triangles = t
        return self._triangles

    def _index(self, i: int) -> int:
        if isinstance(i, bool) or not isinstance(i, (int, np.integer)):
            raise TypeError(f"frame index must be an int, got {type(i).__name__}")
        n = self.frame_count
        j = int(i) + n if i < 0 else int(i)
        if not 0 <= j < n:
            raise IndexError(f"frame {i} requested, stream has {n}")
        return j

    def frame(self, i: int) -> np.ndarray:
        """Frame ``i`` (negative counts from the end) as a float32 array of shape (vertices, 3).

        Raises:
            IndexError: ``i`` is outside the stream.
            HymeshValueError: the frame (or one it depends on) is damaged.
        """
        j = self._index(i)
        out = np.frombuffer(self._native.frame(j), dtype=np.float32).reshape(self.vertex_count, 3)
        self._pos = j + 1
        return out

    def __getitem__(self, i: int) -> np.ndarray:
        return self.frame(i)

    def __len__(self) -> int:
        return self.frame_count

    def seek(self, i: int) -> None:
        """Sets the frame that iteration yields next (``frame_count`` ends the iteration)."""
        if i == self.frame_count:
            self._pos = i
            return
        self._pos = self._index(i)

    def tell(self) -> int:
        """The frame that iteration yields next."""
        return self._pos

    def __iter__(self) -> Iterator[np.ndarray]:
        return self

    def __next__(self) -> np.ndarray:
        if self._pos >= self.frame_count:
            raise StopIteration
        return self.frame(self._pos)

    def decode_all(self) -> np.ndarray:
        """Every frame: float32, shape (frames, vertices, 3)."""
        data = self._native.decode_all()
        self._pos = self.frame_count
        return np.frombuffer(data, dtype=np.float32).reshape(self.frame_count, self.vertex_count, 3)

    def __repr__(self) -> str:
        return (
            f"<hymesh.Decoder {self.vertex_count} vertices x {self.frame_count} frames, "
            f"bound {self.max_error:.6g}, ratio {self.ratio:.2f}:1>"
        )


class StreamEncoder:
    """Encodes frames handed over one at a time, holding at most one key-frame interval of them
    (``hymesh::StreamEncoder``): in the "octree" and "delta" modes one frame, in "best" and
    "hybrid" the frames since the last key frame, so set ``keyframe_interval`` to bound memory.

    Use it as a context manager; leaving the block normally finishes the stream, an exception
    abandons it (a file output is then not created, nor a half-written one left)::

        with hymesh.StreamEncoder("out.hym", triangles, max_error_pct=0.1, keyframe_interval=32) as enc:
            for frame in frames:          # each (vertices, 3)
                enc.write(frame)

    With ``path=None`` the stream is kept in memory and :meth:`getvalue` returns it after the block.

    The threshold as a percentage refers to the first frame's extent. A stream cannot know the
    largest coordinate ahead: frames beyond ``magnitude_limit`` (by default the first frame's
    largest coordinate plus 64 times its extent) are refused. With ``magnitude_limit`` set to the
    animation's largest absolute coordinate, the output is byte-identical to :func:`encode`.
    """

    def __init__(
        self,
        path: PathLike | None,
        triangles: npt.ArrayLike,
        max_error: float | None = None,
        max_error_pct: float | None = None,
        keyframe_interval: int = 0,
        mode: str = "best",
        magnitude_limit: float | None = None,
    ) -> None:
        self._path = None if path is None else os.fspath(path)
        self._triangles = _indices(triangles)
        self._kw = dict(
            max_error=_threshold(max_error, "max_error"),
            max_error_pct=_threshold(max_error_pct, "max_error_pct"),
            keyframe_interval=_check_kwargs(keyframe_interval, mode),
            mode=mode,
            magnitude_limit=_threshold(magnitude_limit, "magnitude_limit"),
        )
        if (max_error is None) == (max_error_pct is None):
            raise HymeshValueError("give exactly one of max_error (data units) and max_error_pct")
        self._native: Any = None
        self._vertices = 0
        self._closed = False
        self._value: bytes | None = None

    @property
    def frames(self) -> int:
        """Frames written so far."""
        return 0 if self._native is None else int(self._native.frames())

    def write(self, frame: npt.ArrayLike) -> None:
        """Codes the next frame, a (vertices, 3) array with the first frame's vertex count.

        Raises:
            HymeshValueError: a frame of another size, a non-finite coordinate, one beyond the
                magnitude limit, or (first frame) an inconsistent mesh or threshold.
        """
        if self._closed:
            raise HymeshError("the stream encoder is closed")
        f = _float32(frame, "frame", 2)
        if self._native is None:
            self._vertices = f.shape[0]
            self._native = _native.StreamEncoder(self._path, self._triangles, f, f.shape[0], **self._kw)
            return
        if f.shape[0] != self._vertices:
            raise HymeshValueError(f"frame {self.frames} has {f.shape[0]} vertices, frame 0 has {self._vertices}")
        self._native.push_frame(f, self._vertices)

    def close(self) -> None:
        """Finishes the stream (renaming a file output into place). Closing twice does nothing.

        Raises:
            HymeshValueError: no frame was written.
            HymeshIOError: the output cannot be written.
        """
        if self._closed:
            return
        self._closed = True
        if self._native is None:
            raise HymeshValueError("no frame was written: a stream needs at least one")
        self._value = self._native.finish()

    def abort(self) -> None:
        """Abandons the stream: nothing is written."""
        self._closed = True
        if self._native is not None:
            self._native.abort()

    def getvalue(self) -> bytes:
        """The finished stream of an in-memory encoder (``path=None``)."""
        if self._value is None:
            raise HymeshError("getvalue() needs a finished in-memory stream (path=None, after close())")
        return self._value

    def __enter__(self) -> StreamEncoder:
        return self

    def __exit__(self, exc_type: Any, exc: Any, tb: Any) -> None:
        if exc_type is None:
            self.close()
        else:
            self.abort()


def verify(
    stream: PathLike | bytes | bytearray | memoryview,
    original: PathLike | npt.ArrayLike | None = None,
    *,
    mesh: PathLike | None = None,
    animation: str | None = None,
    fps: float | None = None,
    max_memory: int | None = None,
) -> dict[str, Any]:
    """Checks a stream as ``hymesh verify --json`` does and returns its report.

    Every frame's checksum and decode are checked (a damaged stream is reported, not raised);
    with ``original`` (a path read as the CLI's ``--original``, with ``mesh`` for a ``.pc2`` and
    ``animation`` / ``fps`` for a glTF, or an array of shape (frames, vertices, 3)) the error is
    measured on the intact frames. This is the library's ``hymesh::verify``.

    Returns:
        A dict with the CLI's fields: frames, intact_frames, lost_frames, checksum_failures,
        damage, damaged, bound, bytes, ratio, ratio_positions, bits_per_vertex_frame,
        decode_seconds, decode_vertex_frames_per_second, ok, and with an original max_error,
        max_error_over_bound, max_at_frame, max_at_vertex, rms_error and kg_error.

    Raises:
        HymeshIOError: a file cannot be read.
        HymeshValueError: the stream's header is unreadable, or the original's shape differs.
    """
    kw: dict[str, Any] = {"max_memory": _memory(max_memory)}
    if isinstance(stream, (bytes, bytearray, memoryview)):
        kw["data"] = _byte_buffer(stream)
    elif isinstance(stream, (str, os.PathLike)):
        kw["path"] = os.fspath(stream)
    else:
        raise HymeshValueError(f"verify: expected a path or bytes, got {type(stream).__name__}")
    if original is not None:
        if isinstance(original, (str, os.PathLike)):
            kw["original"] = os.fspath(original)
            if mesh is not None:
                kw["mesh"] = os.fspath(mesh)
            kw["animation"] = None if animation is None else str(animation)
            kw["fps"] = None if fps is None else float(fps)
        else:
            pos = _float32(original, "original", 3)
            kw.update(positions=pos, frames=pos.shape[0], vertices=pos.shape[1])
    return json.loads(_native.verify(**kw))

