"""Two training runs one after another in one process, against both at once in a pool of two.

    python benchmarks/bench_workers.py [--network simulation|onestep] [--n 8000] [--epochs 4]

The network of a CSV log's default runs (the simulation model: nx 8, width 64, T 50, look-back
10; or the one-step MLP over lf = 10 steps), batch 128, SISO, random data, Adam, MSE, with
validation data as `core.fit` gives it: two runs (seeds 0 and 1) of `--epochs` epochs each,
(a) one after another in a fresh process with TensorFlow's default threads (every CPU), (b)
one after another on `pools.RUN_THREADS` threads (`pools.fix_threads`: what `train.py
--workers 1` does), and (c) at once in `pools.pool(2)` (what `train.py --workers 2` does,
`pools.RUN_THREADS` threads each). Printed: the training time of each (a, b: the sum of both
runs; c: the slower of the two, which start together), side by side in this one invocation,
and (a) / (b), (a) / (c).
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
os.environ.setdefault("TF_CPP_MIN_LOG_LEVEL", "3")

LB, LF, T, BATCH = 10, 10, 50, 128


def fit(network: str, n: int, epochs: int, seed: int) -> float:
    """Seconds of one run's `model.fit` of `epochs` epochs, after one epoch that traces and warms
    the step (data, model and that epoch outside the clock)."""
    import keras
    import numpy as np

    from whiten import onestep, simulation
    from whiten.models import MODELS, ModelConfig

    keras.utils.set_random_seed(seed)
    rng = np.random.default_rng(seed)
    if network == "simulation":
        model = simulation.build_simulation(LB, 1, 1)
        x, y = rng.normal(size=(n, LB + T, 3)), rng.normal(size=(n, T, 1))
    else:
        model = onestep.sequence_model(MODELS["mlp"](ModelConfig(), (LB, 2), (1, 1)), LF)
        x, y = rng.normal(size=(n, LF, LB, 2)), rng.normal(size=(n, LF, 1))
    x, y = x.astype("float32"), y.astype("float32")
    model.compile(keras.optimizers.Adam(1e-3), "mse")
    cut = n // 5
    data = {"x": x[cut:], "y": y[cut:], "batch_size": BATCH, "verbose": 0,
            "validation_data": (x[:cut], y[:cut])}  # fmt: skip
    model.fit(**data, epochs=1)
    start = time.perf_counter()
    model.fit(**data, epochs=epochs)
    return time.perf_counter() - start


def one_after_another(network: str, n: int, epochs: int, fixed: bool = False) -> float:
    fix = "from whiten import pools; pools.fix_threads(); " if fixed else ""
    code = (f"import sys; sys.path.insert(0, {str(ROOT / 'benchmarks')!r}); "
            f"sys.path.insert(0, {str(ROOT)!r}); {fix}import bench_workers as b; "
            f"print(sum(b.fit({network!r}, {n}, {epochs}, s) for s in (0, 1)))")  # fmt: skip
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    return float(out.stdout.strip().splitlines()[-1])


def at_once(network: str, n: int, epochs: int) -> float:
    from whiten import pools

    with pools.pool(2) as pool:  # the two runs start together: the slower one's time is the wall
        return max(pool.map(fit, [network] * 2, [n] * 2, [epochs] * 2, [0, 1]))


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--network", default="simulation", choices=("simulation", "onestep"))
    p.add_argument("--n", type=int, default=8000, help="training + validation examples")
    p.add_argument("--epochs", type=int, default=4)
    a = p.parse_args(argv)
    from whiten import pools

    serial = one_after_another(a.network, a.n, a.epochs)
    fixed = one_after_another(a.network, a.n, a.epochs, fixed=True)
    pooled = at_once(a.network, a.n, a.epochs)
    print(f"{a.network}, 2 runs x {a.epochs} epochs of {a.n * 4 // 5} examples, batch {BATCH}, "
          f"{pools.cpus()} CPUs")  # fmt: skip
    k = pools.RUN_THREADS
    print("| (a) one after another, default threads | (b) one after another, "
          f"{k} thread(s) | (c) at once, pool of 2, {k} thread(s) each | a / b | a / c |\n"
          "|---|---|---|---|---|")  # fmt: skip
    print(f"| {serial:.1f} s | {fixed:.1f} s | {pooled:.1f} s | {serial / fixed:.2f} | "
          f"{serial / pooled:.2f} |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
