"""Runs as the report sees them: every `metrics.json` under `<out>/runs/`, with its key parsed once.

Also the small text helpers every table and sentence uses (number format, plurals, ordinals), so
that generated sentences are tested in one place.
"""

from __future__ import annotations

import dataclasses
import json
from collections import defaultdict
from pathlib import Path

import numpy as np
import pandas as pd

from whiten import compare
from whiten.data_gen.io import DataError, atomic_write_text
from whiten.recipe import CSV, DEFAULT_LJB_WEIGHT, LABELS, MODEL_ORDER, ORACLES, PEERS
from whiten.run_folders import RunKey


def load_runs(out: Path, system: str | None = None) -> list[dict]:
    """Every finished run's metrics.json (failed ones included, with status 'failed').

    Each gets `path` (its folder) and `key`, the `run_folders.RunKey` its metrics.json holds
    (system, model, formulation, options, loss, weight, lags, estimator, seed): no folder name
    is parsed.
    """
    root = Path(out) / "runs"
    pattern = f"{system}/*/*/seed*/metrics.json" if system else "*/*/*/seed*/metrics.json"
    runs = []
    for path in sorted(root.glob(pattern)):
        if path.parent.name.endswith(".partial"):  # a run killed before it was published
            continue
        m = json.loads(path.read_text())
        m["path"] = str(path.parent)
        if "key" not in m:
            raise DataError(
                f"{path}: no run key; a run made before keys were stored: run "
                "`python scripts/backfill_run_keys.py` once"
            )
        m["key"] = RunKey.from_json(m["key"])
        runs.append(m)
    return runs


def plain_scales(runs) -> dict[str, np.ndarray]:
    """Per system, the output scales its validation errors are compared in: rmse / rmse_norm
    (the window normalizer's output std) of one reference run: a plain peer (ARX, NARX, made on
    the plain windows of every system), else a plain network, else any run without `--delta`;
    never an oracle, whose RMSE can be near zero. A `--delta` run's rmse_norm is in units of its
    own targets, the changes from the last observation, whose std is 6x smaller than the plain
    one on the double pendulum's angle: ranked by its own rmse_norm it would lose to a run of the
    same RMSE."""
    scales = {}
    order = sorted(runs, key=lambda m: (m["key"].model not in PEERS, not m["key"].plain))
    for m in order:  # plain peers, plain networks, then networks with options other than delta
        key, v = m["key"], m["splits"].get("val", {})
        if key.system in scales or key.delta or key.model in ORACLES or "rmse_norm" not in v:
            continue
        rmse, norm = np.asarray(v["rmse"], dtype=float), np.asarray(v["rmse_norm"], dtype=float)
        if np.all(norm > 1e-6) and np.all(np.isfinite(rmse / norm)):
            scales[key.system] = rmse / norm
    return scales


def val_error(ms, scales: dict) -> float:
    """The validation error models are chosen by: validation RMSE over the system's reference
    output scale (`plain_scales`), mean over outputs and runs; nan when a run lacks it. It is a
    run's own rmse_norm where the run is normalized like the reference (any plain run, any
    option but --delta or another look-back / look-forward), and where the system has no
    reference run."""
    vals = []
    for m in ms:
        v = m["splits"].get("val", {})
        if "rmse_norm" not in v:
            return float("nan")
        scale = scales.get(m["key"].system)
        own = scale is None or len(scale) != len(v["rmse"])
        vals.append(np.mean(v["rmse_norm"] if own else np.asarray(v["rmse"]) / scale))
    return float(np.mean(vals))


def finished(runs) -> list[dict]:
    return [m for m in runs if m.get("status") == "ok"]


def systems_with_runs(out: Path) -> list[str]:
    return sorted(p.name for p in (Path(out) / "runs").glob("*") if p.is_dir())


def default_ljb_variant(system: str) -> str:
    """The loss folder of the main tables' LJB runs, e.g. 'mse+ljb-w0.001' (a CSV log's name:
    the csv default)."""
    return ljb_twin(RunKey(system, "mlp")).loss_variant


def ljb_twin(key: RunKey) -> RunKey:
    """The key of the main tables' MSE+LJB run of the same model (`default_ljb_variant`)."""
    weight = DEFAULT_LJB_WEIGHT.get(key.system, DEFAULT_LJB_WEIGHT[CSV])
    return key.with_loss("mse+ljb", weight)


def model_label(key: RunKey) -> str:
    """'LSTM', 'LSTM [do0.1-rd0.25]', 'MLP [sim], mean of 3 seeds' (`RunKey.members`)."""
    label = LABELS.get(key.model, key.model)
    options = dataclasses.replace(key, members=0).options
    label += " [" + "-".join(options) + "]" if options else ""
    return label + (f", mean of {key.members} seeds" if key.members else "")


def row_label(key: RunKey) -> str:
    """A table row: the model label and the loss, e.g. 'LSTM (LJB)', 'LSTM (LJB-scaled, 1)'."""
    label = model_label(key)
    if key.loss == "mse+ljb-scaled":
        label += f" (LJB-scaled, {weight_text(key)})"
    elif key.loss == "mse+ljb":
        label += " (LJB)"
    return label


def weight_text(key: RunKey) -> str:
    """The weight as its folder name writes it, with any loss options: '0.001', '1-L3'."""
    return "-".join([f"{key.weight:g}", *key.loss_options])


def noise_of(key: RunKey) -> str | None:
    """The input-noise sigma of an image run as its folder writes it ('0.1'), or None."""
    return f"{key.noise:g}" if key.noise else None


def model_rank(key: RunKey) -> int:
    """Row order of a model family."""
    return MODEL_ORDER.index(key.model) if key.model in MODEL_ORDER else len(MODEL_ORDER)


def diverged(free_run: dict) -> bool:
    """Whether a split's free run (its metrics.json entry) left the finite numbers: it counts as
    diverged, not as missing (a split too short for one has no free run at all)."""
    return free_run.get("finite") is False


def fmt(x) -> str:
    """Three significant digits; small numbers in exponent form; a dash for missing values."""
    if x is None or (isinstance(x, float) and not np.isfinite(x)):
        return "–"
    return f"{x:.3g}" if abs(x) >= 1e-3 or x == 0 else f"{x:.2e}"


def fit_text(rrse) -> str:
    """The fit % of a free-run RRSE, 100 (1 - RRSE) (`whiten.compare.fit_percent`), to one
    decimal, as MATLAB's `compare` shows it; a dash for a missing one (a diverged run)."""
    if rrse is None or not np.isfinite(rrse):
        return "–"
    return f"{float(compare.fit_percent(rrse)):.1f}"


def plural(n: int, word: str, words: str | None = None) -> str:
    """'1 seed', '2 seeds', '0 seeds'."""
    return f"{n} {word if n == 1 else words or word + 's'}"


def ordinal(n: int) -> str:
    """1st, 2nd, 3rd, 4th, 11th, 12th, 13th, 21st, 22nd, 101st, 111th."""
    suffix = "th" if 10 <= n % 100 <= 20 else {1: "st", 2: "nd", 3: "rd"}.get(n % 10, "th")
    return f"{n}{suffix}"


# ---- what every table writer shares ---------------------------------------------------------


def write_file(path: Path, text: str, written: list):
    atomic_write_text(path, text)
    written.append(path)


def csv_text(rows) -> str:
    return pd.DataFrame(rows).drop(columns=["key", "outputs"], errors="ignore").to_csv(index=False)


def by_variant(runs, split) -> dict:
    """Finished runs that have `split`, by (model_variant, loss_variant): the seeds of a row."""
    groups = defaultdict(list)
    for m in runs:
        if m.get("status") == "ok" and split in m["splits"]:
            groups[(m["model_variant"], m["loss_variant"])].append(m)
    return groups
