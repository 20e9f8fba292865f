#!/usr/bin/env bash
# THE benchmark command: installs the peers, builds in release, measures hymesh and every peer on every
# sequence in ../shared/data (and any sequence given), and writes BENCHMARKS.md and docs/bench-*.png.
#
#   bash bench/run.sh [--quick] [--device cpu|gpu|auto] [--no-draco] [EXTRA.pc2|EXTRA_DIR/ ...]
#
# Every option is passed to hymesh-bench (see `hymesh-bench --help`). Takes about 15-20 minutes on a
# 2-core machine; --quick (two production thresholds and the frame-wise one) about 2.
set -euo pipefail
cd "$(dirname "$0")/.."

PY="${PYTHON:-python3}"
# Peers, pinned.
DRACOPY_VERSION=2.2.0
MATPLOTLIB_VERSION=3.10.8
if ! "$PY" -c "import importlib.metadata as m, sys; sys.exit(not (m.version('DracoPy') == '$DRACOPY_VERSION' and m.version('matplotlib') == '$MATPLOTLIB_VERSION'))" 2>/dev/null; then
  echo "run.sh: installing DracoPy==$DRACOPY_VERSION matplotlib==$MATPLOTLIB_VERSION" >&2
  "$PY" -m pip install --quiet --disable-pip-version-check "DracoPy==$DRACOPY_VERSION" "matplotlib==$MATPLOTLIB_VERSION"
fi

FEATURES=()
for a in "$@"; do
  case "$a" in
    gpu|auto|--device=gpu|--device=auto) FEATURES=(--features gpu) ;;
  esac
done
cargo build --release -p hymesh-bench "${FEATURES[@]}"

BIN="${CARGO_TARGET_DIR:-target}/release/hymesh-bench"
"$BIN" --python "$PY" --command-line "bash bench/run.sh${*:+ $*}" "$@"
"$PY" bench/plot.py bench/out/results.json docs

# Issue 3's throughput table: the GPU path against the CPU path in one run (same files, checked).
cargo build --release --bin hymesh
{
  echo
  echo "## Encode throughput: GPU path against CPU path"
  echo
  echo "Command: \`target/release/hymesh bench ../shared/data/chicken.pc2 ../shared/data/dance.pc2 --generate 1000000 --frames 4 --mode hybrid --devices cpu,gpu\`"
  echo "(part of \`bash bench/run.sh\`), commit $(git rev-parse --short HEAD), $(nproc) cores of $(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2 | xargs)."
  echo "Each row encodes the whole sequence with \`--mode hybrid\` (the paper's coders, whose fits and checks are the GPU kernels) at 0.5 %;"
  echo "the GPU row must produce the same bytes as the CPU row or the command fails. Stage seconds are summed over threads on the CPU path."
  echo "The decode figure (one core: opening the stream, then every frame) is the best of at least 5 decodes and of as many as fill 0.3 s."
  echo
  target/release/hymesh bench ../shared/data/chicken.pc2 ../shared/data/dance.pc2 --generate 1000000 --frames 4 --mode hybrid --devices cpu,gpu
  echo
  echo "What bounds these figures. CPU path: the fit (64 exact normal-equation sums per vertex per octree level, three"
  echo "vector-step trials sharing their fits) dominates, then the check; the hybrid's three passes (greedy, octree-only,"
  echo "delta-only) run in parallel on the two cores. GPU path on lavapipe: the \"GPU\" is the same two CPU cores running"
  echo "the kernels, and every octree level costs two synchronous submit-and-read-back round trips (fit, CPU solve, check),"
  echo "so \`fit s\` and \`check s\` are mostly lavapipe's execution plus waiting. On a real GPU the kernels themselves are"
  echo "cheap; what would move the figure is fewer round trips: keep a level's data resident, batch the three vector-step"
  echo "trials into one dispatch, and read back per-cell flags only. No real GPU was available when this table was made"
  echo "(the device rows above name the adapter that was)."
} >> BENCHMARKS.md
echo "run.sh: wrote BENCHMARKS.md and docs/bench-*.png" >&2

# Issue 8's bulk-encoding and streaming-memory figures.
bash bench/bulk.sh >> BENCHMARKS.md
