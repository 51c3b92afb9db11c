"""The rows every network is measured against: the oracle (simulated systems) and the classical
peers, and the DC generator's RRSE table. Sections of REPRODUCTION.md built from their runs,
including claim (c) restated against the oracle.
"""

from __future__ import annotations

import dataclasses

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


ORACLE_TEXT = (
    "The oracle is the system's own simulator, started at each window's last observed instant "
    "and driven by the window's known future actuation (`oracle.py`): with the **true state** "
    "(noise-free, hidden states included) its errors are the targets' measurement noise alone; "
    "with the **estimated state** it starts from a state estimated from the window's noisy "
    "look-back only: what perfect physics reaches from what a model sees."
)


def _output_ratio(ms, ref_ms, split, metric="rmse") -> float:
    """Mean over outputs of (mean over seeds of the metric) / (the reference's)."""
    if any(split not in m["splits"] for m in (*ms, *ref_ms)):
        return float("nan")
    a = np.mean([m["splits"][split][metric] for m in ms], axis=0)
    b = np.mean([m["splits"][split][metric] for m in ref_ms], axis=0)
    return float(np.mean(a / b))


def _seed_ratios(ms, ref_ms, split, metric="rmse") -> list[float]:
    """Per seed that both have: mean over outputs of the metric / the reference's, the spread
    of which says whether a ratio of means is more than seed noise."""
    ref = {m["seed"]: m for m in ref_ms if split in m["splits"]}
    pairs = [(m["splits"][split][metric], ref[m["seed"]]["splits"][split][metric])
             for m in sorted(ms, key=lambda m: m["seed"])
             if m["seed"] in ref and split in m["splits"]]  # fmt: skip
    return [float(np.mean(np.divide(a, b))) for a, b in pairs]


def _range_cell(values) -> str:
    if not values or not np.all(np.isfinite(values)):
        return "–"
    lo, hi = f"{min(values):.3f}", f"{max(values):.3f}"
    return lo if lo == hi else f"{lo}-{hi}"


def _time_sac_ratio(ms, ref_ms, split, lags: int) -> float:
    """Mean over outputs of the ratio of `sum_{k=1..lags} |ACF_k|` of the 1-step residual series
    in time (its `onestep.acf`, the axis of the classical whiteness test), means over seeds."""
    if any(split not in m["splits"] for m in (*ms, *ref_ms)):
        return float("nan")

    def sac(group):
        acfs = [m["splits"][split]["onestep"]["acf"] for m in group]
        per_seed = [[np.abs(np.asarray(a[1 : lags + 1])).sum() for a in acf] for acf in acfs]
        return np.mean(per_seed, axis=0)

    return float(np.mean(sac(ms) / sac(ref_ms)))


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
                floor = _output_ratio(ms, groups[true], "test_interp")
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
                f"| {s} | {model_label(key)} | {_loss_name(key)} | {len(ms)} | "
                f"{fmt(_output_ratio(ms, groups[est], 'test_interp'))} | "
                f"{fmt(_output_ratio(ms, groups[est], 'test_extrap'))} | {fmt(sac)} | "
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
        groups = groups_of([m for m in res.ok(s) if not _setting(m["key"])])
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
                f"{_per_state(ms, groups[est])} | {_per_state(ms, groups[est], 'test_extrap')} |"
            )
        if len(groups[chosen]) > 1:
            pick = best_seed(groups[chosen], scales)
            kept.append(
                f"- {s}, {row_label(chosen)} seed {pick['seed']}: interp "
                f"{_per_state([pick], groups[est])}; extrap "
                f"{_per_state([pick], groups[est], 'test_extrap')}."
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


def best_seed(ms, scales):
    """The run of `ms` (seeds of one model) of the lowest validation error (`val_error`)."""
    return min(ms, key=lambda m: val_error([m], scales))


def _per_state(ms, ref_ms, split="test_interp") -> str:
    if any(split not in m["splits"] for m in (*ms, *ref_ms)):
        return "–"
    a = np.mean([m["splits"][split]["rmse"] for m in ms], axis=0)
    b = np.mean([m["splits"][split]["rmse"] for m in ref_ms], axis=0)
    return ", ".join(f"{v:.2f}" for v in a / b)


def _loss_name(key: RunKey) -> str:
    if not key.network:
        return "least squares" if key.loss == "mse" else "–"
    return "MSE" if key.loss == "mse" else "MSE+LJB"


def excess_ratio(ms_a, ms_b, oracle_ms, split="test_extrap") -> tuple:
    """`(e_a, e_b, e_b / e_a)`: the excess of runs a and b over the estimated-state oracle,
    e = RMSE / oracle RMSE - 1 (mean over outputs, means over seeds), and its ratio; the ratio
    is NaN (undefined) where a is not worse than that oracle (e_a <= 0): it is a better
    predictor than the physics fed a fitted state, and a ratio of two negative excesses would
    read a b that is worse than a as closer to the best possible."""
    e_a = _output_ratio(ms_a, oracle_ms, split) - 1
    e_b = _output_ratio(ms_b, oracle_ms, split) - 1
    return e_a, e_b, (e_b / e_a if e_a > 0 else float("nan"))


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


def _setting_words(setting: tuple) -> tuple[str, str]:
    short, long = SETTING_WORDS[setting[0]]
    return short.format(setting[1]), long.format(setting[1])


def _setting(key: RunKey) -> tuple | None:
    """The pendulum settings where the best predictor is not white, alone on a plain model:
    ('pn', '0.3') (a disturbance torque), ('pastinputs', '') (the future torque unknown)."""
    alone = dataclasses.replace(key, process_noise=0.0, future_inputs=True)
    if alone.options or (key.process_noise and not key.future_inputs):
        return None
    if key.process_noise:
        return ("pn", f"{key.process_noise:g}")
    return None if key.future_inputs else ("pastinputs", "")


def not_white_section(res: Results) -> list[str]:
    """LSTM MSE vs MSE+LJB where even the oracle's 10-step residuals are correlated."""
    ok = [m for m in res.ok("pendulum") if _setting(m["key"])]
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
            "**{}**: {}".format(*_setting_words(x))
            for x in sorted({_setting(m["key"]) for m in ok})
        )
        + ".",
        "",
        "| setting | model | seeds | interp RMSE / oracle | interp ΣAutoCorr | extrap RMSE / "
        "oracle | extrap ΣAutoCorr |",
        "|---|---|---|---|---|---|---|",
    ]
    notes = []
    for setting in sorted({_setting(m["key"]) for m in ok}):
        groups = groups_of([m for m in ok if _setting(m["key"]) == setting])
        est = next((k for k in groups if k.model == "oracle_est"), None)
        true = next((k for k in groups if k.model == "oracle_true"), None)
        label = _setting_words(setting)[0]
        order = sorted(
            groups, key=lambda k: (k.network, k.loss != "mse" and k.network, model_rank(k))
        )
        for key in order:
            if est is None:
                continue
            ms = groups[key]
            lines.append(
                f"| {label} | {row_label(key)} | {len(ms)} | "
                f"{fmt(_output_ratio(ms, groups[est], 'test_interp'))} | "
                f"{fmt(group_mean(ms, 'test_interp', 'sum_autocorr'))} | "
                f"{fmt(_output_ratio(ms, groups[est], 'test_extrap'))} | "
                f"{fmt(group_mean(ms, 'test_extrap', 'sum_autocorr'))} |"
            )
        mse = next((k for k in groups if k.model == "lstm" and k.loss == "mse"), None)
        ljb = next((k for k in groups if k.model == "lstm" and k.loss == "mse+ljb"), None)
        if mse and ljb and true:
            r = [
                group_mean(groups[ljb], split, metric) / group_mean(groups[mse], split, metric)
                for split, metric in (
                    ("test_interp", "rmse"),
                    ("test_extrap", "rmse"),
                    ("test_interp", "sum_autocorr"),
                )
            ]
            floor = group_mean(groups[true], "test_interp", "sum_autocorr")
            notes.append(
                f"- {label}: MSE+LJB / MSE = {r[0]:.2f} (interp RMSE), {r[1]:.2f} (extrap RMSE), "
                f"{r[2]:.2f} (interp ΣAutoCorr); the true-state oracle's interp ΣAutoCorr is "
                f"{fmt(floor)}, the LSTM+LJB's "
                f"{fmt(group_mean(groups[ljb], 'test_interp', 'sum_autocorr'))}."
            )
    return lines + [""] + notes + ([""] if notes else [])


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
        "| model | seeds | val RMSE | 1-step RRSE | 10-step RRSE | free-run RRSE |",
        "|---|---|---|---|---|---|",
    ]
    order = sorted(groups, key=lambda k: (model_rank(k), k.model_variant, k.loss_variant))
    for key in order:
        ms = groups[key]
        lines.append(
            f"| {row_label(key)}{' (best)' if key in (best, peer) else ''} | {len(ms)} | "
            f"{fmt(group_mean(ms, 'val', 'rmse'))} | "
            f"{fmt(group_mean(ms, 'test_interp', 'rrse_1step'))} | "
            f"{fmt(group_mean(ms, 'test_interp', 'rrse_lf'))} | "
            f"{fmt(group_mean(ms, 'test_interp', 'free_run', 'rrse'))} |"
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
        groups = groups_of([m for m in res.ok(s) if not _setting(m["key"])])
        nets = [k for k in groups if k.network and k.loss == "mse"]
        twin = {k: ljb_twin(k) for k in nets}
        nets = [k for k in nets if twin[k] in groups]
        if not nets:
            continue
        scales = plain_scales(res.ok(s))
        best = min(nets, key=lambda k: val_error(groups[k], scales))
        a_ms, b_ms = groups[best], groups[twin[best]]
        sac = _output_ratio(b_ms, a_ms, "test_interp", "sum_autocorr")
        sac_time = _time_sac_ratio(b_ms, a_ms, "test_interp", twin[best].lags)
        interp = _output_ratio(b_ms, a_ms, "test_interp")
        extrap = _output_ratio(b_ms, a_ms, "test_extrap")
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
        per_seed = _seed_ratios(b_ms, a_ms, "test_extrap")
        cells.insert(4, _range_cell(per_seed))
        if per_seed and np.all(np.isfinite(per_seed)):
            checks["c_every_seed"].append(all(r < EXTRAP_RATIO_BETTER for r in per_seed))
        table.append(
            f"| {s} | {model_label(best)} | {min(len(a_ms), len(b_ms))} | "
            + " | ".join(cells)
            + " |"
        )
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


def verdict_of(passed: list) -> str:
    from whiten.report.claims import verdict

    return verdict(sum(passed), len(passed))
