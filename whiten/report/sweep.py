"""The LSTM's LJB-weight sweep (`<system>_ljb_weight.md|csv` and its figure) and the
validation-only rule that picks a weight."""

from __future__ import annotations

from collections import defaultdict

import numpy as np
import pandas as pd

from whiten.report import figures
from whiten.report.runs import fmt, write_file

SWEEP_TOLERANCE = 1.10  # validation RMSE may grow at most 10% over lambda = 0


def sweep_rows(runs, model="lstm", loss="mse+ljb"):
    """Per weight (0 = MSE): mean and std over seeds of channel-mean RMSE and sum AutoCorr."""
    groups = defaultdict(list)
    for m in runs:
        if m.get("status") != "ok" or m["model_variant"] != model:
            continue
        if m["loss"] == "mse" or m["loss"] == loss:
            groups[m["key"].weight].append(m)
    rows = []
    for w in sorted(groups):
        ms = groups[w]
        row = {"weight": w, "seeds": len(ms), "seed_list": sorted(m["seed"] for m in ms)}
        for split in ("val", "test_interp", "test_extrap"):
            if split not in ms[0]["splits"]:
                continue
            for metric in ("rmse", "sum_autocorr"):
                vals = [float(np.mean(m["splits"][split][metric])) for m in ms]
                row[f"{split}_{metric}"] = float(np.mean(vals))
                row[f"{split}_{metric}_std"] = (
                    float(np.std(vals, ddof=1)) if len(vals) > 1 else np.nan
                )
        rows.append(row)
    return rows


def choose_weight(rows):
    """Validation-only rule: among weights whose validation RMSE is within SWEEP_TOLERANCE of
    lambda = 0, the one with the lowest validation sum AutoCorr (lambda = 0 if none)."""
    base = next((r for r in rows if r["weight"] == 0), None)
    if base is None:
        return None
    ok = [r for r in rows if r["val_rmse"] <= SWEEP_TOLERANCE * base["val_rmse"]]
    return min(ok, key=lambda r: r["val_sum_autocorr"])["weight"]


def sweep_markdown(rows, rows_scaled, system, command):
    chosen = choose_weight(rows)
    lines = [
        f"# {system}: LSTM, LJB weight sweep",
        "",
        f"Built by `{command}`. λ = 0 is the MSE model. Channel-mean RMSE (physical units) "
        "and ΣAutoCorr, mean ± std over seeds. Selection uses the validation split only: "
        f"among weights whose validation RMSE is within {SWEEP_TOLERANCE:.2f}x of λ = 0, "
        "the lowest validation ΣAutoCorr.",
        "",
        f"**Chosen on validation: λ = {chosen:g}**"
        if chosen is not None
        else "No λ = 0 run: nothing chosen.",
        "",
        "| form | λ | seeds | val RMSE | val ΣAC | interp RMSE | interp ΣAC | extrap RMSE | "
        "extrap ΣAC |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for form, rs in (("MSE + λ·LJB", rows), ("MSE·(1 + λ·LJB)", rows_scaled)):
        for r in rs:
            cells = []
            for split in ("val", "test_interp", "test_extrap"):
                for metric in ("rmse", "sum_autocorr"):
                    k = f"{split}_{metric}"
                    cells.append(f"{fmt(r.get(k))} ± {fmt(r.get(k + '_std'))}" if k in r else "–")
            lines.append(f"| {form} | {r['weight']:g} | {r['seeds']} | " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def sweep_tables(out, system, ok, command, written):
    """<system>_ljb_weight.md|csv and its figure, when the LSTM was run at more than one weight."""
    rows = sweep_rows(ok)
    if len(rows) <= 2:
        return
    scaled = [r for r in sweep_rows(ok, loss="mse+ljb-scaled") if r["weight"] > 0]
    stem = out / "tables" / f"{system}_ljb_weight"
    write_file(stem.with_suffix(".md"), sweep_markdown(rows, scaled, system, command), written)
    write_file(stem.with_suffix(".csv"), pd.DataFrame(rows + scaled).to_csv(index=False), written)
    fig = figures.sweep_figure(rows, scaled, system, out / "figures" / f"{system}_ljb_weight.png")
    if fig:
        written.append(fig)
