"""Runs against a reference row: groups of runs by key, their mean per output, ratios and seed
ranges against the oracle or a peer, the kept seed."""

from __future__ import annotations

import dataclasses

import numpy as np

from whiten.recipe import PEERS
from whiten.report.runs import (
    val_error,
)
from whiten.run_folders import RunKey


def group_mean(ms, split, key, sub=None) -> float:
    """Mean over runs of the channel-mean metric (nan when a run lacks it)."""
    vals = []
    for m in ms:
        v = m["splits"].get(split, {}).get(key)
        v = v.get(sub) if sub and v is not None else v
        if v is None:
            return float("nan")
        vals.append(np.mean(v))
    return float(np.mean(vals))


def groups_of(runs) -> dict:
    """Finished runs by run key (`run_folders.RunKey`: every option but the seed), seeds
    together."""
    groups = {}
    for m in runs:
        groups.setdefault(m["key"], []).append(m)
    return groups


def best_peer(groups: dict):
    """The peer with the lowest validation RMSE (channel mean), or None."""
    peers = [k for k in groups if k.model in PEERS]
    return min(peers, key=lambda k: group_mean(groups[k], "val", "rmse")) if peers else None


def output_ratio(ms, ref_ms, split, metric="rmse") -> float:
    """Mean over outputs of (mean over seeds of the metric) / (the reference's)."""
    if any(split not in m["splits"] for m in (*ms, *ref_ms)):
        return float("nan")
    a = np.mean([m["splits"][split][metric] for m in ms], axis=0)
    b = np.mean([m["splits"][split][metric] for m in ref_ms], axis=0)
    return float(np.mean(a / b))


def seed_ratios(ms, ref_ms, split, metric="rmse") -> list[float]:
    """Per seed that both have: mean over outputs of the metric / the reference's, the spread
    of which says whether a ratio of means is more than seed noise."""
    ref = {m["seed"]: m for m in ref_ms if split in m["splits"]}
    pairs = [(m["splits"][split][metric], ref[m["seed"]]["splits"][split][metric])
             for m in sorted(ms, key=lambda m: m["seed"])
             if m["seed"] in ref and split in m["splits"]]  # fmt: skip
    return [float(np.mean(np.divide(a, b))) for a, b in pairs]


def range_cell(values) -> str:
    if not values or not np.all(np.isfinite(values)):
        return "–"
    lo, hi = f"{min(values):.3f}", f"{max(values):.3f}"
    return lo if lo == hi else f"{lo}-{hi}"


def time_sac_ratio(ms, ref_ms, split, lags: int) -> float:
    """Mean over outputs of the ratio of `sum_{k=1..lags} |ACF_k|` of the 1-step residual series
    in time (its `onestep.acf`, the axis of the classical whiteness test), means over seeds."""
    if any(split not in m["splits"] for m in (*ms, *ref_ms)):
        return float("nan")

    def sac(group):
        acfs = [m["splits"][split]["onestep"]["acf"] for m in group]
        per_seed = [[np.abs(np.asarray(a[1 : lags + 1])).sum() for a in acf] for acf in acfs]
        return np.mean(per_seed, axis=0)

    return float(np.mean(sac(ms) / sac(ref_ms)))


def best_seed(ms, scales):
    """The run of `ms` (seeds of one model) of the lowest validation error (`val_error`)."""
    return min(ms, key=lambda m: val_error([m], scales))


def per_state(ms, ref_ms, split="test_interp") -> str:
    if any(split not in m["splits"] for m in (*ms, *ref_ms)):
        return "–"
    a = np.mean([m["splits"][split]["rmse"] for m in ms], axis=0)
    b = np.mean([m["splits"][split]["rmse"] for m in ref_ms], axis=0)
    return ", ".join(f"{v:.2f}" for v in a / b)


def loss_name(key: RunKey) -> str:
    if not key.network:
        return "least squares" if key.loss == "mse" else "–"
    return "MSE" if key.loss == "mse" else "MSE+LJB"


def excess_ratio(ms_a, ms_b, oracle_ms, split="test_extrap") -> tuple:
    """`(e_a, e_b, e_b / e_a)`: the excess of runs a and b over the estimated-state oracle,
    e = RMSE / oracle RMSE - 1 (mean over outputs, means over seeds), and its ratio; the ratio
    is NaN (undefined) where a is not worse than that oracle (e_a <= 0): it is a better
    predictor than the physics fed a fitted state, and a ratio of two negative excesses would
    read a b that is worse than a as closer to the best possible."""
    e_a = output_ratio(ms_a, oracle_ms, split) - 1
    e_b = output_ratio(ms_b, oracle_ms, split) - 1
    return e_a, e_b, (e_b / e_a if e_a > 0 else float("nan"))


SETTING_WORDS = {
    "pn": (
        "process noise {} N m",
        "a disturbance torque of std {} N m at every step, unknown to the models and to the oracle",
    ),  # fmt: skip
    "pastinputs": (
        "future torque unknown",
        "the paper-literal inputs: past outputs and torques only; the oracle holds the last torque",
    ),  # fmt: skip
}


def setting_words(setting: tuple) -> tuple[str, str]:
    short, long = SETTING_WORDS[setting[0]]
    return short.format(setting[1]), long.format(setting[1])


def setting_of(key: RunKey) -> tuple | None:
    """The pendulum settings where the best predictor is not white, alone on a plain model:
    ('pn', '0.3') (a disturbance torque), ('pastinputs', '') (the future torque unknown)."""
    alone = dataclasses.replace(key, process_noise=0.0, future_inputs=True)
    if alone.options or (key.process_noise and not key.future_inputs):
        return None
    if key.process_noise:
        return ("pn", f"{key.process_noise:g}")
    return None if key.future_inputs else ("pastinputs", "")
