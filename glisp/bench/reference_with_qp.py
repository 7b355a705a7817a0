#!/usr/bin/env python3
"""The authors' `glis` 2.0.2 with its L1 linear program for the RBF weights replaced by the
paper's QP (min ½λ‖β‖² + Σ c_h s_h, the same constraints and weights), solved with clarabel's
Python package: tells whether the LP/QP difference explains a gap between the two
implementations (README, "What it says").

Usage (after the venv of compare.py, plus `VENV/bin/pip install clarabel scipy`):
  VENV/bin/python glisp/bench/reference_with_qp.py SEEDS PROBLEM [LAMBDA]
Prints the quartiles of the final gap f(x*) - f* over SEEDS seeds and the share of seeds
in the global basin (compare.in_global_basin).
"""
import os
import sys

import clarabel
import numpy as np
from scipy import sparse
from glis.solvers import GLISp

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import compare  # noqa: E402  (the suite and the reference's solve() loop)

LAMBDA = float(sys.argv[3]) if len(sys.argv) > 3 else 1e-6
F_STAR = {"camel": -1.031628453489877, "branin": 0.397887357729738,
          "hartman3": -3.862782147820755, "paper3": 0.0, "levy4": 0.0,
          "shekel4": -10.536409816692046, "michalewicz5": -4.687658179087,
          "hartman6": -3.322368011415515}


def qp_weights(self, M, n, I, Ieq, ibest):
    """Drop-in for GLISp.get_rbf_weights: x = [β; s], rows as in the reference's LP."""
    sep = self.sepvalue
    m, meq = I.shape[0], Ieq.shape[0]
    nv = n + m + meq
    if m + meq == 0:  # no answers left (a leave-one-out refit): the optimum is beta = 0
        return np.zeros(n)
    rows, b = [], []
    for k in range(m):  # f(x_i) <= f(x_j) - sep + s
        i, j = I[k]
        r = np.zeros(nv); r[:n] = M[i, :n] - M[j, :n]; r[n + k] = -1.0
        rows.append(r); b.append(-sep)
    for k in range(meq):  # |f(x_i) - f(x_j)| <= sep + s
        i, j = Ieq[k]
        r = np.zeros(nv); r[:n] = M[i, :n] - M[j, :n]; r[n + m + k] = -1.0
        r2 = -r.copy(); r2[n + m + k] = -1.0
        rows += [r, r2]; b += [sep, sep]
    for k in range(m + meq):  # s >= 0
        r = np.zeros(nv); r[n + k] = -1.0
        rows.append(r); b.append(0.0)
    q = np.zeros(nv); q[n:] = 1.0
    if I.size > 0:
        q[n + np.where(np.any(I == ibest, axis=1))[0]] = 10.0
    if Ieq.size > 0:
        q[n + m + np.where(np.any(Ieq == ibest, axis=1))[0]] = 10.0
    P = sparse.triu(sparse.diags(np.r_[LAMBDA * np.ones(n), np.zeros(m + meq)])).tocsc()
    settings = clarabel.DefaultSettings()
    settings.verbose = False
    sol = clarabel.DefaultSolver(P, q, sparse.csc_matrix(np.array(rows)), np.array(b),
                                 [clarabel.NonnegativeConeT(len(b))], settings).solve()
    return np.array(sol.x[:n])


def main():
    seeds, name = int(sys.argv[1]), sys.argv[2]
    GLISp.get_rbf_weights = qp_weights
    for pname, f, lb, ub, budget, initial in compare.PROBLEMS:
        if pname != name:
            continue
        f_star = F_STAR.get(name)
        if f_star is None:  # the 1-D function: dense grid
            f_star = min(compare.one_d([x]) for x in np.linspace(-3, 3, 60001))
        runs = [compare.reference_run(f, lb, ub, budget, initial, s) for s in range(seeds)]
        gaps = [r[0] - f_star for r in runs]
        basin = [compare.in_global_basin(name, f, r[1]) for r in runs]
        print(name, "reference with the QP, lambda", LAMBDA,
              "gap q25/median/q75", np.percentile(gaps, [25, 50, 75]),
              "in the global basin", "n/a" if basin[0] is None else f"{sum(basin)}/{seeds}")


if __name__ == "__main__":
    main()
