"""deploy/'s job files, run as the schedulers would run them: every Slurm array task (with the
SLURM_* variables Slurm sets) and every Kubernetes Indexed Job pod (its container command with
$JOB_COMPLETION_INDEX) over one list; together they encode every input exactly as one batch."""

from __future__ import annotations

import os
import subprocess
from pathlib import Path

import pytest

from conftest import REPO, run_cli, wave
from test_distributed import write_pc2

DEPLOY = REPO / "deploy"
N = 3


@pytest.fixture
def batch(cli: Path, tmp_path: Path) -> tuple[Path, list[str]]:
    if "--shard" not in run_cli(cli, "encode", "--help").stdout:
        pytest.skip("this CLI has no `encode --shard` yet (the job files need it)")
    (tmp_path / "in").mkdir()
    names = []
    for i in range(8):
        write_pc2(tmp_path / "in" / f"seq{i}", *wave(6, seed=i))
        names.append(f"seq{i}")
    (tmp_path / "inputs.txt").write_text("# the batch\n" + "".join(f"in/{n}.pc2\n" for n in names))
    return tmp_path, names


def check_outputs(cli: Path, root: Path, out: Path, names: list[str], pct: str) -> None:
    """The outputs are exactly one per input and the bytes of a single unsharded batch."""
    ref = root / f"ref-{pct}"
    r = run_cli(cli, "encode", "--list", root / "inputs.txt", "-o", f"{ref}/", "--max-error-pct", pct)
    assert r.returncode == 0, r.stderr
    assert sorted(p.name for p in out.glob("*.hym")) == sorted(f"{n}.hym" for n in names)
    for n in names:
        assert (out / f"{n}.hym").read_bytes() == (ref / f"{n}.hym").read_bytes()


def test_slurm_array_covers_the_list(cli: Path, batch) -> None:
    root, names = batch
    out = root / "slurm-out"
    for k in range(N):
        env = os.environ | {
            "SLURM_ARRAY_TASK_ID": str(k),
            "SLURM_ARRAY_TASK_COUNT": str(N),
            "SLURM_CPUS_PER_TASK": "1",
            "LIST": str(root / "inputs.txt"),
            "OUTDIR": str(out),
            "PCT": "0.2",
            "HYMESH": str(cli),
        }
        r = subprocess.run(["bash", DEPLOY / "slurm-encode.sbatch"], env=env, capture_output=True, text=True)
        assert r.returncode == 0, r.stderr
    check_outputs(cli, root, out, names, "0.2")
    # A rerun of one task skips its up-to-date outputs.
    before = {p.name: p.stat().st_mtime_ns for p in out.glob("*.hym")}
    env["SLURM_ARRAY_TASK_ID"] = "1"
    assert subprocess.run(["bash", DEPLOY / "slurm-encode.sbatch"], env=env, capture_output=True).returncode == 0
    assert {p.name: p.stat().st_mtime_ns for p in out.glob("*.hym")} == before


def test_k8s_indexed_job_covers_the_list(cli: Path, batch) -> None:
    yaml = pytest.importorskip("yaml")
    root, names = batch
    job = yaml.safe_load((DEPLOY / "k8s-indexed-job.yaml").read_text())
    spec = job["spec"]
    assert spec["completionMode"] == "Indexed"
    container = spec["template"]["spec"]["containers"][0]
    env = {e["name"]: e["value"] for e in container["env"]}
    assert int(env["SHARDS"]) == spec["completions"]
    mount = container["volumeMounts"][0]["mountPath"]
    script = container["args"][0].replace(mount, str(root)).replace("exec hymesh ", f"exec {cli} ")
    (root / "encoded").mkdir()
    for k in range(int(env["SHARDS"])):
        run_env = os.environ | env | {"JOB_COMPLETION_INDEX": str(k)}
        # The shell of the container's command, with the volume at `root`.
        r = subprocess.run(container["command"] + [script], env=run_env, capture_output=True, text=True)
        assert r.returncode == 0, r.stderr
    check_outputs(cli, root, root / "encoded", names, env["PCT"])
