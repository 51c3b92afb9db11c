"""From a system's data to what one training run needs: Keras arrays and an evaluation function.

    task = make_task(run)                             # a run of the formulation (`RunSpec`)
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
from whiten.recipe import NOISE_SEED
from whiten.runspec import RunSpec

__all__ = ["Task", "ensure_data", "image_task", "make_task"]


def ensure_data(run: RunSpec, progress: bool = True, given: dict | None = None):
    """`(System, {split: DataFrame})`: the system's record and splits, generating a simulated
    dataset on first use (never overwriting); a CSV log's record is made from the log (its
    files, or the frames `given` in memory: `csv_log.load`), which must hold one window per
    split, and every part but the training one the windows its residual tests need
    (`evaluate.MIN_WINDOWS`)."""
    data, lb, lf = run.data, run.window.lb, run.window.lf
    if data.log is not None:
        system, frames = csv_log.load(data.log, given)
        csv_log.check_length(data.log, frames, lb + lf)
        csv_log.check_windows(
            data.log.name,
            frames,
            system.dt,
            lb,
            lf,
            evaluate.MIN_WINDOWS,
            ", or a smaller --lb / --lf",
        )
        return system, frames
    path, name = data.path, data.system
    if name in SIMULATED and not path.exists():
        print(f"generating {path}/ (first use; python -m data_gen --system {name})", flush=True)
        generate_dataset(name, path, seed=0, progress=progress, process_noise=data.process_noise)
    if name not in SIMULATED:
        return SYSTEMS[name], load_splits(name, path)
    return SYSTEMS[name], load_splits(name, path, process_noise=data.process_noise)


def make_task(run: RunSpec, given: dict | None = None, progress: bool = False) -> Task:
    """The task of a run's formulation, which every run of that formulation in one command
    shares (`task_key`); `given`: a CSV log's frames in memory, by role (data, val, test), in
    place of its files; `progress`: a bar while a simulated dataset is generated."""
    if run.data.image:
        return image_task(run)
    system, frames = ensure_data(run, progress, given)
    task = formulations.FORMULATIONS[run.formulation].task(run, system, frames)
    normalization = task.normalization  # the closure holds this, not a second Task

    def scoring(model):
        return formulations.scored_model(run, system, model, normalization)

    series = task.series
    checked = _free_run_error(run, system, series, scoring)
    return dataclasses.replace(task, evaluate=_evaluation(run, system, series), scoring=scoring,
                               free_run_error=checked)  # fmt: skip


def task_key(run: RunSpec) -> tuple:
    """What a run's task depends on (the runs of one formulation in a command share one task):
    its data, window, formulation (the one-step `rollout`, the simulation model's `horizon`),
    how its batches are made and its profile; not its loss, seed, family nor what acts when the
    model is built (`Task.model`)."""
    from whiten.runspec import OneStepNet, SimulationNet

    model, form = run.model, (run.formulation,)
    if isinstance(model, OneStepNet):
        form += (model.rollout,)
    elif isinstance(model, SimulationNet):
        form += (model.horizon,)
    return (run.data, run.window, form, run.profile)


def _free_run_error(run: RunSpec, system, series: dict, scoring):
    """`free_run_error(model)`: the free-run error of a model in training
    (`evaluate.free_run_error`) over the whole longest episode of the validation part, through
    the predictor and free run of its evaluation (`ensure_data` made sure that the part holds
    one)."""
    checked = evaluate.Scoring.of(run, system, free_run_steps=10**12)
    val = evaluate.Split(series["windows"]["val"], series["frames"]["val"])

    def free_run_error(model) -> float:
        return evaluate.free_run_error(scoring(model), val, checked)

    return free_run_error


def _evaluation(run: RunSpec, system, series: dict):
    """`evaluate(predictor, folder, free_runs=None) -> {split: metrics}` of a time-series task:
    every split but the training one, by `evaluate.evaluate_split`, the same for every
    formulation; `free_runs` (a dict) gets each test split's free run
    (`evaluate.free_run_frame`: what the compare figure draws)."""
    frames, windows = series["frames"], series["windows"]
    prewhiten = [diagnostics.prewhitening_filter(frames["train"][c].to_numpy(float))
                 for c in system.inputs]  # fmt: skip

    scoring = evaluate.Scoring.of(run, system, prewhiten=prewhiten or None)

    def evaluate_all(model, folder, free_runs: dict | None = None):
        out = {}
        for split, w in windows.items():
            if split == "train":
                continue
            kept = {}
            out[split] = evaluate.evaluate_split(model, evaluate.Split(w, frames[split]), scoring,
                                                 keep=kept)  # fmt: skip
            if free_runs is not None and split.startswith("test"):
                free_runs[split] = evaluate.free_run_frame(
                    frames[split], system.outputs, run.window.lb, kept["segment"], kept["sim"]
                )
        return out

    return evaluate_all


def image_task(run: RunSpec) -> Task:
    """CIFAR-10: the paper's 80/20 split of the training images, the 10,000 test images, pixels in
    [0, 1]; with --noise, inputs get fixed Gaussian noise (clipped to [0, 1]), targets stay clean.
    """
    profile, noise = run.settings, run.data.noise
    data = cifar10.load(run.data.cifar_dir, run.data.allow_unverified_pickle)
    order = np.random.default_rng(0).permutation(len(data["x_train"]))
    cut = int(round(0.8 * len(order)))
    idx = {"train": order[:cut], "val": order[cut:]}
    if profile.max_train_windows:
        idx["train"] = idx["train"][: profile.max_train_windows]
    if profile.max_eval_windows:
        idx["val"] = idx["val"][: profile.max_eval_windows]
    clean = {k: data["x_train"][v].astype(np.float32) / 255.0 for k, v in idx.items()}
    test = data["x_test"].astype(np.float32) / 255.0
    clean["test"] = test[: profile.max_eval_windows] if run.profile == "smoke" else test

    def noisy(split, x):
        if not noise:
            return x
        rng = np.random.default_rng([NOISE_SEED, ("train", "val", "test").index(split)])
        return np.clip(x + noise * rng.standard_normal(x.shape), 0.0, 1.0).astype(np.float32)

    inputs = {k: noisy(k, v) for k, v in clean.items()}
    source = data["source"]

    def evaluate_all(model, folder, free_runs=None):  # an image has no free run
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
        "noise_sigma": noise,
        "noise_seed": NOISE_SEED,
        "data_source": source,
    }
    return Task(
        inputs["train"], clean["train"], inputs["val"], clean["val"], ["rgb"], norm, evaluate_all
    )
