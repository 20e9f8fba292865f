"""Round trips with the bound checked in numpy, the decoder's access paths, the stream encoder,
and byte-for-byte agreement with the CLI."""

from __future__ import annotations

import json
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest

import hymesh
from conftest import max_dist, run_cli, wave, write_gltf


@pytest.mark.parametrize("mode", hymesh.MODES)
@pytest.mark.parametrize("keyframe_interval", [0, 7])
def test_round_trip_within_bound(mode: str, keyframe_interval: int) -> None:
    pos, tri = wave(30, seed=keyframe_interval)
    data = hymesh.encode(pos, tri, max_error=2e-3, mode=mode, keyframe_interval=keyframe_interval)
    dec = hymesh.Decoder(data)
    assert (dec.vertex_count, dec.frame_count, dec.triangle_count) == (pos.shape[1], 30, len(tri))
    assert dec.max_error == dec.threshold == 2e-3
    assert dec.keyframe_interval == keyframe_interval
    np.testing.assert_array_equal(dec.triangles, tri)
    back = dec.decode_all()
    assert back.shape == pos.shape and back.dtype == np.float32
    assert max_dist(back, pos) <= 2e-3
    # The coder really quantizes: a lossless copy would not be a test of the bound.
    assert max_dist(back, pos) > 1e-4
    assert dec.ratio == pytest.approx(12 * pos.size / 3 / len(data))
    kinds = dec.frame_kinds
    assert kinds[0] == "key" and len(kinds) == 30
    if keyframe_interval:
        assert [i for i, k in enumerate(kinds) if k == "key"] == list(range(0, 30, keyframe_interval))


def test_percent_threshold_is_of_frame_zero_extent() -> None:
    pos, tri = wave(10)
    extent = float((pos[0].max(axis=0) - pos[0].min(axis=0)).max())
    dec = hymesh.Decoder(hymesh.encode(pos, tri, max_error_pct=0.5))
    assert dec.max_error == pytest.approx(0.005 * extent, rel=1e-12)
    assert max_dist(dec.decode_all(), pos) <= dec.max_error


def test_frames_seek_and_iteration_agree_with_decode_all() -> None:
    pos, tri = wave(25)
    dec = hymesh.Decoder(hymesh.encode(pos, tri, max_error=1e-3, keyframe_interval=8))
    every = dec.decode_all()
    assert len(dec) == 25
    for i in [0, 24, 3, 4, 17, 8, 9, -1, -25]:
        np.testing.assert_array_equal(dec.frame(i), every[i])
        np.testing.assert_array_equal(dec[i], every[i])
    dec.seek(10)
    assert dec.tell() == 10
    got = list(dec)
    assert len(got) == 15
    np.testing.assert_array_equal(np.stack(got), every[10:])
    dec.seek(25)
    assert list(dec) == []
    dec.seek(0)
    np.testing.assert_array_equal(next(dec), every[0])
    assert dec.tell() == 1


def test_decoder_from_path_bytes_and_memoryview(tmp_path: Path) -> None:
    pos, tri = wave(6)
    data = hymesh.encode(pos, tri, max_error=1e-3)
    p = tmp_path / "a.hym"
    p.write_bytes(data)
    spread = np.zeros(2 * len(data), np.uint8)
    spread[::2] = np.frombuffer(data, np.uint8)
    strided = memoryview(spread[::2])  # the stream's bytes, not contiguous in memory
    assert not strided.c_contiguous
    sources = (p, str(p), data, bytearray(data), memoryview(data), strided)
    frames = [hymesh.Decoder(s).decode_all() for s in sources]
    for f in frames[1:]:
        np.testing.assert_array_equal(f, frames[0])
    assert "6 frames" in repr(hymesh.Decoder(data))


def test_positions_of_other_dtypes_and_lists() -> None:
    pos, tri = wave(4)
    ref = hymesh.encode(pos, tri, max_error=1e-3)
    assert hymesh.encode(pos.astype(np.float64), tri.astype(np.int64), max_error=1e-3) == ref
    assert hymesh.encode(pos.tolist(), tri.tolist(), max_error=1e-3) == ref
    # Non-contiguous views are copied into place, not misread.
    fortran = np.asfortranarray(pos)
    assert hymesh.encode(fortran, tri[:, :], max_error=1e-3) == ref


def test_stream_encoder_matches_encode_with_the_magnitude_limit(tmp_path: Path) -> None:
    pos, tri = wave(40)
    limit = float(np.abs(pos).max())
    for mode, ki in [("best", 0), ("hybrid", 16), ("octree", 0), ("delta", 9)]:
        ref = hymesh.encode(pos, tri, max_error=1e-3, mode=mode, keyframe_interval=ki)
        with hymesh.StreamEncoder(
            None, tri, max_error=1e-3, mode=mode, keyframe_interval=ki, magnitude_limit=limit
        ) as enc:
            for f in pos:
                enc.write(f)
            assert enc.frames == 40
        assert enc.getvalue() == ref
        out = tmp_path / f"{mode}.hym"
        with hymesh.StreamEncoder(out, tri, max_error=1e-3, mode=mode, keyframe_interval=ki, magnitude_limit=limit) as enc:
            for f in pos:
                enc.write(f)
            assert not out.exists()  # renamed into place only when finished
        assert out.read_bytes() == ref
    assert sorted(p.name for p in tmp_path.iterdir()) == ["best.hym", "delta.hym", "hybrid.hym", "octree.hym"]


def test_stream_encoder_failure_leaves_no_file(tmp_path: Path) -> None:
    pos, tri = wave(10)
    out = tmp_path / "x.hym"
    with pytest.raises(RuntimeError, match="boom"):
        with hymesh.StreamEncoder(out, tri, max_error=1e-3) as enc:
            enc.write(pos[0])
            enc.write(pos[1])
            raise RuntimeError("boom")
    with pytest.raises(hymesh.HymeshValueError, match="vertices"):
        with hymesh.StreamEncoder(out, tri, max_error=1e-3) as enc:
            enc.write(pos[0])
            enc.write(pos[1][:-1])
    with pytest.raises(hymesh.HymeshValueError, match="non-finite"):
        with hymesh.StreamEncoder(out, tri, max_error=1e-3) as enc:
            enc.write(pos[0])
            bad = pos[1].copy()
            bad[3, 1] = np.nan
            enc.write(bad)
    # The default limit (frame 0's magnitude plus 64 times its extent) refuses a runaway frame.
    with pytest.raises(hymesh.HymeshValueError):
        with hymesh.StreamEncoder(out, tri, max_error=1e-3) as enc:
            enc.write(pos[0])
            enc.write(pos[1] + 1e4)
    assert list(tmp_path.iterdir()) == []
    enc = hymesh.StreamEncoder(out, tri, max_error=1e-3)
    with pytest.raises(hymesh.HymeshValueError, match="no frame"):
        enc.close()
    enc = hymesh.StreamEncoder(None, tri, max_error=1e-3)
    enc.write(pos[0])
    enc.close()
    enc.close()  # a second close does nothing
    with pytest.raises(hymesh.HymeshError, match="closed"):
        enc.write(pos[1])
    assert hymesh.Decoder(enc.getvalue()).frame_count == 1


def test_stream_encoder_memory_is_bounded(tmp_path: Path) -> None:
    """400 frames of 20,000 vertices are 96 MB of float32; in the delta mode with a key frame every
    25 frames the process grows by far less than that. Measured as the peak RSS of a child
    interpreter, so that no earlier test's peak hides the growth."""
    script = textwrap.dedent(
        f"""
        import resource, sys
        import numpy as np, hymesh
        sys.path.insert(0, {str(Path(__file__).parent)!r})
        from conftest import wave
        pos0, tri = wave(2, rings=100, segments=200)
        base = pos0[0]
        drift = np.random.default_rng(1).normal(scale=1e-3, size=base.shape).astype(np.float32)
        frame = np.empty_like(base)
        before = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
        with hymesh.StreamEncoder({str(tmp_path / "big.hym")!r}, tri, max_error=1e-3, mode="delta",
                                  keyframe_interval=25) as enc:
            for f in range(400):
                np.multiply(drift, f, out=frame)
                frame += base
                enc.write(frame)
        print((resource.getrusage(resource.RUSAGE_SELF).ru_maxrss - before) / 1024)
        """
    )
    r = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stderr[-2000:]
    grown_mib = float(r.stdout)
    assert hymesh.Decoder(tmp_path / "big.hym").frame_count == 400
    assert grown_mib < 40, f"peak RSS grew by {grown_mib:.1f} MiB for 96 MB of frames"


@pytest.mark.parametrize(
    "name, args",
    [
        ("fox-walk", ["--max-error-pct", "0.2"]),
        ("rigged-simple.pc2", ["--max-error-pct", "0.1", "--mode", "hybrid", "--keyframe-interval", "16"]),
        ("cesium-man.pc2", ["--max-error", "0.002", "--mode", "delta"]),
        ("cesium-man.pc2", ["--max-error-pct", "0.5", "--mode", "octree", "--keyframe-interval", "10"]),
    ],
)
def test_bit_identical_to_cli(cli: Path, data: Path, tmp_path: Path, name: str, args: list[str]) -> None:
    src = data / name
    out_cli = tmp_path / "cli.hym"
    r = run_cli(cli, "encode", src, "-o", out_cli, "--device", "cpu", "--json", *args)
    assert r.returncode == 0, r.stderr
    row_cli = json.loads(r.stdout)
    kw: dict = {}
    it = iter(args)
    for flag in it:
        kw[flag.lstrip("-").replace("-", "_")] = next(it)
    kw = {k: (v if k == "mode" else int(v) if k == "keyframe_interval" else float(v)) for k, v in kw.items()}
    out_py = tmp_path / "py.hym"
    row = hymesh.encode_file(src, out_py, **kw)
    assert out_py.read_bytes() == out_cli.read_bytes()
    anim = hymesh.read_animation(src)
    meta = dict(frame_rate=anim.frame_rate, start_frame=anim.start_frame)
    assert hymesh.encode(anim.positions, anim.triangles, **meta, **kw) == out_cli.read_bytes()
    dec = hymesh.Decoder(out_cli)
    assert (dec.frame_rate, dec.start_frame) == (anim.frame_rate, anim.start_frame)
    for k in ["vertices", "frames", "triangles", "max_error", "measured_max_error", "bytes", "ratio", "key_frames",
              "octree_frames", "delta_frames", "predict_frames"]:
        assert row[k] == row_cli[k], k
    assert row["measured_max_error"] <= row["max_error"]


def test_gltf_read_and_bit_identical(cli: Path, tmp_path: Path) -> None:
    pos, tri = wave(1)
    g = tmp_path / "tube.gltf"
    write_gltf(g, pos[0], tri)
    anim = hymesh.read_animation(g)
    assert anim.positions.shape == (1, *pos.shape[1:])
    np.testing.assert_array_equal(anim.positions[0], pos[0])
    np.testing.assert_array_equal(anim.triangles, tri)
    out = tmp_path / "cli.hym"
    r = run_cli(cli, "encode", g, "-o", out, "--max-error", "0.001", "--device", "cpu")
    assert r.returncode == 0, r.stderr
    assert hymesh.encode_file(g, tmp_path / "py.hym", max_error=0.001)["frames"] == 1
    assert (tmp_path / "py.hym").read_bytes() == out.read_bytes()


def test_read_animation_formats(data: Path) -> None:
    pc2 = hymesh.read_animation(data / "rigged-simple.pc2")
    assert pc2.positions.shape == (200, 944, 3) and pc2.triangles.shape == (892, 3)
    assert pc2.positions.dtype == np.float32 and pc2.triangles.dtype == np.uint32
    assert pc2.start_frame == 0.0
    # The PC2 header as the data's README describes it, read here independently.
    raw = (data / "rigged-simple.pc2").read_bytes()
    assert raw[:12] == b"POINTCACHE2\0"
    np.testing.assert_array_equal(np.frombuffer(raw, "<f4", offset=32).reshape(200, 944, 3), pc2.positions)
    same = hymesh.read_animation(data / "rigged-simple.pc2", mesh=data / "rigged-simple.obj")
    np.testing.assert_array_equal(same.positions, pc2.positions)
    folder = hymesh.read_animation(data / "fox-walk")
    assert folder.positions.shape == (22, 290, 3) and folder.triangles.shape == (576, 3)
    one = hymesh.read_animation(data / "fox-walk" / "frame_0003.obj")
    np.testing.assert_array_equal(one.positions[0], folder.positions[3])


def test_verify_matches_cli_json(cli: Path, data: Path, tmp_path: Path) -> None:
    src = data / "rigged-simple.pc2"
    out = tmp_path / "r.hym"
    assert run_cli(cli, "encode", src, "-o", out, "--max-error-pct", "0.2", "--keyframe-interval", "50").returncode == 0
    damaged = tmp_path / "d.hym"
    b = bytearray(out.read_bytes())
    b[len(b) // 2] ^= 0x40  # a bit flip inside a frame payload
    damaged.write_bytes(bytes(b))
    timing = {"decode_seconds", "decode_vertex_frames_per_second"}
    for stream, ok in [(out, True), (damaged, False)]:
        for orig in [None, src]:
            r = run_cli(cli, "verify", stream, "--json", *(["--original", orig] if orig else []))
            assert r.returncode == (0 if ok else 1), r.stderr
            want = json.loads(r.stdout)
            got = hymesh.verify(stream, orig)
            assert set(got) == set(want)
            assert {k: v for k, v in got.items() if k not in timing} == {k: v for k, v in want.items() if k not in timing}
            assert got["ok"] is ok
    # From bytes, against an array: the same figures.
    anim = hymesh.read_animation(src)
    a = hymesh.verify(out.read_bytes(), anim.positions)
    b2 = hymesh.verify(out, src)
    for k in ["max_error", "max_at_frame", "max_at_vertex", "rms_error", "kg_error", "ratio", "ok"]:
        assert a[k] == b2[k], k
    assert a["max_error"] <= a["bound"]
