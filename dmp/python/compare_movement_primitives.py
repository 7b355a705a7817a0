#!/usr/bin/env python3
"""Side by side in Python: the dmps_rs wheel vs movement_primitives' CartesianDMP, both called
from Python as a user would, on one demonstration, in one process.

Measures learning from arrays in memory (median of 5 / 3), one step (a Python call per step: dmps_rs
`CartesianDmp.step(dt)` vs movement_primitives `CartesianDMP.step(y, yd)`), a whole rollout per
step (dmps_rs `rollout()` vs movement_primitives `open_loop()`), and the reproduction RMSE
with 50 kernels. movement_primitives' measurement is the one of dmp/bench/
compare_movement_primitives.py (imported from there).

Set up (a venv outside the repository, with the wheel installed, e.g. by dmp/python/ci.sh):
    VENV/bin/pip install movement_primitives==0.9.1 scipy pytransform3d
Run from the repository root:
    VENV/bin/python dmp/python/compare_movement_primitives.py [DEMO.csv]
(default DEMO.csv: cli/data/c_shape_demo.csv, 500 Hz, 8 s).
"""
import json
import os
import sys
import time

import numpy as np

import dmps_rs

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.abspath(os.path.join(HERE, "..", ".."))
sys.path.insert(0, os.path.join(ROOT, "dmp", "bench"))
from compare_movement_primitives import measure_mp, median_time  # noqa: E402


def measure_ours(path):
    t, p, q = dmps_rs.read_demonstration(path)
    dt = float(t[1] - t[0])
    # from arrays already in memory, as movement_primitives' imitate() is timed
    learn_s, model = median_time(lambda: dmps_rs.CartesianDmp.learn(t, p, q), 5)
    run = model.rollout(dt=dt)
    n = min(len(run), len(t))
    pos = float(np.sqrt(np.mean(np.sum((run.positions[:n] - p[:n]) ** 2, axis=1))))
    ori = float(np.sqrt(np.mean([dmps_rs.quat_distance(a, b) ** 2
                                 for a, b in zip(run.quaternions[:n], q[:n])])))
    steps = model.steps_to_end(dt)
    step_times = []
    for _ in range(5):
        model.reset()
        t0 = time.perf_counter()
        for _ in range(steps):
            model.step(dt)
        step_times.append((time.perf_counter() - t0) / steps)
    rollout_s, _ = median_time(lambda: model.rollout(dt=dt), 5)
    return {
        "learn_s": learn_s,
        "step_s": float(np.median(step_times)),
        "rollout_step_s": rollout_s / steps,
        "position_rmse_m": pos,
        "orientation_rmse_rad": ori,
    }


def mp_rollout_per_step(path):
    """movement_primitives' open_loop() over the demo's duration, per step."""
    from movement_primitives.dmp import CartesianDMP
    data = np.loadtxt(path, delimiter=",", skiprows=1)
    t, p, q_xyzw = data[:, 0], data[:, 1:4], data[:, 4:8]
    y = np.column_stack([p, q_xyzw[:, 3], q_xyzw[:, :3]])
    dmp = CartesianDMP(execution_time=float(t[-1] - t[0]), dt=float(t[1] - t[0]),
                       n_weights_per_dim=50, int_dt=0.001)
    dmp.imitate(t - t[0], y)
    s, (_, y_run) = median_time(dmp.open_loop, 3)
    return s / (len(y_run) - 1)


def main():
    path = sys.argv[1] if len(sys.argv) > 1 else os.path.join(ROOT, "cli", "data", "c_shape_demo.csv")
    path = os.path.abspath(path)
    ours = measure_ours(path)
    mp = measure_mp(path)
    mp["rollout_step_s"] = mp_rollout_per_step(path)
    print(f"demo: {os.path.basename(path)}; movement_primitives {mp['version']} vs dmps_rs "
          f"{dmps_rs.__version__} (ridge, 50 kernels), both from Python")
    print()
    print("| implementation | learning | one step (a Python call) | rollout, per step | position RMSE | orientation RMSE |")
    print("|---|---|---|---|---|---|")
    print(f"| movement_primitives | {mp['learn_s'] * 1e3:.0f} ms | {mp['step_s'] * 1e6:.0f} µs | "
          f"{mp['rollout_step_s'] * 1e6:.0f} µs | {mp['position_rmse_m'] * 1e3:.3f} mm | "
          f"{mp['orientation_rmse_rad'] * 1e3:.3f} mrad |")
    o = ours
    print(f"| dmps_rs | {o['learn_s'] * 1e3:.2f} ms ({mp['learn_s'] / o['learn_s']:.0f}× faster) | "
          f"{o['step_s'] * 1e6:.2f} µs ({mp['step_s'] / o['step_s']:.0f}× faster) | "
          f"{o['rollout_step_s'] * 1e9:.0f} ns ({mp['rollout_step_s'] / o['rollout_step_s']:.0f}× faster) | "
          f"{o['position_rmse_m'] * 1e3:.3f} mm ({mp['position_rmse_m'] / o['position_rmse_m']:.1f}× lower) | "
          f"{o['orientation_rmse_rad'] * 1e3:.3f} mrad ({mp['orientation_rmse_rad'] / o['orientation_rmse_rad']:.1f}× lower) |")
    print()
    print("raw:", json.dumps({"movement_primitives": mp, "dmps_rs": ours}))


if __name__ == "__main__":
    main()
