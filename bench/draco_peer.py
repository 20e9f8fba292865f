#!/usr/bin/env python3
"""Google Draco (DracoPy) as a peer of hymesh: every frame of an animation as a static Draco mesh on
one explicit global quantization grid, written by `hymesh-bench` (which measures the decoded output).

Input (written by hymesh-bench):
  INPUT.bin: b"HYMB", u32 vertex_count, u32 frame_count, u32 triangle_count,
             float32 positions frame by frame, uint32 triangles.
  JOB.json:  {"bits": B, "range": R, "origin": [x, y, z], "compression_level": L}
             Draco quantizes each axis as round((x - origin) * (2^B - 1) / R): a grid step of
             R / (2^B - 1), which hymesh-bench chose to be its grid step for the bound.
Output:
  OUT.bin:   per frame: u32 point_count, float32 points (Draco's order), u32 face_count.
  OUT.json:  per-frame encoded bytes, bytes shared with frame 0's or the previous frame's stream
             (header and connectivity), encode and decode seconds, and the DracoPy version.
"""

import json
import struct
import sys
import time
from importlib.metadata import version

import DracoPy
import numpy as np


def common_prefix(a: bytes, b: bytes) -> int:
    n = min(len(a), len(b))
    lo, hi = 0, n
    # Binary search on equal prefixes (bytes comparison is done in C).
    while lo < hi:
        mid = (lo + hi + 1) // 2
        if a[:mid] == b[:mid]:
            lo = mid
        else:
            hi = mid - 1
    return lo


def main() -> None:
    inp, job_path, out_bin, out_json = sys.argv[1:5]
    job = json.load(open(job_path))
    raw = open(inp, "rb").read()
    if raw[:4] != b"HYMB":
        sys.exit("draco_peer: bad input file")
    v, f, t = struct.unpack_from("<III", raw, 4)
    off = 16
    pos = np.frombuffer(raw, dtype="<f4", count=v * f * 3, offset=off).reshape(f, v, 3)
    off += v * f * 12
    faces = np.frombuffer(raw, dtype="<u4", count=t * 3, offset=off).reshape(t, 3)
    origin = [float(x) for x in job["origin"]]
    frames = []
    first = prev = None
    with open(out_bin, "wb") as out:
        for i in range(f):
            pts = np.ascontiguousarray(pos[i])
            t0 = time.perf_counter()
            enc = DracoPy.encode(
                pts,
                faces,
                quantization_bits=int(job["bits"]),
                quantization_range=float(job["range"]),
                quantization_origin=origin,
                compression_level=int(job["compression_level"]),
            )
            t1 = time.perf_counter()
            mesh = DracoPy.decode(enc)
            dec = np.ascontiguousarray(np.asarray(mesh.points, dtype="<f4").reshape(-1, 3))
            nf = len(mesh.faces)
            t2 = time.perf_counter()
            shared = 0
            if first is not None:
                shared = max(common_prefix(enc, first), common_prefix(enc, prev))
            else:
                first = enc
            prev = enc
            frames.append({"bytes": len(enc), "shared": shared, "enc_s": t1 - t0, "dec_s": t2 - t1})
            out.write(struct.pack("<I", dec.shape[0]))
            out.write(dec.tobytes())
            out.write(struct.pack("<I", nf))
    json.dump({"dracopy": version("DracoPy"), "frames": frames}, open(out_json, "w"))


if __name__ == "__main__":
    main()
