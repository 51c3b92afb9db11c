"""One free-run step of each model: an eager Keras call against the compiled `predict_on_batch`.

    python benchmarks/bench_free_run_call.py [--calls 50]

A free run calls the model once per lf samples on a batch of one window. Eager calls of the
recurrent models run their time loop in Python; `data_gen.windows.free_run_predictor` therefore
uses `predict_on_batch` for free runs longer than `data_gen.windows.EAGER_FREE_RUN` samples.
Prints ms per call of both, their ratio, and the largest difference of the outputs, measured
side by side here.
"""

import argparse
import os
import sys
import time
from pathlib import Path

os.environ.setdefault("TF_CPP_MIN_LOG_LEVEL", "3")
sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import keras  # noqa: E402
import numpy as np  # noqa: E402

from models import MODELS, ModelConfig  # noqa: E402


def ms_per_call(fn, x, calls):
    fn(x)  # trace / warm up
    start = time.perf_counter()
    for _ in range(calls):
        fn(x)
    return 1e3 * (time.perf_counter() - start) / calls


def main():
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--calls", type=int, default=50)
    p.add_argument("--models", default="dense,rnn,cnn,lstm,mlp,linear")
    a = p.parse_args()
    x = np.random.default_rng(0).standard_normal((1, 20, 3)).astype(np.float32)
    print("| model | eager ms/call | compiled ms/call | eager / compiled | max |difference| |")
    print("|---|---|---|---|---|")
    for name in a.models.split(","):
        keras.utils.set_random_seed(0)
        model = MODELS[name](ModelConfig(), (20, 3), (10, 1))
        eager = ms_per_call(lambda z: model(z, training=False), x, a.calls)  # noqa: B023
        compiled = ms_per_call(model.predict_on_batch, x, a.calls)
        diff = np.abs(np.asarray(model(x, training=False)) - model.predict_on_batch(x)).max()
        print(f"| {name} | {eager:.2f} | {compiled:.2f} | {eager / compiled:.0f} | {diff:.1e} |")


if __name__ == "__main__":
    main()
