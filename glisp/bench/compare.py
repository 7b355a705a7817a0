#!/usr/bin/env python3
"""Side-by-side comparison of our `glis` crate with the authors' `glis` 2.0.2 (PyPI).

Runs, in one go, the spec's suite (camel six-hump, Branin, Hartman-3, the 1-D function, a
smooth 3-D function on the paper's box) with synthetic preferences over SEEDS seeds for
both implementations, and prints per problem the median and quartiles of the final gap
f(x*) - f* and the median time per active iteration and per recalibration iteration, with
ratios (reference / ours).

Usage (from the workspace root, after
  python3 -m venv VENV && VENV/bin/pip install glis==2.0.2 pyswarm==0.6 pyDOE==0.3.8):
  VENV/bin/python glisp/bench/compare.py [SEEDS] [PROBLEM]
It builds `cargo build --release -p glis --example glis_compare` itself and runs it (one
process per seed, interleaved with the reference's run of the same seed).
"""
import contextlib
import io
import json
import math
import os
import subprocess
import sys
import time
import warnings

import numpy as np
from glis.solvers import GLISp

warnings.filterwarnings("ignore")


def camel(x):
    a, b = x[0], x[1]
    return (4 - 2.1 * a * a + a ** 4 / 3) * a * a + a * b + (-4 + 4 * b * b) * b * b


def branin(x):
    a, b = x[0], x[1]
    bb, c, r, s, t = 5.1 / (4 * math.pi ** 2), 5 / math.pi, 6.0, 10.0, 1 / (8 * math.pi)
    return (b - bb * a * a + c * a - r) ** 2 + s * (1 - t) * math.cos(a) + s


HA = np.array([[3.0, 10, 30], [0.1, 10, 35], [3.0, 10, 30], [0.1, 10, 35]])
HP = np.array([[0.3689, 0.1170, 0.2673], [0.4699, 0.4387, 0.7470],
               [0.1091, 0.8732, 0.5547], [0.0381, 0.5743, 0.8828]])
HC = np.array([1.0, 1.2, 3.0, 3.2])


def hartman3(x):
    x = np.asarray(x, dtype=float)
    return float(-np.sum(HC * np.exp(-np.sum(HA * (x - HP) ** 2, axis=1))))


def one_d(x):
    x = float(np.asarray(x).reshape(-1)[0])
    return (1 + x * math.sin(2 * x) * math.cos(3 * x) / (1 + x * x)) ** 2 + x * x / 12 + x / 10


def paper3(t):
    u = (t[0] - 0.045) / 0.04
    v = (t[1] - 0.55) / 0.2
    w = (t[2] - 1.15) / 0.25
    return u * u + v * v + w * w + 0.5 * u * v - 0.3 * v * w


PROBLEMS = [
    ("camel", camel, [-2.0, -1.0], [2.0, 1.0], 40, 10),
    ("branin", branin, [-5.0, 0.0], [10.0, 15.0], 40, 10),
    ("hartman3", hartman3, [0.0] * 3, [1.0] * 3, 50, 15),
    ("one_d", one_d, [-3.0], [3.0], 25, 10),
    ("paper3", paper3, [0.02, 0.3, 1.0], [0.1, 0.7, 1.5], 15, 6),
]


def reference_run(f, lb, ub, budget, initial, seed):
    """glis 2.0.2 as solve() runs it, with each update timed."""
    np.random.seed(seed)

    def pref(a, b):
        fa, fb = f(a), f(b)
        return -1 if fa < fb - 1e-4 else (1 if fa > fb + 1e-4 else 0)

    prob = GLISp(bounds=(np.array(lb), np.array(ub)), n_initial_random=initial, display=0)
    prob.expected_max_evals = budget
    xbest, x = prob.initialize()
    prob.UnknownFeasible.append(True)
    prob.UnknownSatisfactory.append(True)
    active, recal = [], []
    for _ in range(budget - 1):
        p = pref(x, xbest)
        n = prob.iter
        will_recal = prob.RBFcalibrate and (n + 1) in list(prob.RBFcalibrationSteps)
        t0 = time.perf_counter()
        with contextlib.redirect_stdout(io.StringIO()):
            x = prob.update(p, True, True)
        dt = time.perf_counter() - t0
        if n >= prob.n_initial_random - 1 and prob.iter < budget:
            (recal if will_recal else active).append(dt)
        xbest = prob.xbest
    return f(xbest), active, recal


def quartiles(v):
    return np.percentile(v, [25, 50, 75])


def our_run(binary, name, seed):
    out = subprocess.run([binary, "1", name, str(seed)], check=True, capture_output=True, text=True).stdout
    return json.loads(out.splitlines()[0])


def main():
    seeds = int(sys.argv[1]) if len(sys.argv) > 1 else 20
    only = sys.argv[2] if len(sys.argv) > 2 else None
    root = os.path.abspath(os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", ".."))
    subprocess.run(["cargo", "build", "--quiet", "--release", "-p", "glis", "--example", "glis_compare"],
                   cwd=root, check=True)
    target = os.environ.get("CARGO_TARGET_DIR", os.path.join(root, "target"))
    binary = os.path.join(target, "release", "examples", "glis_compare")
    # numba JIT warm-up, so that compilation time is not charged to the first problem
    reference_run(paper3, [0.02, 0.3, 1.0], [0.1, 0.7, 1.5], 8, 4, 0)
    rows = []
    for name, f, lb, ub, budget, initial in PROBLEMS:
        if only and name != only:
            continue
        ref_gap, ref_act, ref_rec, our_gap, our_act, our_rec = [], [], [], [], [], []
        # Interleaved per seed, so that both see the same machine load.
        for seed in range(seeds):
            ours = our_run(binary, name, seed)
            fb, a, r = reference_run(f, lb, ub, budget, initial, seed)
            ref_gap.append(fb - ours["f_star"])
            ref_act += a
            ref_rec += r
            our_gap.append(ours["gap"])
            our_act += ours["active_s"]
            our_rec += ours["recal_s"]
        rows.append((name, budget, initial, quartiles(our_gap), quartiles(ref_gap),
                     np.median(our_act), np.median(ref_act), np.median(our_rec), np.median(ref_rec)))
    print(f"seeds: {seeds}; gap = f(x*) - f* after N samples (quartiles 25/50/75 %); "
          "times: median wall-clock per ask+tell (ours) / per update() (reference), "
          "active = non-recalibrating active iteration")
    print("| problem | N/N̄ | ours gap q25 / median / q75 | reference gap q25 / median / q75 "
          "| active iter ours | ref | ref/ours | recal iter ours | ref | ref/ours |")
    print("|---|---|---|---|---|---|---|---|---|---|")
    for (name, n, nb, og, rg, oa, ra, orc, rrc) in rows:
        print(f"| {name} | {n}/{nb} | {og[0]:.2e} / **{og[1]:.2e}** / {og[2]:.2e} "
              f"| {rg[0]:.2e} / **{rg[1]:.2e}** / {rg[2]:.2e} "
              f"| {oa * 1e3:.3f} ms | {ra * 1e3:.2f} ms | {ra / oa:.0f}x "
              f"| {orc * 1e3:.2f} ms | {rrc * 1e3:.0f} ms | {rrc / orc:.0f}x |")


if __name__ == "__main__":
    main()
