"""Every bad input raises a hymesh exception (or the built-in one Python users expect) with the
library's message; none crashes the interpreter."""

from __future__ import annotations

import errno
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest

import hymesh
from conftest import wave

POS, TRI = wave(5)

BAD_ENCODES = {
    "positions 2-D": (dict(positions=POS[0]), "expected shape"),
    "positions (F, V, 2)": (dict(positions=POS[..., :2]), "expected shape"),
    "positions strings": (dict(positions=np.full(POS.shape, "a")), "dtype"),
    "positions complex": (dict(positions=POS.astype(np.complex64)), "dtype"),
    "positions ragged": (dict(positions=[[[0, 0, 0]], [[0, 0]]]), "positions"),
    "no frames": (dict(positions=np.zeros((0, 4, 3), np.float32)), "invalid animation"),
    "no vertices": (dict(positions=np.zeros((3, 0, 3), np.float32), triangles=np.zeros((0, 3), int)), "invalid"),
    "NaN coordinate": (dict(positions=np.where(np.arange(POS.size).reshape(POS.shape) == 7, np.nan, POS)), "finite"),
    "infinite coordinate": (dict(positions=np.where(np.arange(POS.size).reshape(POS.shape) == 9, np.inf, POS)), "finite"),
    "triangles float": (dict(triangles=TRI.astype(np.float32)), "integer"),
    "triangles shape": (dict(triangles=TRI[:, :2]), "expected shape"),
    "triangles 1-D": (dict(triangles=TRI.ravel()), "expected shape"),
    "negative index": (dict(triangles=np.where(TRI == 3, -1, TRI.astype(np.int64))), "out of range"),
    "index past u32": (dict(triangles=np.where(TRI == 3, 2**40, TRI.astype(np.int64))), "out of range"),
    "index past vertices": (dict(triangles=np.where(TRI == 3, POS.shape[1], TRI)), "invalid animation"),
    "frame rate zero": (dict(frame_rate=0.0), "frame_rate"),
    "start frame NaN": (dict(start_frame=float("nan")), "start_frame"),
    "both thresholds": (dict(max_error=1e-3, max_error_pct=1.0), "not both"),
    "no threshold": (dict(max_error=None), "threshold is required"),
    "negative threshold": (dict(max_error=-1.0), "threshold"),
    "zero threshold": (dict(max_error=0.0), "threshold"),
    "NaN threshold": (dict(max_error=float("nan")), "threshold"),
    "threshold text": (dict(max_error="abc"), "number"),
    "negative percent": (dict(max_error=None, max_error_pct=-2.0), "percentage"),
    "too fine": (dict(positions=POS + np.float32(1e6), max_error=1e-9), "finer than float32"),
    "mode": (dict(mode="fast"), "unknown mode"),
    "keyframe interval negative": (dict(keyframe_interval=-1), "keyframe_interval"),
    "keyframe interval float": (dict(keyframe_interval=1.5), "keyframe_interval"),
    "keyframe interval bool": (dict(keyframe_interval=True), "keyframe_interval"),
}


@pytest.mark.parametrize("case", BAD_ENCODES, ids=list(BAD_ENCODES))
def test_bad_encode_raises_value_error(case: str) -> None:
    kw, match = BAD_ENCODES[case]
    args = dict(positions=POS, triangles=TRI, max_error=1e-3) | kw
    with pytest.raises(hymesh.HymeshValueError, match=match) as e:
        hymesh.encode(**args)
    assert isinstance(e.value, ValueError) and isinstance(e.value, hymesh.HymeshError)
    assert str(e.value)


def stream() -> bytes:
    return hymesh.encode(POS, TRI, max_error=1e-3, keyframe_interval=2)


def test_damaged_streams_raise() -> None:
    good = stream()
    for bad in [b"", b"garbage", good[: len(good) // 2], good[:-3], good[:8] + b"\0" * 64]:
        with pytest.raises(hymesh.HymeshValueError, match="stream"):
            hymesh.Decoder(bad).decode_all()
    flipped = bytearray(good)
    flipped[-40] ^= 0xFF
    with pytest.raises(hymesh.HymeshValueError):
        hymesh.Decoder(bytes(flipped)).decode_all()
    with pytest.raises(hymesh.HymeshValueError, match="path or bytes"):
        hymesh.Decoder(123)  # type: ignore[arg-type]


def test_memory_limit_refuses_before_decoding() -> None:
    data = stream()
    assert hymesh.Decoder(data, max_memory=1 << 30).frame_count == 5
    with pytest.raises(hymesh.HymeshValueError, match="more than the limit"):
        hymesh.Decoder(data, max_memory=1000)
    with pytest.raises(hymesh.HymeshValueError, match="more than the limit"):
        hymesh.verify(data, max_memory=1000)
    with pytest.raises(hymesh.HymeshValueError, match="max_memory"):
        hymesh.Decoder(data, max_memory=-1)


def test_frame_index_errors() -> None:
    dec = hymesh.Decoder(stream())
    for i in [5, -6, 10**12]:
        with pytest.raises(IndexError, match="stream has 5"):
            dec.frame(i)
    with pytest.raises(TypeError):
        dec.frame("1")  # type: ignore[arg-type]
    with pytest.raises(IndexError):
        dec.seek(6)


def test_file_errors_are_os_errors(tmp_path: Path) -> None:
    missing = tmp_path / "missing.hym"
    with pytest.raises(hymesh.HymeshIOError) as e:
        hymesh.Decoder(missing)
    assert isinstance(e.value, OSError) and e.value.errno == errno.ENOENT
    assert e.value.filename == str(missing) and str(missing) in str(e.value)
    with pytest.raises(OSError):
        hymesh.encode_file(tmp_path / "none.pc2", tmp_path / "o.hym", max_error=1e-3)
    with pytest.raises(OSError):
        hymesh.read_animation(tmp_path / "nothing-here.pc2")
    with pytest.raises(OSError):
        hymesh.verify(missing)
    src = tmp_path / "t.gltf"
    from conftest import write_gltf

    write_gltf(src, POS[0], TRI)
    with pytest.raises(hymesh.HymeshIOError):
        hymesh.encode_file(src, tmp_path / "no" / "such" / "dir" / "o.hym", max_error=1e-3)
    with pytest.raises(hymesh.HymeshIOError):
        hymesh.StreamEncoder(tmp_path / "no" / "dir" / "o.hym", TRI, max_error=1e-3).write(POS[0])


def test_bad_input_files_are_value_errors(tmp_path: Path) -> None:
    pc2 = tmp_path / "a.pc2"
    pc2.write_bytes(b"POINTCACHE2\0" + b"\1\0\0\0" * 2)  # truncated header
    (tmp_path / "a.obj").write_text("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n")
    with pytest.raises(hymesh.HymeshValueError, match="a.pc2"):
        hymesh.read_animation(pc2)
    obj = tmp_path / "b.obj"
    obj.write_text("v 0 0 0\nf 1 2 9\n")
    with pytest.raises(hymesh.HymeshValueError):
        hymesh.read_animation(obj)
    weird = tmp_path / "c.txt"
    weird.write_text("hello")
    with pytest.raises(hymesh.HymeshValueError, match="unknown input type"):
        hymesh.read_animation(weird)
    good = tmp_path / "g.gltf"
    from conftest import write_gltf

    write_gltf(good, POS[0], TRI)
    with pytest.raises(hymesh.HymeshValueError, match="refusing to overwrite"):
        hymesh.encode_file(good, good, max_error=1e-3)
    assert good.stat().st_size > 0
    with pytest.raises(hymesh.HymeshValueError, match="vertices"):
        hymesh.verify(stream(), POS[:, :-1])
    with pytest.raises(hymesh.HymeshValueError):
        hymesh.verify(b"nonsense")


def test_stream_encoder_bad_arguments() -> None:
    with pytest.raises(hymesh.HymeshValueError, match="exactly one"):
        hymesh.StreamEncoder(None, TRI)
    with pytest.raises(hymesh.HymeshValueError, match="unknown mode"):
        hymesh.StreamEncoder(None, TRI, max_error=1e-3, mode="x")
    enc = hymesh.StreamEncoder(None, TRI, max_error=1e-3)
    with pytest.raises(hymesh.HymeshValueError, match="expected shape"):
        enc.write(POS)
    with pytest.raises(hymesh.HymeshValueError):
        hymesh.StreamEncoder(None, np.where(TRI == 3, 10**6, TRI), max_error=1e-3).write(POS[0])


def test_mutated_streams_never_crash_the_interpreter(tmp_path: Path) -> None:
    """Thousands of random corruptions of a valid stream through every reading entry point, in a
    child interpreter: a crash (a signal) would show as its exit status; each raises or decodes."""
    good = tmp_path / "good.hym"
    good.write_bytes(stream())
    script = textwrap.dedent(
        f"""
        import numpy as np, hymesh
        good = open({str(good)!r}, "rb").read()
        rng = np.random.default_rng(7)
        raised = decoded = 0
        for i in range(1500):
            b = bytearray(good)
            for _ in range(int(rng.integers(1, 4))):
                b[int(rng.integers(len(b)))] = int(rng.integers(256))
            if i % 5 == 0:
                b = b[: int(rng.integers(len(b)))]
            try:
                d = hymesh.Decoder(bytes(b))
                d.decode_all()
                d.frame(d.frame_count - 1)
                decoded += 1
            except hymesh.HymeshError:
                raised += 1
            try:
                r = hymesh.verify(bytes(b))
                assert isinstance(r["ok"], bool) and (r["ok"] or r["damaged"] or r["checksum_failures"])
            except hymesh.HymeshValueError:
                pass  # a header it cannot read: reported as an error, as by the CLI
        print(raised, decoded)
        """
    )
    r = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stderr[-2000:]
    raised, decoded = map(int, r.stdout.split())
    assert raised + decoded == 1500 and raised > 1000
