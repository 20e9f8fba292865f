#!/usr/bin/env python3
"""Regenerates docs/DESIGN.md's table against the paper: compression ratio of --mode delta, octree, hybrid and best on
chicken and dance at the paper's thresholds, every file checked by `hymesh verify`.

Usage: python3 scripts/paper_table.py [--bin target/release/hymesh] [--data ../shared/data]
Prints a Markdown table on stdout; exits non-zero if any verify fails.
"""
import argparse, json, os, subprocess, sys, tempfile

PAPER = {
    "chicken": ([2.5, 5, 7.5, 10, 15, 20], {"delta": [21, 26, 28, 30, 33, 35], "hybrid": [29, 47, 60, 77, 112, 153]}),
    "dance": ([1, 2, 3, 4, 5, 6], {"delta": [10, 15, 18, 19, 21, 23], "hybrid": [17, 28, 37, 48, 62, 72]}),
}

def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--bin", default="target/release/hymesh")
    ap.add_argument("--data", default="../shared/data")
    ap.add_argument("--device", default="cpu")
    a = ap.parse_args()
    rev = subprocess.run(["git", "rev-parse", "--short", "HEAD"], capture_output=True, text=True).stdout.strip()
    ok = True
    out = []
    with tempfile.TemporaryDirectory() as tmp:
        for name, (pcts, paper) in PAPER.items():
            src = os.path.join(a.data, name + ".pc2")
            res = {}
            for mode in ["delta", "octree", "hybrid", "best"]:
                for p in pcts:
                    hym = os.path.join(tmp, f"{name}-{mode}-{p}.hym")
                    subprocess.run([a.bin, "encode", src, "-o", hym, "--max-error-pct", str(p), "--mode", mode,
                                    "--device", a.device, "--json"], check=True, capture_output=True)
                    v = subprocess.run([a.bin, "verify", hym, "--original", src, "--json"], capture_output=True, text=True)
                    j = json.loads(v.stdout)
                    if v.returncode != 0 or not j["ok"]:
                        ok = False
                    info = json.loads(subprocess.run([a.bin, "info", hym, "--json"], capture_output=True, text=True, check=True).stdout)
                    res[(mode, p)] = (j, info)
            out.append(f"**{name}** (T = p % of the largest frame-0 extent; ratio = 12·V·F ÷ file bytes, triangle list included; "
                       f"in brackets: positions only, the paper's definition)\n")
            out.append("| p | " + " | ".join(f"{p} %" for p in pcts) + " |")
            out.append("|---|" + "---:|" * len(pcts))
            for mode in ["delta", "octree", "hybrid", "best"]:
                cells = []
                for p in pcts:
                    j, _ = res[(mode, p)]
                    cells.append(f"{j['ratio']:.1f} ({j['ratio_positions']:.1f})")
                out.append(f"| hymesh --mode {mode} | " + " | ".join(cells) + " |")
                if mode in paper:
                    out.append(f"| paper, {mode} | " + " | ".join(str(x) for x in paper[mode]) + " |")
            out.append("| hybrid: delta frames | " + " | ".join(f"{res[('hybrid', p)][1]['delta_pct']:.0f} %" for p in pcts) + " |")
            out.append("| max error ÷ T (hybrid) | " + " | ".join(f"{res[('hybrid', p)][0]['max_error_over_bound']:.3f}" for p in pcts) + " |")
            out.append("")
    out.append(f"Produced by `python3 scripts/paper_table.py` at commit {rev}; every file passed `hymesh verify`."
               if ok else "SOME FILES FAILED VERIFY")
    print("\n".join(out))
    sys.exit(0 if ok else 1)

if __name__ == "__main__":
    main()
