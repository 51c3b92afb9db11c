"""Training-step time of MSE+LJB over MSE, per model, with and without XLA, side by side.

    python benchmarks/bench_train_step.py [--steps 20] [--models dense,rnn,cnn,lstm]

Both losses are compiled and warmed up, then timed in alternating blocks of --steps steps of batch
512 (input 20 x 5, output 10 x 3: the pendulum with future inputs); the median block of each is
reported, so slow drifts in machine load hit both. Prints ms/step and the ratio LJB / MSE (target
<= 1.03 for the time-series models).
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

from whiten import losses  # noqa: E402
from whiten.models import MODELS, ModelConfig  # noqa: E402


def build(model_name, loss, jit, x, y):
    keras.utils.set_random_seed(0)
    model = MODELS[model_name](ModelConfig(), x.shape[1:], y.shape[1:])
    model.compile(keras.optimizers.Adam(1e-3), loss, jit_compile=jit)
    for _ in range(3):  # compile and warm up
        model.train_on_batch(x, y)
    return model


def block(model, steps, x, y):
    start = time.perf_counter()
    for _ in range(steps):
        model.train_on_batch(x, y)
    return (time.perf_counter() - start) / steps * 1e3


def compare(model_name, jit, steps, rounds, x, y):
    """Median ms/step of MSE and MSE+LJB, timed in alternating blocks so load drifts cancel."""
    ljb = losses.SpatialLjungBoxLoss(1e-3) if x.ndim == 4 else losses.LjungBoxLoss(1e-3)
    a = build(model_name, "mse", jit, x, y)
    b = build(model_name, ljb, jit, x, y)
    ta, tb = [], []
    for _ in range(rounds):
        ta.append(block(a, steps, x, y))
        tb.append(block(b, steps, x, y))
    return float(np.median(ta)), float(np.median(tb))


def main():
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--steps", type=int, default=5, help="steps per timed block")
    p.add_argument("--rounds", type=int, default=5, help="alternating blocks per loss")
    p.add_argument("--models", default="dense,rnn,cnn,lstm,autoencoder")
    p.add_argument("--jit", default="0,1", help="0, 1 or 0,1")
    a = p.parse_args()
    rng = np.random.default_rng(0)
    x = rng.standard_normal((512, 20, 5)).astype("float32")
    y = rng.standard_normal((512, 10, 3)).astype("float32")
    images = rng.uniform(size=(128, 32, 32, 3)).astype("float32")  # autoencoder: batch 128
    print(f"keras {keras.__version__} backend {keras.backend.backend()}, cpus {os.cpu_count()}")
    print(f"{'model':6s} {'jit':>3s} {'mse ms':>8s} {'ljb ms':>8s} {'ljb/mse':>8s}")
    for name in a.models.split(","):
        for jit in (bool(int(j)) for j in a.jit.split(",")):
            xy = (images, images) if name == "autoencoder" else (x, y)
            t_mse, t_ljb = compare(name, jit, a.steps, a.rounds, *xy)
            print(f"{name:6s} {int(jit):3d} {t_mse:8.1f} {t_ljb:8.1f} {t_ljb / t_mse:8.3f}")


if __name__ == "__main__":
    main()
