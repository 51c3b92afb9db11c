"""The paper's claims (a)-(f): one function per claim, each returning a `Claim` (title, rule,
table, verdict), every verdict from `verdict()`; rules and thresholds are stated next to each
claim (see `report.reproduction` for the list).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from whiten.report.images import image_rows
from whiten.report.paired import paired
from whiten.report.runs import default_ljb_variant, finished, fmt, load_runs, model_label, plural

SIMULATED_SYSTEMS = ("pendulum", "double_pendulum", "dc_motor")
# Rules of the claims (ratio = MSE+LJB / MSE); the functions below and the tests use these.
SAC_RATIO_MAX = 0.5  # (a) "several-fold": at least 2x lower
INTERP_RATIO_MAX = 1.2  # (b) "little cost": at most 20% worse
EXTRAP_RATIO_BETTER = 0.95  # (c) better by 5% or more
EXTRAP_RATIO_WORSE = 1.05  # (c) worse by more than 5%
EXTRAP_SHARE = 0.75  # (c) share of pairs that must be better
LB_P_WHITE = 0.05  # (d) Ljung-Box p above this: white
ACF_INSIDE_SHARE = 0.95  # (d) share of ACF lags inside the band


@dataclass
class Claim:
    """One section of REPRODUCTION.md: what was tested, by which rule, the numbers, the verdict."""

    title: str
    rule: str  # the paragraph above the table (what the ratio is, the rule); or why not measured
    table: list = field(default_factory=list)
    verdict: str | None = None  # "Verdict: ..." line; None when not measured
    notes: list = field(default_factory=list)  # lines after the verdict

    def lines(self) -> list[str]:
        out = [f"## {self.title}", "", self.rule, ""]
        if self.table:
            out += [*self.table, ""]
        if self.verdict:
            out += [self.verdict, ""]
        return out + self.notes


def verdict(passed: int, total: int, *, share: float = 1.0, worse: int = 0, partial=None) -> str:
    """The one verdict rule: **reproduced** when at least `share` of `total` checks pass (all of
    them for share 1) and no check is `worse`; **partly reproduced** when any check passes (or
    `partial`, when given, is true); else **not reproduced**; "not measured" without checks."""
    if total == 0:
        return "not measured"
    if passed >= share * total and not worse:
        return "**reproduced**"
    return (
        "**partly reproduced**"
        if (passed if partial is None else partial)
        else "**not reproduced**"
    )


@dataclass
class Results:
    """The runs REPRODUCTION.md is built from: finished runs per system, under `out/runs/`."""

    out: Path
    runs: dict  # system -> every run (failed included)
    simulated: list  # the simulated systems with a runs/ folder, in SIMULATED_SYSTEMS order

    @classmethod
    def load(cls, out: Path) -> Results:
        out = Path(out)
        systems = [s for s in SIMULATED_SYSTEMS if (out / "runs" / s).is_dir()]
        runs = {s: load_runs(out, s) for s in (*systems, "dc_generator", "cifar10")}
        return cls(out, runs, systems)

    def ok(self, system: str) -> list[dict]:
        return finished(self.runs.get(system, []))

    def ratios(self, split: str, metric: str = "rmse") -> list[dict]:
        """Paired MSE+LJB / MSE ratios of every simulated system's plain models on a split."""
        rows = []
        for s in self.simulated:
            ok = self.ok(s)
            if split == "test_extrap" and s == "double_pendulum":
                if not any("test_extrap" in m["splits"] for m in ok):
                    continue
            rows += ratio_rows(ok, s, split, metric)
        return rows


def ratio_rows(runs, system, split, metric="rmse") -> list[dict]:
    plain = [m for m in runs if m["key"].plain]
    return [
        {**p, "system": system} for p in paired(plain, split, default_ljb_variant(system), metric)
    ]


# ---- the claims ------------------------------------------------------------------------------


def claim_a(res: Results) -> Claim:
    rows = res.ratios("test_interp", "sum_autocorr")
    passed = sum(_passes_a(r["ratio_mean"]) for r in rows)
    return Claim(
        "(a) LJB lowers residual autocorrelation several-fold",
        "Ratio = ΣAutoCorr(MSE+LJB) / ΣAutoCorr(MSE), interpolating test set, channel mean. "
        f"Rule: ratio <= {SAC_RATIO_MAX:g} for every (system, model).",
        ratio_table(rows),
        f"Verdict: {verdict(passed, len(rows))} ({passed} of {len(rows)} pairs at least 2x "
        "lower)." + median_note(rows, _passes_a),
        lag_split_table(res),
    )


def _passes_a(ratio: float) -> bool:
    return ratio <= SAC_RATIO_MAX


def lag_split_table(res: Results) -> list[str]:
    """Mean |rho_k| of the LSTM along the look-forward axis, penalized lags vs the others."""
    lines = [
        "Where the correlation goes: mean |pooled rho_k| along the look-forward axis of the "
        "LSTM, interpolating test set, for the penalized lags 1-5 and the unpenalized lags "
        "6-9 (mean over states and seeds).",
        "",
        "| system | loss | lags 1-5 | lags 6-9 |",
        "|---|---|---|---|",
    ]
    for s in res.simulated:
        for lv, label in (("mse", "MSE"), (default_ljb_variant(s), "MSE+LJB")):
            acfs = [
                np.abs(np.array(m["splits"]["test_interp"]["acf_lookforward"]))
                for m in res.ok(s)
                if m["model_variant"] == "lstm" and m["loss_variant"] == lv
            ]
            if acfs:
                a = np.mean(acfs, axis=0)
                lines.append(f"| {s} | {label} | {a[1:6].mean():.3f} | {a[6:].mean():.3f} |")
    return lines + [""]


def claim_b(res: Results) -> Claim:
    rows = res.ratios("test_interp")
    passed = sum(_passes_b(r["ratio_mean"]) for r in rows)
    return Claim(
        "(b) LJB costs little interpolation RMSE",
        "Ratio = RMSE(MSE+LJB) / RMSE(MSE), interpolating test set, channel mean. Rule: ratio "
        f"<= {INTERP_RATIO_MAX:g} for every pair.",
        ratio_table(rows),
        f"Verdict: {verdict(passed, len(rows))} ({passed} of {len(rows)} pairs within 20%)."
        + median_note(rows, _passes_b),
    )


def _passes_b(ratio: float) -> bool:
    return ratio <= INTERP_RATIO_MAX


def extrapolation_rule(ratios) -> tuple[int, int, str]:
    """(c)'s rule on LJB/MSE ratios: (pairs better by 5% or more, pairs worse by more than 5%,
    the verdict)."""
    passed = sum(_passes_c(r) for r in ratios)
    worse = sum(r > EXTRAP_RATIO_WORSE for r in ratios)
    return passed, worse, verdict(passed, len(ratios), share=EXTRAP_SHARE, worse=worse)


def claim_c(res: Results) -> Claim:
    rows = res.ratios("test_extrap")
    passed, worse, v = extrapolation_rule([r["ratio_mean"] for r in rows])
    return Claim(
        "(c) LJB improves extrapolation RMSE",
        "Ratio = RMSE(MSE+LJB) / RMSE(MSE), extrapolating test set (larger torques for the "
        "pendulum, faster PWM for the DC motor, higher releases for the double pendulum). "
        f"Rule: ratio < {EXTRAP_RATIO_BETTER:g} for >= {100 * EXTRAP_SHARE:.0f}% of pairs and "
        f"none above {EXTRAP_RATIO_WORSE:g}.",
        ratio_table(rows),
        f"Verdict: {v} ({passed} of {len(rows)} pairs better by 5% or more, {worse} worse by "
        "more than 5%)." + median_note(rows, _passes_c),
    )


def _passes_c(ratio: float) -> bool:
    return ratio < EXTRAP_RATIO_BETTER


def claim_d(res: Results) -> Claim:
    title = "(d) LJB captures the unobserved second pendulum"
    d = whiteness("double_pendulum", res.ok("double_pendulum"))
    if not d:
        return Claim(title, "Not measured (no double-pendulum LSTM runs).")
    mse, ljb = d["mse"], d[default_ljb_variant("double_pendulum")]
    table = [
        "| LSTM | seeds | Ljung-Box p (min-max) | ACF lags inside band | ΣAutoCorr |",
        "|---|---|---|---|---|",
    ]
    for r, label in ((mse, "MSE"), (ljb, "MSE+LJB")):
        table.append(
            f"| {label} | {r['seeds']} | {r['min_p']:.2g} - {r['max_p']:.2g} | "
            f"{100 * r['inside']:.0f}% | {r['sumac']:.3f} |"
        )
    passed = (ljb["all_white"] and not mse["all_white"]) or ljb["inside"] >= ACF_INSIDE_SHARE
    return Claim(
        title,
        "1-step residuals of the LSTM on the double pendulum's interpolating test set "
        "(10,000 windows in time order): Ljung-Box p over seeds and states, and the share of "
        "ACF lags 1-40 inside the 95% white-noise band. Figure: "
        "`figures/double_pendulum_acf_lstm.png`. Rule: the LSTM+LJB passes Ljung-Box "
        f"(p > {LB_P_WHITE:g}) on every state and seed while the MSE LSTM does not, or "
        f">= {100 * ACF_INSIDE_SHARE:.0f}% of its ACF lags are inside the band.",
        table,
        f"Verdict: {verdict(int(passed), 1)}.",
    )


def whiteness(system: str, runs) -> dict | None:
    """LSTM vs LSTM+LJB 1-step residual whiteness on the interpolating test set."""
    out = {}
    for lv in ("mse", default_ljb_variant(system)):
        ms = [m for m in runs if m["model_variant"] == "lstm" and m["loss_variant"] == lv]
        if not ms:
            return None
        pvals, inside, sacs = [], [], []
        for m in ms:
            one = m["splits"]["test_interp"]["onestep"]
            pvals.append(one["lb_pvalue"])
            acf = np.array(one["acf"])[:, 1:]
            inside.append(np.mean(np.abs(acf) <= np.array(one["band"])[:, None]))
            sacs.append(np.mean(m["splits"]["test_interp"]["sum_autocorr"]))
        out[lv] = {
            "seeds": len(ms),
            "min_p": float(np.min(pvals)),
            "max_p": float(np.max(pvals)),
            "inside": float(np.mean(inside)),
            "sumac": float(np.mean(sacs)),
            "all_white": all(min(p) > LB_P_WHITE for p in pvals),
        }
    return out


REGULARIZER_NAMES = {
    ("none", False): "LSTM",
    ("none", True): "LSTM (LJB)",
    ("dropout", False): "Dropout",
    ("dropout", True): "Dropout & LJB",
    ("l2", False): "L2Norm",
    ("l2", True): "L2Norm & LJB",
}


def claim_e(res: Results) -> Claim:
    title = "(e) Dropout + LJB is best; L2 + LJB does not help (DC motor, LSTM)"
    ext = regularizer_variants(res.ok("dc_motor"), "test_extrap")
    if len(ext) != len(REGULARIZER_NAMES):
        return Claim(title, "Not measured (the dropout / L2 runs are missing).")
    itp = regularizer_variants(res.ok("dc_motor"), "test_interp")
    table = [
        "| variant | seeds | interp RMSE | interp ΣAC | extrap RMSE | extrap ΣAC |",
        "|---|---|---|---|---|---|",
    ]
    for key, label in REGULARIZER_NAMES.items():
        table.append(
            f"| {label} | {ext[key]['seeds']} | {fmt(itp[key]['rmse'])} | "
            f"{fmt(itp[key]['sumac'])} | {fmt(ext[key]['rmse'])} | {fmt(ext[key]['sumac'])} |"
        )
    best = min(ext, key=lambda k: ext[k]["rmse"])
    dropout_best = best == ("dropout", True)
    l2_no_help = ext[("l2", True)]["rmse"] >= ext[("l2", False)]["rmse"]
    return Claim(
        title,
        "Dropout: input 0.1, recurrent 0.25; L2: 1e-3 (the paper's settings). Channel-mean "
        "RMSE and ΣAutoCorr; per-state tables: `tables/dc_motor_regularizers_*.md`. Rule: "
        "dropout + LJB has the lowest extrapolation RMSE of the six variants, and L2 + LJB is "
        "not better than L2 alone; both: reproduced, one: partly.",
        table,
        f"Verdict: {verdict(dropout_best + l2_no_help, 2)}. Lowest extrapolation RMSE: "
        f"{REGULARIZER_NAMES[best]}; L2 + LJB {'is not' if l2_no_help else 'is'} better than "
        "L2 alone.",
    )


def regularizer_variants(runs, split) -> dict:
    """(regularizer, with LJB) -> seeds, channel-mean RMSE and ΣAutoCorr of the DC-motor LSTM."""
    ljb = default_ljb_variant("dc_motor")
    variants = {}
    for m in runs:
        kind = m["key"].regularizer
        if m["model"] != "lstm" or m["loss_variant"] not in ("mse", ljb) or kind is None:
            continue
        variants.setdefault((kind, m["loss"] != "mse"), []).append(m)
    return {
        key: {
            "seeds": len(ms),
            "rmse": float(np.mean([np.mean(m["splits"][split]["rmse"]) for m in ms])),
            "sumac": float(np.mean([np.mean(m["splits"][split]["sum_autocorr"]) for m in ms])),
        }
        for key, ms in variants.items()
    }


def claim_f(res: Results) -> Claim:
    title = "(f) Spatial whitening in the CIFAR-10 autoencoder"
    rows = image_rows(res.ok("cifar10"))
    by = {(r["noise"], r["loss"] != "mse"): r for r in rows}
    settings = [n for n in ("no", "yes") if (n, False) in by and (n, True) in by]
    if not settings:
        return Claim(title, "Not measured (no CIFAR-10 runs with both losses).")
    table = [
        "| noise | MSE (MSE) | MSE (LJB) | Q2D (MSE) | Q2D (LJB) | PSNR (MSE) | PSNR (LJB) |",
        "|---|---|---|---|---|---|---|",
    ]
    q_ok = mse_ok = 0
    for n in settings:
        a, b = by[(n, False)], by[(n, True)]
        q_ok += b["ljb_q2d"] < a["ljb_q2d"]
        mse_ok += b["mse"] < a["mse"]
        table.append(
            f"| {n} | {fmt(a['mse'])} | {fmt(b['mse'])} | {fmt(a['ljb_q2d'])} | "
            f"{fmt(b['ljb_q2d'])} | {a['psnr']:.2f} | {b['psnr']:.2f} |"
        )
    v = verdict(q_ok + mse_ok, 4, partial=q_ok)  # Q2D and MSE, with and without noise
    return Claim(
        title,
        "Test set; see `tables/cifar10_test.md` (with PSNR, SSIM and the paper's numbers) "
        "and `figures/cifar10_reconstructions.png`. Data: " + rows[0]["data_source"] + ". "
        "Rule: with and without input noise, MSE + 2-D LJB gives a lower pooled Q2D and a "
        "lower MSE than MSE alone; Q2D alone: partly.",
        table,
        f"Verdict: {v} (Q2D lower with LJB in {q_ok} of {plural(len(settings), 'setting')}, "
        f"MSE lower in {mse_ok}). The paper's own Table 6 has MSE growing about 100x with LJB "
        "while its text says LJB improves reconstruction; the rule above follows the text.",
    )


CLAIMS = (claim_a, claim_b, claim_c, claim_d, claim_e, claim_f)


# ---- tables and sentences shared by the claims ----------------------------------------------


def ratio_table(rows, value_label: str = "ratio") -> list[str]:
    lines = [
        f"| system | model | seeds | MSE | MSE+LJB | {value_label} | 95% CI | median {value_label} "
        "| p (paired t) |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        lines.append(
            f"| {r['system']} | {model_label(r['key'])} | "
            f"{r['pairs']} | {fmt(r['mse_mean'])} | {fmt(r['ljb_mean'])} | "
            f"{r['ratio_mean']:.3f} | [{fmt(r['ratio_lo'])}, {fmt(r['ratio_hi'])}] | "
            f"{r['ratio_median']:.3f} | {fmt(r['p_paired_t'])} |"
        )
    return lines


def median_note(rows, passes) -> str:
    """The same rule on the median of the per-seed ratios, when that changes the count."""
    mean = sum(passes(r["ratio_mean"]) for r in rows)
    median = sum(passes(r["ratio_median"]) for r in rows)
    if mean == median:
        return ""
    return f" On the median per-seed ratio instead of the mean: {median} of {len(rows)}."
