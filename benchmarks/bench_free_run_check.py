"""What the simulation model's validation free-run check costs (`--select free-run`).

    python benchmarks/bench_free_run_check.py [--samples 2000,10000,150000] [--steps 100]

For a synthetic second-order log of each size (the CSV path's split: 60 / 20 / 20), the run the
CSV defaults plan for the simulation model (the size rule's batch and `check_every`), untrained:
the seconds of one check (`Task.free_run_error`: one free run over the whole validation part),
the seconds of `--steps` training steps at the rule's batch, and the share of the training time
the checks add (a check per `check_every` steps), side by side in one process.
"""

import argparse
import os
import sys
import tempfile
import time
from pathlib import Path

os.environ.setdefault("TF_CPP_MIN_LOG_LEVEL", "3")
ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

import keras  # noqa: E402
import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402

from whiten import command, core, plan, tasks  # noqa: E402
from whiten.models import MODELS  # noqa: E402


def second_order_log(n: int, seed: int = 0) -> pd.DataFrame:
    rng = np.random.default_rng(seed)
    u = np.repeat(rng.uniform(-1, 1, n // 5 + 1), 5)[:n]
    x = np.zeros(n)
    for k in range(2, n):
        x[k] = 1.5 * x[k - 1] - 0.7 * x[k - 2] + u[k - 1] + 0.5 * u[k - 2]
    return pd.DataFrame({"t": np.arange(n, dtype=float), "u": u, "y": x + 0.1 * rng.normal(size=n)})


def measure(n: int, steps: int, folder: Path) -> dict:
    path = folder / f"log{n}.csv"
    second_order_log(n).to_csv(path, index=False)
    cfg = command.parse_args(["--system", "csv", "--data", str(path), "--inputs", "u",
                              "--outputs", "y", "--formulation", "simulation", "--loss", "mse",
                              "--seeds", "0"])  # fmt: skip
    (run,) = plan.expand(cfg)
    task = tasks.make_task(run)
    (run,) = plan.expand(cfg, lambda _: task.n_train)
    model = task.model(MODELS[run.family], run.model)
    model.compile(keras.optimizers.Adam(run.budget.lr), core._loss(run))
    task.free_run_error(model)  # traces the free run once
    start = time.perf_counter()
    for _ in range(3):
        task.free_run_error(model)
    check = (time.perf_counter() - start) / 3
    data = task.fit_data(0, run.budget.batch_size, steps)
    callbacks = data.pop("callbacks")
    model.fit(**data, epochs=1, verbose=0, callbacks=callbacks)  # traces the step
    start = time.perf_counter()
    model.fit(**data, epochs=1, verbose=0, callbacks=callbacks)
    step = (time.perf_counter() - start) / steps
    every = run.budget.check_every
    return {"n": n, "val": len(task.series["frames"]["val"]), "batch": run.budget.batch_size,
            "every": every, "check": check, "step": step,
            "share": check / (check + every * step)}  # fmt: skip


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--samples", default="2000,10000,150000")
    parser.add_argument("--steps", type=int, default=100)
    a = parser.parse_args(argv)
    print("| log samples | validation samples | batch | check every (steps) | one check, s | "
          "one step, ms | checks' share of the training time |")  # fmt: skip
    print("|---|---|---|---|---|---|---|")
    with tempfile.TemporaryDirectory() as tmp:
        for n in (int(s) for s in a.samples.split(",")):
            r = measure(n, a.steps, Path(tmp))
            print(f"| {r['n']:,} | {r['val']:,} | {r['batch']} | {r['every']} | "
                  f"{r['check']:.3f} | {1e3 * r['step']:.1f} | {100 * r['share']:.1f}% |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
