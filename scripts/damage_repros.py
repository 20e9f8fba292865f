#!/usr/bin/env python3
"""Issue 27's length-changing damage, through the CLI: a byte inserted into chicken, a frame of the
fox walk (key frame every 5) dropped, duplicated and swapped, two streams spliced, bytes deleted.
For each it runs `decode --keep-going` and `verify --original` and prints how many frames were
called intact and the max error over them against the bound (at most 1: no wrong frame intact).

Usage: python3 scripts/damage_repros.py [--bin target/release/hymesh] [--data ../shared/data]
"""
import argparse, json, os, struct, subprocess, tempfile

ap = argparse.ArgumentParser()
ap.add_argument("--bin", default="target/release/hymesh")
ap.add_argument("--data", default="../shared/data")
a = ap.parse_args()
B, W = a.bin, tempfile.mkdtemp()
CH, FX = os.path.join(a.data, "chicken.pc2"), "samples/fox-walk"


def encode(src, out, pct, kfi):
    subprocess.run([B, "-q", "encode", src, "-o", out, "--max-error-pct", str(pct),
                    "--keyframe-interval", str(kfi), "--device", "cpu"], check=True)
    return open(out, "rb").read()


def spans(b):
    """Frame byte spans of an intact stream (walks the length words)."""
    hlen = struct.unpack_from("<H", b, 10)[0]
    pos = 12 + hlen + 4
    pos += 8 + struct.unpack_from("<I", b, pos)[0]
    out = []
    for _ in range(struct.unpack_from("<I", b, 16)[0]):
        s, v, sh = pos, 0, 0
        while True:
            c = b[pos]; pos += 1; v |= (c & 0x7F) << sh; sh += 7
            if c < 0x80:
                break
        pos += 4 + (v >> 2)
        out.append((s, pos))
    return out


def run(name, data, orig):
    p = os.path.join(W, name + ".hym")
    open(p, "wb").write(data)
    d = subprocess.run([B, "-q", "decode", p, "-o", os.path.join(W, name + ".pc2"), "--keep-going"])
    strict = subprocess.run([B, "-q", "decode", p, "-o", os.path.join(W, name + "-s.pc2")], capture_output=True)
    v = subprocess.run([B, "verify", p, "--original", orig, "--json"], capture_output=True, text=True)
    if v.returncode == 2:
        print(f"{name:10} refused: {v.stderr.strip()[:90]}")
        return
    j = json.loads(v.stdout)
    print(f"{name:10} keep-going exit {d.returncode}, strict exit {strict.returncode}: "
          f"{j['intact_frames']} of {j['frames']} intact, max error / bound {j['max_error_over_bound']:.4f}")


ch = encode(CH, os.path.join(W, "chicken.hym"), 1, 50)
fx = encode(FX, os.path.join(W, "fox5.hym"), 1, 5)
sp = spans(fx)
(s7, e7), (s2, e2), (s3, e3) = sp[7], sp[2], sp[3]
run("insert", ch[:13060] + b"\0" + ch[13060:], CH)
run("drop", fx[:s7] + fx[e7:], FX)
run("duplicate", fx[:e7] + fx[s7:e7] + fx[e7:], FX)
run("swap", fx[:s2] + fx[s3:e3] + fx[s2:e2] + fx[e3:], FX)
run("splice", ch[:122290] + fx[2795:], CH)
run("delete", ch[:100000] + ch[100003:], CH)
