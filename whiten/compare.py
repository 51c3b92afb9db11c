"""The measured output against free-run simulations, with each model's fit, as MATLAB's `compare`.

    fit = 100 (1 - ||y - ŷ|| / ||y - ȳ||)  %     per output, over the simulated samples

100 is a perfect simulation, 0 one no better than the output's mean, below 0 worse than it.
It is 100 (1 - RRSE) of the same samples (`fit_percent`), the RRSE of the tables.

`figure(measured, sims, outputs, path)` draws, per output, the whole simulated record with the
zoomed window shaded, the zoom (its first `ZOOM` samples), and each model's error below, each
model's fit in the legend: REPORT.md (`report.log_report`), predict.py and the API
(`Identifier.compare`) draw the same figure from a free-run frame (`evaluate.free_run_frame`:
`t`, the outputs and `<y>_sim`), which the run store keeps for each test split
(`write_free_runs`, `FREE_RUN`) and the report reads back (`read_free_run`).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from whiten.data_gen.io import save_figure, write_csv

ZOOM = 300  # samples in the zoomed window: a few hundred, where a long record is a solid band
FREE_RUN = "free_run_{split}.csv"  # a test split's free run: t, the outputs and <y>_sim


def write_free_runs(free_runs: dict, folder) -> None:
    """Each test split's free run (`core.Fitted.free_runs`) into `folder`."""
    for split, frame in free_runs.items():
        if frame is not None:
            write_csv(frame, folder / FREE_RUN.format(split=split))


def read_free_run(folder, split: str):
    """A run folder's free run of `split` as a frame, or None (a run made before they were
    kept, an oracle's, or a split too short for one)."""
    import pandas as pd

    path = Path(folder) / FREE_RUN.format(split=split)
    return pd.read_csv(path) if path.is_file() else None


def fit_percent(rrse):
    """MATLAB compare's fit, 100 (1 - RRSE), per output; None stays None (a diverged run)."""
    if rrse is None:
        return None
    return 100.0 * (1.0 - np.asarray(rrse, dtype=float))


def seed_spread(per_seed) -> dict:
    """Per output, the median, min and max over seeds of a per-seed metric `(seeds, outputs)`
    (the test free run's RRSE): how much a model owes to its seed, as REPORT.md and the API's
    `seed_spread` state it beside the kept model's fit."""
    a = np.asarray(per_seed, dtype=float).reshape(len(per_seed), -1)
    return {"median": np.median(a, axis=0), "min": a.min(axis=0), "max": a.max(axis=0)}


def fit_of(y, sim) -> np.ndarray:
    """The fit `(C,)` of simulated outputs `sim` `(N, C)` against the measured `y` `(N, C)`:
    100 (1 - ||y - ŷ|| / ||y - ȳ||) per output (NaN for a constant output)."""
    y, sim = np.asarray(y, dtype=float), np.asarray(sim, dtype=float)
    spread = np.linalg.norm(y - y.mean(axis=0), axis=0)
    err = np.linalg.norm(y - sim, axis=0)
    with np.errstate(divide="ignore", invalid="ignore"):
        return 100.0 * (1.0 - err / np.where(spread > 0, spread, np.nan))


def figure(measured, sims: dict, outputs, path=None, title: str = "", time: str | None = None):
    """The compare figure; returns the matplotlib Figure (saved to `path` if given).

    Args:
        measured: a frame with `t` and the outputs (the simulated samples' rows).
        sims: label -> a frame with `<y>_sim` per output on the same rows (`measured`'s index).
        outputs: the output columns, one block of three axes each.
        time: the name of the time column in the axis label (default `t`).
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    outputs = list(outputs)
    t = measured["t"].to_numpy(dtype=float)
    n = len(t)
    zoom = slice(0, min(ZOOM, n))
    y_all = measured[outputs].to_numpy()
    fits = {label: fit_of(y_all, _sim(f, outputs)) for label, f in sims.items()}
    heights = [2.2, 2.2, 1.3] * len(outputs)
    fig, axes = plt.subplots(3 * len(outputs), 1, figsize=(11, sum(heights) * 0.9),
                             gridspec_kw={"height_ratios": heights}, squeeze=False)  # fmt: skip
    for c, name in enumerate(outputs):
        full, near, err = axes[3 * c : 3 * c + 3, 0]
        y = measured[name].to_numpy(dtype=float)
        for ax, rows in ((full, slice(None)), (near, zoom)):
            ax.plot(t[rows], y[rows], color="k", lw=1.0, label="measured")
        for k, (label, frame) in enumerate(sims.items()):
            sim = frame[f"{name}_sim"].to_numpy(dtype=float)
            legend = f"{label} (fit {fits[label][c]:.1f}%)"
            for ax, rows in ((full, slice(None)), (near, zoom)):
                ax.plot(t[rows], sim[rows], color=f"C{k}", lw=0.9, label=legend)
            err.plot(t, y - sim, color=f"C{k}", lw=0.8, label=label)
        full.axvspan(t[zoom][0], t[zoom][-1], color="0.9", zorder=0)
        full.set_ylabel(name)
        full.set_title(f"{name}: the whole free run ({n:,} samples)", fontsize=9, loc="left")
        near.set_ylabel(name)
        near.set_title(f"zoom: its first {len(t[zoom]):,} samples (shaded above)", fontsize=9,
                       loc="left")  # fmt: skip
        err.axhline(0.0, color="0.6", lw=0.6)
        err.set_ylabel("error")
        err.set_title("measured - simulated", fontsize=9, loc="left")
        near.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=8, frameon=False)
    axes[-1, 0].set_xlabel(time or "t")
    if title:
        fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    if path is not None:
        save_figure(fig, path)
    return fig


def _sim(frame, outputs) -> np.ndarray:
    return frame[[f"{o}_sim" for o in outputs]].to_numpy(dtype=float)
