#!/usr/bin/env python3
"""Plots for BENCHMARKS.md from bench/out/results.json (written by hymesh-bench):
docs/bench-rd-NAME.png (rate-distortion of every system) and docs/bench-frames-NAME.png (the paper's
Fig. 6-8: frame-wise compression ratio of the octree and the delta coder, from hymesh's hybrid encode)."""

import json
import sys
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

STYLE = {
    "hymesh hybrid": dict(color="C3", marker="o", lw=2.2),
    "hymesh octree": dict(color="C1", marker="s", ls="--"),
    "hymesh delta": dict(color="C5", marker="^", ls="--"),
    "grid+delta+zstd": dict(color="C0", marker="v"),
    "grid+delta+meshopt+zstd": dict(color="C2", marker="D"),
    "Draco (connectivity every frame)": dict(color="C7", marker="x"),
    "Draco (connectivity once)": dict(color="C4", marker="+"),
}


def main() -> None:
    results = Path(sys.argv[1] if len(sys.argv) > 1 else "bench/out/results.json")
    docs = Path(sys.argv[2] if len(sys.argv) > 2 else "docs")
    docs.mkdir(parents=True, exist_ok=True)
    res = json.loads(results.read_text())
    meta = res["meta"]
    foot = f"{meta['command']} @ {meta['commit'].split()[0]}"
    for seq in res["sequences"]:
        name = seq["name"]
        rows = [r for r in res["rows"] if r["sequence"] == name]
        systems = list(dict.fromkeys(r["system"] for r in rows))
        fig, (a, b) = plt.subplots(1, 2, figsize=(13, 5.2))
        for s in systems:
            rs = sorted((r for r in rows if r["system"] == s), key=lambda r: r["pct"])
            st = STYLE.get(s, {})
            a.plot([r["pct"] for r in rs], [r["bpvf"] for r in rs], label=s, **st)
            b.plot([r["bpvf"] for r in rs], [r["kg"] for r in rs], label=s, **st)
            bad = [r for r in rs if r["violation"]]
            if bad:
                a.scatter([r["pct"] for r in bad], [r["bpvf"] for r in bad], s=160, facecolors="none", edgecolors="red", zorder=5)
        a.set(xscale="log", yscale="log", xlabel="guaranteed max error T (% of largest frame-0 extent)",
              ylabel="bits per vertex per frame (all bytes)", title=f"{name}: rate at a guaranteed max error")
        b.set(xscale="log", yscale="log", xlabel="bits per vertex per frame", ylabel="Karni-Gotsman error (measured)",
              title=f"{name}: measured distortion vs rate")
        for ax in (a, b):
            ax.grid(True, which="both", alpha=0.3)
        a.legend(fontsize=8)
        fig.text(0.99, 0.01, foot, ha="right", fontsize=7, color="gray")
        fig.tight_layout()
        fig.savefig(docs / f"bench-rd-{name}.png", dpi=110)
        plt.close(fig)

        series = [s for s in res["frame_series"] if s["sequence"] == name]
        if not series:
            continue
        want = seq["framewise_pct"]
        fs = next((s for s in series if s["pct"] == want), series[0])
        v = fs["vertex_count"]
        frames = [i for i, k in enumerate(fs["kind"]) if k != "key"]
        oct_ = [(i, 12 * v / fs["octree_bytes"][i]) for i in frames if fs["octree_bytes"][i]]
        dlt = [(i, 12 * v / fs["delta_bytes"][i]) for i in frames if fs["delta_bytes"][i]]
        better = sum(1 for i in frames if fs["delta_bytes"][i] is not None and fs["octree_bytes"][i] is not None
                     and fs["delta_bytes"][i] < fs["octree_bytes"][i])
        fig, ax = plt.subplots(figsize=(11, 4.5))
        ax.plot([x for x, _ in oct_], [y for _, y in oct_], color="C1", lw=1.2, label="octree coder")
        ax.plot([x for x, _ in dlt], [y for _, y in dlt], color="C5", lw=1.2, label="delta coder")
        ax.set(xlabel="frame", ylabel="frame compression ratio (12 V / payload bytes)", yscale="log",
               title=f"{name}: frame-wise octree vs delta at T = {fs['pct']} % "
                     f"(delta smaller on {100 * better / max(1, len(frames)):.0f} % of inter frames)")
        ax.grid(True, which="both", alpha=0.3)
        ax.legend()
        fig.text(0.99, 0.01, foot, ha="right", fontsize=7, color="gray")
        fig.tight_layout()
        fig.savefig(docs / f"bench-frames-{name}.png", dpi=110)
        plt.close(fig)
    print(f"plot.py: wrote plots for {len(res['sequences'])} sequences in {docs}/")


if __name__ == "__main__":
    main()
