"""The oracle rows: the system's own simulator, started at each window's last observed instant and
driven by the window's known future actuation, predicts the look-forward horizon.

- `oracle_true`, "Oracle (true state)": started from the noise-free state the generator had at
  that instant, hidden states included (the small pendulum, the gear's play), re-simulated from
  the dataset's seed (`System.oracle.true_states`). It predicts the noise-free outputs, so its
  errors are the targets' measurement noise alone: the floor set by that noise.
- `oracle_est`, "Oracle (estimated state)": started from a state estimated from the window's noisy
  look-back only (`System.oracle.estimate`, e.g. a least-squares fit of the look-back's initial
  state through the simulator): what perfect physics reaches from what a model sees.

With the paper-literal inputs (`--no-future-inputs`) the oracle knows only the past, as a model
does: it holds the last actuation over the horizon. With process noise (`--process-noise`) it
does not know the disturbance torque either: the true state carries the disturbances so far, the
prediction none of those to come. Both variants are predictors (`OraclePredictor`) scored by
`evaluate.evaluate_split`, the networks' metric code.
"""

from __future__ import annotations

import numpy as np

from whiten import recipe
from whiten.data_gen import split_rng
from whiten.data_gen.io import read_json
from whiten.evaluate import Scoring, Split, evaluate_split

ORACLES = dict(zip(recipe.ORACLES, ("true", "estimated"), strict=True))  # name -> state kind


def split_states(system, meta: dict, split: str) -> np.ndarray:
    """The true state of every row of a split, re-simulated from the dataset's seed."""
    n = meta["sizes"][split]
    options = {"process_noise": meta["process_noise"]} if meta.get("process_noise") else {}
    return system.oracle.true_states(split, n, split_rng(meta["seed"], split), **options)


def start_states(kind: str, system, y_hist, u_hist, rows, states, noise: bool) -> np.ndarray:
    """The states the oracle starts from: true (`states[rows]`) or estimated from the look-back."""
    if kind == "true":
        return states[rows]
    return system.oracle.estimate(y_hist, u_hist, noise)


def window_predictions(kind, system, w, states, noise, future_inputs) -> np.ndarray:
    """Predictions `(N, lf, C)` in the windows' coordinates (drifting outputs relative to y_t)."""
    y_hist = w.y_hist + w.offset[:, None, :]  # the measured look-back
    lf = w.y_next.shape[1]
    u_future = w.u_future if future_inputs else np.repeat(w.u_hist[:, -1:], lf, axis=1)
    state = start_states(kind, system, y_hist, w.u_hist, w.start, states, noise)
    pred = system.oracle.predict(state, u_future, y_hist[:, -1], noise)
    return pred - w.offset[:, None, :]


class OraclePredictor:
    """An oracle variant on one split (`formulations.Predictor`): the system's simulator from
    the true state of the split's rows (`states`, re-simulated from the dataset's seed) or from
    a state estimated from each look-back. It fits nothing, so it has no file to save: it is
    remade from its dataset (`predictor`)."""

    look_back = None  # the windows' own

    def __init__(self, kind: str, system, states, noise: bool, future_inputs: bool, norm):
        self.kind, self.system, self.states, self.noise = kind, system, states, noise
        self.future_inputs, self.norm = future_inputs, norm

    def count_params(self) -> int:
        return 0

    def predict_windows(self, w, spec, batch_size=None) -> np.ndarray:
        """Normalized predictions `(N, lf, C)` of a split's windows (`window_predictions`)."""
        pred = window_predictions(self.kind, self.system, w, self.states, self.noise,
                                  self.future_inputs)  # fmt: skip
        return (pred - self.norm.y_mean) / self.norm.y_std

    def free_run(self, seg, spec) -> np.ndarray:
        """`(steps, C)`: the simulator started at the segment's look-back (its true state at
        `seg.start`, or one estimated from `seg.y0`) and driven by `seg.u` (held at its last
        look-back value with the paper-literal inputs)."""
        lb, u, steps = spec.lb, seg.u, seg.steps
        state = start_states(self.kind, self.system, seg.y0[None], u[None, :lb],
                             np.array([seg.start]), self.states, self.noise)  # fmt: skip
        u_run = u[lb - 1 : lb - 1 + steps][None]
        if not self.future_inputs:
            u_run = np.repeat(u[None, lb - 1 : lb], steps, axis=1)
        return self.system.oracle.predict(state, u_run, seg.y0[None, -1], self.noise)[0]

    def save(self, folder) -> None:
        raise TypeError("an oracle fits nothing to save: it is remade from its dataset")


def predictor(kind: str, task, split: str) -> OraclePredictor:
    """An oracle variant on one split of a task's simulated dataset (its meta.json)."""
    series = task.series
    run, system, df = series["run"], series["system"], series["frames"][split]
    meta = read_json(run.data.path / "meta.json")
    noise = bool(meta.get("noise", True))
    states = split_states(system, meta, split) if kind == "true" else None
    if states is not None and len(states) != len(df):
        raise ValueError(f"{split}: {len(df)} rows but the seed re-simulates {len(states)}")
    return OraclePredictor(kind, system, states, noise, run.window.future_inputs, series["norm"])


def evaluate_all(kind: str, task) -> dict:
    """Every evaluation split of a time-series task, by the metric code of every network
    (`evaluate.evaluate_split`, with no prewhitening filter: what the oracle tables show)."""
    series = task.series
    scoring = Scoring.of(series["run"], series["system"])
    return {
        split: evaluate_split(predictor(kind, task, split), Split(w, series["frames"][split]),
                              scoring)  # fmt: skip
        for split, w in series["windows"].items()
        if split != "train"
    }
