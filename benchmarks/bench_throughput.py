"""Training throughput (samples/s) per model: NumPy arrays vs a tf.data pipeline, XLA off vs on.

    python benchmarks/bench_throughput.py [--windows 8192] [--epochs 2] [--models dense,lstm]

Each configuration trains for --epochs epochs of --windows windows (batch 512, input 20 x 5,
output 10 x 3) after one warm-up epoch; prints samples/s and the ratio to the default
(NumPy arrays, jit_compile=False), all measured in this one process.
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
import tensorflow as tf  # noqa: E402

from whiten.models import MODELS, ModelConfig  # noqa: E402


def throughput(name, x, y, jit, pipeline, epochs):
    keras.utils.set_random_seed(0)
    model = MODELS[name](ModelConfig(), x.shape[1:], y.shape[1:])
    model.compile(keras.optimizers.Adam(1e-3), "mse", jit_compile=jit)
    if pipeline == "tf.data":
        data = tf.data.Dataset.from_tensor_slices((x, y)).shuffle(len(x), seed=0).batch(512)
        data = data.prefetch(tf.data.AUTOTUNE)
        fit = lambda n: model.fit(data, epochs=n, verbose=0)  # noqa: E731
    else:
        fit = lambda n: model.fit(x, y, batch_size=512, epochs=n, verbose=0)  # noqa: E731
    fit(1)  # compile, warm up
    start = time.perf_counter()
    fit(epochs)
    return epochs * len(x) / (time.perf_counter() - start)


def main():
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--windows", type=int, default=8192)
    p.add_argument("--epochs", type=int, default=2)
    p.add_argument("--models", default="dense,rnn,cnn,lstm")
    a = p.parse_args()
    rng = np.random.default_rng(0)
    x = rng.standard_normal((a.windows, 20, 5)).astype("float32")
    y = rng.standard_normal((a.windows, 10, 3)).astype("float32")
    print(f"tensorflow {tf.__version__}, keras {keras.__version__}, cpus {os.cpu_count()}")
    print(f"{'model':6s} {'pipeline':8s} {'jit':>3s} {'samples/s':>10s} {'vs default':>10s}")
    for name in a.models.split(","):
        base = None
        for pipeline in ("numpy", "tf.data"):
            for jit in (False, True):
                s = throughput(name, x, y, jit, pipeline, a.epochs)
                base = base or s
                print(
                    f"{name:6s} {pipeline:8s} {int(jit):3d} {s:10.0f} {s / base:10.2f}", flush=True
                )


if __name__ == "__main__":
    main()
