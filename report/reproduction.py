"""`REPRODUCTION.md`: every claim of the paper, the numbers measured here, a verdict.

Built only from `metrics.json` files, like every table. Each claim is one function returning a
`Claim` (title, rule, table, verdict); every verdict comes from `verdict()`, by a fixed rule stated
next to the claim, so that nobody's hopes pick them:

- (a) "several-fold lower autocorrelation": ΣAutoCorr(LJB) / ΣAutoCorr(MSE) on the interpolating
  test set <= 0.5 for a (system, model) pair. Reproduced if every pair passes, partly if some do.
- (b) "little interpolation cost": RMSE(LJB) / RMSE(MSE) on the interpolating test set <= 1.2.
- (c) "better extrapolation": RMSE(LJB) / RMSE(MSE) on the extrapolating test set < 0.95.
  Reproduced if >= 75% of pairs pass and none is worse by more than 5%, partly if any pass.
- (d) "LJB captures the hidden second pendulum": the double-pendulum LSTM+LJB's 1-step residuals
  pass Ljung-Box (p > 0.05, 5 lags) on every state while the MSE LSTM's do not, or its residual ACF
  (lags 1-40) stays inside the 95% white-noise band at >= 95% of lags.
- (e) "dropout + LJB is best, L2 + LJB does not help" (DC motor, LSTM, extrapolating set): dropout
  + LJB has the lowest RMSE of the six variants, and L2 + LJB is not better than L2 alone.
  Reproduced if both hold, partly if one does.
- (f) "spatial whitening improves the autoencoder, most of all for denoising" (CIFAR-10, test set):
  with and without input noise, MSE + 2-D LJB gives a lower pooled Q2D and a lower MSE than MSE
  alone. Reproduced if both hold in both settings, partly if Q2D alone falls.

    python -m report --out results      # tables, figures and this file
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from data_gen.io import atomic_write_text
from recipe import DEFAULT_BATCH_SIZE, DEFAULT_LJB_WEIGHT, PEERS, PROFILES, RunKey
from report.runs import (
    default_ljb_variant,
    finished,
    fmt,
    load_runs,
    model_label,
    model_rank,
    ordinal,
    plural,
    row_label,
)
from report.tables import STALL_FACTOR, choose_weight, image_rows, paired, stalled_runs, sweep_rows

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

    @classmethod
    def load(cls, out: Path) -> Results:
        out = Path(out)
        systems = [s for s in SIMULATED_SYSTEMS if (out / "runs" / s).is_dir()]
        runs = {s: load_runs(out, s) for s in (*systems, "dc_generator", "cifar10")}
        return cls(out, runs)

    @property
    def simulated(self) -> list[str]:
        return [s for s in SIMULATED_SYSTEMS if (self.out / "runs" / s).is_dir()]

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


def claim_c(res: Results) -> Claim:
    rows = res.ratios("test_extrap")
    passed = sum(_passes_c(r["ratio_mean"]) for r in rows)
    worse = sum(r["ratio_mean"] > EXTRAP_RATIO_WORSE for r in rows)
    v = verdict(passed, len(rows), share=EXTRAP_SHARE, worse=worse)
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
            f"| {r['system']} | {model_label(r['model_variant'])} | "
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


def seed_text(rows, key: str = "seeds", each: str = " each") -> str:
    """'5 seeds each', '1 seed each', '2-5 seeds' from the seed counts of table rows."""
    counts = sorted({r[key] for r in rows}) or [0]
    if len(counts) == 1:
        return plural(counts[0], "seed") + each
    return f"{counts[0]}-{counts[-1]} seeds"


def profile_text(name: str) -> str:
    """One line on a training profile, from recipe.PROFILES."""
    if name not in PROFILES:
        return f"Profile `{name}`."
    q = PROFILES[name]
    stride = (
        "every training window"
        if q.train_stride == 1
        else f"every {ordinal(q.train_stride)} training window"
    )
    return (
        f"Profile `{name}`: Adam, batch {DEFAULT_BATCH_SIZE}, at most {q.epochs} epochs, "
        f"ReduceLROnPlateau (x0.5, patience {q.lr_patience}), EarlyStopping (patience "
        f"{q.es_patience}, best weights), {stride}. Runs that override these (e.g. the DC "
        "generator's batch, epochs and patience) carry their settings in config.json."
    )


def paper_profile_text(res: Results, profiles) -> str:
    """Whether paper-length training is in this report, and where (checked on the runs)."""
    text = "The paper trains up to 1000 epochs with patience 10/30 and 10 seeds. "
    here = [m for rs in res.runs.values() for m in finished(rs) if m.get("profile") == "paper"]
    if here:
        systems = sorted({m["system"] for m in here})
        seeds = sorted({m["seed"] for m in here})
        return text + (
            f"The paper-profile runs here cover {', '.join(systems)} with "
            f"{plural(len(seeds), 'seed')}: fewer systems and seeds than the paper."
            if len(systems) < len(SIMULATED_SYSTEMS) or len(seeds) < 10
            else "The paper-profile runs here cover every simulated system with 10 seeds."
        )
    if paper_subset(res.out):
        return text + (
            "Those runs are not in the tables here; a paper-profile subset is under "
            f'`{res.out / "paper"}/` and its ratios are in "The same ratios after paper-length '
            'training" below. Absolute RMSEs here are higher than a 1000-epoch run gives.'
        )
    return text + (
        "**No paper-profile run is included**: short training favours neither loss in "
        "particular, but absolute RMSEs are higher than a 1000-epoch run would give."
    )


def paper_subset(out: Path) -> bool:
    return (Path(out) / "paper" / "runs").is_dir()


# ---- the other sections ----------------------------------------------------------------------


def header(res: Results, command: str) -> list[str]:
    profiles = sorted({m.get("profile") or "?" for rs in res.runs.values() for m in rs})
    return [
        "# Reproduction report",
        "",
        f"Generated by `{command}` from the metrics.json files under `{res.out}/runs/`. Each "
        "run's exact command is in its config.json.",
        "",
        "## What was run",
        "",
        *[f"- {profile_text(p)}" for p in profiles],
        "- " + paper_profile_text(res, profiles),
        "- Data are simulated here (`python -m data_gen`); the DC motor is a simulated gearmotor "
        "with backlash, not the paper's rig. Inputs include the actuation over the look-forward "
        "horizon (our default; `--no-future-inputs` is the paper-literal reading).",
        f"- LJB weight λ = {DEFAULT_LJB_WEIGHT['pendulum']:g} in the main tables, fixed before "
        "any test number was seen from the scale of the MSE models' validation statistics "
        "(λ·Q comparable to the normalized MSE). The LSTM sweep below shows what other weights "
        "do, and which weight the validation-only rule picks.",
        "- Beside the networks, every time-series table has the oracle (simulated systems: the "
        "system's own simulator from the true or an estimated state) and the classical peers "
        "(least-squares ARX, SysIdentPy's polynomial NARX), evaluated by the same code; see "
        '"How close to the best possible" and "How far from the classical peers".',
        "- ΣAutoCorr = sum over lags 1-5 of |pooled autocorrelation| of the residuals along "
        "the look-forward axis; RMSE = mean over the 10 look-forward steps of the per-step RMSE, "
        "physical units; Std in tables = standard deviation over seeds.",
        "",
    ]


def weight_section(res: Results) -> list[str]:
    lines = ["## Choosing the LJB weight (LSTM sweeps)", ""]
    for s in res.simulated:
        rows = sweep_rows(res.ok(s))
        if len(rows) <= 2:
            lines.append(f"- {s}: no sweep run.")
            continue
        chosen = choose_weight(rows)
        base = next(r for r in rows if r["weight"] == 0)
        at = next(r for r in rows if r["weight"] == chosen)
        white = min(rows, key=lambda r: r["val_sum_autocorr"])
        doubled = [
            r["weight"] for r in rows if r["test_interp_rmse"] >= 2 * base["test_interp_rmse"]
        ]
        grid = ", ".join(f"{r['weight']:g}" for r in rows)
        lines.append(
            f"- {s}: weights {grid} ({seed_text(rows)}); the validation rule picks "
            f"λ = {chosen:g}: {_relative(at, base)} vs λ = 0. The whitest on validation, "
            f"λ = {white['weight']:g}, gives {_relative(white, base)}. "
            + (
                f"Interpolation RMSE doubles from λ = {min(doubled):g}. "
                if doubled
                else "Interpolation RMSE never doubles on this grid. "
            )
            + f"Table `tables/{s}_ljb_weight.md`, figure `figures/{s}_ljb_weight.png`."
        )
    return lines + [""]


def _relative(row, base) -> str:
    return (
        f"interp RMSE x{row['test_interp_rmse'] / base['test_interp_rmse']:.2f}, extrap RMSE x"
        f"{row['test_extrap_rmse'] / base['test_extrap_rmse']:.2f}, interp ΣAutoCorr x"
        f"{row['test_interp_sum_autocorr'] / base['test_interp_sum_autocorr']:.2f}"
    )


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
    """Finished runs by key (model variant, loss variant), seeds together."""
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
    lines += [
        "The oracles themselves (mean over outputs; ΣAutoCorr of their 10-step residuals along "
        "the look-forward axis, as for the models):",
        "",
        "| system | oracle | interp RMSE / true-state oracle | interp ΣAutoCorr "
        "| extrap ΣAutoCorr |",
        "|---|---|---|---|---|",
    ]
    for s in systems:
        groups, true, est = oracle_groups(res, s)
        for key in (true, est):
            if key is None:
                continue
            ms = groups[key]
            floor = _output_ratio(ms, groups[true], "test_interp") if true else float("nan")
            lines.append(
                f"| {s} | {row_label(key)} | {fmt(floor)} | "
                f"{fmt(group_mean(ms, 'test_interp', 'sum_autocorr'))} | "
                f"{fmt(group_mean(ms, 'test_extrap', 'sum_autocorr'))} |"
            )
    lines += [
        "",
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
        keys = [k for k in groups if k.model not in ORACLE_NAMES and k.loss_variant in ("mse", ljb)]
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
    lines += [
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
    lines += best_against_oracle(res, systems)
    return lines + claim_c_oracle(res, systems).lines()


def best_against_oracle(res: Results, systems) -> list[str]:
    """Per system: the best network by validation (any formulation or option on the system's own
    data and inputs), per state against the estimated-state oracle and the best peer."""
    lines = [
        "The best network of each system, picked by its normalized validation RMSE (mean over "
        "outputs and seeds) among every formulation and option run on the system's own data, "
        "and the best peer; per state, RMSE / RMSE of the estimated-state oracle on the "
        "interpolating set:",
        "",
        "| system | best network | seeds | per state: RMSE / oracle | best peer | per state: "
        "RMSE / oracle |",
        "|---|---|---|---|---|---|",
    ]
    for s in systems:
        groups = groups_of([m for m in res.ok(s) if not _setting(m["key"])])
        est = next(k for k in groups if k.model == "oracle_est")
        nets = [k for k in groups if k.network]
        peer = best_peer(groups)
        if not nets:
            continue
        best = min(nets, key=lambda k: group_mean(groups[k], "val", "rmse_norm"))
        lines.append(
            f"| {s} | {row_label(best)} | {len(groups[best])} | "
            f"{_per_state(groups[best], groups[est])} | "
            + (
                f"{row_label(peer)} | {_per_state(groups[peer], groups[est])} |"
                if peer
                else "– | – |"
            )
        )
    return lines + [""]


def _per_state(ms, ref_ms, split="test_interp") -> str:
    a = np.mean([m["splits"][split]["rmse"] for m in ms], axis=0)
    b = np.mean([m["splits"][split]["rmse"] for m in ref_ms], axis=0)
    return ", ".join(f"{v:.2f}" for v in a / b)


ORACLE_NAMES = ("oracle_true", "oracle_est")


def _loss_name(key: RunKey) -> str:
    if not key.network:
        return "least squares" if key.loss == "mse" else "–"
    return "MSE" if key.loss == "mse" else "MSE+LJB"


def claim_c_oracle(res: Results, systems) -> Claim:
    """(c) restated: does MSE+LJB bring a model closer to the oracle on extrapolation?"""
    table = [
        "| system | model | seeds | MSE excess | MSE+LJB excess | ratio |",
        "|---|---|---|---|---|---|",
    ]
    ratios = []
    for s in systems:
        groups, _, est = oracle_groups(res, s)
        ljb = default_ljb_variant(s)
        for key in sorted((k for k in groups if k.network and k.loss == "mse"), key=model_rank):
            other = RunKey.parse(key.model_variant, ljb)
            if other not in groups or "test_extrap" not in groups[est][0]["splits"]:
                continue
            a = _output_ratio(groups[key], groups[est], "test_extrap") - 1
            b = _output_ratio(groups[other], groups[est], "test_extrap") - 1
            ratios.append(b / a)
            table.append(
                f"| {s} | {model_label(key)} | {len(groups[key])} | {fmt(a)} | {fmt(b)} | "
                f"{b / a:.3f} |"
            )
    passed = sum(r < EXTRAP_RATIO_BETTER for r in ratios)
    worse = sum(r > EXTRAP_RATIO_WORSE for r in ratios)
    v = verdict(passed, len(ratios), share=EXTRAP_SHARE, worse=worse)
    return Claim(
        "(c) against the oracle: does LJB bring extrapolation closer to the best possible?",
        "Excess = RMSE / RMSE of the estimated-state oracle - 1 on the extrapolating set (mean "
        "over outputs, means over seeds); ratio = excess(MSE+LJB) / excess(MSE). Same rule as "
        f"(c): ratio < {EXTRAP_RATIO_BETTER:g} for >= {100 * EXTRAP_SHARE:.0f}% of pairs and "
        f"none above {EXTRAP_RATIO_WORSE:g}.",
        table if ratios else [],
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


def _setting_words(setting: str) -> tuple[str, str]:
    short, long = SETTING_WORDS["pn" if setting.startswith("pn") else setting]
    value = setting[2:] if setting.startswith("pn") else ""
    return short.format(value), long.format(value)


def _setting(key: RunKey) -> str | None:
    """The pendulum settings where the best predictor is not white: 'pn0.3', 'pastinputs'."""
    if len(key.options) == 1 and (
        key.options[0] == "pastinputs" or key.options[0].startswith("pn")
    ):
        return key.options[0]
    return None


def not_white_section(res: Results) -> list[str]:
    """LSTM MSE vs MSE+LJB where even the oracle's 10-step residuals are correlated."""
    ok = [m for m in res.ok("pendulum") if _setting(m["key"])]
    if not ok:
        return []
    lines = [
        "## Where the best predictor is not white",
        "",
        "With white measurement noise and the future torque known, the true-state oracle's "
        "residuals are white. With a disturbance nobody knows, or with the future torque "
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
    return lines + [""]


PEER_TEXT = (
    "Peers: a least-squares ARX and SysIdentPy's polynomial NARX (FROLS, BIC), one model per "
    "output, orders chosen on the validation windows only (`peers.py`), evaluated by the same "
    "code as the networks."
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


def stalled_section(res: Results) -> list[str]:
    stalled = [r for runs in res.runs.values() if runs for r in stalled_runs(runs)]
    lines = [
        "## Runs that did not train",
        "",
        f"A run is listed when its normalized validation RMSE exceeds {STALL_FACTOR:g}x "
        "the median of the runs with the same system, model and loss (groups of 3 or more "
        "seeds; validation split only). They stay in every table and ratio above; the median "
        "ratio columns show how much they move a result.",
        "",
    ]
    if not stalled:
        return lines + ["None.", ""]
    lines += [
        "| system | model | loss | seed | val RMSE (norm.) | group median | epochs |",
        "|---|---|---|---|---|---|---|",
    ]
    for r in stalled:
        lines.append(
            f"| {r['system']} | {r['model_variant']} | {r['loss_variant']} | {r['seed']} | "
            f"{fmt(r['val_rmse_norm'])} | {fmt(r['group_median'])} | {r['epochs_run']} |"
        )
    return lines + [""]


def longer_training_section(out: Path) -> list[str]:
    """The three ratios of claims (a)-(c) on the paper-profile runs kept in `out/paper/`;
    nothing when there are none."""
    if not paper_subset(out):
        return []
    paper = Results.load(Path(out) / "paper")
    lines = [
        "## The same ratios after paper-length training",
        "",
        f"Runs under `{paper.out}/` (profile `paper`; see its own REPRODUCTION.md and tables). "
        "Ratio = MSE+LJB / MSE per seed, as in (a)-(c).",
        "",
        "| system | model | seeds | ΣAutoCorr ratio (interp) | RMSE ratio (interp) "
        "| RMSE ratio (extrap) |",
        "|---|---|---|---|---|---|",
    ]
    n = 0
    for s in paper.simulated:
        cols = [
            {r["model_variant"]: r for r in ratio_rows(paper.ok(s), s, split, metric)}
            for split, metric in (
                ("test_interp", "sum_autocorr"),
                ("test_interp", "rmse"),
                ("test_extrap", "rmse"),
            )
        ]
        for mv in sorted(cols[0], key=model_rank):
            cells = [f"{c[mv]['ratio_mean']:.3f}" if mv in c else "-" for c in cols]
            lines.append(
                f"| {s} | {model_label(mv)} | {cols[0][mv]['pairs']} | " + " | ".join(cells) + " |"
            )
            n += 1
    if not n:
        return lines[:4] + ["No paired paper-profile runs yet.", ""]
    return lines + [""]


def not_done_section(res: Results, pairs) -> list[str]:
    subset = "; only the subset above was run." if paper_subset(res.out) else "."
    return [
        "## Not done here",
        "",
        "- The full paper profile (1000 epochs, 10 seeds, every system and model): "
        "`python sweep.py --profile paper --out results/paper ...`" + subset,
        "- " + seed_caveat(pairs),
        "",
    ]


def seed_caveat(pairs) -> str:
    """What the number of seeds allows a reader to conclude from the paired ratios."""
    most = max((r["pairs"] for r in pairs), default=0)
    if most <= 1:
        return (
            f"With {plural(most, 'seed')} per pair there is no paired interval or p-value: "
            "each ratio is one run against one run."
        )
    return (
        f"With {seed_text(pairs, 'pairs', '')} the paired p-values and intervals are wide; "
        "they are shown so that nobody reads more into a ratio than the seeds allow."
    )


def build(out: Path, command: str) -> str:
    """The text of REPRODUCTION.md for the runs under `out`."""
    res = Results.load(out)
    lines = header(res, command)
    for claim in CLAIMS:
        lines += claim(res).lines()
    lines += weight_section(res)
    lines += oracle_section(res)
    lines += not_white_section(res)
    lines += peer_section(res)
    lines += dc_generator_section(res)
    lines += stalled_section(res)
    lines += longer_training_section(res.out)
    lines += not_done_section(res, res.ratios("test_interp", "sum_autocorr"))
    return "\n".join(lines)


def write(out: Path, command: str) -> Path:
    path = Path(out) / "REPRODUCTION.md"
    atomic_write_text(path, build(out, command))
    return path
