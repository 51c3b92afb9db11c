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
    streamed,
    time_series_task,
    training_batches,
)
from whiten.models import MODELS
from whiten.recipe import Config


def task(cfg: Config, system, frames: dict) -> Task:
    """The one-step formulation (`onestep.py`): sequences of lf teacher-forced one-step samples
    for training; evaluated on the windows of `time_series_task`, run recursively."""
    base = time_series_task(cfg, system, frames)
    profile = cfg.profile_settings
    rel = cfg.relative(system)
    mask = np.array([o in rel for o in system.outputs])
    stream = None
    try:
        if streamed(cfg, frames["train"]):
            from whiten import streaming

            y, u, _ = series_of(frames["train"], system.inputs, system.outputs, rel)
            start = onestep.sequence_starts(frames["train"], system, cfg.lb, cfg.lf)
            start = start[:: profile.train_stride][: profile.max_train_windows]
            scaler = streaming.fit_sequence_scaler(y, u, mask, start, cfg.lb, cfg.lf)
            cut = streaming.sequence_batch(y, u, mask, scaler, cfg.lb, cfg.lf)
            stream = streaming.WindowBatches(start, cut, cfg.resolved.batch_size)
            shapes = stream.shapes
        else:
            xr, yr = onestep.sequences(frames["train"], system, rel, cfg.lb, cfg.lf)
            xr, yr = xr[:: profile.train_stride], yr[:: profile.train_stride]
            if profile.max_train_windows:
                xr, yr = xr[: profile.max_train_windows], yr[: profile.max_train_windows]
            scaler = onestep.OneStepScaler.fit(xr, yr, len(system.outputs))
            shapes = (xr.shape[1:], yr.shape[1:])
        xvr, yvr = onestep.sequences(frames["val"], system, rel, cfg.lb, cfg.lf)
    except ValueError as exc:
        raise DataError(str(exc)) from None
    if profile.max_eval_windows:
        xvr, yvr = xvr[: profile.max_eval_windows], yvr[: profile.max_eval_windows]

    def build(builder, model_cfg):
        core = builder(model_cfg, shapes[0][1:], (1, shapes[1][-1]))
        if cfg.arx_linear and builder is MODELS["mlp"]:  # fitted on the same training samples
            onestep.fix_linear(core, *onestep.least_squares_linear(training_batches(stream, x, y)))
        return onestep.sequence_model(core, cfg.lf)

    def refine(model):  # --rollout: the same network on its own recursive predictions
        return onestep.rollout_model(onestep.core_of(model), cfg.lf, scaler, mask)

    normalization = {"windows": base.normalization, "one_step": scaler.to_dict()}
    x, y = (None, None) if stream else (scaler.inputs(xr), scaler.targets(yr))
    xv, yv = scaler.inputs(xvr), scaler.targets(yvr)
    return Task(x, y, xv, yv, base.outputs, normalization, None, base.series, build, stream,
                refine if cfg.rollout else None)  # fmt: skip


def predictor(cfg: Config, system, model, normalization: dict):
    """The one-step core run recursively, with the run's own scaler."""
    norm = _normalizer(normalization["windows"])
    one_step = normalization["one_step"]
    scaler = onestep.OneStepScaler(**{k: np.asarray(v) for k, v in one_step.items()})
    mask = np.array([o in cfg.relative(system) for o in system.outputs])
    core = onestep.core_of(model)
    return WindowPredictor(onestep.OneStepPredictor(core, scaler, norm, cfg.lb, cfg.lf, mask)), norm
