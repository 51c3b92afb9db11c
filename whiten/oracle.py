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
prediction none of those to come. Both variants go through
`evaluate.window_metrics` and `evaluate.free_run_scores`, the networks' metric code.
"""

from __future__ import annotations

import numpy as np

from whiten import recipe
from whiten.data_gen import split_rng
from whiten.data_gen.io import read_json
from whiten.evaluate import first_windows, free_run_scores, free_run_segment, window_metrics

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


def evaluate_split(kind, run, system, meta, split, w, df, norm) -> dict:
    """Metrics of one oracle variant on one split, as for a network (`evaluate.evaluate_split`)."""
    profile, window = run.settings, run.window
    noise = bool(meta.get("noise", True))
    states = split_states(system, meta, split) if kind == "true" else None
    if states is not None and len(states) != len(df):
        raise ValueError(f"{split}: {len(df)} rows but the seed re-simulates {len(states)}")
    w = first_windows(w, profile.max_eval_windows)
    pred = window_predictions(kind, system, w, states, noise, window.future_inputs)
    out = window_metrics(w, (pred - norm.y_mean) / norm.y_std, norm, window.score_lags)
    segment = free_run_segment(
        df, window.spec, system.inputs, system.outputs, system.relative, profile.free_run_steps
    )
    if segment is None:
        out["free_run"] = {"steps": 0}
        return out
    a, y, u, _, steps = segment
    lb = window.lb
    rows = np.array([a + lb - 1])
    state = start_states(kind, system, y[None, :lb], u[None, :lb], rows, states, noise)
    u_run = u[lb - 1 : lb - 1 + steps][None]
    if not window.future_inputs:
        u_run = np.repeat(u[None, lb - 1 : lb], steps, axis=1)
    sim = system.oracle.predict(state, u_run, y[None, lb - 1], noise)[0]
    out["free_run"] = free_run_scores(sim, y[lb:])
    return out


def evaluate_all(kind: str, task) -> dict:
    """Every evaluation split of a time-series task (what `task.evaluate` gives a network)."""
    series = task.series
    run, system = series["run"], series["system"]
    meta = read_json(run.data.path / "meta.json")
    return {
        split: evaluate_split(
            kind, run, system, meta, split, w, series["frames"][split], series["norm"]
        )
        for split, w in series["windows"].items()
        if split != "train"
    }
