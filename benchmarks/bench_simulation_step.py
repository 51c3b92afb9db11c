"""The simulation model's training step: the horizon unrolled vs one `keras.ops.scan` loop.

    python benchmarks/bench_simulation_step.py [--batch 16,256] [--horizon 50]

The same model (nx 8, width 64, SISO, look-back 10), the same data, Adam, MSE, one compiled
`train_on_batch` step, timed side by side in one run: steps per second of each path and their
ratio. `simulation.UNROLL_UP_TO` decides which one training uses.
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path

os.environ.setdefault("TF_CPP_MIN_LOG_LEVEL", "3")
sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import keras  # noqa: E402
import numpy as np  # noqa: E402

from whiten import simulation  # noqa: E402


def steps_per_second(unroll: bool, batch: int, horizon: int, seconds: float = 5.0) -> float:
    keras.utils.set_random_seed(0)
    model = simulation.build_simulation(10, 1, 1)
    model.get_layer("state_space").unroll_up_to = 10**9 if unroll else 0
    model.compile(keras.optimizers.Adam(1e-3), "mse")
    rng = np.random.default_rng(0)
    x = rng.normal(size=(batch, 10 + horizon, 3)).astype(np.float32)
    y = rng.normal(size=(batch, horizon, 1)).astype(np.float32)
    for _ in range(3):  # trace and warm up
        model.train_on_batch(x, y)
    n, start = 0, time.perf_counter()
    while time.perf_counter() - start < seconds:
        model.train_on_batch(x, y)
        n += 1
    return n / (time.perf_counter() - start)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--batch", default="16,256")
    parser.add_argument("--horizon", type=int, default=50)
    args = parser.parse_args(argv)
    print("| batch | T | unrolled steps/s | scan steps/s | unrolled / scan |")
    print("|---|---|---|---|---|")
    for batch in (int(b) for b in args.batch.split(",")):
        a = steps_per_second(True, batch, args.horizon)
        b = steps_per_second(False, batch, args.horizon)
        print(f"| {batch} | {args.horizon} | {a:.1f} | {b:.1f} | {a / b:.2f} |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
