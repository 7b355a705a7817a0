#!/usr/bin/env python3
"""Tabulates a per-seed file of `compare.py` (GLIS_PER_SEED=FILE) by blocks of seeds.

Usage: python3 glisp/bench/blocks.py RUN.json [BASELINE.json] [--block 60]

For each block of consecutive seeds (60 by default, from the file's first seed) and pooled over
all of them, prints the cells of issue 15's "done when" that are not met (our median gap above
the reference's, or fewer of our seeds in the global basin than the reference's). With a
BASELINE (another per-seed file of our side on the same seeds, e.g. the defaults), it also
lists the problems of the spec's suite whose median gap is higher or whose basin share is lower
than the baseline's, and per problem how many seeds end with a different gap. The last lines
are the pooled row in the README's format: median gap, seeds in the global basin in brackets.
Only the standard library is used.
"""
import json
import statistics
import sys

PROBLEMS = ["camel", "branin", "hartman3", "one_d", "paper3", "levy4", "shekel4", "michalewicz5",
            "hartman6"]
PRESENT = PROBLEMS[:5]  # the spec's suite, before the multi-modal problems were added


def load(path):
    with open(path) as fh:
        return {(r["problem"], r["seed"]): r for r in json.load(fh)}


def cell(rows, key, flag):
    median = statistics.median(r[key] for r in rows)
    share = None if rows[0][flag] is None else sum(bool(r[flag]) for r in rows)
    return median, share


def main():
    args = [a for a in sys.argv[1:] if not a.startswith("--")]
    block = 60
    if "--block" in sys.argv:
        block = int(sys.argv[sys.argv.index("--block") + 1])
        args.remove(str(block))
    run = load(args[0])
    base = load(args[1]) if len(args) > 1 else None
    seeds = sorted({s for (_, s) in run})
    first, last = seeds[0], seeds[-1] + 1
    spans = [(lo, min(lo + block, last)) for lo in range(first, last, block)]
    if len(spans) > 1:
        spans.append((first, last))
    for lo, hi in spans:
        missed, worse, changed = [], [], []
        for p in PROBLEMS:
            rows = [run[(p, s)] for s in range(lo, hi) if (p, s) in run]
            if not rows:
                continue
            ours, ours_in = cell(rows, "ours", "ours_in")
            ref, ref_in = cell(rows, "ref", "ref_in")
            if ours > ref:
                missed.append(f"{p} median ({ours:.3g} vs {ref:.3g})")
            if ours_in is not None and ref_in is not None and ours_in < ref_in:
                missed.append(f"{p} share ({ours_in} vs {ref_in})")
            if base is not None:
                brows = [base[(p, r["seed"])] for r in rows]
                b, b_in = cell(brows, "ours", "ours_in")
                if p in PRESENT and (ours > b or (ours_in is not None and ours_in < b_in)):
                    share = "" if ours_in is None else f", share {ours_in} vs {b_in}"
                    worse.append(f"{p} ({ours / b:.2f}x median{share})")
                changed.append(f"{p} {sum(r['ours'] != q['ours'] for r, q in zip(rows, brows))}")
        print(f"seeds {lo}-{hi - 1}: not met: {', '.join(missed) or 'none'}")
        if base is not None:
            print(f"  worse than the baseline: {', '.join(worse) or 'none'}; "
                  f"seeds with another gap: {', '.join(changed)}")
    lo, hi = first, last
    for label, key, flag in (("ours", "ours", "ours_in"), ("reference", "ref", "ref_in")):
        out = []
        for p in PROBLEMS:
            rows = [run[(p, s)] for s in range(lo, hi) if (p, s) in run]
            if rows:
                m, n = cell(rows, key, flag)
                out.append(f"{m:.2e}" + ("" if n is None else f" ({n})"))
        print(f"| {label}, seeds {lo}-{hi - 1} | " + " | ".join(out) + " |")


if __name__ == "__main__":
    main()
