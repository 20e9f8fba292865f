"""Bulk encoding on a Dask cluster: one task per input file, mapped over an existing
``distributed.Client`` (a ``LocalCluster``, ``dask-jobqueue`` on Slurm/PBS/LSF, ``dask-kubernetes``,
or any scheduler the pipeline already runs).

Why Dask rather than Ray: pipeline code that batches assets is usually already numpy/pandas code,
and Dask is the scheduler that stack uses; it is pure Python (``pip install distributed``), starts
on a laptop or joins the farm's batch system through ``dask-jobqueue``, and its worker processes
import this package like any other. A task here is one whole file, so Ray's actor model and
object store would add nothing.

Semantics, the same as ``hymesh encode IN... -o DIR/``:

- output ``DIR/NAME.hym`` for input ``NAME.pc2`` (or folder ``NAME/``); two inputs with one name
  are refused before anything runs;
- an output that parses as a complete stream and is newer than its input is up to date and is
  skipped (``force=True`` re-encodes);
- each output is written whole or not at all (a temporary file renamed into place), so a worker
  killed mid-task leaves no partial output. The scheduler reruns a task whose worker died (up to
  the cluster's ``distributed.scheduler.allowed-failures``), and rerunning the whole batch after a
  failure only encodes what is missing;
- a bad input is reported in the summary, not retried, and does not stop the others.

>>> from distributed import Client, LocalCluster
>>> with LocalCluster(n_workers=2, threads_per_worker=1) as cluster, Client(cluster) as client:
...     summary = encode_many(["a.pc2", "walk/"], "out/", client=client, max_error_pct=0.1)
...     print(summary.table())
"""

from __future__ import annotations

import dataclasses
import os
import time
import uuid
from pathlib import Path
from typing import Any, Iterable

import hymesh

__all__ = ["Result", "Summary", "encode_many", "output_path", "up_to_date"]


@dataclasses.dataclass(frozen=True)
class Result:
    """What happened to one input."""

    input: str
    output: str
    #: "encoded", "skipped" (up to date) or "failed".
    status: str
    bytes: int = 0
    frames: int = 0
    vertices: int = 0
    ratio: float = 0.0
    max_error: float = 0.0
    measured_max_error: float = 0.0
    seconds: float = 0.0
    #: The worker that ran the encode (its address).
    worker: str = ""
    error: str = ""


@dataclasses.dataclass(frozen=True)
class Summary:
    """Every input's result, in input order, and the batch's wall time."""

    results: list[Result]
    seconds: float

    def _count(self, status: str) -> int:
        return sum(r.status == status for r in self.results)

    @property
    def encoded(self) -> int:
        return self._count("encoded")

    @property
    def skipped(self) -> int:
        return self._count("skipped")

    @property
    def failed(self) -> int:
        return self._count("failed")

    @property
    def ok(self) -> bool:
        return self.failed == 0

    def to_dict(self) -> dict[str, Any]:
        return {"results": [dataclasses.asdict(r) for r in self.results], "seconds": self.seconds}

    def table(self) -> str:
        rows = ["| input | status | frames | vertices | ratio | max error (bound) | time s | worker |", "|---|---|---:|---:|---:|---|---:|---|"]
        for r in self.results:
            if r.status == "encoded":
                rows.append(
                    f"| {r.input} | encoded | {r.frames} | {r.vertices} | {r.ratio:.2f} | "
                    f"{r.measured_max_error:.4e} ({r.max_error:.4e}) | {r.seconds:.2f} | {r.worker} |"
                )
            else:
                rows.append(f"| {r.input} | {r.status}{': ' + r.error if r.error else ''} | | | | | | {r.worker} |")
        rows.append(
            f"{self.encoded} encoded, {self.skipped} up to date, {self.failed} failed, in {self.seconds:.2f}s"
        )
        return "\n".join(rows)


def output_path(input_path: str | os.PathLike[str], output_dir: str | os.PathLike[str]) -> Path:
    """``output_dir/NAME.hym`` for ``NAME.pc2``, ``NAME.gltf`` or a folder ``NAME/`` (as the CLI names it)."""
    p = Path(input_path)
    stem = p.stem if p.name not in ("", ".", "..") else p.resolve().name
    return Path(output_dir) / f"{stem or p.name}.hym"


def up_to_date(input_path: str | os.PathLike[str], output: str | os.PathLike[str]) -> bool:
    """The CLI's rule: the output parses as a complete stream and is no older than its input
    (for a PC2, than the PC2 and the OBJ beside it; for a folder, than its newest OBJ)."""
    inp, out = Path(input_path), Path(output)
    try:
        out_m = out.stat().st_mtime
    except OSError:
        return False
    if inp.is_dir():
        times = [f.stat().st_mtime for f in inp.iterdir() if f.suffix.lower() == ".obj"]
    else:
        times = [p.stat().st_mtime for p in (inp, inp.with_suffix(".obj")) if p.exists()]
    if not times or out_m < max(times):
        return False
    try:
        hymesh.Decoder(out)
    except hymesh.HymeshError:
        return False
    return True


def _encode_task(input_path: str, output: str, options: dict[str, Any], force: bool) -> Result:
    """Runs on a worker. A library error (a bad input) is a result, not an exception: retrying
    it would fail again. Anything else (the worker dying) is the scheduler's to retry."""
    try:
        from distributed import get_worker

        worker = get_worker().address
    except (ImportError, ValueError):
        worker = ""
    if not force and up_to_date(input_path, output):
        return Result(input_path, output, "skipped", bytes=os.path.getsize(output), worker=worker)
    try:
        row = hymesh.encode_file(input_path, output, **options)
    except hymesh.HymeshError as e:
        return Result(input_path, output, "failed", worker=worker, error=str(e))
    return Result(
        input_path,
        output,
        "encoded",
        bytes=row["bytes"],
        frames=row["frames"],
        vertices=row["vertices"],
        ratio=row["ratio"],
        max_error=row["max_error"],
        measured_max_error=row["measured_max_error"],
        seconds=row["seconds"],
        worker=worker,
    )


def _remove_stale_temporaries(output: Path) -> None:
    """Removes what a worker killed while writing `output` left: the library writes
    ``.NAME.tmp-PID`` beside it and renames it into place. Called only once every task is done."""
    prefix = f".{output.name}.tmp-"
    try:
        for f in output.parent.iterdir():
            if f.name.startswith(prefix):
                f.unlink(missing_ok=True)
    except OSError:
        pass


def encode_many(
    inputs: Iterable[str | os.PathLike[str]],
    output_dir: str | os.PathLike[str],
    *,
    client: Any = None,
    max_error: float | None = None,
    max_error_pct: float | None = None,
    keyframe_interval: int = 0,
    mode: str = "best",
    force: bool = False,
    retries: int = 1,
) -> Summary:
    """Encodes every input into ``output_dir`` on the Dask cluster of ``client`` (default: the
    current client, ``distributed.get_client()``), one task per input, and waits for them all.

    The encode options are those of :func:`hymesh.encode_file`. ``retries`` reruns a task that
    raised an unexpected exception (a library error is a failed result at once); a task whose
    worker died is rerun by the scheduler on another worker.

    Returns:
        A :class:`Summary` with one :class:`Result` per input, in input order.

    Raises:
        HymeshValueError: two inputs would write the same output, or bad options.
    """
    import distributed

    if client is None:
        client = distributed.get_client()
    if (max_error is None) == (max_error_pct is None):
        raise hymesh.HymeshValueError("give exactly one of max_error (data units) and max_error_pct")
    if mode not in hymesh.MODES:
        raise hymesh.HymeshValueError(f"unknown mode {mode!r}: expected one of {', '.join(hymesh.MODES)}")
    paths = [os.fspath(p) for p in inputs]
    outs = [output_path(p, output_dir) for p in paths]
    seen: dict[Path, str] = {}
    for p, o in zip(paths, outs):
        if o in seen:
            raise hymesh.HymeshValueError(f"{seen[o]} and {p} would both write {o}")
        seen[o] = p
    Path(output_dir).mkdir(parents=True, exist_ok=True)
    options = dict(max_error=max_error, max_error_pct=max_error_pct, keyframe_interval=keyframe_interval, mode=mode)
    t0 = time.perf_counter()
    batch = uuid.uuid4().hex[:8]
    futures = [
        client.submit(
            _encode_task,
            p,
            str(o),
            options,
            force,
            key=f"hymesh-encode-{batch}-{i}-{Path(p).name}",
            pure=False,
            retries=retries,
        )
        for i, (p, o) in enumerate(zip(paths, outs))
    ]
    distributed.wait(futures)
    results = []
    for p, o, f in zip(paths, outs, futures):
        if f.status == "finished":
            results.append(f.result())
        else:
            err = f.exception()
            results.append(Result(p, str(o), "failed", error=f"{type(err).__name__}: {err}"))
        _remove_stale_temporaries(o)
    for f in futures:
        f.release()
    return Summary(results, time.perf_counter() - t0)
