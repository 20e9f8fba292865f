"""hymesh.distributed on a real local Dask cluster (a scheduler and 2 worker processes, no mock):
every file of the shared data plus 50 generated sequences, byte-identical to the CLI's
single-process batch; a worker killed mid-task leaves no partial output and its task reruns."""

from __future__ import annotations

import os
import signal
import threading
import time
from pathlib import Path

import numpy as np
import pytest

import hymesh
from conftest import run_cli, wave

distributed = pytest.importorskip("distributed")
from distributed import Client, LocalCluster  # noqa: E402

import hymesh.distributed as hd  # noqa: E402

OPTS = ["--max-error-pct", "0.5", "--mode", "delta", "--keyframe-interval", "20"]
KW = dict(max_error_pct=0.5, mode="delta", keyframe_interval=20)


def write_pc2(stem: Path, positions: np.ndarray, triangles: np.ndarray) -> Path:
    """NAME.pc2 (the layout of ../shared/data/README.md) and NAME.obj beside it."""
    f, v, _ = positions.shape
    header = b"POINTCACHE2\0" + np.array([1, v], "<i4").tobytes() + np.array([0.0, 1.0], "<f4").tobytes()
    header += np.array([f], "<i4").tobytes()
    stem.with_suffix(".pc2").write_bytes(header + np.ascontiguousarray(positions, "<f4").tobytes())
    lines = [f"v {x!r} {y!r} {z!r}" for x, y, z in positions[0].tolist()]
    lines += [f"f {a + 1} {b + 1} {c + 1}" for a, b, c in triangles.tolist()]
    stem.with_suffix(".obj").write_text("\n".join(lines) + "\n")
    return stem.with_suffix(".pc2")


@pytest.fixture(scope="module")
def client():
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None) as cluster:
        with Client(cluster) as c:
            c.wait_for_workers(2, timeout=120)
            yield c


def test_cluster_batch_is_byte_identical_and_reports_every_input(client, cli: Path, data: Path, tmp_path: Path) -> None:
    src = tmp_path / "in"
    src.mkdir()
    inputs = [data / n for n in ["chicken.pc2", "dance.pc2", "cesium-man.pc2", "rigged-simple.pc2", "fox-walk"]]
    for i in range(50):
        pos, tri = wave(10 + i % 7, rings=4 + i % 5, segments=6 + i % 4, seed=i)
        inputs.append(write_pc2(src / f"gen{i:02d}", pos, tri))
    bad = src / "broken.pc2"
    bad.write_bytes(b"POINTCACHE2\0garbage")
    (src / "broken.obj").write_text("v 0 0 0\n")
    ref = tmp_path / "ref"
    t0 = time.perf_counter()
    r = run_cli(cli, "encode", *inputs, "-o", f"{ref}/", "--device", "cpu", *OPTS)
    cli_s = time.perf_counter() - t0
    assert r.returncode == 0, r.stderr

    out = tmp_path / "out"
    summary = hd.encode_many([*inputs, bad], out, client=client, **KW)
    print(f"\n55 inputs: CLI batch {cli_s:.2f}s, Dask 2 workers {summary.seconds:.2f}s")
    assert len(summary.results) == 56
    assert [r.input for r in summary.results] == [str(p) for p in [*inputs, bad]]
    assert (summary.encoded, summary.skipped, summary.failed) == (55, 0, 1)
    failed = summary.results[-1]
    assert failed.status == "failed" and "broken.pc2" in failed.error
    workers = {r.worker for r in summary.results}
    assert len(workers) == 2, workers  # both workers took part
    for p in inputs:
        name = hd.output_path(p, out).name
        assert (out / name).read_bytes() == (ref / name).read_bytes(), name
    assert sorted(f.name for f in out.iterdir()) == sorted(f.name for f in ref.iterdir())
    assert "55 encoded, 0 up to date, 1 failed" in summary.table()

    # A rerun skips what is up to date and encodes nothing again.
    again = hd.encode_many(inputs[:8], out, client=client, **KW)
    assert (again.encoded, again.skipped, again.failed) == (0, 8, 0)


def _executing(dask_worker) -> list[str]:
    return [str(ts.key) for ts in dask_worker.state.executing]


def test_killed_worker_leaves_no_partial_output_and_its_task_reruns(client, tmp_path: Path) -> None:
    src = tmp_path / "in"
    src.mkdir()
    big_pos, big_tri = wave(60, rings=150, segments=120, seed=99)
    big = write_pc2(src / "big", big_pos, big_tri)
    small = [write_pc2(src / f"s{i}", *wave(8, seed=i)) for i in range(6)]
    out = tmp_path / "out"
    opts = dict(max_error_pct=0.05, mode="best", keyframe_interval=0)
    box: dict = {}
    runner = threading.Thread(target=lambda: box.setdefault("s", hd.encode_many([big, *small], out, client=client, **opts)))
    runner.start()
    killed = None
    deadline = time.monotonic() + 120
    while killed is None and time.monotonic() < deadline:
        for addr, keys in client.run(_executing).items():
            if any("big.pc2" in k for k in keys):
                time.sleep(1.0)  # well inside the encode
                pid = client.run(os.getpid, workers=[addr])[addr]
                os.kill(pid, signal.SIGKILL)
                killed = addr
                break
        time.sleep(0.05)
    assert killed, "the big task never started"
    # Killed mid-task: nothing at the output path, partial or whole.
    assert not (out / "big.hym").exists()
    runner.join(timeout=600)
    summary = box["s"]
    assert len(summary.results) == 7 and summary.ok, summary.table()
    row = summary.results[0]
    assert row.status == "encoded" and row.worker != killed  # rerun on a live worker
    ref = hymesh.encode(big_pos, big_tri, frame_rate=1.0, start_frame=0.0, **opts)
    assert (out / "big.hym").read_bytes() == ref
    assert sorted(f.name for f in out.iterdir()) == sorted(["big.hym"] + [f"s{i}.hym" for i in range(6)])
    client.wait_for_workers(2, timeout=120)  # the nanny restarted the killed worker
