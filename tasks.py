"""From a system's data to what one training run needs: Keras arrays and an evaluation function.

    task = time_series_task(cfg, ensure_data(cfg))   # or image_task(cfg) for cifar10
    model.fit(task.x, task.y, validation_data=(task.xv, task.yv))
    metrics = task.evaluate(model, run_folder)        # {split: metrics}, as in metrics.json

Time series: windows per split (`data_gen.windows`), the normalizer fitted on training data only,
every `train_stride`-th training window (the profile's). Images: the paper's 80/20 split of the
CIFAR-10 training images, with fixed input noise for the denoising variant.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

import evaluate
from data_gen import SIMULATED, SYSTEMS, DataError, cifar10, generate_dataset, load_splits
from data_gen.windows import Normalizer, arrays, make_windows
from recipe import NOISE_SEED, Config


@dataclass
class Task:
    """What one run needs from its data: Keras arrays, and how to evaluate a trained model."""

    x: np.ndarray
    y: np.ndarray
    xv: np.ndarray
    yv: np.ndarray
    outputs: list
    normalization: dict
    evaluate: Callable  # evaluate(model, folder) -> {split: metrics}; may write files into folder
    series: dict | None = None  # time series: the splits, the system, the Normalizer (for peers)


def ensure_data(cfg: Config, progress: bool = True) -> dict:
    """Load the system's splits, generating a simulated dataset on first use (never overwriting)."""
    path = cfg.data_path
    if cfg.system in SIMULATED and not path.exists():
        print(
            f"generating {path}/ (first use; python -m data_gen --system {cfg.system})", flush=True
        )
        generate_dataset(cfg.system, path, seed=0, progress=progress)
    return load_splits(cfg.system, path)


def make_task(cfg: Config) -> Task:
    return image_task(cfg) if cfg.image else time_series_task(cfg, ensure_data(cfg, not cfg.quiet))


def time_series_task(cfg: Config, frames: dict) -> Task:
    """Windows per split, the normalizer (training data only), Keras arrays."""
    system = SYSTEMS[cfg.system]
    profile = cfg.profile_settings
    spec = cfg.spec
    windows = {}
    for split, df in frames.items():
        try:
            windows[split] = make_windows(
                df, system.inputs, system.outputs, system.dt, spec, system.relative
            )
        except ValueError as exc:
            raise DataError(f"{split}: {exc}") from None
    train = windows["train"]
    u_train = (
        frames["train"][list(system.inputs)].to_numpy(float) if system.inputs else np.zeros((1, 0))
    )
    norm = Normalizer.fit(train.y_next, u_train)
    x, y = arrays(train, norm, spec)
    x, y = x[:: profile.train_stride], y[:: profile.train_stride]
    if profile.max_train_windows:
        x, y = x[: profile.max_train_windows], y[: profile.max_train_windows]
    xv, yv = arrays(windows["val"], norm, spec)
    if profile.max_eval_windows:
        xv, yv = xv[: profile.max_eval_windows], yv[: profile.max_eval_windows]

    def evaluate_all(model, folder):
        return {
            split: evaluate.evaluate_split(
                model,
                w,
                frames[split],
                norm,
                spec,
                system.inputs,
                system.outputs,
                system.relative,
                cfg.lags,
                profile.free_run_steps,
                profile.max_eval_windows,
            )
            for split, w in windows.items()
            if split != "train"
        }

    series = {"frames": frames, "system": system, "norm": norm, "windows": windows, "cfg": cfg}
    return Task(x, y, xv, yv, list(system.outputs), norm.to_dict(), evaluate_all, series)


def image_task(cfg: Config) -> Task:
    """CIFAR-10: the paper's 80/20 split of the training images, the 10,000 test images, pixels in
    [0, 1]; with --noise, inputs get fixed Gaussian noise (clipped to [0, 1]), targets stay clean.
    """
    profile = cfg.profile_settings
    data = cifar10.load(cfg.cifar_dir, cfg.allow_unverified_pickle)
    order = np.random.default_rng(0).permutation(len(data["x_train"]))
    cut = int(round(0.8 * len(order)))
    idx = {"train": order[:cut], "val": order[cut:]}
    if profile.max_train_windows:
        idx["train"] = idx["train"][: profile.max_train_windows]
    if profile.max_eval_windows:
        idx["val"] = idx["val"][: profile.max_eval_windows]
    clean = {k: data["x_train"][v].astype(np.float32) / 255.0 for k, v in idx.items()}
    test = data["x_test"].astype(np.float32) / 255.0
    clean["test"] = test[: profile.max_eval_windows] if cfg.profile == "smoke" else test

    def noisy(split, x):
        if not cfg.noise:
            return x
        rng = np.random.default_rng([NOISE_SEED, ("train", "val", "test").index(split)])
        return np.clip(x + cfg.noise * rng.standard_normal(x.shape), 0.0, 1.0).astype(np.float32)

    inputs = {k: noisy(k, v) for k, v in clean.items()}
    source = data["source"]

    def evaluate_all(model, folder):
        out = {}
        for split in ("val", "test"):
            metrics, pred = evaluate.evaluate_images(
                model, inputs[split], clean[split], cfg.spatial_lag
            )
            out[split] = {**metrics, "data_source": source}
            if split == "test":  # eight fixed test images for the Figure 4 grid
                np.savez_compressed(
                    folder / "samples.npz",
                    clean=clean[split][:8],
                    input=inputs[split][:8],
                    reconstruction=pred[:8],
                )
        return out

    norm = {
        "pixels": "x / 255",
        "noise_sigma": cfg.noise,
        "noise_seed": NOISE_SEED,
        "data_source": source,
    }
    return Task(
        inputs["train"], clean["train"], inputs["val"], clean["val"], ["rgb"], norm, evaluate_all
    )
