"""The simulation formulation (`whiten.simulation`, SUBNET's structure): an encoder, a state
update and an output map trained on their simulated outputs over T = --horizon steps."""

from __future__ import annotations

from whiten import simulation
from whiten.data_gen import DataError
from whiten.data_gen.windows import arrays, make_windows, segments
from whiten.formulations.window import Task, _normalizer, time_series_task
from whiten.model_files import Saved
from whiten.runspec import RunSpec


def task(run: RunSpec, system, frames: dict) -> Task:
    """The simulation formulation (`simulation.py`): windows of lb look-back rows and T = --horizon
    simulated steps for training and early stopping, normalized like the lf-step windows of
    `time_series_task` (the same Normalizer), on which it is evaluated with every other model."""
    base = time_series_task(run, system, frames)
    profile, norm, rel = run.settings, base.series["norm"], run.window.relative(system)
    spec = simulation.training_spec(run.window.spec, run.model.horizon)
    arrays_of = {}
    for split in ("train", "val"):
        df = frames[split]
        longest = max(b - a for a, b in segments(df["t"].to_numpy(), system.dt))
        if longest < spec.lb + spec.lf:
            raise DataError(
                f"{split}: its longest episode has {longest} samples; --lb {spec.lb} + --horizon "
                f"{spec.lf} = {spec.lb + spec.lf} are needed ({spec.lb + spec.lf - longest} short)"
            )
        w = make_windows(df, system.inputs, system.outputs, system.dt, spec, rel)
        x_split, y_split = arrays(w, norm, spec)
        arrays_of[split] = (simulation.with_horizon_rows(x_split, spec.lb, spec.lf), y_split)
    x, y = arrays_of["train"]  # every window (deepSI's subsections): not the profile's stride
    if profile.max_train_windows:
        x, y = x[: profile.max_train_windows], y[: profile.max_train_windows]
    xv, yv = arrays_of["val"]
    if profile.max_eval_windows:
        xv, yv = xv[: profile.max_eval_windows], yv[: profile.max_eval_windows]
    n_out, n_u = len(system.outputs), len(system.inputs)

    def build(builder, net):  # the run's `SimulationNet`
        return simulation.build_simulation(spec.lb, n_out, n_u, net.nx, net.width)

    return Task(x, y, xv, yv, base.outputs, base.normalization, None, base.series, build)


def predictor(run: RunSpec, system, model, normalization: dict):
    """The state-space model: windows of any horizon, a free run in one call."""
    norm, saved = _normalizer(normalization), Saved(model, normalization)
    return simulation.SimulationPredictor(model, run.window.lf, norm, saved)
