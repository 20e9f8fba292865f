#!/usr/bin/env bash
# Measures one experiment against the code it applies to: builds `hymesh` and the `decode_speed`
# example as they are and with PATCH applied, encodes each sequence at the threshold with both
# encoders, and decodes each build's file in fresh processes under `setarch -R`, in turns.
#
#   bash experiments/measure.sh experiments/NAME.patch [PCT [RUNS [TURNS [SEQUENCE...]]]]
#
# Defaults: 0.05 %, `--runs 1500`, 3 turns, fox-walk. Prints each file's size and, each turn, the
# whole stream's rate and the `decode_speed --split` line (with OPEN=1 in the environment instead:
# `decode_speed --open-only`, the best time to open the stream). Needs a clean `src/` (the patch is
# applied and taken back out).
set -euo pipefail
cd "$(git rev-parse --show-toplevel)"
patch=$1
pct=${2:-0.05}
runs=${3:-1500}
turns=${4:-3}
shift $(($# < 4 ? $# : 4))
seqs=("$@")
[ ${#seqs[@]} -gt 0 ] || seqs=(../shared/data/fox-walk)
git diff --quiet -- src || { echo "src/ has changes: commit or stash them first" >&2; exit 2; }
git apply --check "$patch"
work=$(mktemp -d)
build() {
    cargo build --release -q --bin hymesh --example decode_speed
    mkdir -p "$work/$1"
    cp target/release/hymesh target/release/examples/decode_speed "$work/$1/"
}
build base
git apply "$patch"
trap 'git apply -R "'"$patch"'"' EXIT
build exp
git apply -R "$patch"
trap - EXIT
for s in "${seqs[@]}"; do
    name=$(basename "$s" .pc2)
    for b in base exp; do
        "$work/$b/hymesh" encode "$s" --max-error-pct "$pct" --device cpu -o "$work/$b/$name.hym" > /dev/null 2>&1
        echo "$name $pct % $b: $(stat -c %s "$work/$b/$name.hym") bytes"
    done
    for t in $(seq "$turns"); do
        for b in base exp; do
            if [ "${OPEN:-0}" = 1 ]; then
                line=$(setarch -R "$work/$b/decode_speed" --runs "$runs" --open-only "$work/$b/$name.hym")
                echo "$name turn $t $b: ${line#*: }"
            else
                out=$(setarch -R "$work/$b/decode_speed" --runs "$runs" --split "$work/$b/$name.hym")
                whole=$(grep -o 'with opening the stream [0-9.]* M/s' <<< "$out")
                echo "$name turn $t $b: whole stream ${whole#with opening the stream }; $(grep -o 'opening [0-9.]* ms; key.*' <<< "$out")"
            fi
        done
    done
done
rm -rf "$work"
