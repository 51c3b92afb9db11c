"""The formulations, one registry: how a network is trained on a time series, and scored.

    FORMULATIONS[name].task(run, system, frames)        # its training data and its model
    predictor, norm = scored_model(run, system, keras_model, normalization)  # normalization.json
    predictor.predict(x)              # normalized windows (N, lb [+ lf], F) -> (N, lf, C)
    predictor.free_run(y0, u, norm, spec, relative_mask, steps)  # (steps, C), physical units

One module per formulation: `window` (the paper's direct lf-step forecast, whose windows are
the base of the others), `onestep` (a one-step network run recursively) and `simulation` (the
neural state-space model). Every scored model keeps the `Predictor` contract, so
`evaluate.evaluate_split` scores them all alike, with the classical peers: training
(`tasks.Task.scored`), predict.py and the Python API score a trained model by `scored_model`.
A new formulation is a new module and one registry entry.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Protocol, runtime_checkable

import numpy as np

from whiten.formulations import onestep, simulation, window
from whiten.runspec import RunSpec

__all__ = ["FORMULATIONS", "Formulation", "Predictor", "load_model", "scored_model"]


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


def scored_model(run: RunSpec, system, model, normalization: dict):
    """`(predictor, window Normalizer)`: a trained model of the run's formulation as `evaluate`
    scores it, from the model and its normalization.json (`Task.normalization`)."""
    return FORMULATIONS[run.formulation].predictor(run, system, model, normalization)


@dataclass(frozen=True)
class Formulation:
    """One way of training a network on a time series, and of scoring it.

    Attributes:
        task: `task(run, system, frames) -> Task`: its training and validation data from a
            system's splits, and how it builds its Keras model.
        predictor: `predictor(run, system, model, normalization) -> (Predictor, Normalizer)`:
            the trained model (and its normalization.json) as `evaluate` scores it.
    """

    task: Callable
    predictor: Callable


FORMULATIONS = {
    "window": Formulation(window.time_series_task, window.window_predictor),
    "onestep": Formulation(onestep.task, onestep.predictor),
    "simulation": Formulation(simulation.task, simulation.predictor),
}
