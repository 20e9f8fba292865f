#!/usr/bin/env bash
# Measures one experiment against the code it applies to: builds `hymesh` and the `decode_speed`
# example as they are and with PATCH applied, encodes each sequence at the threshold with both
# encoders, and decodes each build's file in fresh processes under `setarch -R`, in turns.
#
#   bash experiments/measure.sh experiments/NAME.patch [PCT [RUNS [TURNS [SEQUENCE...]]]]
#
# Defaults: 0.05 %, `--runs 1500`, 3 turns, fox-walk. Prints each file's size and, each turn, the
# whole stream's rate and the `decode_speed --split` line (with OPEN=1 in the environment instead:
# `decode_speed --open-only`, the best time to open the stream); then each build's best over the
# turns (the highest rate, the lowest times). Needs a clean `src/` (the patch is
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
    done | tee "$work/turns.txt"
    # The best of the turns, per build: on a shared machine whole turns can fall in a slow spell, and
    # the best is what the bench keeps.
    for b in base exp; do
        if [ "${OPEN:-0}" = 1 ]; then
            grep " $b: opened" "$work/turns.txt" | awk -v n="$name" -v b="$b" '{t=$7+0; if (!m || t < m) m=t} END {printf "%s best %s: opened in %.2f us\n", n, b, m}'
        else
            # `NAME turn T BUILD: whole stream W M/s; opening O ms; key frames (K) S ms, NS ns a
            # vertex; inter frames (I) S ms, NS ns a vertex-frame`.
            grep " $b: whole" "$work/turns.txt" | awk -v n="$name" -v b="$b" '{
                w=$7+0; o=$10+0; k=$17+0; f=$26+0
                if (w > bw) bw=w; if (!bo || o < bo) bo=o; if (!bk || k < bk) bk=k; if (!bf || f < bf) bf=f
            } END {printf "%s best %s: whole stream %.2f M/s; opening %.3f ms; key frames %.1f ns a vertex; inter frames %.1f ns a vertex-frame\n", n, b, bw, bo, bk, bf}'
        fi
    done
done
rm -rf "$work"
