"""Forward + backward time of the LJB statistics alone, against the formulations they replaced.

    python benchmarks/bench_ljb_term.py [--repeats 50]

In one process, in graph mode (tf.function), alternating the variants:
- 1-D, pooled, residual 512 x 10 x 3, L = 5: `losses.ljung_box` (one shifted product per lag)
  vs all lags from one Gram-matrix einsum;
- 2-D, pooled, residual 128 x 32 x 32 x 3, K = 2: `losses.spatial_ljung_box` (one FFT power
  spectrum) vs one shifted product per lag (the implementation before 2026-12-14, kept here).
Prints the median ms of each and the ratio, and checks that the variants agree.
"""

import argparse
import os
import sys
import time
from pathlib import Path

os.environ.setdefault("TF_CPP_MIN_LOG_LEVEL", "3")
sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import numpy as np  # noqa: E402
import tensorflow as tf  # noqa: E402
from keras import ops  # noqa: E402

from whiten import losses  # noqa: E402


def ljung_box_gram(r, lags=5, eps=losses.DEFAULT_EPSILON):
    """Pooled 1-D Q with every lag-k sum read off one (n, n) Gram matrix per channel."""
    n = r.shape[1]
    t = np.arange(n)
    mask = np.stack([(t[:, None] - t[None, :]) == k for k in range(1, lags + 1)], -1)
    gram = ops.einsum("btc,bsc->tsc", r, r)
    s = ops.einsum("tsc,tsk->kc", gram, mask.astype("float32"))
    rho = s / (n * ops.cast(ops.shape(r)[0], r.dtype)) / (ops.mean(r * r, axis=(0, 1)) + eps)
    k = np.arange(1, lags + 1, dtype="float32")[:, None]
    return n * (n + 2) * ops.sum(rho * rho / (n - k), axis=0)


def spatial_ljung_box_slices(r, max_lag=2, eps=losses.DEFAULT_EPSILON):
    """Pooled 2-D Q with one shifted product per lag (the replaced implementation)."""
    _, height, width, _ = r.shape
    denom = ops.mean(r * r, axis=(0, 1, 2)) + eps
    count = height * width * ops.cast(ops.shape(r)[0], r.dtype)
    q = 0.0
    for dy, dx in losses._spatial_lags(max_lag, height, width):
        j0, j1 = max(0, -dx), width - max(0, dx)
        c = ops.sum(r[:, : height - dy, j0:j1, :] * r[:, dy:, j0 + dx : j1 + dx, :], (0, 1, 2))
        q = q + (c / count / denom) ** 2 / ((height - dy) * (width - abs(dx)))
    return height * width * (height * width + 2) * q


def timed(fn, r, repeats):
    @tf.function
    def step():
        with tf.GradientTape() as tape:
            q = ops.sum(fn(r))
        return tape.gradient(q, r)

    step()
    start = time.perf_counter()
    for _ in range(repeats):
        step()
    return (time.perf_counter() - start) / repeats * 1e3


def compare(name, new, old, r, repeats, rounds=5):
    np.testing.assert_allclose(new(r).numpy(), old(r).numpy(), rtol=1e-3)
    a, b = [], []
    for _ in range(rounds):
        a.append(timed(new, r, repeats))
        b.append(timed(old, r, repeats))
    a, b = np.median(a), np.median(b)
    print(f"{name:34s} {a:9.2f} {b:9.2f} {a / b:8.3f}")


def main():
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--repeats", type=int, default=50, help="timed calls per block")
    a = p.parse_args()
    rng = np.random.default_rng(0)
    r1 = tf.Variable(rng.normal(size=(512, 10, 3)).astype("float32"))
    r2 = rng.normal(size=(128, 32, 32, 3)).astype("float32")
    r2[:, 1:] += 0.5 * r2[:, :-1]
    r2 = tf.Variable(r2)
    print(f"cpus {os.cpu_count()}; forward + backward, graph mode, median of 5 blocks")
    print(f"{'statistic':34s} {'used ms':>9s} {'other ms':>9s} {'ratio':>8s}")
    compare("1-D slices (used) vs Gram", losses.ljung_box, ljung_box_gram, r1, a.repeats * 4)
    compare(
        "2-D FFT (used) vs slices",
        losses.spatial_ljung_box,
        spatial_ljung_box_slices,
        r2,
        a.repeats,
    )


if __name__ == "__main__":
    main()
