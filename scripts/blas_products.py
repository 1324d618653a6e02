#!/usr/bin/env python3
"""The LSTM's per-step products through numpy's BLAS (OpenBLAS in the PyPI wheel), for the
comparison beside `bench`'s lstm_product_ms_m{1,12,72} and gemm_gflops_2048 (docs/TRAINING.md).

    pip install numpy && python3 scripts/blas_products.py [d_in]

Prints one JSON object: the median milliseconds of [m x d_in]·[d_in x 2048] for m = 1, 12, 72,
and the 2048² rate in GFLOP/s, with the BLAS numpy reports.
"""
import json
import sys
import time

import numpy as np


def median_seconds(f, reps):
    f()
    times = []
    for _ in range(reps):
        t = time.perf_counter()
        f()
        times.append(time.perf_counter() - t)
    times.sort()
    return times[len(times) // 2]


def main():
    d_in = int(sys.argv[1]) if len(sys.argv) > 1 else 3136
    rng = np.random.default_rng(1)
    w = rng.uniform(-1, 1, (d_in, 2048)).astype(np.float32)
    out = {}
    for m in (1, 12, 72):
        x = rng.uniform(-1, 1, (m, d_in)).astype(np.float32)
        out[f"lstm_product_ms_m{m}"] = 1e3 * median_seconds(lambda: x @ w, 21)
    a = rng.uniform(-1, 1, (2048, 2048)).astype(np.float32)
    b = rng.uniform(-1, 1, (2048, 2048)).astype(np.float32)
    out["gemm_gflops_2048"] = 2 * 2048**3 / median_seconds(lambda: a @ b, 5) / 1e9
    try:
        cfg = np.show_config(mode="dicts")
        out["blas"] = cfg["Build Dependencies"]["blas"]["name"]
    except Exception:  # older numpy: no dict mode
        out["blas"] = "unknown"
    print(json.dumps(out))


if __name__ == "__main__":
    main()
