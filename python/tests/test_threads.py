"""The GIL is released during encode and decode: threads encode in parallel, and Python code
keeps running while one does."""

from __future__ import annotations

import threading
import time
from concurrent.futures import ThreadPoolExecutor

import hymesh
from conftest import max_dist, wave


def test_threads_encode_in_parallel_with_the_same_results() -> None:
    jobs = [wave(20, seed=s) for s in range(6)]
    serial = [hymesh.encode(p, t, max_error=1e-3, keyframe_interval=5) for p, t in jobs]
    with ThreadPoolExecutor(max_workers=4) as pool:
        parallel = list(pool.map(lambda j: hymesh.encode(j[0], j[1], max_error=1e-3, keyframe_interval=5), jobs))
    assert parallel == serial
    # Decoding one stream from several threads at once (the decoder serialises them).
    dec = hymesh.Decoder(serial[0])
    with ThreadPoolExecutor(max_workers=4) as pool:
        frames = list(pool.map(dec.frame, [3, 17, 0, 12, 19, 5] * 3))
    ref = hymesh.Decoder(serial[0]).decode_all()
    for i, f in zip([3, 17, 0, 12, 19, 5] * 3, frames):
        assert (f == ref[i]).all()
    assert max_dist(ref, jobs[0][0]) <= 1e-3


def _python_progress_during(call) -> tuple[int, float]:
    """How many times the main thread's loop ran while `call` ran in another thread."""
    t = threading.Thread(target=call)
    n = 0
    start = time.perf_counter()
    t.start()
    while t.is_alive():
        n += 1
    return n, time.perf_counter() - start


def test_gil_is_released_during_encode_and_decode() -> None:
    pos, tri = wave(120, rings=60, segments=80)
    out: dict = {}
    n, secs = _python_progress_during(lambda: out.setdefault("data", hymesh.encode(pos, tri, max_error=1e-4)))
    # With the GIL held for the whole encode the loop could not run at all during it.
    assert secs > 0.2, "the encode is too short to tell"
    assert n > 10_000, f"the main thread ran {n} times in {secs:.2f}s of encoding"
    dec = hymesh.Decoder(out["data"])
    n, secs = _python_progress_during(dec.decode_all)
    assert n > 100, f"the main thread ran {n} times in {secs:.3f}s of decoding"
