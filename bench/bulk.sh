#!/usr/bin/env bash
# Bulk-encoding figures (issue 8), appended to BENCHMARKS.md by bench/run.sh: every sequence of
# ../shared/data in one batch run against the sum of single-sequence runs, and the peak memory of a
# long generated sequence streamed through the encoder and decoder.
set -euo pipefail
cd "$(dirname "$0")/.."
cargo build --release --bin hymesh --example stream_long >&2
BIN=target/release/hymesh
INPUTS=(../shared/data/chicken.pc2 ../shared/data/dance.pc2 ../shared/data/cesium-man.pc2 ../shared/data/rigged-simple.pc2 ../shared/data/fox-walk)
OUT=$(mktemp -d)
now() { date +%s.%N; }
t0=$(now)
"$BIN" encode "${INPUTS[@]}" -o "$OUT/batch/" --max-error-pct 0.5 --device cpu --force > /dev/null
t1=$(now)
for i in "${INPUTS[@]}"; do
  "$BIN" encode "$i" -o "$OUT/single.hym" --max-error-pct 0.5 --device cpu 2> /dev/null
done
t2=$(now)
same=yes
for i in "${INPUTS[@]}"; do
  n=$(basename "${i%.pc2}")
  "$BIN" encode "$i" -o "$OUT/one.hym" --max-error-pct 0.5 --device cpu 2> /dev/null
  cmp -s "$OUT/one.hym" "$OUT/batch/$n.hym" || same=no
done
rm -rf "$OUT"
echo
echo "## Bulk encoding"
echo
echo "Command: \`bash bench/bulk.sh\` (part of \`bash bench/run.sh\`), commit $(git rev-parse --short HEAD), $(nproc) cores."
echo
echo "| what | wall time |"
echo "|---|---:|"
printf "| all of ../shared/data/ (5 sequences) in one batch: \`hymesh encode IN... -o DIR/ --max-error-pct 0.5\` | %.2f s |\n" "$(python3 -c "print($t1 - $t0)")"
printf "| the same 5 encodes one after another | %.2f s |\n" "$(python3 -c "print($t2 - $t1)")"
echo
echo "Batch outputs byte-identical to single encodes: $same."
echo "(A single encode already runs its candidate coders, trials and key-frame intervals on every core, so on a"
echo "2-core machine a batch gains little over the same encodes one after another; it pays with more cores than one"
echo "encode can use, and for many small inputs.)"
echo
echo "Streaming a long generated sequence (\`cargo run --release --example stream_long -- 20000 1000 100\`: a deforming tube, frames"
echo "generated one at a time, \`StreamEncoder\` into a file, then \`Decoder::decode_frame\` frame by frame):"
echo
target/release/examples/stream_long 20000 1000 100
