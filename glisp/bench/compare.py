#!/usr/bin/env python3
"""Side-by-side comparison of our `glis` crate with the authors' `glis` 2.0.2 (PyPI).

Runs, in one go, the spec's suite (camel six-hump, Branin, Hartman-3, the 1-D function, a
smooth 3-D function on the paper's box) and four multi-modal problems of 4-6 dimensions
(Levy-4, Shekel-4 with m = 10, Michalewicz-5 with m = 10, Hartman-6) with synthetic
preferences over SEEDS seeds for both implementations, and prints per problem the median and
quartiles of the final gap f(x*) - f*, the share of seeds whose x* is in the global basin
(see in_global_basin) and the median time per active iteration and per recalibration iteration, with
ratios (reference / ours).

Usage (from the workspace root, after
  python3 -m venv .venv && .venv/bin/pip install glis==2.0.2 pyswarm==0.6 pyDOE==0.3.8):
  .venv/bin/python glisp/bench/compare.py [SEEDS [PROBLEM[,PROBLEM…]|all [FIRST_SEED]]] [--ours-only]
(default 30 seeds from 0, every problem). With GLIS_REFERENCE_CACHE=FILE the reference's final
points (and, since 2026-12-15, its times) are written to FILE, and `--ours-only` reads them from
there instead of running the reference (for tuning: the reference is deterministic for a seed); GLIS_PER_SEED=FILE writes
every seed's gaps, and GLIS_TAILS=1 prints a second table of our active iterations' median, 90th
percentile and maximum. It builds `cargo build --release -p glis --example glis_compare` itself and runs it (one
process per seed, interleaved with the reference's run of the same seed).
"""
import atexit
import contextlib
import io
import json
import math
import os
import shutil
import subprocess
import sys
import tempfile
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


def levy_terms(x):
    """Levy's separable 1-D terms g_i(x_i) (d = len(x)), with f = sum of them."""
    x = np.asarray(x, dtype=float)
    w = 1 + (x - 1) / 4
    g = (w - 1) ** 2 * (1 + 10 * np.sin(np.pi * w + 1) ** 2)
    g[-1] = (w[-1] - 1) ** 2 * (1 + np.sin(2 * np.pi * w[-1]) ** 2)
    g[0] += np.sin(np.pi * w[0]) ** 2
    return g


def levy(x):
    return float(np.sum(levy_terms(x)))


SA = np.array([[4, 4, 4, 4], [1, 1, 1, 1], [8, 8, 8, 8], [6, 6, 6, 6], [3, 7, 3, 7],
               [2, 9, 2, 9], [5, 5, 3, 3], [8, 1, 8, 1], [6, 2, 6, 2], [7, 3.6, 7, 3.6]], dtype=float)
SC = np.array([0.1, 0.2, 0.2, 0.4, 0.4, 0.6, 0.3, 0.7, 0.5, 0.5])


def shekel(x):
    x = np.asarray(x, dtype=float)
    return float(-np.sum(1 / (np.sum((x - SA) ** 2, axis=1) + SC)))


def michalewicz(x):
    x = np.asarray(x, dtype=float)
    i = np.arange(1, len(x) + 1)
    return float(-np.sum(np.sin(x) * np.sin(i * x * x / np.pi) ** 20))


H6A = np.array([[10, 3, 17, 3.5, 1.7, 8], [0.05, 10, 17, 0.1, 8, 14],
                [3, 3.5, 1.7, 10, 17, 8], [17, 8, 0.05, 10, 0.1, 14]])
H6P = np.array([[0.1312, 0.1696, 0.5569, 0.0124, 0.8283, 0.5886],
                [0.2329, 0.4135, 0.8307, 0.3736, 0.1004, 0.9991],
                [0.2348, 0.1451, 0.3522, 0.2883, 0.3047, 0.6650],
                [0.4047, 0.8828, 0.8732, 0.5743, 0.1091, 0.0381]])


def hartman6(x):
    x = np.asarray(x, dtype=float)
    return float(-np.sum(HC * np.exp(-np.sum(H6A * (x - H6P) ** 2, axis=1))))


# "In the global basin" (README, "Benchmark"). Non-separable problems: f(x*) < f2, the
# second-lowest local minimum value in the box (L-BFGS-B from every centre of the function and
# 1000-3000 uniform starts, scipy 1.17): each connected component of {f < f2} contains a
# global minimiser, so x* is in a global minimiser's basin. Separable problems: every
# coordinate lies in the global basin of its own 1-D term (between the two local maxima of the
# term that enclose its minimiser).
SECOND_MINIMUM = {"camel": -0.265415, "hartman3": -3.682271, "one_d": 0.468895,
                  "shekel4": -5.175647, "hartman6": -3.203162}


def levy_basins(d, lb=-10.0, ub=10.0):
    """(low, high) per coordinate: the local maxima of g_i around its minimiser x_i = 1,
    on a grid of step 2e-5."""
    xs = np.linspace(lb, ub, 1_000_001)
    out = []
    for i in range(d):
        w = 1 + (xs - 1) / 4
        if i == d - 1:
            g = (w - 1) ** 2 * (1 + np.sin(2 * np.pi * w) ** 2)
        else:
            g = (w - 1) ** 2 * (1 + 10 * np.sin(np.pi * w + 1) ** 2)
        if i == 0:
            g = g + np.sin(np.pi * w) ** 2
        k = int(np.argmin(g))
        lo, hi = k, k
        while lo > 0 and g[lo - 1] >= g[lo]:
            lo -= 1
        while hi < xs.size - 1 and g[hi + 1] >= g[hi]:
            hi += 1
        out.append((xs[lo], xs[hi]))
    return out


def michalewicz_basins(d):
    """(low, high) per coordinate: the zeros pi*sqrt(k/i) of sin(i x^2/pi) around the term's
    minimiser (the term -sin(x) sin^20(i x^2/pi) is <= 0 and 0 exactly there)."""
    xs = np.linspace(0, np.pi, 2_000_001)
    out = []
    for i in range(1, d + 1):
        k = int(np.floor(i * xs[np.argmin(-np.sin(xs) * np.sin(i * xs * xs / np.pi) ** 20)] ** 2
                         / np.pi ** 2))
        out.append((np.pi * math.sqrt(k / i), np.pi * math.sqrt((k + 1) / i)))
    return out


COORDINATE_BASINS = {"levy4": levy_basins(4), "michalewicz5": michalewicz_basins(5)}


def in_global_basin(name, f, x):
    """True / False, or None where every local minimum is global (Branin) or f is convex."""
    if name in COORDINATE_BASINS:
        return bool(all(lo < xi < hi for xi, (lo, hi) in zip(x, COORDINATE_BASINS[name])))
    if name in SECOND_MINIMUM:
        return bool(f(x) < SECOND_MINIMUM[name])
    return None


PROBLEMS = [
    ("camel", camel, [-2.0, -1.0], [2.0, 1.0], 40, 10),
    ("branin", branin, [-5.0, 0.0], [10.0, 15.0], 40, 10),
    ("hartman3", hartman3, [0.0] * 3, [1.0] * 3, 50, 15),
    ("one_d", one_d, [-3.0], [3.0], 25, 10),
    ("paper3", paper3, [0.02, 0.3, 1.0], [0.1, 0.7, 1.5], 15, 6),
    # multi-modal, 4-6 dimensions, N = 10-15 d (issue 15)
    ("levy4", levy, [-10.0] * 4, [10.0] * 4, 60, 15),
    ("shekel4", shekel, [0.0] * 4, [10.0] * 4, 60, 15),
    ("michalewicz5", michalewicz, [0.0] * 5, [math.pi] * 5, 60, 15),
    ("hartman6", hartman6, [0.0] * 6, [1.0] * 6, 60, 15),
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
    return f(xbest), np.asarray(xbest, dtype=float).reshape(-1), active, recal


def quartiles(v):
    return np.percentile(v, [25, 50, 75])


def our_run(binary, name, seed):
    out = subprocess.run([binary, "1", name, str(seed)], check=True, capture_output=True, text=True).stdout
    return json.loads(out.splitlines()[0])


def share(flags):
    return "n/a" if any(v is None for v in flags) else f"{sum(flags)}/{len(flags)}"


def main():
    args = [a for a in sys.argv[1:] if not a.startswith("--")]
    # tuning runs: the reference's results from GLIS_REFERENCE_CACHE (blank where absent)
    ours_only = "--ours-only" in sys.argv
    seeds = int(args[0]) if args else 30
    only = args[1].split(",") if len(args) > 1 and args[1] != "all" else None
    first = int(args[2]) if len(args) > 2 else 0
    root = os.path.abspath(os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", ".."))
    cache_path = os.environ.get("GLIS_REFERENCE_CACHE")
    cache = {}
    if cache_path and os.path.exists(cache_path):
        with open(cache_path) as fh:
            cache = json.load(fh)
    subprocess.run(["cargo", "build", "--quiet", "--release", "-p", "glis", "--example", "glis_compare"],
                   cwd=root, check=True)
    target = os.environ.get("CARGO_TARGET_DIR", os.path.join(root, "target"))
    # A private copy, so that a rebuild while this runs cannot change the program half-way.
    private = tempfile.mkdtemp(prefix="glis_compare.")
    atexit.register(shutil.rmtree, private, ignore_errors=True)
    binary = os.path.join(private, "glis_compare")
    shutil.copy2(os.path.join(target, "release", "examples", "glis_compare"), binary)
    if not ours_only:
        # numba JIT warm-up, so that compilation time is not charged to the first problem
        reference_run(paper3, [0.02, 0.3, 1.0], [0.1, 0.7, 1.5], 8, 4, 0)
    rows, per_seed = [], []
    for name, f, lb, ub, budget, initial in PROBLEMS:
        if only and name not in only:
            continue
        r = {k: [] for k in ("ref_gap", "ref_act", "ref_rec", "ref_in", "our_gap", "our_act", "our_rec",
                             "our_in")}
        # Interleaved per seed, so that both see the same machine load.
        for seed in range(first, first + seeds):
            ours = our_run(binary, name, seed)
            key = f"{name}/{seed}"
            if ours_only and key not in cache:
                fb, xb, a, rc = math.nan, None, [], []
            elif ours_only:
                c = cache[key]
                fb, xb, a, rc = c["f"], np.array(c["x"]), c.get("active_s", []), c.get("recal_s", [])
            else:
                fb, xb, a, rc = reference_run(f, lb, ub, budget, initial, seed)
                cache[key] = {"f": float(fb), "x": xb.tolist(), "active_s": a, "recal_s": rc}
            r["ref_gap"].append(fb - ours["f_star"])
            r["ref_act"] += a
            r["ref_rec"] += rc
            r["ref_in"].append(None if xb is None else in_global_basin(name, f, xb))
            r["our_gap"].append(ours["gap"])
            r["our_act"] += ours["active_s"]
            r["our_rec"] += ours["recal_s"]
            r["our_in"].append(in_global_basin(name, f, ours["best"]))
            per_seed.append({"problem": name, "seed": seed, "ours": ours["gap"], "ref": fb - ours["f_star"],
                             "ours_in": r["our_in"][-1], "ref_in": r["ref_in"][-1]})
        rows.append((name, budget, initial, r))
    if cache_path and not ours_only:
        with open(cache_path, "w") as fh:
            json.dump(cache, fh)
    if os.environ.get("GLIS_PER_SEED"):
        with open(os.environ["GLIS_PER_SEED"], "w") as fh:
            json.dump(per_seed, fh)
    print(f"seeds: {first}..{first + seeds - 1}; gap = f(x*) - f* after N samples (quartiles 25/50/75 %); "
          "in basin = seeds whose x* is in the global basin; "
          "times: median wall-clock per ask+tell (ours) / per update() (reference), "
          "active = non-recalibrating active iteration; load average "
          f"{' '.join(f'{v:.1f}' for v in os.getloadavg())} at the end")
    print("| problem | N/N̄ | ours gap q25 / median / q75 | reference gap q25 / median / q75 | in basin ours | ref "
          "| active iter ours | ref | ref/ours | recal iter ours | ref | ref/ours |")
    print("|---|---|---|---|---|---|---|---|---|---|---|---|")
    for (name, n, nb, r) in rows:
        og, rg = quartiles(r["our_gap"]), quartiles(r["ref_gap"])
        oa, orc = np.median(r["our_act"]), np.median(r["our_rec"])
        if not r["ref_act"]:
            times = f"| {oa * 1e3:.3f} ms | — | — | {orc * 1e3:.2f} ms | — | — |"
        else:
            ra, rrc = np.median(r["ref_act"]), np.median(r["ref_rec"])
            times = (f"| {oa * 1e3:.3f} ms | {ra * 1e3:.2f} ms | {ra / oa:.0f}x "
                     f"| {orc * 1e3:.2f} ms | {rrc * 1e3:.0f} ms | {rrc / orc:.0f}x |")
        print(f"| {name} | {n}/{nb} | {og[0]:.2e} / **{og[1]:.2e}** / {og[2]:.2e} "
              f"| {rg[0]:.2e} / **{rg[1]:.2e}** / {rg[2]:.2e} | {share(r['our_in'])} | {share(r['ref_in'])} "
              + times)
    if os.environ.get("GLIS_TAILS"):
        # The tail of our active iterations (every seed's pooled): median, 90th percentile
        # and maximum.
        print()
        print("| problem | active iter ours median | p90 | max |")
        print("|---|---|---|---|")
        for (name, _, _, r) in rows:
            a = np.asarray(r["our_act"]) * 1e3
            print(f"| {name} | {np.median(a):.3f} ms | {np.percentile(a, 90):.3f} ms | {a.max():.3f} ms |")


if __name__ == "__main__":
    main()
