"""The residual tests of a log's REPORT.md: are the 1-step errors white (Ljung-Box) and
independent of past inputs (the prewhitened cross-correlation test), as tables and as the
figures `figures/<name>_residual_acf.png` and `figures/<name>_input_ccf.png`."""

from __future__ import annotations

from pathlib import Path

import numpy as np
from scipy import stats

from whiten import diagnostics
from whiten.report.runs import (
    plural,
    row_label,
)

ALPHA = 0.05
SPLIT = "test_interp"  # residual tests and figures; accuracy and LJB also on test_extrap if given


def p_text(p: float) -> str:
    """A p-value: two digits; below 1e-16 (what double precision resolves) as '< 1e-16'."""
    return "< 1e-16" if p < 1e-16 else f"{p:.2g}"


def ccf_pvalues(onestep: dict) -> np.ndarray:
    """Per output: the cross-correlation test's p-value, the lowest over the inputs (1 with no
    input)."""
    white = "ccf_white" in onestep  # prewhitened (exact for any input); else the raw CCF
    per_output = onestep["ccf_white"] if white else diagnostics.ccf_per_output(onestep)
    if not per_output:
        return np.ones(len(onestep["lb_pvalue"]))
    n = onestep["n_white"] if white else [onestep["n"]] * len(per_output[0])
    out = []
    for per_input in per_output:
        ps = [float(stats.chi2.sf(n_i * np.sum(np.square(r)), len(r)))
              for r, n_i in zip(per_input, n, strict=True)]  # fmt: skip
        out.append(min(ps))
    return np.array(out)


def figure(figures, name) -> list[str]:
    path = figures.get(name)
    if not path:
        return []
    rel = Path("..") / ".." / "figures" / Path(path).name
    return [f"![{name}]({rel.as_posix()})", ""]


def test_table(table, outputs, column: str, key: str, yes: str, no: str) -> list[str]:
    """Per model: the p-values `row[key]` per output and the verdict (`yes` when none is below
    ALPHA)."""
    lines = [
        "| Model | " + " | ".join(f"{o} {column}" for o in outputs) + " | verdict |",
        "|---|" + "---|" * (len(outputs) + 1),
    ]
    for r in table:
        verdict = yes if np.all(r[key] >= ALPHA) else no
        cells = " | ".join(p_text(x) for x in r[key])
        lines.append(f"| {row_label(r['key'])} | {cells} | {verdict} |")
    return lines


def whiteness_section(table, outputs, figures) -> list[str]:
    lines = [
        "## Are the prediction errors white?",
        "",
        "A model that has captured everything predictable in the output leaves 1-step-ahead "
        "prediction errors that are white: uncorrelated with their own past. The Ljung-Box test "
        "(statsmodels, 5 lags) on the 1-step errors over the test file says whether what is "
        f"left is distinguishable from white noise: p below {ALPHA} means it is not white (the "
        "model misses dynamics, or the noise is coloured and a noise model is missing). The "
        "lowest p over seeds.",
        "",
        *test_table(table, outputs, "Ljung-Box p", "lb_p_min", "white", "not white"),
    ]
    n_white = sum(bool(np.all(r["lb_p_min"] >= ALPHA)) for r in table)
    lines += ["", f"White 1-step errors: {n_white} of {plural(len(table), 'model')}.", ""]
    return lines + figure(figures, "acf")


def independence_section(table, outputs, figures) -> list[str]:
    lines = [
        "## Are the prediction errors independent of the input?",
        "",
        "Errors correlated with past inputs mean input-output dynamics the model has not "
        "captured, whatever the noise. Cross-correlation of the 1-step errors with each input "
        "at lags 0-40 (input leading), both first filtered by the inverse of an AR model of "
        "the training input (prewhitening, as MATLAB's `resid`), so that the test holds for a "
        "coloured input too; S = N Σ r²(k) against χ²(41); the lowest p over inputs and seeds; "
        f"p below {ALPHA}: dependent. The figure shows the raw cross-correlation.",
        "",
        *test_table(table, outputs, "p", "ccf_p_min", "independent", "input left in the errors"),
    ]
    return [*lines, "", *figure(figures, "ccf")]


# ---- figures --------------------------------------------------------------------------------


def shown_runs(ok, table, peer, net):
    """(row, lowest-seed run) of the best peer, the best network (rows of `table`, by
    validation) and that network with the other loss."""
    picks = [r for r in (peer, net) if r]
    if net:
        twin = [
            r
            for r in table
            if r["key"].model_variant == net["key"].model_variant
            and r["key"].loss_variant != net["key"].loss_variant
            and r["key"].network
        ]
        picks += twin[:1]
    shown = []
    for r in picks:
        runs = [
            m
            for m in ok
            if m["key"].model_variant == r["key"].model_variant
            and m["key"].loss_variant == r["key"].loss_variant
        ]
        shown.append((r, min(runs, key=lambda m: m["seed"])))
    return shown


def residual_figure(shown, system, path):
    series = {}
    for r, m in shown:
        one = m["splits"][SPLIT]["onestep"]
        for c, name in enumerate(m["outputs"]):
            rho = np.array(one["acf"][c])
            band = np.full(rho.size, one["band"][c])
            band[0] = 0
            label = (
                f"{row_label(r['key'])} · {name} · Ljung-Box p = {one['lb_pvalue'][c]:.2g} "
                f"(seed {m['seed']})"
            )
            series[label] = (rho, band)
    if not series:
        return None
    title = f"{system}: ACF of the 1-step prediction errors, test set, with the 95% band"
    return diagnostics.plot_acf(series, path, title=title)


def input_figure(shown, log, system, path):
    inputs = log.get("inputs") or ["u"]
    series = {}
    for r, m in shown:
        one = m["splits"][SPLIT]["onestep"]
        per_output = diagnostics.ccf_per_output(one)
        for c, name in enumerate(m["outputs"][: len(per_output)]):
            for i, rho in enumerate(per_output[c]):
                rho = np.array(rho)
                band = np.full(rho.size, one["band"][c])
                label = f"{row_label(r['key'])} · e({name}) vs {inputs[i]} (seed {m['seed']})"
                series[label] = (rho, band)
    if not series:
        return None
    title = f"{system}: cross-correlation of the 1-step errors with past inputs, test set"
    return diagnostics.plot_acf(series, path, title=title, lag0=True, ylabel="CCF")
