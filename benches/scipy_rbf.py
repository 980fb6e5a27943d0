#!/usr/bin/env python3
"""Times scipy.interpolate.RBFInterpolator (multiquadric, degree 1) on the data the esk_rbf
benchmark uses, and writes JSON the benchmark report reads for its ratio.

Usage: python3 benches/scipy_rbf.py [OUT.json]   (default docs/bench/scipy_rbf.json)
Needs numpy and scipy (pip install numpy scipy). Single-threaded BLAS for a fair comparison.
"""
import json
import os
import sys
import time

for var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(var, "1")

import numpy as np  # noqa: E402
import scipy  # noqa: E402
from scipy.interpolate import RBFInterpolator  # noqa: E402
from scipy.spatial import cKDTree  # noqa: E402

CHANNELS = 78
QUERIES = 1000
MASK = (1 << 64) - 1


class Lcg:
    """The generator of crates/esk_rbf/benches/rbf.rs: a 64-bit LCG, top 53 bits."""

    def __init__(self, seed=0x9E3779B97F4A7C15):
        self.state = seed

    def next(self):
        self.state = (self.state * 6364136223846793005 + 1442695040888963407) & MASK
        return (self.state >> 11) / float(1 << 53)


def data(k):
    rng = Lcg()
    side = k ** (1.0 / 3.0)
    point = lambda: [rng.next() * side, rng.next() * side, rng.next() * side]  # noqa: E731
    centres = np.array([point() for _ in range(k)])
    values = np.array([[2.0 * rng.next() - 1.0 for _ in range(CHANNELS)] for _ in range(k)])
    queries = np.array([point() for _ in range(QUERIES)])
    return centres, values, queries


def best(fn, repeats):
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        fn()
        times.append(time.perf_counter() - start)
    return min(times)


def main():
    out = sys.argv[1] if len(sys.argv) > 1 else "docs/bench/scipy_rbf.json"
    cases = []
    for k, repeats in ((30, 200), (1000, 5)):
        centres, values, queries = data(k)
        # Uniform width = mean nearest-neighbour distance (scipy has no per-centre widths).
        nearest = cKDTree(centres).query(centres, k=2)[0][:, 1].mean()
        make = lambda: RBFInterpolator(centres, values, kernel="multiquadric", epsilon=1.0 / nearest, degree=1)  # noqa: E731
        fit_s = best(make, repeats)
        rbf = make()
        eval_s = best(lambda: rbf(queries), max(repeats // 10, 3))
        cases.append({"k": k, "channels": CHANNELS, "fit_s": fit_s, "eval_per_point_s": eval_s / QUERIES})
        print(f"scipy {scipy.__version__} k = {k}: fit {fit_s * 1e3:.3f} ms, eval {eval_s / QUERIES * 1e6:.3f} µs per point")
    os.makedirs(os.path.dirname(out) or ".", exist_ok=True)
    with open(out, "w") as f:
        json.dump({"scipy": scipy.__version__, "numpy": np.__version__, "cases": cases}, f, indent=1)


if __name__ == "__main__":
    main()
