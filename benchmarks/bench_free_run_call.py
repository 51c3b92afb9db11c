"""A free run's model calls: an eager Keras call against the compiled `predict_on_batch`.

    python benchmarks/bench_free_run_call.py [--calls 50]
    python benchmarks/bench_free_run_call.py --run mine/runs/pendulum/lstm/mse/seed0 [...]

A free run calls the model once per lf samples on a batch of one window. Eager calls of the
recurrent models run their time loop in Python, so `data_gen.windows.free_run_predictor` calls
`predict_on_batch`. Without `--run`: ms per call of both for each family (untrained, batch of
one window), their ratio and the largest difference of the outputs, side by side in one
process. With `--run`: each finished window or one-step run folder that keeps its model.keras
(one you trained, e.g. by `train.py --out mine`; the committed ones keep no weights) is
evaluated twice on its own data as training evaluates it, every free run compiled and then
eager, and the script prints how many of the metric values (as metrics.json holds them) are
equal in the two, the largest relative difference and both evaluation times. The compiled pass
runs first, so it alone pays for building Keras' predict function.
"""

import argparse
import os
import sys
import tempfile
import time
from pathlib import Path

os.environ.setdefault("TF_CPP_MIN_LOG_LEVEL", "3")
sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import keras  # noqa: E402
import numpy as np  # noqa: E402

from whiten.models import MODELS, ModelConfig  # noqa: E402


def ms_per_call(fn, x, calls):
    fn(x)  # trace / warm up
    start = time.perf_counter()
    for _ in range(calls):
        fn(x)
    return 1e3 * (time.perf_counter() - start) / calls


def per_family(calls: int, models: str):
    x = np.random.default_rng(0).standard_normal((1, 20, 3)).astype(np.float32)
    print("| model | eager ms/call | compiled ms/call | eager / compiled | max |difference| |")
    print("|---|---|---|---|---|")
    for name in models.split(","):
        keras.utils.set_random_seed(0)
        model = MODELS[name](ModelConfig(), (20, 3), (10, 1))
        eager = ms_per_call(lambda z: model(z, training=False), x, calls)  # noqa: B023
        compiled = ms_per_call(model.predict_on_batch, x, calls)
        diff = np.abs(np.asarray(model(x, training=False)) - model.predict_on_batch(x)).max()
        print(f"| {name} | {eager:.2f} | {compiled:.2f} | {eager / compiled:.0f} | {diff:.1e} |")


class Eager:
    """The model without `predict_on_batch`, so that its free runs call it eagerly."""

    def __init__(self, model):
        self.model = model

    def __call__(self, x, training=False):
        return self.model(x, training=training)

    def __getattr__(self, name):
        if name in ("predict_on_batch", "model"):
            raise AttributeError(name)
        return getattr(self.model, name)


def leaves(tree, path=""):
    """Every number (or string) of a metrics dict, by its path."""
    if isinstance(tree, dict):
        for k, v in tree.items():
            yield from leaves(v, f"{path}/{k}")
    elif isinstance(tree, list):
        for i, v in enumerate(tree):
            yield from leaves(v, f"{path}[{i}]")
    else:
        yield path, tree


def relative_difference(a, b) -> float:
    """0 for equal values, |a - b| / max(|a|, |b|) for two floats, inf for anything else."""
    if a == b:
        return 0.0
    if isinstance(a, float) and isinstance(b, float):
        return abs(a - b) / max(abs(a), abs(b))
    return float("inf")


def fail(message: str):
    """One line on stderr and exit code 2, as the project's commands do for bad input."""
    print(f"bench_free_run_call.py: error: {message}", file=sys.stderr)
    raise SystemExit(2)


def per_run(folders):
    from whiten import formulations, predict, tasks
    from whiten.data_gen.windows import WindowPredictor

    runs = {}
    for folder in map(Path, folders):  # every folder checked before anything is printed
        try:
            runs[folder] = predict.load_run(folder)[0]
        except predict.UsageError as exc:
            fail(f"{exc} (--run needs a run you trained)")
    print("| run | metric values | equal | max relative difference | eager s | compiled s |")
    print("|---|---|---|---|---|---|")
    for folder, cfg in runs.items():
        task = tasks.make_task(cfg)
        scored = task.scored(formulations.load_model(folder / "model.keras"))
        if not isinstance(scored, WindowPredictor):
            fail(f"{folder}: not a window or one-step run (a simulation run has one call)")
        found, seconds = {}, {}
        eager = WindowPredictor(Eager(scored.model), scored.norm)
        for name, model in (("compiled", scored), ("eager", eager)):
            start = time.perf_counter()
            with tempfile.TemporaryDirectory() as scratch:
                found[name] = dict(leaves(task.evaluate(model, Path(scratch))))
            seconds[name] = time.perf_counter() - start
        a, b = found["eager"], found["compiled"]
        equal = sum(a[k] == b.get(k) for k in a)
        worst = max(relative_difference(a[k], b.get(k)) for k in a)
        print(f"| {folder} | {len(a)} | {equal} | {worst:.1e} | {seconds['eager']:.1f} "
              f"| {seconds['compiled']:.1f} |")  # fmt: skip


def main():
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--calls", type=int, default=50, help="timed calls per family (default: 50)")
    p.add_argument("--models", default="dense,rnn,cnn,lstm,mlp,linear", help="families")
    p.add_argument("--run", nargs="+", help="finished run folders to evaluate both ways")
    a = p.parse_args()
    if a.run:
        per_run(a.run)
    else:
        per_family(a.calls, a.models)


if __name__ == "__main__":
    main()
