"""Tables built only from `metrics.json` files (the training/reporting contract).

Writes, per system:
- `tables/<system>_<split>.md|csv`: the paper's table shape (rows Dense, RNN, 1D-CNN, LSTM and
  their LJB versions; per state RMSE, Std over seeds, sum AutoCorr), next to the paper's numbers
  from `paper_tables.csv`;
- `tables/<system>_paired.md|csv`: MSE vs MSE+LJB paired across seeds (ratio, 95% interval, p);
- `tables/dc_motor_regularizers_<split>.md` for the dropout / L2 study (paper Tables 7-8);
- `tables/<system>_ljb_weight.md|csv`: the LSTM's LJB-weight sweep and the validation-only rule;
- `tables/cifar10_test.md|csv`: the autoencoder (paper Table 6);
- `tables/<system>_failed.md`: runs whose loss became NaN;
and the figures of `report.figures`.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from whiten.recipe import ORACLES
from whiten.report import figures
from whiten.report.images import image_tables
from whiten.report.paired import paired, paired_tables
from whiten.report.paper import PAPER_CSV, paper_rows
from whiten.report.runs import (
    by_variant,
    csv_text,
    default_ljb_variant,
    diverged,
    finished,
    fmt,
    load_runs,
    model_rank,
    row_label,
    systems_with_runs,
    write_file,
)
from whiten.report.sweep import sweep_tables

__all__ = ["PAPER_CSV", "build_tables", "summarize", "table_markdown"]

PAPER_TABLES = {  # (system, split) -> paper table number
    ("pendulum", "test_interp"): 1,
    ("pendulum", "test_extrap"): 2,
    ("double_pendulum", "test_interp"): 3,
    ("dc_motor", "test_interp"): 4,
    ("dc_motor", "test_extrap"): 5,
}
REGULARIZER_TABLES = {"test_interp": 7, "test_extrap": 8}
SPLIT_TITLES = {
    "val": "validation",
    "test_interp": "interpolating test",
    "test_extrap": "extrapolating test",
}



def summarize(runs, split):
    """Aggregate ok runs by (model_variant, loss_variant): mean/std over seeds, per state."""
    groups = by_variant(runs, split)
    rows = []
    for (mv, lv), ms in groups.items():
        rmse = np.array([m["splits"][split]["rmse"] for m in ms])
        sac = np.array([m["splits"][split]["sum_autocorr"] for m in ms])
        fr = [m["splits"][split].get("free_run", {}) for m in ms]
        fr_rmse = [f["rmse"] for f in fr if f.get("rmse")]
        row = {
            "key": ms[0]["key"],
            "model_variant": mv,
            "loss_variant": lv,
            "model": ms[0]["model"],
            "loss": ms[0]["loss"],
            "seeds": len(ms),
            "outputs": ms[0]["outputs"],
        }
        for c, name in enumerate(ms[0]["outputs"]):
            row[f"{name}_rmse"] = rmse[:, c].mean()
            row[f"{name}_std"] = rmse[:, c].std(ddof=1) if len(ms) > 1 else np.nan
            row[f"{name}_sumac"] = sac[:, c].mean()
            row[f"{name}_freerun"] = np.mean([f[c] for f in fr_rmse]) if fr_rmse else np.nan
        row["freerun_diverged"] = sum(map(diverged, fr))  # left out above
        rows.append(row)
    return rows


def _sort_key(row):
    network = row["key"].network  # the oracle and the peers first, in MODEL_ORDER
    return (
        network,
        row["loss"] not in ("mse", "none"),
        row["loss"] if network else "",
        model_rank(row["key"]),
        row["model_variant"],
        row["loss_variant"],
    )




def _paper_markdown(table: int, n_states: int) -> str:
    df = paper_rows(table)
    if df.empty:
        return ""
    lines = [f"Paper, Table {table} (published numbers, for comparison only):", ""]
    header = (
        "| Model | "
        + " | ".join(f"S{s} RMSE | S{s} Std | S{s} ΣAC" for s in range(n_states))
        + " |"
    )
    lines += [header, "|" + "---|" * (1 + 3 * n_states)]
    for (model, loss, reg), g in df.groupby(["model", "loss", "regularizer"], sort=False):
        name = model + ("" if reg == "none" else f" [{reg}]") + (" (LJB)" if loss != "mse" else "")
        vals = []
        for s in range(n_states):
            for metric in ("rmse", "std", "sum_autocorr"):
                v = g[(g["state"] == f"state-{s}") & (g["metric"] == metric)]["value"]
                vals.append(str(v.iloc[0]) if len(v) else "–")
        lines.append(f"| {name} | " + " | ".join(vals) + " |")
    return "\n".join(lines) + "\n"


ORACLE_TEXT = (
    " Oracle rows: the system's own simulator from the true state (the measurement-noise floor) "
    "or from a state estimated from the look-back (`oracle.py`);"
)
PEER_TEXT = (
    " ARX and NARX: classical peers (`peers.py`), one-step models iterated over the horizon with "
    "the known input, orders chosen on validation. Every row is evaluated by the same code on "
    "the same windows."
)


def reference_text(rows) -> str:
    """What the reference rows of a table are: the oracles (a simulated system's), the peers."""
    models = {r["key"].model for r in rows if not r["key"].network}
    if not models:
        return ""
    return (ORACLE_TEXT if models & set(ORACLES) else "") + PEER_TEXT


ONESTEP_TEXT = (
    " Rows [onestep]: one-step networks (`onestep.py`) run recursively over the horizon with the "
    "known input; their LJB term acts on consecutive one-step residuals in time (the axis of the "
    "classical whiteness test), the window models' along the look-forward horizon."
)
ROLLOUT_TEXT = (
    " Rows [onestep-rollout]: the same networks refined after that training on their own "
    "recursive predictions over the lf steps (`--rollout`; kept where the validation simulation "
    "error fell), whose LJB term then acts on those simulated residuals."
)

ARXLIN_TEXT = (
    " Rows [onestep-arxlin]: one-step MLPs whose linear map is fixed to the least-squares "
    "one-step (ARX) fit of the training samples (`--arx-linear`); only their tanh layers are "
    "trained, on what that linear predictor leaves."
)


SIM_TEXT = (
    " Rows [sim]: neural state-space models (`simulation.py`: an encoder of the look-back, a "
    "state update and an output map) trained on their simulation error over --horizon steps; "
    "their free run encodes once and simulates the whole segment, and their LJB term acts on "
    "the simulated residuals along that horizon."
)


def lags_text(rows) -> str:
    """The lags the rows' ΣAutoCorr is taken over: "1-5" ("1" at lf 2), or each look-forward's,
    named, where the rows' differ ("1-3 (lf 4), 1-5 (lf 10)")."""
    by_lf = {r["key"].lf: r["key"].score_lags for r in rows} or {10: 5}
    text = {lf: "1" if n == 1 else f"1-{n}" for lf, n in sorted(by_lf.items())}
    if len(set(text.values())) == 1:
        return next(iter(text.values()))
    return ", ".join(f"{t} (lf {lf})" for lf, t in text.items())


def table_markdown(rows, outputs, title, command, paper_table=None) -> str:
    lines = [
        f"# {title}",
        "",
        f"Built by `{command}` from the runs' metrics.json files.",
        "RMSE: mean over the look-forward steps of the per-step RMSE, physical units, "
        "averaged over seeds; Std: standard deviation of that RMSE over seeds; ΣAC: "
        f"sum over lags {lags_text(rows)} of |pooled autocorrelation| along the look-forward axis; "
        "free-run: RMSE of the model simulated on its own predictions, over the seeds whose "
        "free run stayed finite (the others are counted: k of n diverged)."
        + reference_text(rows)
        + (ONESTEP_TEXT if any("onestep" in r["key"].options for r in rows) else "")
        + (ARXLIN_TEXT if any(r["key"].arx_linear for r in rows) else "")
        + (ROLLOUT_TEXT if any(r["key"].rollout for r in rows) else "")
        + (SIM_TEXT if any("sim" in r["key"].options for r in rows) else ""),
        "",
    ]
    header = (
        "| Model | seeds | "
        + " | ".join(f"{o} RMSE | {o} Std | {o} ΣAC | {o} free-run" for o in outputs)
        + " |"
    )
    lines += [header, "|" + "---|" * (2 + 4 * len(outputs))]
    for r in sorted(rows, key=_sort_key):
        vals = []
        for o in outputs:
            vals += [
                fmt(r[f"{o}_rmse"]),
                fmt(r[f"{o}_std"]),
                fmt(r[f"{o}_sumac"]),
                free_run_cell(r[f"{o}_freerun"], r.get("freerun_diverged", 0), r["seeds"]),
            ]
        lines.append(f"| {row_label(r['key'])} | {r['seeds']} | " + " | ".join(vals) + " |")
    lines.append("")
    if paper_table:
        lines.append(_paper_markdown(paper_table, len(outputs)))
    return "\n".join(lines)


def free_run_cell(rmse, diverged: int, seeds: int) -> str:
    """A free-run figure over the finite seeds, and how many seeds diverged (tables, REPORT.md)."""
    if not diverged:
        return fmt(rmse)
    if diverged == seeds:
        return "diverged"
    return f"{fmt(rmse)} ({diverged} of {seeds} diverged)"











# ---- images (paper Table 6, Figure 4) ------------------------------------------------------------





def build_tables(out: Path, systems=None, command=None) -> list:
    """Write every table and figure for the given systems (default: all with runs)."""
    out = Path(out)
    command = command or f"python -m report --out {out}"
    written = []
    for system in systems_with_runs(out) if systems is None else systems:
        runs = load_runs(out, system)
        _failed_table(out, system, runs, written)
        ok = finished(runs)
        if not ok:
            continue
        if system == "cifar10":
            image_tables(out, ok, command, written)
            continue
        ljb = default_ljb_variant(system)
        main_runs = [
            m
            for m in ok
            if m["loss_variant"] in ("none", "mse", ljb) or m["loss"] == "mse+ljb-scaled"
        ]
        plain = [m for m in main_runs if m["key"].plain]
        tabled = [m for m in main_runs if m["key"].formulation_only]
        pairs = []
        for split in ok[0]["splits"]:
            _split_table(out, system, split, tabled, command, written)
            pairs += [
                p for metric in ("rmse", "sum_autocorr") for p in paired(plain, split, ljb, metric)
            ]
            if system == "dc_motor" and split in REGULARIZER_TABLES:
                lstm = [
                    m for m in main_runs if m["model"] == "lstm" and m["loss"] != "mse+ljb-scaled"
                ]
                _regularizer_table(out, split, lstm, command, written)
        if pairs:
            paired_tables(out, system, ljb, pairs, command, written)
        sweep_tables(out, system, ok, command, written)
        for kind, stem in (("onestep", "acf_lstm"), ("lookforward", "acf_lookforward_lstm")):
            fig = figures.acf_figure(
                ok, system, ljb, out / "figures" / f"{system}_{stem}.png", kind
            )
            if fig:
                written.append(fig)
    return written


def _failed_table(out, system, runs, written):
    failed = [m for m in runs if m.get("status") != "ok"]
    if failed:
        lines = [f"# {system}: failed runs", ""] + [
            f"- {m['path']}: {m.get('reason')}" for m in failed
        ]
        write_file(out / "tables" / f"{system}_failed.md", "\n".join(lines) + "\n", written)


def _split_table(out, system, split, runs, command, written):
    """`<system>_<split>.md|csv`: the paper's table shape, next to the paper's numbers."""
    rows = summarize(runs, split)
    if not rows:
        return
    table = PAPER_TABLES.get((system, split))
    title = f"{system}: {SPLIT_TITLES.get(split, split)} set" + (
        f" (paper Table {table})" if table else ""
    )
    stem = out / "tables" / f"{system}_{split}"
    outputs = rows[0]["outputs"]
    markdown = table_markdown(rows, outputs, title, command, table)
    write_file(stem.with_suffix(".md"), markdown, written)
    write_file(stem.with_suffix(".csv"), csv_text(rows), written)
    steps = step_rows(runs, split)
    steps_stem = out / "tables" / f"{system}_{split}_steps"
    markdown = steps_markdown(steps, outputs, title, command)
    write_file(steps_stem.with_suffix(".md"), markdown, written)
    write_file(steps_stem.with_suffix(".csv"), csv_text(steps), written)


def step_rows(runs, split) -> list[dict]:
    """Per model: RMSE at every look-forward step and the 1-step residuals' Ljung-Box p, per
    output (mean over seeds; p: the lowest and highest seed)."""
    groups = by_variant(runs, split)
    rows = []
    for (mv, lv), ms in groups.items():
        steps = np.mean([m["splits"][split]["rmse_per_step"] for m in ms], axis=0)  # (lf, C)
        p = np.array([m["splits"][split]["onestep"]["lb_pvalue"] for m in ms])  # (seeds, C)
        row = {"key": ms[0]["key"], "model_variant": mv, "loss_variant": lv}
        row.update(loss=ms[0]["loss"], seeds=len(ms), outputs=ms[0]["outputs"])
        for c, name in enumerate(ms[0]["outputs"]):
            for j in range(steps.shape[0]):
                row[f"{name}_rmse_step{j + 1}"] = float(steps[j, c])
            row[f"{name}_lb_p_min"], row[f"{name}_lb_p_max"] = (
                float(p[:, c].min()),
                float(p[:, c].max()),
            )
        rows.append(row)
    return rows


def steps_markdown(rows, outputs, title, command) -> str:
    lines = [
        f"# {title}: RMSE per look-forward step",
        "",
        f"Built by `{command}` from the runs' metrics.json files. RMSE at each step j of the "
        "look-forward horizon (physical units, mean over seeds), and the Ljung-Box p-value "
        "(statsmodels, 5 lags) of the 1-step residuals over time (lowest - highest seed; above "
        "0.05: white at the 5% level).",
        "",
    ]
    n_steps = max(sum(1 for k in r if k.startswith(f"{outputs[0]}_rmse_step")) for r in rows)
    for o in outputs:
        lines += [
            f"## {o}",
            "",
            "| Model | seeds | "
            + " | ".join(f"step {j}" for j in range(1, n_steps + 1))
            + " | Ljung-Box p |",
            "|" + "---|" * (n_steps + 3),
        ]
        for r in sorted(rows, key=_sort_key):
            cells = [fmt(r.get(f"{o}_rmse_step{j}")) for j in range(1, n_steps + 1)]  # short lf: –
            p = f"{r[f'{o}_lb_p_min']:.2g} - {r[f'{o}_lb_p_max']:.2g}"
            lines.append(
                f"| {row_label(r['key'])} | {r['seeds']} | " + " | ".join(cells) + f" | {p} |"
            )
        lines.append("")
    return "\n".join(lines)


def _regularizer_table(out, split, lstm_runs, command, written):
    """dc_motor_regularizers_<split>.md: LSTM with dropout / L2 (paper Tables 7-8)."""
    rows = summarize(lstm_runs, split)
    if not any(not r["key"].plain for r in rows):
        return
    t = REGULARIZER_TABLES[split]
    title = f"dc_motor: LSTM with dropout / L2, {SPLIT_TITLES[split]} set (paper Table {t})"
    write_file(
        out / "tables" / f"dc_motor_regularizers_{split}.md",
        table_markdown(rows, rows[0]["outputs"], title, command, t),
        written,
    )
