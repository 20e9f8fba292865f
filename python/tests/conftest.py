"""Shared fixtures: the real sequences of ../shared/data, the CLI built by `cargo build --release`,
and small generated animations."""

from __future__ import annotations

import os

import subprocess
from pathlib import Path

import numpy as np
import pytest

REPO = Path(__file__).resolve().parents[2]
DATA = Path(os.environ.get("HYMESH_DATA", REPO.parent / "shared" / "data"))
CLI = Path(os.environ.get("HYMESH_CLI", REPO / "target" / "release" / "hymesh"))


@pytest.fixture(scope="session")
def data() -> Path:
    if not (DATA / "rigged-simple.pc2").exists():
        pytest.fail(f"the shared data is missing at {DATA} (set HYMESH_DATA)")
    return DATA


@pytest.fixture(scope="session")
def cli() -> Path:
    """The CLI the package must match byte for byte (CI builds it before the Python tests)."""
    if not CLI.exists():
        pytest.fail(f"{CLI} is missing: run `cargo build --release` first (or set HYMESH_CLI)")
    return CLI


def run_cli(cli: Path, *args: object) -> subprocess.CompletedProcess[str]:
    return subprocess.run([str(cli), *map(str, args)], capture_output=True, text=True, timeout=600)


def wave(frames: int, rings: int = 12, segments: int = 16, seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """A bending, breathing tube: positions (frames, rings * segments, 3) float32 and triangles."""
    rng = np.random.default_rng(seed)
    phase = rng.uniform(0, 2 * np.pi)
    r = np.arange(rings)[:, None]
    s = np.arange(segments)[None, :]
    ang = 2 * np.pi * s / segments
    t = np.arange(frames)[:, None, None] / max(frames, 1)
    radius = 0.5 + 0.1 * np.sin(2 * np.pi * t + r / 3 + phase)
    z = np.broadcast_to(r / (rings - 1) * 4.0, radius.shape)
    bend = 0.8 * np.sin(2 * np.pi * t + phase) * (z / 4.0) ** 2
    x = radius * np.cos(ang) + bend
    y = radius * np.sin(ang)
    pos = np.stack([x, np.broadcast_to(y, x.shape), np.broadcast_to(z, x.shape)], axis=-1).reshape(frames, rings * segments, 3)
    tris = []
    for i in range(rings - 1):
        for j in range(segments):
            a, b = i * segments + j, i * segments + (j + 1) % segments
            c, d = a + segments, b + segments
            tris += [[a, b, d], [a, d, c]]
    return pos.astype(np.float32), np.array(tris, dtype=np.uint32)


def max_dist(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.linalg.norm(a.astype(np.float64) - b.astype(np.float64), axis=-1).max())


def write_gltf(path: Path, positions: np.ndarray, triangles: np.ndarray) -> None:
    """A static glTF (one mesh, no animation: read as one frame) with the buffer embedded."""
    import base64
    import json

    pos = np.ascontiguousarray(positions, dtype="<f4")
    idx = np.ascontiguousarray(triangles, dtype="<u4")
    blob = pos.tobytes() + idx.tobytes()
    doc = {
        "asset": {"version": "2.0", "generator": "hymesh python tests"},
        "scene": 0,
        "scenes": [{"nodes": [0]}],
        "nodes": [{"mesh": 0}],
        "meshes": [{"primitives": [{"attributes": {"POSITION": 0}, "indices": 1}]}],
        "buffers": [
            {"byteLength": len(blob), "uri": "data:application/octet-stream;base64," + base64.b64encode(blob).decode()}
        ],
        "bufferViews": [
            {"buffer": 0, "byteOffset": 0, "byteLength": pos.nbytes},
            {"buffer": 0, "byteOffset": pos.nbytes, "byteLength": idx.nbytes},
        ],
        "accessors": [
            {
                "bufferView": 0,
                "componentType": 5126,
                "count": len(pos),
                "type": "VEC3",
                "min": pos.min(axis=0).tolist(),
                "max": pos.max(axis=0).tolist(),
            },
            {"bufferView": 1, "componentType": 5125, "count": idx.size, "type": "SCALAR"},
        ],
    }
    path.write_text(json.dumps(doc))


