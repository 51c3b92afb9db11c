"""How a trained network of each formulation is scored: one function per formulation, the same
for the run that trains it (`tasks.Task.scored`), predict.py and the Python API.

    predictor, norm = scored_model(cfg, system, keras_model, normalization)  # normalization.json
    predictor.predict(x)              # normalized windows (N, lb [+ lf], F) -> (N, lf, C)
    predictor.free_run(y0, u, norm, spec, relative_mask, steps)  # (steps, C), physical units

Every predictor has `predict` and `__call__` over the normalized windows of `data_gen.windows`
and `free_run` over a record (`predict_on_batch`, `count_params` where it has them), so
`evaluate.evaluate_split` scores them all alike: a window model as it is and a one-step network
run recursively with its own scaler (`onestep.OneStepPredictor`), both freely run `lf` samples
per call (`data_gen.windows.WindowPredictor`), and the state-space model with its one-call
free run (`simulation.SimulationPredictor`). The training halves are in `tasks.py`.
"""

from __future__ import annotations

from typing import Protocol, runtime_checkable

import numpy as np

from whiten.data_gen.windows import Normalizer, WindowPredictor
from whiten.recipe import Config


@runtime_checkable
class Predictor(Protocol):
    """What evaluation, predict.py and the API call on every formulation's scored model: a
    window network, the one-step network run recursively, the state-space model, a classical
    peer (`scored_model`), and the oracle's per-window simulator (`oracle.py`) in its own way.

    - `look_back`: rows read before a window's first prediction (None: the windows' lb).
    - `predict(x)`: normalized windows `(N, lb [+ lf], F)` -> normalized predictions
      `(N, lf, C)` of the next lf samples (k steps ahead for k = 1..lf).
    - `free_run(y0, u, norm, spec, relative_mask, steps)`: `(steps, C)` outputs in physical
      units, simulated from the measured look-back `y0` on the model's own outputs, driven by
      the input `u` alone.
    - `count_params()`: its number of fitted parameters.
    """

    @property
    def look_back(self) -> int | None: ...

    def predict(self, x, batch_size=None, verbose=0) -> np.ndarray: ...

    def free_run(self, y0, u, norm, spec, relative_mask, steps: int) -> np.ndarray: ...

    def count_params(self) -> int: ...


def kind(cfg: Config) -> str:
    """The formulation of one run's config: "auto" (a built-in system's default, or a stored
    config made before there were others) is the window formulation."""
    return cfg.formulation if cfg.formulation in PREDICTORS else "window"


def load_model(path):
    """A run's saved `model.keras` (uncompiled: scoring needs no loss). Keras finds a custom
    layer only once its registering decorator has run, so the simulation model's module is
    imported first, in a fresh process too."""
    import keras

    from whiten import (
        onestep,
        simulation,  # noqa: F401  registers NeuralStateSpace and its residual MLPs
    )

    onestep.Rollout  # noqa: B018  registers the one-step rollout layer
    return keras.models.load_model(path, compile=False)


def scored_model(cfg: Config, system, model, normalization: dict):
    """`(predictor, window Normalizer)`: a trained model of cfg's formulation as `evaluate` scores
    it, from the model and its normalization.json (`Task.normalization`)."""
    return PREDICTORS[kind(cfg)](cfg, system, model, normalization)


def _normalizer(d: dict) -> Normalizer:
    return Normalizer(**{k: np.asarray(v) for k, v in d.items()})


def window_predictor(cfg: Config, system, model, normalization: dict):
    """A window model (or a peer) is scored as it is; its free run: `lf` samples per call."""
    return WindowPredictor(model), _normalizer(normalization)


def one_step_predictor(cfg: Config, system, model, normalization: dict):
    """The one-step core run recursively, with the run's own scaler."""
    from whiten import onestep

    norm = _normalizer(normalization["windows"])
    one_step = normalization["one_step"]
    scaler = onestep.OneStepScaler(**{k: np.asarray(v) for k, v in one_step.items()})
    mask = np.array([o in cfg.relative(system) for o in system.outputs])
    core = onestep.core_of(model)
    return WindowPredictor(onestep.OneStepPredictor(core, scaler, norm, cfg.lb, cfg.lf, mask)), norm


def simulation_predictor(cfg: Config, system, model, normalization: dict):
    """The state-space model: windows of any horizon, a free run in one call."""
    from whiten import simulation

    return simulation.SimulationPredictor(model, cfg.lf), _normalizer(normalization)


PREDICTORS = {
    "window": window_predictor,
    "onestep": one_step_predictor,
    "simulation": simulation_predictor,
}
