"""Packs the add-on as a Blender extension (Blender >= 4.2) with the hymesh wheel bundled:

    python blender/build_extension.py                 # builds the wheel from ./python with pip
    python blender/build_extension.py --wheel W.whl   # bundles a wheel built before

writes blender/dist/hymesh_io-VERSION.zip; install it with Edit > Preferences > Get Extensions >
Install from Disk (or `blender --command extension install-file -r user_default FILE.zip`).
Blender installs the bundled wheel into its own Python. The wheel is abi3 (CPython >= 3.11), so
one build serves every Blender from 4.2 on, for the platform it was built on.
"""

from __future__ import annotations

import argparse
import shutil
import subprocess
import sys
import tempfile
import zipfile
from pathlib import Path

HERE = Path(__file__).resolve().parent
ADDON = HERE / "hymesh_io"
VERSION = "0.1.0"

MANIFEST = """schema_version = "1.0.0"
id = "hymesh_io"
version = "{version}"
name = "hymesh (.hym) animated meshes"
tagline = "Import and export hymesh animated mesh streams with a guaranteed error bound"
maintainer = "hymesh contributors"
type = "add-on"
blender_version_min = "4.2.0"
license = ["SPDX:MIT", "SPDX:Apache-2.0"]
platforms = ["{platform}"]
wheels = ["./wheels/{wheel}"]

[permissions]
files = "Import and export .hym files"
"""


def platform_of(wheel: str) -> str:
    tag = wheel.rsplit("-", 1)[-1].removesuffix(".whl")
    for key, name in [("x86_64", "x64"), ("aarch64", "arm64"), ("arm64", "arm64"), ("amd64", "x64")]:
        if key in tag:
            os_name = "linux" if "linux" in tag else "macos" if "macosx" in tag else "windows"
            return f"{os_name}-{name}"
    raise SystemExit(f"cannot tell the platform of {wheel}")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--wheel", type=Path, help="a hymesh wheel built before (default: build one)")
    ap.add_argument("-o", "--output", type=Path, default=HERE / "dist")
    args = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        wheel = args.wheel
        if wheel is None:
            subprocess.run(
                [sys.executable, "-m", "pip", "wheel", "--no-deps", "-w", tmp, str(HERE.parent / "python")], check=True
            )
            wheel = next(Path(tmp).glob("hymesh-*.whl"))
        args.output.mkdir(parents=True, exist_ok=True)
        out = args.output / f"hymesh_io-{VERSION}.zip"
        part = out.with_suffix(".zip.part")
        with zipfile.ZipFile(part, "w", zipfile.ZIP_DEFLATED) as z:
            z.write(ADDON / "__init__.py", "__init__.py")
            z.writestr("blender_manifest.toml", MANIFEST.format(version=VERSION, platform=platform_of(wheel.name), wheel=wheel.name))
            z.write(wheel, f"wheels/{wheel.name}")
        shutil.move(part, out)  # whole or not at all
    print(out)


if __name__ == "__main__":
    main()
