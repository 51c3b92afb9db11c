"""`reports/<name>/REPORT.md` for a system of your own (a CSV log), from its runs' metrics.json.

What a controls engineer asks of a model of a log, answered from the test split only after every
choice was made on the validation split:
- how accurate: RMSE over the look-forward horizon, RRSE of 1-step and lf-step predictions and of
  the free run over the whole test file, for every network and the classical peers;
- which model to use: the one with the lowest validation error, network and peer;
- does MSE+LJB beat MSE: the two paired by seed;
- residual analysis (Ljung, *System Identification*, ch. 16): are the 1-step prediction errors
  white (Ljung-Box test) and independent of past inputs (cross-correlation test)?
and two figures of the same, `figures/<name>_residual_acf.png` and `figures/<name>_input_ccf.png`.

The cross-correlation test: S = N sum_{k=0..M} r_eu(k)^2, compared with chi^2(M + 1), on the
errors and the input after both went through the input's prewhitening filter (an AR model of the
training input, order by AIC: `diagnostics.prewhitened_ccf`, as Ljung's book and MATLAB's
`resid` do), so that it holds for a coloured input as far as that filter whitens the test
input; runs made before the filter was stored fall back to the raw cross-correlation (exact for
a white input only).
"""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path

import numpy as np

from whiten.compare import seed_spread as seed_spread_of
from whiten.data_gen.io import atomic_write_text
from whiten.peers import selection_score
from whiten.report.log_compare import compare_figure, compare_section
from whiten.report.log_residuals import (
    SPLIT,
    ccf_pvalues,
    independence_section,
    input_figure,
    residual_figure,
    shown_runs,
    whiteness_section,
)
from whiten.report.paired import paired
from whiten.report.runs import (
    by_variant,
    default_ljb_variant,
    diverged,
    finished,
    fit_text,
    fmt,
    load_runs,
    model_label,
    plain_scales,
    plural,
    row_label,
    val_error,
)
from whiten.report.tables import _sort_key, free_run_cell, lags_text
from whiten.run_folders import seeds_text

TEST_SPLITS = {"test_interp": "test set", "test_extrap": "extrapolating test set (--test-extrap)"}


def report_path(out: Path, system: str) -> Path:
    return Path(out) / "reports" / system / "REPORT.md"


def write(out: Path, system: str, command: str) -> list[Path]:
    """Write the log's REPORT.md and its two figures; returns the paths (none without runs)."""
    out = Path(out)
    ok = [m for m in finished(load_runs(out, system)) if SPLIT in m["splits"]]
    if not ok:
        return []
    table, log = rows(ok), _log_config(ok)
    shown = shown_runs(ok, table, best(table, False), best(table, True))
    figures = {
        "acf": residual_figure(shown, system, out / "figures" / f"{system}_residual_acf.png"),
        "ccf": input_figure(shown, log, system, out / "figures" / f"{system}_input_ccf.png"),
        "compare": compare_figure(out, system, compared(table), log),
    }
    path = report_path(out, system)
    paired_table = (out / "tables" / f"{system}_paired.md").is_file()  # window networks only
    atomic_write_text(path, document(ok, table, log, system, command, figures, paired_table))
    return [*(p for p in figures.values() if p), path]


# ---- what the document is made of ------------------------------------------------------------


def rows(ok, split=SPLIT) -> list[dict]:
    """One row per model and loss: test metrics averaged over seeds, per output; validation
    error (normalized RMSE, output mean) for the choice of a model; residual tests."""
    out = []
    val, scales = by_variant(ok, "val"), plain_scales(ok)
    for key, ms in by_variant(ok, split).items():
        s = [m["splits"][split] for m in ms]
        fr = [x.get("free_run", {}) for x in s]
        scores = [val_score(m, scales) for m in val.get(key, [])]
        kept = val[key][int(np.argmin(scores))] if scores else None
        n_diverged = sum(map(diverged, fr))
        finite = [f["rrse"] for f in fr if f.get("rrse")]
        row = {
            "key": ms[0]["key"],
            "model_variant": key[0],
            "loss_variant": key[1],
            "loss": ms[0]["loss"],
            "seeds": len(ms),
            "outputs": ms[0]["outputs"],
            "val_rmse_norm": val_error(val[key], scales) if key in val else np.nan,
            "val_score": float(np.mean(scores)) if scores else np.nan,
            # the seed a user keeps: its folder under the results root, runs/<log>/<model>/...
            "kept_run": "/".join(Path(kept["path"]).parts[-5:]) if kept else None,
            "kept_seed": kept["key"].seed if kept else None,
            "kept_split": kept["splits"].get(split) if kept else None,  # that seed's metrics
            "members": kept.get("members") if kept else None,  # an ensemble's seeds
            "rmse": np.mean([x["rmse"] for x in s], axis=0),
            "rrse_1step": np.mean([x["rrse_1step"] for x in s], axis=0),
            "rrse_lf": np.mean([x["rrse_lf"] for x in s], axis=0),
            "sum_autocorr": np.mean([x["sum_autocorr"] for x in s], axis=0),
            # over the seeds whose free run stayed finite; None where a seed has none at all
            "free_run_rrse": np.mean(finite, axis=0)
            if finite and len(finite) + n_diverged == len(fr)
            else None,
            "free_run_diverged": n_diverged,
            "free_run_rrse_seeds": finite,  # each finite seed's, for the spread over seeds
            "free_run_steps": fr[0].get("steps", 0),
            "lb_p_min": np.min([x["onestep"]["lb_pvalue"] for x in s], axis=0),
            "ccf_p_min": np.min([ccf_pvalues(x["onestep"]) for x in s], axis=0),
        }
        out.append(row)
    return sorted(out, key=_sort_key)


def val_score(m, scales) -> float:
    """A run's validation error as the peers choose their lags by (`peers.selection_score`): the
    geometric mean of its normalized k-step RMSE (`val_error`) and its free-run RRSE capped at
    1, a diverged free run counting as 1, so that a model which cannot simulate the log is not
    the one to use however good its k-step forecasts."""
    free = m["splits"]["val"].get("free_run", {})
    rrse = free.get("rrse") if free.get("finite", True) else None
    return selection_score([val_error([m], scales)], rrse)[0]


def best(rows_, network: bool):
    """The row with the lowest validation score (`val_score`, mean over seeds) among networks
    (or among references)."""
    pool = [r for r in rows_ if r["key"].network == network and np.isfinite(r["val_score"])]
    return min(pool, key=lambda r: r["val_score"]) if pool else None


def peer_is_better(net, peer) -> bool:
    """Whether the best peer row scores lower on validation than the best network row: the
    report then says to use the peer."""
    return peer["val_score"] < net["val_score"]


def compared(table) -> list:
    """The rows the compare figure draws: the best network's and the best peer's kept seeds,
    the model to use first (`peer_is_better`)."""
    net, peer = best(table, True), best(table, False)
    rows_ = [r for r in (net, peer) if r is not None and r["kept_run"]]
    return rows_[::-1] if net and peer and peer_is_better(net, peer) else rows_


def _mean(a) -> float:
    return float(np.mean(a)) if a is not None else np.nan


# ---- the document -------------------------------------------------------------------------------


def document(
    ok, table, log: dict, system: str, command: str, figures: dict, paired_table: bool = False
) -> str:
    outputs = table[0]["outputs"]
    lines = [f"# {system}: your log, MSE vs MSE+LJB, networks vs classical peers", ""]
    lines += [f"Built by `{command}` from the runs' metrics.json files.", ""]
    lines += _data_section(log, ok)
    tests = [s for s in TEST_SPLITS if any(s in m["splits"] for m in ok)]
    for split in tests:
        lines += _accuracy_section(table if split == SPLIT else rows(ok, split), outputs, split)
    lines += _choice_section(table)
    lines += compare_section(compared(table), figures)
    for split in tests:
        lines += _ljb_section(ok, system, split)
    lines += whiteness_section(table, outputs, figures)
    lines += independence_section(table, outputs, figures)
    lines += [
        "## Tables",
        "",
        f"Every table of this system is in `tables/{system}_*.md` (and `.csv`): "
        f"`{system}_<split>.md` (RMSE, Std over seeds, ΣAutoCorr, free run per output)"
        + (", " if paired_table else " and ")
        + f"`{system}_<split>_steps.md` (RMSE at every look-forward step, Ljung-Box p)"
        + (f" and `{system}_paired.md` (MSE vs MSE+LJB by seed)." if paired_table else "."),
        "",
    ]
    return "\n".join(lines)


def _log_config(ok) -> dict:
    for m in ok:
        path = Path(m["path"]) / "config.json"
        if path.is_file():
            log = json.loads(path.read_text()).get("log")
            if log:
                return log
    return {}


def _data_section(log: dict, ok) -> list[str]:
    lines = ["## The data", ""]
    if log:
        files = ", ".join(f"{role} `{path}`" for role, (path, _) in log["files"].items())
        order = ("train", "val", "test_interp", "test_extrap")
        samples = ", ".join(f"{s} {log['samples'][s]:,}" for s in order if s in log["samples"])
        lines += [
            f"- files: {files}",
            f"- inputs: {', '.join(log['inputs'])}; outputs: {', '.join(log['outputs'])}",
            f"- sampling time: {log.get('dt', float('nan')):g} (time unit of "
            f"`{log.get('time') or 't'}`, or samples), "
            f"decimated by {log['decimate']}",
            f"- samples per split: {samples} (split in time order; normalization from the "
            "training part only)",
        ]
    seeds = sorted({m["seed"] for m in ok if m["key"].network})
    profiles = sorted({m["profile"] for m in ok})
    lines += [
        f"- profile: {', '.join(profiles)}; network seeds: {', '.join(map(str, seeds)) or '–'}",
        "",
    ]
    return lines


def _accuracy_section(table, outputs, split=SPLIT) -> list[str]:
    steps = max(r["free_run_steps"] for r in table)
    lines = [
        f"## Accuracy on the {TEST_SPLITS[split]}",
        "",
        "Per output: RMSE (physical units, mean over the look-forward steps), RRSE of the "
        "1-step and of the last-step predictions, RRSE of the free run (the model simulated on "
        f"its own outputs over {steps:,} test samples, from the true first window only), and "
        f"ΣAutoCorr (sum of |ACF| at lags {lags_text(table)} along the horizon, what LJB "
        "minimizes). RRSE = sqrt(Σ e² / Σ (y - ȳ)²): 0 is perfect, 1 is no better than the mean; "
        "the free run's fit = 100 (1 - RRSE) %, MATLAB `compare`'s (100 perfect, 0 the mean). "
        "Means over seeds "
        "(the free run's over the seeds whose free run stayed finite; the others are counted).",
        "",
    ]
    cols = ["RMSE", "RRSE 1-step", "RRSE last step", "RRSE free run", "fit % free run", "ΣAC"]
    header = "| Model | seeds | " + " | ".join(f"{o} {c}" for o in outputs for c in cols) + " |"
    lines += [header, "|" + "---|" * (2 + len(cols) * len(outputs))]
    for r in table:
        cells = []
        for c in range(len(outputs)):
            fr = r["free_run_rrse"][c] if r["free_run_rrse"] is not None else None
            cells += [
                fmt(r["rmse"][c]),
                fmt(r["rrse_1step"][c]),
                fmt(r["rrse_lf"][c]),
                free_run_cell(fr, r["free_run_diverged"], r["seeds"]),
                fit_text(fr),
                fmt(r["sum_autocorr"][c]),
            ]
        lines.append(f"| {row_label(r['key'])} | {r['seeds']} | " + " | ".join(cells) + " |")
    return [*lines, ""]


def _choice_section(table) -> list[str]:
    net, peer = best(table, True), best(table, False)
    lines = ["## Which model to use", ""]
    if not net or not peer:
        return [*lines, "Needs at least one network and one peer.", ""]
    lines.append(
        "Chosen on the validation split only, by the score the peers choose their lags by: the "
        "geometric mean of the normalized k-step RMSE and the free-run RRSE capped at 1 (a "
        "diverged free run counts as 1), mean over outputs and seeds, so that a model that "
        f"cannot simulate the log is not chosen: the best network is **{row_label(net['key'])}** "
        f"({fmt(net['val_score'])}), the best classical peer **{row_label(peer['key'])}** "
        f"({fmt(peer['val_score'])})."
    )
    if peer_is_better(net, peer):
        lower = (f"{net['val_score'] / peer['val_score']:.3g}x lower than the best network's"
                 if peer["val_score"] > 0 else "0")  # fmt: skip
        lines.append(
            f"**On this log the peer is the model to use:** its validation score is {lower}. "
            f"Its run is `{peer['kept_run']}/`: its terms are in the run's config.json "
            "(`terms`), its coefficients in peer.json; `python predict.py --run <that folder> "
            "--data NEW.csv` applies it to a new log (in Python: "
            "`whiten.Identifier.from_run(<that folder>)`)" + _kept_figures(peer) + " The best "
            f"network's run, {_which_run(net)}, is `{net['kept_run']}/`" + _kept_figures(net)
        )
    elif net["kept_run"]:
        means = "" if net["key"].members else " (the figures below are means over seeds)"
        lines.append(
            f"Its run to use on a new log is `{net['kept_run']}/` in this results folder, "
            f"{_which_run(net)}{means}: "
            "`python predict.py --run <that folder> --data NEW.csv` (in Python: "
            "`whiten.Identifier.from_run(<that folder>)`)" + _kept_figures(net)
        )
    lines += [*seed_spread(net, table), ""]
    for what, key in (("k-step RMSE", "rmse"), ("free-run RRSE", "free_run_rrse")):
        a, b = _mean(net[key]), _mean(peer[key])
        if not (np.isfinite(a) and np.isfinite(b)) or b == 0:
            continue
        verdict = "better" if a < b else "worse"
        lines.append(
            f"- test {what}, means over seeds: network {fmt(a)}, peer {fmt(b)}: the network is "
            f"{max(a, b) / min(a, b):.2f}x {verdict}"
            + (_diverged_note(net) if key == "free_run_rrse" else "")
            + "."
        )
    return [*lines, ""]


def _which_run(row) -> str:
    """What the row's run to use is: its seed of the lowest validation score, or the mean of
    its seeds' models (an ensemble row, `RunKey.members`)."""
    if row["key"].members:
        return f"the mean of the simulations of seeds {seeds_text(row['members'])}"
    return "the seed of the lowest validation score"


def seed_spread(row, table=()) -> list[str]:
    """How much the network's test free run owes to its seed: the median, min and max over its
    seeds of the free-run RRSE, per output, beside the seed kept on validation; for an ensemble
    row, over the seeds it averages (their own row in `table`), beside their mean."""
    kept = "the seed kept on validation"
    if row["key"].members:
        single = dataclasses.replace(row["key"], members=0)
        seeds = next((r for r in table if r["key"] == single), None)
        if seeds is None:
            return []
        kept = f"the mean of the simulations of seeds {seeds_text(row['members'])}"
        row = {**seeds, "kept_split": row["kept_split"]}
    per_seed = np.array(row["free_run_rrse_seeds"], dtype=float)
    free = (row["kept_split"] or {}).get("free_run", {})
    if len(per_seed) < 2 or not free.get("rrse"):
        return []
    text = lambda a: " / ".join(map(fmt, a))  # noqa: E731  (per output)
    med, lo, hi = seed_spread_of(per_seed).values()
    left = row["free_run_diverged"]
    return ["", (
        f"Over the best network's {plural(len(per_seed), 'seed')} with a "
        f"finite free run{f' ({left} diverged)' if left else ''}, its test free-run RRSE is "
        f"{text(med)} at the median (min {text(lo)}, max {text(hi)}); {kept} has "
        f"{text(free['rrse'])} (fit {' / '.join(map(fit_text, free['rrse']))} %)."
    )]


def _kept_figures(row) -> str:
    """The kept seed's own test figures, what predict.py gives on the test file."""
    m = row["kept_split"]
    if not m:
        return "."
    free = m.get("free_run", {})
    rrse = "diverged" if diverged(free) else fmt(None)  # or: no free run
    rrse = " / ".join(map(fmt, free["rrse"])) if free.get("rrse") else rrse
    rmse = " / ".join(map(fmt, m["rmse"]))
    return f"; that run's own test figures: k-step RMSE {rmse}, free-run RRSE {rrse}."


def _diverged_note(row) -> str:
    k = row["free_run_diverged"]
    return f" ({k} of the network's {row['seeds']} seeds diverged, left out)" if k else ""


def _ljb_section(ok, system, split=SPLIT) -> list[str]:
    ljb = default_ljb_variant(system)
    single = [m for m in ok if not m["key"].members]  # an ensemble's seeds are paired already
    pairs = [p for metric in ("rmse", "sum_autocorr") for p in paired(single, split, ljb, metric)]
    lines = [f"## Does MSE+LJB beat MSE? ({TEST_SPLITS[split]})", ""]
    if not pairs:
        return [*lines, f"No network was trained with both MSE and MSE+LJB ({ljb}).", ""]
    lines += [
        f"Each network trained with MSE and with MSE + λ·LJB ({ljb}), the same seeds; ratio = "
        "LJB / MSE of the test metric (below 1: LJB lower), 95% t-interval over seeds, paired "
        "t-test p.",
        "",
        "| Model | metric | seeds | MSE | MSE+LJB | ratio | 95% CI | p |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for p in pairs:
        lines.append(
            f"| {model_label(p['key'])} | {p['metric']} | {p['pairs']} | "
            f"{fmt(p['mse_mean'])} | {fmt(p['ljb_mean'])} | {p['ratio_mean']:.3f} | "
            f"[{fmt(p['ratio_lo'])}, {fmt(p['ratio_hi'])}] | {fmt(p['p_paired_t'])} |"
        )
    rmse = [p for p in pairs if p["metric"] == "rmse"]
    better = sum(p["ratio_mean"] < 1 and p["ratio_hi"] < 1 for p in rmse)
    worse = sum(p["ratio_mean"] > 1 and p["ratio_lo"] > 1 for p in rmse)
    lines += [
        "",
        f"On {split} RMSE, LJB is lower with a 95% interval below 1 for {better} of "
        f"{plural(len(rmse), 'network')}, higher with an interval above 1 for {worse}; the rest "
        "are within what the seeds allow (with a single seed there is no interval).",
        "",
    ]
    return lines
