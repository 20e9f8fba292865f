"""The packed extension (blender/build_extension.py) installs into Blender, registers the
operators, and its bundled wheel is a working hymesh in Blender's extension site-packages."""

from __future__ import annotations

import os
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

pytest.importorskip("bpy", reason="bpy (Blender as a Python module) is not installed in this Python")

ZIP = Path(__file__).resolve().parents[1] / "dist" / "hymesh_io-0.1.0.zip"


def test_extension_installs_with_its_wheel(tmp_path: Path) -> None:
    if not ZIP.exists():
        pytest.fail(f"{ZIP} is missing: run `python blender/build_extension.py` first")
    script = textwrap.dedent(
        f"""
        import bpy
        r = bpy.ops.extensions.package_install_files(filepath={str(ZIP)!r}, repo="user_default", enable_on_install=True)
        assert r == {{"FINISHED"}}, r
        assert hasattr(bpy.ops.import_scene, "hymesh") and hasattr(bpy.ops.export_scene, "hymesh")
        print("INSTALLED")
        """
    )
    env = os.environ | {"BLENDER_USER_RESOURCES": str(tmp_path)}
    r = subprocess.run([sys.executable, "-c", script], env=env, capture_output=True, text=True, timeout=300)
    assert r.returncode == 0 and "INSTALLED" in r.stdout, r.stdout[-2000:] + r.stderr[-2000:]
    sites = list(tmp_path.glob("extensions/.local/lib/python3*/site-packages"))
    assert len(sites) == 1 and (sites[0] / "hymesh" / "py.typed").exists()
    # The bundled copy (first on the path), not another install, encodes and decodes.
    check = textwrap.dedent(
        f"""
        import sys
        sys.path.insert(0, {str(sites[0])!r})
        import numpy as np, hymesh
        assert hymesh.__file__.startswith({str(sites[0])!r}), hymesh.__file__
        pos = np.random.default_rng(0).normal(size=(5, 4, 3)).astype(np.float32)
        back = hymesh.Decoder(hymesh.encode(pos, [[0, 1, 2], [1, 2, 3]], max_error=1e-3)).decode_all()
        assert np.linalg.norm(back - pos, axis=-1).max() <= 1e-3
        print("BUNDLED OK")
        """
    )
    r = subprocess.run([sys.executable, "-c", check], capture_output=True, text=True, timeout=120)
    assert "BUNDLED OK" in r.stdout, r.stderr[-2000:]
