"""From a system's data to what one training run needs: Keras arrays and an evaluation function.

    task = make_task(cfg)                             # or image_task(cfg) for cifar10
    model.fit(**task.fit_data(seed, batch_size), validation_data=(task.xv, task.yv))
    metrics = task.evaluate(task.scored(model), run_folder)  # {split: metrics}, as in metrics.json

A time-series task is its formulation's (`formulations.FORMULATIONS[name].task`: the training
and validation data, the model it builds) with the evaluation every formulation shares (each
split's windows and record, by `evaluate.evaluate_split`) and its formulation's scoring
(`formulations.scored_model`, the one function that training, predict.py and the Python API
score a trained model by). Images: the paper's 80/20 split of the CIFAR-10 training images,
with fixed input noise for the denoising variant.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from whiten import diagnostics, evaluate, formulations
from whiten.data_gen import (
    SIMULATED,
    SYSTEMS,
    cifar10,
    csv_log,
    generate_dataset,
    load_splits,
)
from whiten.formulations.window import Task
from whiten.recipe import CSV, NOISE_SEED, Config

__all__ = ["Task", "ensure_data", "image_task", "make_task"]


def ensure_data(cfg: Config, progress: bool = True, given: dict | None = None):
    """`(System, {split: DataFrame})`: the system's record and splits, generating a simulated
    dataset on first use (never overwriting); a CSV log's record is made from the log (its
    files, or the frames `given` in memory: `csv_log.load`), which must hold one window per
    split, and every part but the training one the windows its residual tests need
    (`evaluate.MIN_WINDOWS`)."""
    if cfg.system == CSV:
        system, frames = csv_log.load(cfg.log_spec, given)
        csv_log.check_length(cfg.log_spec, frames, cfg.lb + cfg.lf)
        csv_log.check_windows(
            cfg.log_spec.name,
            frames,
            system.dt,
            cfg.lb,
            cfg.lf,
            evaluate.MIN_WINDOWS,
            ", or a smaller --lb / --lf",
        )
        return system, frames
    path = cfg.data_path
    if cfg.system in SIMULATED and not path.exists():
        print(
            f"generating {path}/ (first use; python -m data_gen --system {cfg.system})", flush=True
        )
        generate_dataset(
            cfg.system, path, seed=0, progress=progress, process_noise=cfg.process_noise
        )
    if cfg.system not in SIMULATED:
        return SYSTEMS[cfg.system], load_splits(cfg.system, path)
    return SYSTEMS[cfg.system], load_splits(cfg.system, path, process_noise=cfg.process_noise)


def make_task(cfg: Config, given: dict | None = None) -> Task:
    """The task of one formulation's config; `given`: a CSV log's frames in memory, by role
    (data, val, test), in place of its files."""
    if cfg.image:
        return image_task(cfg)
    system, frames = ensure_data(cfg, not cfg.quiet, given)
    task = formulations.FORMULATIONS[formulations.kind(cfg)].task(cfg, system, frames)

    def scoring(model):
        return formulations.scored_model(cfg, system, model, task.normalization)[0]

    return dataclasses.replace(task, evaluate=_evaluation(cfg, system, task.series),
                               scoring=scoring)  # fmt: skip


def _evaluation(cfg: Config, system, series: dict):
    """`evaluate(predictor, folder) -> {split: metrics}` of a time-series task: every split but
    the training one, by `evaluate.evaluate_split`, the same for every formulation."""
    frames, windows, norm = series["frames"], series["windows"], series["norm"]
    prewhiten = [diagnostics.prewhitening_filter(frames["train"][c].to_numpy(float))
                 for c in system.inputs]  # fmt: skip

    scoring = evaluate.Scoring.of(cfg, system, prewhiten=prewhiten or None)

    def evaluate_all(model, folder):
        return {
            split: evaluate.evaluate_split(model, evaluate.Split(w, frames[split], norm), scoring)
            for split, w in windows.items()
            if split != "train"
        }

    return evaluate_all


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
            # the 2-D Ljung-Box score at its default K = 2 for every run, as the tables say
            metrics, pred = evaluate.evaluate_images(model, inputs[split], clean[split])
            out[split] = {**metrics, "data_source": source}
            if split == "test" and folder is not None:  # eight test images for Figure 4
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
