#!/usr/bin/env python3
"""Side-by-side comparison of dmps with movement_primitives (PyPI) on one demonstration.

Runs, in one session on the same machine: movement_primitives' CartesianDMP (learning, one
step, reproduction RMSE with 50 kernels) and `cargo run --release -p dmps --example
compare_timing` (the same measures), then prints a markdown table with the ratios.

Set up (a venv outside the repository):
    python3 -m venv VENV && VENV/bin/pip install movement_primitives==0.9.1 numpy scipy pytransform3d
Run from the workspace root:
    VENV/bin/python dmp/bench/compare_movement_primitives.py [DEMO.csv]
(default DEMO.csv: the workspace's cli/data/c_shape_demo.csv).
"""
import json
import os
import subprocess
import sys
import time

import numpy as np
from movement_primitives.dmp import CartesianDMP
import movement_primitives

HERE = os.path.dirname(os.path.abspath(__file__))
WORKSPACE = os.path.abspath(os.path.join(HERE, "..", ".."))


def quat_dist(a_wxyz, b_wxyz):
    """Ude's distance 2·‖log(a ⊗ b*)‖ with the shortest arc, row by row (rad)."""
    dot = np.abs(np.sum(a_wxyz * b_wxyz, axis=1)).clip(0.0, 1.0)
    return 2.0 * np.arccos(dot)


def median_time(fn, repeats):
    times = []
    out = None
    for _ in range(repeats):
        t0 = time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - t0)
    return float(np.median(times)), out


def measure_mp(path):
    data = np.loadtxt(path, delimiter=",", skiprows=1)
    t, p, q_xyzw = data[:, 0], data[:, 1:4], data[:, 4:8]
    q_wxyz = np.column_stack([q_xyzw[:, 3], q_xyzw[:, :3]])
    dt = float(t[1] - t[0])
    duration = float(t[-1] - t[0])
    y = np.column_stack([p, q_wxyz])

    def learn():
        dmp = CartesianDMP(execution_time=duration, dt=dt, n_weights_per_dim=50, int_dt=0.001)
        dmp.imitate(t - t[0], y)
        return dmp

    learn_s, dmp = median_time(learn, 3)
    _, y_run = dmp.open_loop()
    n = min(len(y_run), len(y))
    pos_rmse = float(np.sqrt(np.mean(np.sum((y_run[:n, :3] - p[:n]) ** 2, axis=1))))
    ori_rmse = float(np.sqrt(np.mean(quat_dist(y_run[:n, 3:], q_wxyz[:n]) ** 2)))
    # the same against the demo shifted by one sample (movement_primitives leads by one step)
    pos_shift = float(np.sqrt(np.mean(np.sum((y_run[: n - 1, :3] - p[1:n]) ** 2, axis=1))))

    steps = 1000
    dmp.reset()
    y_cur, yd_cur = y[0].copy(), np.zeros(6)
    t0 = time.perf_counter()
    for _ in range(steps):
        y_cur, yd_cur = dmp.step(y_cur, yd_cur)
    step_s = (time.perf_counter() - t0) / steps
    return {
        "version": movement_primitives.__version__,
        "learn_s": learn_s,
        "step_s": step_s,
        "position_rmse_m": pos_rmse,
        "position_rmse_shifted_m": pos_shift,
        "orientation_rmse_rad": ori_rmse,
    }


def measure_dmps(path):
    cmd = ["cargo", "run", "--quiet", "--release", "-p", "dmps", "--example", "compare_timing", "--", path]
    out = subprocess.run(cmd, cwd=WORKSPACE, check=True, capture_output=True, text=True).stdout
    return json.loads(out)


def main():
    path = sys.argv[1] if len(sys.argv) > 1 else os.path.join(WORKSPACE, "cli", "data", "c_shape_demo.csv")
    path = os.path.abspath(path)
    ours = measure_dmps(path)  # builds first, so that compilation does not overlap the Python timing
    mp = measure_mp(path)
    print(f"demo: {os.path.basename(path)}; movement_primitives {mp['version']} (CartesianDMP, 50 kernels, "
          f"RK4 position, 1 ms orientation sub-steps) vs dmps (50 kernels, 500 Hz)")
    print()
    print("| implementation | learning | one step | position RMSE | orientation RMSE |")
    print("|---|---|---|---|---|")
    print(f"| movement_primitives | {mp['learn_s'] * 1e3:.1f} ms | {mp['step_s'] * 1e6:.1f} µs | "
          f"{mp['position_rmse_m'] * 1e3:.3f} mm ({mp['position_rmse_shifted_m'] * 1e6:.2f} µm vs demo shifted one sample) | "
          f"{mp['orientation_rmse_rad'] * 1e3:.3f} mrad |")
    for name, r in ours.items():
        print(f"| dmps {name} | {r['learn_s'] * 1e3:.2f} ms ({mp['learn_s'] / r['learn_s']:.0f}× faster) | "
              f"{r['step_s'] * 1e9:.0f} ns ({mp['step_s'] / r['step_s']:.0f}× faster) | "
              f"{r['position_rmse_m'] * 1e3:.3f} mm ({mp['position_rmse_m'] / r['position_rmse_m']:.1f}× lower) | "
              f"{r['orientation_rmse_rad'] * 1e3:.3f} mrad ({mp['orientation_rmse_rad'] / r['orientation_rmse_rad']:.1f}× lower) |")
    print()
    print("raw:", json.dumps({"movement_primitives": mp, "dmps": ours}))


if __name__ == "__main__":
    main()
