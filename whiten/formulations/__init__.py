"""The formulations, one registry: how a network is trained on a time series, and scored.

    FORMULATIONS[name].task(run, system, frames)        # its training data and its model
    predictor = scored_model(run, system, keras_model, normalization)  # normalization.json
    predictor.predict_windows(w, spec)  # a record's windows -> normalized (N, lf, C)
    predictor.free_run(segment, spec)   # (steps, C), physical units
    predictor.save(folder); load(folder, run, system)  # its model file and normalization.json

One module per formulation: `window` (the paper's direct lf-step forecast, whose windows are
the base of the others), `onestep` (a one-step network run recursively) and `simulation` (the
neural state-space model). Every scored model keeps the `Predictor` contract, so
`evaluate.evaluate_split` scores them all alike, with the classical peers and the oracle
(`oracle.OraclePredictor`): training (`tasks.Task.scored`), predict.py and the Python API score
a trained model by `scored_model`, and read a saved one by `load`.
A new formulation is a new module and one registry entry.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Protocol, runtime_checkable

import numpy as np

from whiten.formulations import onestep, simulation, window
from whiten.model_files import load_model
from whiten.runspec import RunSpec

__all__ = ["FORMULATIONS", "Formulation", "Predictor", "load", "load_model", "scored_model"]


@runtime_checkable
class Predictor(Protocol):
    """What evaluation, predict.py and the API call on every scored model: a window network,
    the one-step network run recursively, the state-space model, a classical peer
    (`scored_model`), and the oracle (`oracle.OraclePredictor`).

    - `look_back`: rows read before a window's first prediction (None: the windows' lb).
    - `norm`: the windows' normalization it was trained with (`data_gen.windows.Normalizer`).
    - `predict_windows(w, spec)`: the windows of a record (`data_gen.windows.Windows`, physical
      units, cut with `spec`) -> normalized predictions `(N, lf, C)` of the next lf samples
      (k steps ahead for k = 1..lf).
    - `free_run(segment, spec)`: `(steps, C)` outputs in physical units, simulated from the
      measured look-back `segment.y0` on the model's own outputs, driven by the input
      `segment.u` alone (`data_gen.windows.Segment`).
    - `count_params()`: its number of fitted parameters.
    - `save(folder)`: its model file and normalization.json, which `load` reads back (the
      oracle, which fits nothing, is remade from its dataset instead).
    """

    norm: object

    @property
    def look_back(self) -> int | None: ...

    def predict_windows(self, w, spec, batch_size=None) -> np.ndarray: ...

    def free_run(self, segment, spec) -> np.ndarray: ...

    def count_params(self) -> int: ...

    def save(self, folder) -> None: ...


def scored_model(run: RunSpec, system, model, normalization: dict) -> Predictor:
    """A trained model of the run's formulation as `evaluate` scores it (a `Predictor`), from
    the model and its normalization.json (`Task.normalization`)."""
    return FORMULATIONS[run.formulation].predictor(run, system, model, normalization)


def load(folder, run: RunSpec, system) -> Predictor:
    """The predictor a folder holds (`Predictor.save`'s files: a run folder's too); the mean
    of several seeds' models (`ensemble.MeanPredictor`) where it holds their members."""
    import dataclasses

    from whiten import ensemble, model_files
    from whiten.data_gen.io import read_json

    if ensemble.is_ensemble(folder):
        return ensemble.load(
            folder, lambda f, seed: load(f, dataclasses.replace(run, seed=seed), system)
        )
    normalization = read_json(folder / model_files.NORMALIZATION)
    return scored_model(run, system, model_files.load(folder), normalization)


@dataclass(frozen=True)
class Formulation:
    """One way of training a network on a time series, and of scoring it.

    Attributes:
        task: `task(run, system, frames) -> Task`: its training and validation data from a
            system's splits, and how it builds its Keras model.
        predictor: `predictor(run, system, model, normalization) -> Predictor`: the trained
            model (with its normalization.json) as `evaluate` scores it.
    """

    task: Callable
    predictor: Callable


FORMULATIONS = {
    "window": Formulation(window.time_series_task, window.window_predictor),
    "onestep": Formulation(onestep.task, onestep.predictor),
    "simulation": Formulation(simulation.task, simulation.predictor),
}
