#!/bin/bash
# Base streams for the `edits` target, encoded with this checkout's CLI (target/release/hymesh):
#   fuzz/streams/make_streams.sh            # the committed ones, into fuzz/streams/
#   fuzz/streams/make_streams.sh DIR        # also chicken and dance cut to 60 frames, into DIR
#                                             (their licences forbid redistributing: not committed;
#                                             use them with HYMESH_FUZZ_STREAMS=DIR)
# Re-run after a format change, and delete the corpus-*.hym files of older versions (re-encoded here
# from their decoded frames with the same mode, bound and key-frame interval when OLD=DIR names a
# folder of them).
set -euo pipefail
root=$(cd "$(dirname "$0")/../.." && pwd)
out=$root/fuzz/streams
hym=$root/target/release/hymesh
data=$root/../shared/data
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT

# The first N frames of a PC2 cache, with its OBJ beside.
cut_pc2() { # NAME FRAMES DEST_STEM
  python3 - "$data/$1.pc2" "$2" "$3.pc2" <<'PY'
import struct, sys
src, n, dst = sys.argv[1], int(sys.argv[2]), sys.argv[3]
b = open(src, "rb").read()
magic, ver, pts, start, rate, samples = struct.unpack("<12siiffi", b[:32])
n = min(n, samples)
open(dst, "wb").write(struct.pack("<12siiffi", magic, ver, pts, start, rate, n) + b[32:32 + n * pts * 12])
PY
  cp "$data/$1.obj" "$3.obj"
}

enc() { # INPUT OUTPUT ARGS...
  local in=$1 o=$2; shift 2
  "$hym" encode "$in" -o "$o" "$@" >/dev/null
}

for k in 0 1 3 5; do enc "$root/samples/fox-walk" "$out/fox-walk-1pct-k$k.hym" --max-error-pct 1 --keyframe-interval $k; done
enc "$root/samples/fox-walk" "$out/fox-walk-0.1pct-k5.hym" --max-error-pct 0.1 --keyframe-interval 5
enc "$root/samples/fox-walk" "$out/fox-walk-octree-k3.hym" --max-error-pct 1 --keyframe-interval 3 --mode octree
enc "$root/samples/fox-walk" "$out/fox-walk-delta-k3.hym" --max-error-pct 1 --keyframe-interval 3 --mode delta
cut_pc2 cesium-man 20 "$tmp/cesium-man"
enc "$tmp/cesium-man.pc2" "$out/cesium-man-20f-1pct-k5.hym" --max-error-pct 1 --keyframe-interval 5
cut_pc2 rigged-simple 30 "$tmp/rigged-simple"
enc "$tmp/rigged-simple.pc2" "$out/rigged-simple-30f-0.5pct-k10.hym" --max-error-pct 0.5 --keyframe-interval 10

if [ -n "${OLD:-}" ]; then
  for f in "$OLD"/corpus-*.hym; do
    [ -e "$f" ] || continue
    "$hym" decode "$f" -o "$tmp/old.pc2" >/dev/null
    read -r mode bound kfi < <("$hym" info --json "$f" |
      python3 -c 'import json,sys; i=json.load(sys.stdin); print(i["mode"], repr(i["max_error"]), i["keyframe_interval"])')
    enc "$tmp/old.pc2" "$out/$(basename "$f" .hym | sed 's/-v[0-9]*-/-/').hym" --mode "$mode" --max-error "$bound" --keyframe-interval "$kfi"
  done
fi

if [ $# -ge 1 ]; then
  mkdir -p "$1"
  cut_pc2 chicken 60 "$tmp/chicken"
  enc "$tmp/chicken.pc2" "$1/chicken-60f-1pct-k25.hym" --max-error-pct 1 --keyframe-interval 25
  cut_pc2 dance 30 "$tmp/dance"
  enc "$tmp/dance.pc2" "$1/dance-30f-1pct-k10.hym" --max-error-pct 1 --keyframe-interval 10
fi
ls -l "$out"/*.hym ${1:+"$1"/*.hym}
