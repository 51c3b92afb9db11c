"""The classical peers every network is measured against, the DC generator's RRSE table, the
runs whose errors are not white and the best formulation per system: sections of
REPRODUCTION.md built from their runs (the oracle's are `oracle_rows`).
"""

from __future__ import annotations

import numpy as np

from whiten.report.claims import (
    EXTRAP_RATIO_BETTER,
    EXTRAP_RATIO_WORSE,
    EXTRAP_SHARE,
    Claim,
    Results,
    extrapolation_rule,
)
from whiten.report.rows import (
    best_peer,
    best_seed,
    excess_ratio,
    group_mean,
    groups_of,
    output_ratio,
    range_cell,
    seed_ratios,
    setting_of,
    setting_words,
    time_sac_ratio,
)
from whiten.report.runs import (
    default_ljb_variant,
    fit_text,
    fmt,
    ljb_twin,
    model_label,
    model_rank,
    plain_scales,
    plural,
    row_label,
    val_error,
)


def not_white_section(res: Results) -> list[str]:
    """LSTM MSE vs MSE+LJB where even the oracle's 10-step residuals are correlated."""
    ok = [m for m in res.ok("pendulum") if setting_of(m["key"])]
    if not ok:
        return []
    lines = [
        "## Where the best predictor is not white",
        "",
        "With white measurement noise and the future torque known, the true-state oracle's "
        "residuals are white. With a disturbance no model knows, or with the future torque "
        "unknown, even the best predictor's 10-step errors are correlated along the horizon "
        "(the h-step errors of an optimal forecast are a moving average of order h-1). RMSE / "
        "RMSE of the estimated-state oracle of the same data (mean over outputs) and ΣAutoCorr, "
        "pendulum, mean over seeds. Settings: "
        + "; ".join(
            "**{}**: {}".format(*setting_words(x))
            for x in sorted({setting_of(m["key"]) for m in ok})
        )
        + ".",
        "",
        "| setting | model | seeds | interp RMSE / oracle | interp ΣAutoCorr | extrap RMSE / "
        "oracle | extrap ΣAutoCorr |",
        "|---|---|---|---|---|---|---|",
    ]
    notes = []
    for setting in sorted({setting_of(m["key"]) for m in ok}):
        groups = groups_of([m for m in ok if setting_of(m["key"]) == setting])
        est = next((k for k in groups if k.model == "oracle_est"), None)
        true = next((k for k in groups if k.model == "oracle_true"), None)
        label = setting_words(setting)[0]
        order = sorted(
            groups, key=lambda k: (k.network, k.loss != "mse" and k.network, model_rank(k))
        )
        for key in order:
            if est is None:
                continue
            ms = groups[key]
            lines.append(
                f"| {label} | {row_label(key)} | {len(ms)} | "
                f"{fmt(output_ratio(ms, groups[est], 'test_interp'))} | "
                f"{fmt(group_mean(ms, 'test_interp', 'sum_autocorr'))} | "
                f"{fmt(output_ratio(ms, groups[est], 'test_extrap'))} | "
                f"{fmt(group_mean(ms, 'test_extrap', 'sum_autocorr'))} |"
            )
        note = _lstm_note(groups, label, true)
        if note:
            notes.append(note)
    return lines + [""] + notes + ([""] if notes else [])


def _lstm_note(groups: dict, label: str, true) -> str | None:
    """One setting's LSTM MSE+LJB against its MSE twin, and the true-state oracle's ΣAutoCorr."""
    mse = next((k for k in groups if k.model == "lstm" and k.loss == "mse"), None)
    ljb = next((k for k in groups if k.model == "lstm" and k.loss == "mse+ljb"), None)
    if not (mse and ljb and true):
        return None
    r = [
        group_mean(groups[ljb], split, metric) / group_mean(groups[mse], split, metric)
        for split, metric in (
            ("test_interp", "rmse"),
            ("test_extrap", "rmse"),
            ("test_interp", "sum_autocorr"),
        )
    ]
    floor = group_mean(groups[true], "test_interp", "sum_autocorr")
    return (
        f"- {label}: MSE+LJB / MSE = {r[0]:.2f} (interp RMSE), {r[1]:.2f} (extrap RMSE), "
        f"{r[2]:.2f} (interp ΣAutoCorr); the true-state oracle's interp ΣAutoCorr is "
        f"{fmt(floor)}, the LSTM+LJB's "
        f"{fmt(group_mean(groups[ljb], 'test_interp', 'sum_autocorr'))}."
    )


def dc_generator_section(res: Results) -> list[str]:
    lines = ["## Real DC motor/generator logs", ""]
    ok = res.ok("dc_generator")
    if not ok:
        return lines + ["Not run.", ""]
    groups = groups_of(ok)
    nets = [k for k in groups if k.network]
    best = min(nets, key=lambda k: group_mean(groups[k], "val", "rmse")) if nets else None
    peer = best_peer(groups)
    picks = [f"network **{row_label(best)}** ({plural(len(groups[best]), 'seed')})"] if best else []
    picks += [f"peer **{row_label(peer)}**"] if peer else []
    lines += [
        f"Best by validation RMSE: {' and '.join(picks)}. RRSE on the peers' validation half "
        "(test_interp):",
        "",
        "| model | seeds | val RMSE | 1-step RRSE | 10-step RRSE | free-run RRSE | free-run "
        "fit % |",
        "|---|---|---|---|---|---|---|",
    ]
    order = sorted(groups, key=lambda k: (model_rank(k), k.model_variant, k.loss_variant))
    for key in order:
        ms = groups[key]
        lines.append(
            f"| {row_label(key)}{' (best)' if key in (best, peer) else ''} | {len(ms)} | "
            f"{fmt(group_mean(ms, 'val', 'rmse'))} | "
            f"{fmt(group_mean(ms, 'test_interp', 'rrse_1step'))} | "
            f"{fmt(group_mean(ms, 'test_interp', 'rrse_lf'))} | "
            f"{fmt(rrse := group_mean(ms, 'test_interp', 'free_run', 'rrse'))} | "
            f"{fit_text(rrse)} |"
        )
    lines += [
        "",
        "A window network's 10-step RRSE is the 10th output of its direct 10-step forecast; "
        "one-step networks (`onestep`) and the peers iterate their one-step model over the same "
        "windows with the known input. "
        + (PEER_TEXT if peer else "No classical peer was fitted here (`--no-peers`)."),
    ]
    if best and peer:
        a, b = (group_mean(groups[k], "test_interp", "free_run", "rrse") for k in (best, peer))
        lines.append(
            f"Free-run RRSE, best network / best peer: {fmt(a)} / {fmt(b)} = {a / b:.2f}: the "
            + ("network is better." if a < b else "peer is better.")
        )
    if best and len(groups[best]) > 1:
        pick = best_seed(groups[best], plain_scales(ok))
        t = pick["splits"]["test_interp"]
        lines.append(
            f"The seed a user would keep (of the best network's {len(groups[best])} seeds, the "
            f"one of the lowest validation error): seed {pick['seed']}, 1-step / 10-step / "
            f"free-run RRSE {fmt(np.mean(t['rrse_1step']))} / {fmt(np.mean(t['rrse_lf']))} / "
            f"{fmt(np.mean(t['free_run']['rrse']))}; the table's rows are means over seeds."
        )
    return lines + [""]


PEER_TEXT = (
    "Peers: a least-squares ARX and SysIdentPy's polynomial NARX (FROLS, BIC; degree 2 up to "
    "lag 3, linear beyond), one model per output, evaluated by the same code as the networks. "
    "Their lag is searched upwards until the validation error (normalized k-step RMSE and "
    "free-run RRSE) stops improving (`peers.search_lags`), no longer in a fixed grid of lags 1-6 "
    "(ARX) and 1-3 (NARX) that a high-order log could not be fitted in; the lags chosen and every "
    "candidate's validation error are in each peer's config.json."
)


def peer_section(res: Results) -> list[str]:
    """Every network's RMSE relative to the best classical peer of its system."""
    lines = [
        "## How far from the classical peers",
        "",
        "RMSE / RMSE of the best peer (ARX or NARX, the one with the lower validation RMSE), per "
        "output and then averaged over the outputs; RMSE is the mean over seeds of the "
        "look-forward RMSE, as in the tables. Below 1: the network is better than the peer. "
        + PEER_TEXT,
        "",
        "| system | best peer | model | loss | seeds | interp RMSE / peer | extrap RMSE / peer |",
        "|---|---|---|---|---|---|---|",
    ]
    n = 0
    for s in (*res.simulated, "dc_generator"):
        groups = groups_of([m for m in res.ok(s) if m["key"].plain])
        peer = best_peer(groups)
        if peer is None:
            continue
        ljb = default_ljb_variant(s)
        nets = [k for k in groups if k.network and k.loss_variant in ("mse", ljb)]
        for key in sorted(nets, key=lambda k: (k.loss != "mse", model_rank(k))):
            cells = [_peer_ratio(groups[key], groups[peer], split) for split in SPLITS_TEST]
            loss = "MSE" if key.loss == "mse" else "MSE+LJB"
            lines.append(
                f"| {s} | {row_label(peer)} | {model_label(key)} | {loss} | "
                f"{len(groups[key])} | " + " | ".join(cells) + " |"
            )
            n += 1
    if not n:
        return lines[:2] + ["No peer runs yet.", ""]
    return lines + [""]


SPLITS_TEST = ("test_interp", "test_extrap")


def _peer_ratio(ms, peer_ms, split) -> str:
    if any(split not in m["splits"] for m in (*ms, *peer_ms)):
        return "–"
    net = np.mean([m["splits"][split]["rmse"] for m in ms], axis=0)
    peer = np.mean([m["splits"][split]["rmse"] for m in peer_ms], axis=0)
    return f"{float(np.mean(net / peer)):.2f}"


def best_formulation_claims(res: Results) -> Claim:
    """(a)-(c) and (c) against the oracle, on each system's best network: the MSE model of the
    lowest validation error among every formulation and family run on the system's own data,
    against its MSE+LJB twin (same family, formulation, options and seeds)."""
    from whiten.report.claims import INTERP_RATIO_MAX, SAC_RATIO_MAX

    table = [
        "| system | best network (validation) | seeds | ΣAC interp ratio (look-forward) | "
        "1-step ΣAC interp ratio (time) | RMSE interp ratio | RMSE extrap ratio | "
        "RMSE extrap ratio per seed (range) | extrap excess over oracle, ratio |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    checks = {"a": [], "b": [], "c": [], "c_oracle": [], "c_every_seed": []}
    for s in (*res.simulated, "dc_generator"):
        row = _best_network_row(res, s, checks)
        if row is not None:
            table.append(row)
    if len(table) == 2:
        return Claim("The claims on each system's best network", "No paired runs yet.")
    c_pass, c_worse, c_v = extrapolation_rule(checks["c"])
    o_pass, o_worse, o_v = extrapolation_rule(checks["c_oracle"])
    rule = (
        "The claims (a)-(c) restated on models near the best possible: per system, the network "
        "(any family, formulation or option on the system's own data) whose MSE model has the "
        "lowest validation error, against its MSE+LJB twin; ratio = MSE+LJB / MSE of the mean "
        "over seeds (mean over outputs). LJB acts where it belongs for that formulation: along "
        "the look-forward horizon (window models), along time (one-step models), along the "
        "simulated horizon (simulation models, and one-step models refined on their own "
        "recursive predictions, `--rollout`, whose lf simulated steps are the look-forward "
        "horizon). Rules as above: (a) ΣAC ratio <= "
        f"{SAC_RATIO_MAX:g} on the axis LJB acts on (a one-step model's: the ΣAC of its 1-step "
        "residual series in time, lags 1 to --lags; the others': along the look-forward "
        f"horizon, as everywhere else); (b) interpolating RMSE ratio <= {INTERP_RATIO_MAX:g}; (c) "
        f"extrapolating RMSE ratio < {EXTRAP_RATIO_BETTER:g} for >= {100 * EXTRAP_SHARE:.0f}% "
        f"and none above {EXTRAP_RATIO_WORSE:g}; the per-seed column is the extrapolating "
        "ratio of each seed's MSE+LJB run to the same seed's MSE run, its range over seeds (where "
        "it straddles 1, (c) is within seed noise); the last column is (c) against the "
        "estimated-state oracle (excess = RMSE / oracle RMSE - 1; – where the MSE network is "
        "not worse than that oracle, excess <= 0, and then not counted)."
    )
    verdicts = (
        f"Verdicts on the best networks: (a) {verdict_of(checks['a'])} "
        f"({sum(checks['a'])} of {len(checks['a'])} whiter by 2x or more); (b) "
        f"{verdict_of(checks['b'])} ({sum(checks['b'])} of {len(checks['b'])} within 20%); (c) "
        f"{c_v} ({c_pass} of {len(checks['c'])} better by 5% or more, {c_worse} worse by more "
        f"than 5%; better by 5% or more in every seed: {sum(checks['c_every_seed'])} of "
        f"{len(checks['c_every_seed'])}); (c) against the oracle {o_v} ({o_pass} of "
        f"{len(checks['c_oracle'])} closer, {o_worse} farther)."
    )
    return Claim("The claims on each system's best network", rule, table, verdicts)


def _best_network_row(res: Results, s: str, checks: dict) -> str | None:
    """System `s`'s row of `best_formulation_claims` (None: no paired runs), its checks added
    to `checks`."""
    from whiten.report.claims import INTERP_RATIO_MAX, SAC_RATIO_MAX

    groups = groups_of([m for m in res.ok(s) if not setting_of(m["key"])])
    nets = [k for k in groups if k.network and k.loss == "mse"]
    twin = {k: ljb_twin(k) for k in nets}
    nets = [k for k in nets if twin[k] in groups]
    if not nets:
        return None
    scales = plain_scales(res.ok(s))
    best = min(nets, key=lambda k: val_error(groups[k], scales))
    a_ms, b_ms = groups[best], groups[twin[best]]
    sac = output_ratio(b_ms, a_ms, "test_interp", "sum_autocorr")
    sac_time = time_sac_ratio(b_ms, a_ms, "test_interp", twin[best].lags)
    interp = output_ratio(b_ms, a_ms, "test_interp")
    extrap = output_ratio(b_ms, a_ms, "test_extrap")
    est = next((k for k in groups if k.model == "oracle_est"), None)
    excess = float("nan")
    if est is not None and np.isfinite(extrap):
        excess = excess_ratio(a_ms, b_ms, groups[est])[2]
    # (a) on the axis LJB acts on: time for a one-step model, the horizon for the others
    in_time = best.formulation == "onestep" and not best.rollout  # else along the horizon
    checks["a"].append((sac_time if in_time else sac) <= SAC_RATIO_MAX)
    checks["b"].append(interp <= INTERP_RATIO_MAX)
    for name, value in (("c", extrap), ("c_oracle", excess)):
        if np.isfinite(value):
            checks[name].append(value)
    cells = [f"{v:.3f}" if np.isfinite(v) else "–"
             for v in (sac, sac_time, interp, extrap, excess)]  # fmt: skip
    per_seed = seed_ratios(b_ms, a_ms, "test_extrap")
    cells.insert(4, range_cell(per_seed))
    if per_seed and np.all(np.isfinite(per_seed)):
        checks["c_every_seed"].append(all(r < EXTRAP_RATIO_BETTER for r in per_seed))
    seeds = min(len(a_ms), len(b_ms))
    return f"| {s} | {model_label(best)} | {seeds} | " + " | ".join(cells) + " |"


def verdict_of(passed: list) -> str:
    from whiten.report.claims import verdict

    return verdict(sum(passed), len(passed))
