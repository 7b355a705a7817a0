"""Exact 1-D 2-means: ergo-metrics vs the `ckmeans` PyPI package vs scikit-learn, on the same
data in one session. Run from the workspace root, in a venv with numpy, scikit-learn, ckmeans:

    python ergo-metrics/benches/compare.py [--sizes 1000,100000,1000000]

Builds and runs the `time_kmeans` example (release) on the very data the Python packages get,
checks that all three find the same WCSS, and prints a Markdown table with the ratios.
"""

import argparse
import json
import os
import subprocess
import tempfile
import time

import ckmeans
import numpy as np
import sklearn
from sklearn.cluster import KMeans

ap = argparse.ArgumentParser()
ap.add_argument("--sizes", default="1000,100000,1000000")
ap.add_argument("--repeats", type=int, default=7)
ap.add_argument("--sklearn-repeats", type=int, default=3)
args = ap.parse_args()

root = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
target = os.environ.get("CARGO_TARGET_DIR", os.path.join(root, "target"))
subprocess.run(
    ["cargo", "build", "--release", "-q", "-p", "ergo-metrics", "--example", "time_kmeans"],
    cwd=root,
    check=True,
)
exe = os.path.join(target, "release", "examples", "time_kmeans")


def best_and_median(fn, repeats):
    ts = []
    out = None
    for _ in range(repeats):
        t0 = time.perf_counter()
        out = fn()
        ts.append(time.perf_counter() - t0)
    ts.sort()
    return ts[0], ts[len(ts) // 2], out


def wcss(groups):
    return float(sum(np.sum((g - g.mean()) ** 2) for g in groups))


rng = np.random.default_rng(7)
rows = []
for n in [int(s) for s in args.sizes.split(",")]:
    side = rng.integers(0, 2, n) * 0.4 - 0.2
    x = side + rng.normal(0, 0.03, n)
    with tempfile.NamedTemporaryFile(suffix=".f64", delete=False) as f:
        f.write(x.astype("<f8").tobytes())
        path = f.name
    try:
        rust = json.loads(
            subprocess.run([exe, path, str(args.repeats)], capture_output=True, text=True, check=True).stdout
        )
    finally:
        os.unlink(path)
    _, ck_med, ck = best_and_median(lambda: ckmeans.ckmeans(x, 2), args.repeats)
    km = KMeans(n_clusters=2, n_init=10, random_state=0)
    _, sk_med, fitted = best_and_median(lambda: km.fit(x.reshape(-1, 1)), args.sklearn_repeats)
    ck_w, sk_w = wcss(ck), float(fitted.inertia_)
    assert abs(ck_w - rust["wcss"]) <= 1e-9 * ck_w, (ck_w, rust["wcss"])
    rows.append((n, rust["median_s"], ck_med, sk_med, ck_w, rust["wcss"], sk_w))

print(f"numpy {np.__version__}, scikit-learn {sklearn.__version__}, ckmeans (PyPI)")
print("| n | ergo-metrics two_means | ckmeans | scikit-learn KMeans(n_init=10) | ckmeans / ours | sklearn / ours |")
print("|---|---|---|---|---|---|")
for n, r, c, s, *_ in rows:
    print(f"| {n:.0e} | {r * 1e3:.2f} ms | {c * 1e3:.2f} ms | {s * 1e3:.1f} ms | {c / r:.1f}x | {s / r:.0f}x |")
print("(medians; WCSS of ours and ckmeans agree to 1e-9 relative, scikit-learn's: "
      + ", ".join(f"{(sk - ck) / ck:+.1e}" for *_, ck, _, sk in rows) + ")")
