"""The one-step formulation (`whiten.onestep`): a one-step model trained on sequences of lf
teacher-forced one-step predictions and run recursively over each window; `--rollout` refines
it on its own recursive predictions."""

from __future__ import annotations

import numpy as np

from whiten import onestep
from whiten.data_gen import DataError
from whiten.data_gen.windows import WindowPredictor, series_of
from whiten.formulations.window import (
    Task,
    _normalizer,
    model_config,
    streamed,
    time_series_task,
    training_batches,
)
from whiten.model_files import Saved
from whiten.runspec import RunSpec


def task(run: RunSpec, system, frames: dict) -> Task:
    """The one-step formulation (`onestep.py`): sequences of lf teacher-forced one-step samples
    for training; evaluated on the windows of `time_series_task`, run recursively."""
    base = time_series_task(run, system, frames)
    profile, lb, lf = run.settings, run.window.lb, run.window.lf
    rel = run.window.relative(system)
    mask = np.array([o in rel for o in system.outputs])
    stream = None
    try:
        if streamed(run, frames["train"]):
            from whiten import streaming

            y, u, _ = series_of(frames["train"], system.inputs, system.outputs, rel)
            start = onestep.sequence_starts(frames["train"], system, lb, lf)
            start = start[:: profile.train_stride][: profile.max_train_windows]
            scaler = streaming.fit_sequence_scaler(y, u, mask, start, lb, lf)
            cut = streaming.sequence_batch(y, u, mask, scaler, lb, lf)
            stream = streaming.WindowBatches(start, cut, run.budget.batch_size)
            shapes = stream.shapes
        else:
            xr, yr = onestep.sequences(frames["train"], system, rel, lb, lf)
            xr, yr = xr[:: profile.train_stride], yr[:: profile.train_stride]
            if profile.max_train_windows:
                xr, yr = xr[: profile.max_train_windows], yr[: profile.max_train_windows]
            scaler = onestep.OneStepScaler.fit(xr, yr, len(system.outputs))
            shapes = (xr.shape[1:], yr.shape[1:])
        xvr, yvr = onestep.sequences(frames["val"], system, rel, lb, lf)
    except ValueError as exc:
        raise DataError(str(exc)) from None
    if profile.max_eval_windows:
        xvr, yvr = xvr[: profile.max_eval_windows], yvr[: profile.max_eval_windows]

    def build(builder, net):
        core = builder(model_config(net), shapes[0][1:], (1, shapes[1][-1]))
        if net.arx_linear:  # the mlp's (`OneStepNet`), fitted on the same training samples
            onestep.fix_linear(core, *onestep.least_squares_linear(training_batches(stream, x, y)))
        return onestep.sequence_model(core, lf)

    def refine(model):  # --rollout: the same network on its own recursive predictions
        return onestep.rollout_model(onestep.core_of(model), lf, scaler, mask)

    normalization = {"windows": base.normalization, "one_step": scaler.to_dict()}
    x, y = (None, None) if stream else (scaler.inputs(xr), scaler.targets(yr))
    xv, yv = scaler.inputs(xvr), scaler.targets(yvr)
    return Task(x, y, xv, yv, base.outputs, normalization, None, base.series, build, stream,
                refine if run.model.rollout else None)  # fmt: skip


def predictor(run: RunSpec, system, model, normalization: dict):
    """The one-step core run recursively, with the run's own scaler."""
    norm = _normalizer(normalization["windows"])
    one_step = normalization["one_step"]
    scaler = onestep.OneStepScaler(**{k: np.asarray(v) for k, v in one_step.items()})
    mask = np.array([o in run.window.relative(system) for o in system.outputs])
    core, w = onestep.core_of(model), run.window
    recursive = onestep.OneStepPredictor(core, scaler, norm, w.lb, w.lf, mask)
    return WindowPredictor(recursive, norm, Saved(model, normalization))
