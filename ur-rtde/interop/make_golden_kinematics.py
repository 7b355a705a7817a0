"""Generates ur-rtde/tests/data/ur5e_golden.txt with the independent `ur-analytic-ik` package.

Run once (from the repository root, in a venv with `pip install ur-analytic-ik==0.1.0.post3`):
    python ur-rtde/interop/make_golden_kinematics.py

Each data line: q0..q5, the 16 entries of T = FK(q) row-major, n, then the n IK solutions of T
(6 numbers each), all printed with repr() (round-trip exact doubles).
"""
import pathlib

import numpy as np
from ur_analytic_ik import ur5e

rng = np.random.default_rng(20261213)
out = pathlib.Path(__file__).resolve().parent.parent / "tests" / "data" / "ur5e_golden.txt"
lines = [
    "# UR5e golden FK/IK vectors from ur-analytic-ik 0.1.0.post3 (ur5e module), seed 20261213",
    "# q0..q5 | T row-major (16) | n | n IK solutions x 6",
]
samples = [np.zeros(6)] + [rng.uniform(-np.pi, np.pi, 6) for _ in range(299)]
for q in samples:
    T = np.asarray(ur5e.forward_kinematics(*q))
    sols = [np.asarray(s) for s in ur5e.inverse_kinematics(T)]
    fields = [repr(float(x)) for x in q] + [repr(float(x)) for x in T.reshape(-1)]
    fields.append(str(len(sols)))
    for s in sols:
        fields += [repr(float(x)) for x in s]
    lines.append(" ".join(fields))
out.write_text("\n".join(lines) + "\n")
print(f"wrote {len(samples)} samples to {out}")
