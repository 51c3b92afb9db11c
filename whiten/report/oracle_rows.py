"""The oracle rows (the simulated systems' own simulator): REPRODUCTION.md's oracle section,
the models and the best network against it, and claim (c) restated against the oracle."""

from __future__ import annotations

import numpy as np

from whiten.recipe import ORACLES, PEERS
from whiten.report.claims import (
    EXTRAP_RATIO_BETTER,
    EXTRAP_RATIO_WORSE,
    EXTRAP_SHARE,
    Claim,
    Results,
    extrapolation_rule,
)
from whiten.report.rows import (
    best_seed,
    excess_ratio,
    group_mean,
    groups_of,
    loss_name,
    output_ratio,
    per_state,
    setting_of,
)
from whiten.report.runs import (
    default_ljb_variant,
    fmt,
    ljb_twin,
    model_label,
    model_rank,
    plain_scales,
    plural,
    row_label,
    val_error,
)

ORACLE_TEXT = (
    "The oracle is the system's own simulator, started at each window's last observed instant "
    "and driven by the window's known future actuation (`oracle.py`): with the **true state** "
    "(noise-free, hidden states included) its errors are the targets' measurement noise alone; "
    "with the **estimated state** it starts from a state estimated from the window's noisy "
    "look-back only: what perfect physics reaches from what a model sees."
)


def oracle_groups(res: Results, system: str):
    groups = groups_of([m for m in res.ok(system) if m["key"].plain])
    true = next((k for k in groups if k.model == "oracle_true"), None)
    est = next((k for k in groups if k.model == "oracle_est"), None)
    return groups, true, est


def oracle_section(res: Results) -> list[str]:
    """Each model's distance from the best possible, and claim (c) against the oracle."""
    lines = ["## How close to the best possible", "", ORACLE_TEXT, ""]
    systems = [s for s in res.simulated if oracle_groups(res, s)[2] is not None]
    if not systems:
        return lines + ["No oracle runs yet.", ""]
    lines += oracle_table(res, systems) + models_against_oracle(res, systems)
    lines += best_against_oracle(res, systems)
    return lines + claim_c_oracle(res, systems).lines()


def oracle_table(res: Results, systems) -> list[str]:
    """The oracles themselves: the estimated state against the true one, their ΣAutoCorr."""
    lines = [
        "The oracles themselves (mean over outputs; ΣAutoCorr of their 10-step residuals along "
        "the look-forward axis, as for the models):",
        "",
        "| system | oracle | interp RMSE / true-state oracle | interp ΣAutoCorr "
        "| extrap ΣAutoCorr |",
        "|---|---|---|---|---|",
    ]
    zero = []
    for s in systems:
        groups, true, est = oracle_groups(res, s)
        exact = true is not None and group_mean(groups[true], "test_interp", "rmse") < 1e-6
        if exact:
            zero.append(s)
        for key in (k for k in (true, est) if k is not None):
            ms = groups[key]
            floor = float("nan")
            if true is not None and not exact:
                floor = output_ratio(ms, groups[true], "test_interp")
            lines.append(
                f"| {s} | {row_label(key)} | {fmt(floor)} | "
                f"{fmt(group_mean(ms, 'test_interp', 'sum_autocorr'))} | "
                f"{fmt(group_mean(ms, 'test_extrap', 'sum_autocorr'))} |"
            )
    if zero:
        lines += [
            "",
            f"The true-state oracle of {', '.join(zero)} has no error at all: its measured "
            "outputs (the encoder's quantized angle and its difference) are a function of the "
            "state, so there the floor is 0 and no ratio to it is shown.",
        ]
    return lines + [""]


def models_against_oracle(res: Results, systems) -> list[str]:
    """Every model's RMSE / estimated-state oracle, its ΣAutoCorr next to the oracle's."""
    lines = [
        "Every model's RMSE / RMSE of the estimated-state oracle (per output, then the mean over "
        "outputs; 1 is the best a predictor from the look-back can do, up to the estimate), and "
        "its ΣAutoCorr next to the oracle's:",
        "",
        "| system | model | loss | seeds | interp RMSE / oracle | extrap RMSE / oracle | interp "
        "ΣAutoCorr | oracle interp ΣAutoCorr |",
        "|---|---|---|---|---|---|---|---|",
    ]
    whiter = []
    for s in systems:
        groups, _, est = oracle_groups(res, s)
        oracle_sac = group_mean(groups[est], "test_interp", "sum_autocorr")
        ljb = default_ljb_variant(s)
        keys = [k for k in groups if k.model not in ORACLES and k.loss_variant in ("mse", ljb)]
        for key in sorted(keys, key=lambda k: (k.network, k.loss != "mse", model_rank(k))):
            ms = groups[key]
            sac = group_mean(ms, "test_interp", "sum_autocorr")
            if key.loss != "mse":
                whiter.append(sac < oracle_sac)
            lines.append(
                f"| {s} | {model_label(key)} | {loss_name(key)} | {len(ms)} | "
                f"{fmt(output_ratio(ms, groups[est], 'test_interp'))} | "
                f"{fmt(output_ratio(ms, groups[est], 'test_extrap'))} | {fmt(sac)} | "
                f"{fmt(oracle_sac)} |"
            )
    return lines + [
        "",
        "What the oracle's ΣAutoCorr means: it is the autocorrelation that the best possible "
        "predictor leaves. With the true state it is the white measurement noise's; with the "
        "estimated state the estimate's error propagates along the horizon, so even perfect "
        "physics leaves correlated 10-step residuals. A model whose residuals are whiter than "
        "the estimated-state oracle's is not closer to the best possible predictor for it: it "
        "differs from that predictor. "
        f"{sum(whiter)} of {plural(len(whiter), 'MSE+LJB model')} here are whiter than the "
        "estimated-state oracle on the interpolating set.",
        "",
    ]


def best_against_oracle(res: Results, systems) -> list[str]:
    """Per system: every network trained on MSE (any formulation or option on the system's own
    data and inputs) and every peer, per state against the estimated-state oracle, in the order
    of their normalized validation RMSE; the network chosen on validation (any loss) in bold."""
    lines = [
        "Every formulation against the best possible: each network trained on MSE (every family, "
        "formulation and option run on the system's own data) and each peer, ordered by its "
        "normalized validation RMSE (mean over outputs and seeds); per state, RMSE / RMSE of "
        "the estimated-state oracle on the interpolating and the extrapolating set. In bold: "
        "the network chosen on validation among every loss (the claims on each system's best "
        "network, below, take the MSE network of the lowest validation error and its MSE+LJB "
        "twin).",
        "",
        "| system | model | seeds | val RMSE (normalized) | interp: RMSE / oracle per state "
        "| extrap: RMSE / oracle per state |",
        "|---|---|---|---|---|---|",
    ]
    kept = []
    for s in systems:
        groups = groups_of([m for m in res.ok(s) if not setting_of(m["key"])])
        est = next((k for k in groups if k.model == "oracle_est" and k.plain), None)
        nets = [k for k in groups if k.network]
        if not nets or est is None:
            continue
        scales = plain_scales(res.ok(s))
        chosen = min(nets, key=lambda k: val_error(groups[k], scales))
        rows = [k for k in groups if (k.network and k.loss == "mse") or k.model in PEERS]
        rows += [chosen] if chosen not in rows else []
        for key in sorted(rows, key=lambda k: val_error(groups[k], scales)):
            ms = groups[key]
            name = f"**{row_label(key)}**" if key == chosen else row_label(key)
            lines.append(
                f"| {s} | {name} | {len(ms)} | {fmt(val_error(ms, scales))} | "
                f"{per_state(ms, groups[est])} | {per_state(ms, groups[est], 'test_extrap')} |"
            )
        if len(groups[chosen]) > 1:
            pick = best_seed(groups[chosen], scales)
            kept.append(
                f"- {s}, {row_label(chosen)} seed {pick['seed']}: interp "
                f"{per_state([pick], groups[est])}; extrap "
                f"{per_state([pick], groups[est], 'test_extrap')}."
            )
    if kept:
        lines += ["", KEPT_TEXT, "", *kept]
    return lines + [""]


KEPT_TEXT = (
    "The seed a user would keep: of the chosen network's seeds (restarts of the same recipe), the "
    "one of the lowest validation error, per state RMSE / RMSE of the estimated-state oracle as "
    "above. The rows above are means over seeds, what the recipe gives; this is the one model a "
    "user would deploy, chosen on validation only."
)


def claim_c_oracle(res: Results, systems) -> Claim:
    """(c) restated: does MSE+LJB bring a model closer to the oracle on extrapolation?"""
    table = [
        "| system | model | seeds | MSE excess | MSE+LJB excess | ratio |",
        "|---|---|---|---|---|---|",
    ]
    ratios = []
    for s in systems:
        groups, _, est = oracle_groups(res, s)
        for key in sorted((k for k in groups if k.network and k.loss == "mse"), key=model_rank):
            other = ljb_twin(key)
            if other not in groups or "test_extrap" not in groups[est][0]["splits"]:
                continue
            a, b, ratio = excess_ratio(groups[key], groups[other], groups[est])
            if np.isfinite(ratio):
                ratios.append(ratio)
            table.append(
                f"| {s} | {model_label(key)} | {len(groups[key])} | {fmt(a)} | {fmt(b)} | "
                + (f"{ratio:.3f} |" if np.isfinite(ratio) else "– |")
            )
    passed, worse, v = extrapolation_rule(ratios)
    return Claim(
        "(c) against the oracle: does LJB bring extrapolation closer to the best possible?",
        "Excess = RMSE / RMSE of the estimated-state oracle - 1 on the extrapolating set (mean "
        "over outputs, means over seeds); ratio = excess(MSE+LJB) / excess(MSE), – where the "
        "MSE model is not worse than that oracle (excess <= 0; not counted). Same rule as "
        f"(c): ratio < {EXTRAP_RATIO_BETTER:g} for >= {100 * EXTRAP_SHARE:.0f}% of pairs and "
        f"none above {EXTRAP_RATIO_WORSE:g}.",
        table if len(table) > 2 else [],
        f"Verdict: {v} ({passed} of {len(ratios)} pairs closer by 5% or more, {worse} farther "
        "by more than 5%).",
    )
