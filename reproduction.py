"""`results/REPRODUCTION.md`: every claim of the paper, the numbers measured here, a verdict.

Built only from `metrics.json` files (through `report`), like every table. The verdicts follow
fixed rules, stated next to each claim and applied by code, so that nobody's hopes pick them:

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
- (f) "spatial whitening improves the autoencoder, most of all for denoising" (CIFAR-10, test set):
  with and without input noise, MSE + 2-D LJB gives a lower pooled Q2D and a lower MSE than MSE
  alone. Reproduced if both hold in both settings, partly if Q2D alone falls.

    python reproduction.py --out results
"""

from __future__ import annotations

import argparse
import platform
import subprocess
import sys
from pathlib import Path

import numpy as np

import report
from data_gen.io import atomic_write_text

PEERS_DC_GENERATOR = "DOMAIN.md section 7 (SysIdentPy 0.9.0, polynomial NARX, same split)"


def _ratio_rows(runs, system, split_num, split_den=None, metric="rmse"):
    ljb = report.default_ljb_variant(system)
    rows = []
    for p in report.paired(
        [m for m in runs if "-" not in m["model_variant"]], split_num, ljb, metric
    ):
        rows.append({**p, "system": system})
    return rows


def _verdict(passed: int, total: int, all_needed=True, frac=1.0):
    if total == 0:
        return "not measured"
    if passed >= total * frac and (passed == total or not all_needed):
        return "**reproduced**"
    return "**partly reproduced**" if passed else "**not reproduced**"


def _table(rows, value_label):
    lines = [
        f"| system | model | seeds | MSE | MSE+LJB | {value_label} | 95% CI | median {value_label} "
        "| p (paired t) |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        lines.append(
            f"| {r['system']} | {report.LABELS.get(r['model_variant'], r['model_variant'])} | "
            f"{r['pairs']} | {report._fmt(r['mse_mean'])} | {report._fmt(r['ljb_mean'])} | "
            f"{r['ratio_mean']:.3f} | "
            f"[{report._fmt(r['ratio_lo'])}, {report._fmt(r['ratio_hi'])}] | "
            f"{r['ratio_median']:.3f} | {report._fmt(r['p_paired_t'])} |"
        )
    return "\n".join(lines)


def _median_note(rows, passes) -> str:
    """The same rule on the median of the per-seed ratios, when that changes the count."""
    mean = sum(passes(r["ratio_mean"]) for r in rows)
    median = sum(passes(r["ratio_median"]) for r in rows)
    if mean == median:
        return ""
    return f" On the median per-seed ratio instead of the mean: {median} of {len(rows)}."


def stalled_section(runs_by_system) -> list[str]:
    stalled = [r for runs in runs_by_system.values() for r in report.stalled_runs(runs)]
    L = [
        "## Runs that did not train",
        "",
        f"A run is listed when its normalized validation RMSE exceeds {report.STALL_FACTOR:g}x "
        "the median of the runs with the same system, model and loss (groups of 3 or more "
        "seeds; validation split only). They stay in every table and ratio above; the median "
        "ratio columns show how much they move a result.",
        "",
    ]
    if not stalled:
        return L + ["None.", ""]
    L += [
        "| system | model | loss | seed | val RMSE (norm.) | group median | epochs |",
        "|---|---|---|---|---|---|---|",
    ]
    for r in stalled:
        L.append(
            f"| {r['system']} | {r['model_variant']} | {r['loss_variant']} | {r['seed']} | "
            f"{report._fmt(r['val_rmse_norm'])} | {report._fmt(r['group_median'])} | "
            f"{r['epochs_run']} |"
        )
    return L + [""]


def longer_training_section(paper_out: Path) -> list[str]:
    """The three ratios of claims (a)-(c) on the paper-profile runs kept in `paper_out`."""
    if not (paper_out / "runs").is_dir():
        return []
    L = [
        "## The same ratios after paper-length training",
        "",
        f"Runs under `{paper_out}/` (profile `paper`; see its own REPRODUCTION.md and tables). "
        "Ratio = MSE+LJB / MSE per seed, as in (a)-(c).",
        "",
        "| system | model | seeds | ΣAutoCorr ratio (interp) | RMSE ratio (interp) "
        "| RMSE ratio (extrap) |",
        "|---|---|---|---|---|---|",
    ]
    n = 0
    for s in ("pendulum", "double_pendulum", "dc_motor"):
        ok = [m for m in report.load_runs(paper_out, s) if m.get("status") == "ok"]
        if not ok:
            continue
        cols = [
            {r["model_variant"]: r for r in _ratio_rows(ok, s, split, metric=metric)}
            for split, metric in (
                ("test_interp", "sum_autocorr"),
                ("test_interp", "rmse"),
                ("test_extrap", "rmse"),
            )
        ]
        for mv in sorted(cols[0], key=lambda m: report.MODEL_ORDER.index(m.split("-")[0])):
            cells = [f"{c[mv]['ratio_mean']:.3f}" if mv in c else "-" for c in cols]
            L.append(
                f"| {s} | {report.LABELS.get(mv, mv)} | {cols[0][mv]['pairs']} | "
                + " | ".join(cells)
                + " |"
            )
            n += 1
    if not n:
        return L[:4] + ["No paired paper-profile runs yet.", ""]
    return L + [""]


def profile_text(name: str) -> str:
    """One line on a training profile, from train.PROFILES."""
    from train import PROFILES

    if name not in PROFILES:
        return f"Profile `{name}`."
    q = PROFILES[name]
    stride = (
        "every training window"
        if q.train_stride == 1
        else f"every {q.train_stride}nd training window"
    )
    return (
        f"Profile `{name}`: Adam, batch 512, at most {q.epochs} epochs, ReduceLROnPlateau "
        f"(x0.5, patience {q.lr_patience}), EarlyStopping (patience {q.es_patience}, best "
        f"weights), {stride}. Runs that override these (e.g. the DC generator's batch, epochs "
        "and patience) carry their settings in config.json."
    )


def seed_text(rows, key: str = "seeds", each: str = " each") -> str:
    counts = sorted({r[key] for r in rows}) or [0]
    return f"{counts[0]} seeds{each}" if len(counts) == 1 else f"{counts[0]}-{counts[-1]} seeds"


def _git_commit():
    try:
        return subprocess.run(
            ["git", "rev-parse", "--short", "HEAD"], capture_output=True, text=True, check=True
        ).stdout.strip()
    except (OSError, subprocess.CalledProcessError):
        return "unknown"


def claim_d(runs):
    """Double pendulum: LSTM vs LSTM+LJB 1-step residual whiteness."""
    ljb = report.default_ljb_variant("double_pendulum")
    out = {}
    for lv in ("mse", ljb):
        ms = [
            m
            for m in runs
            if m.get("status") == "ok" and m["model_variant"] == "lstm" and m["loss_variant"] == lv
        ]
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
            "all_white": all(min(p) > 0.05 for p in pvals),
        }
    return out


def claim_e(runs, split):
    ljb = report.default_ljb_variant("dc_motor")
    variants = {}
    for m in runs:
        if m.get("status") != "ok" or m["model"] != "lstm" or m["loss_variant"] not in ("mse", ljb):
            continue
        mv = m["model_variant"]
        kind = (
            "none" if mv == "lstm" else "dropout" if "-do" in mv else "l2" if "-l2" in mv else None
        )
        if kind is None:
            continue
        key = (kind, m["loss"] != "mse")
        variants.setdefault(key, []).append(m)
    rows = {}
    for key, ms in variants.items():
        rows[key] = {
            "seeds": len(ms),
            "rmse": float(np.mean([np.mean(m["splits"][split]["rmse"]) for m in ms])),
            "sumac": float(np.mean([np.mean(m["splits"][split]["sum_autocorr"]) for m in ms])),
            "state_rmse": np.mean([m["splits"][split]["rmse"] for m in ms], axis=0).tolist(),
        }
    return rows


def dc_generator_section(runs):
    ok = [m for m in runs if m.get("status") == "ok"]
    if not ok:
        return ["Not run."]
    groups = {}
    for m in ok:
        groups.setdefault((m["model_variant"], m["loss_variant"]), []).append(m)

    def mean(ms, split, key, sub=None):
        vals = []
        for m in ms:
            v = m["splits"][split][key]
            v = v.get(sub) if sub else v
            if v is None:
                return float("nan")
            vals.append(np.mean(v))
        return float(np.mean(vals))

    best = min(groups, key=lambda k: mean(groups[k], "val", "rmse"))
    lines = [
        f"Best by validation RMSE: **{report.row_label(*best)}** "
        f"({len(groups[best])} seeds). RRSE on the peers' validation half (test_interp):",
        "",
        "| model | seeds | val RMSE | 1-step RRSE | 10-step RRSE | free-run RRSE |",
        "|---|---|---|---|---|---|",
    ]
    for key in sorted(groups):
        ms = groups[key]
        lines.append(
            f"| {report.row_label(*key)}{' (best)' if key == best else ''} | {len(ms)} | "
            f"{report._fmt(mean(ms, 'val', 'rmse'))} | "
            f"{report._fmt(mean(ms, 'test_interp', 'rrse_1step'))} | "
            f"{report._fmt(mean(ms, 'test_interp', 'rrse_lf'))} | "
            f"{report._fmt(mean(ms, 'test_interp', 'free_run', 'rrse'))} |"
        )
    peers = report.paper_rows("peers-dc_generator")
    if not peers.empty:
        vals = {r.metric: r.value for r in peers.itertuples()}
        lines += [
            "",
            f"Peers ({PEERS_DC_GENERATOR}): 1-step RRSE {vals.get('rrse_1step')}, "
            f"10-step RRSE {vals.get('rrse_10step')}, free-run RRSE {vals.get('rrse_free_run')}. "
            "Their 10-step figure iterates a one-step model; ours is the 10th output of a direct "
            "10-step model, so the two are not the same quantity.",
        ]
    return lines


def build(out: Path, command: str) -> Path:
    from train import DEFAULT_LJB_WEIGHT

    out = Path(out)
    systems = [
        s for s in ("pendulum", "double_pendulum", "dc_motor") if (out / "runs" / s).is_dir()
    ]
    runs = {s: report.load_runs(out, s) for s in systems + ["dc_generator"]}
    profiles = sorted({m.get("profile") or "?" for rs in runs.values() for m in rs})
    L = [
        "# Reproduction report",
        "",
        f"Generated by `{command}` from the metrics.json files under `{out}/runs/` "
        f"(git {_git_commit()}, {platform.machine()}, {platform.python_version()}). Each run's "
        "exact command is in its config.json; the scripts `reproduce_*.sh` make them all.",
        "",
        "## What was run",
        "",
        *[f"- {profile_text(p)}" for p in profiles],
        "- The paper trains up to 1000 epochs with patience 10/30 and 10 seeds. "
        + (
            "No GPU was available to this session, so **no paper-profile run was made** here; "
            "short training favours neither loss in particular, but absolute RMSEs are higher "
            "than a 1000-epoch run would give."
            if "paper" not in profiles
            else "The paper-profile runs here were made on 2 CPU cores (no GPU was available), "
            "with fewer seeds and systems than the paper."
        ),
        "- Data are simulated here (`python -m data_gen`); the DC motor is a simulated gearmotor "
        "with backlash, not the paper's rig. Inputs include the actuation over the look-forward "
        "horizon (our default; `--no-future-inputs` is the paper-literal reading).",
        f"- LJB weight λ = {DEFAULT_LJB_WEIGHT['pendulum']:g} in the main tables, fixed before "
        "any test number was seen from the scale of the MSE models' validation statistics "
        "(λ·Q comparable to the normalized MSE). The LSTM sweep below shows what other weights "
        "do, and which weight the validation-only rule picks.",
        "- ΣAutoCorr = sum over lags 1-5 of |pooled autocorrelation| of the residuals along "
        "the look-forward axis; RMSE = mean over the 10 look-forward steps of the per-step RMSE, "
        "physical units; Std in tables = standard deviation over seeds.",
        "",
    ]

    interp, extrap, sac = [], [], []
    for s in systems:
        ok = [m for m in runs[s] if m.get("status") == "ok"]
        sac += _ratio_rows(ok, s, "test_interp", metric="sum_autocorr")
        interp += _ratio_rows(ok, s, "test_interp")
        if s != "double_pendulum" or any("test_extrap" in m["splits"] for m in ok):
            extrap += _ratio_rows(ok, s, "test_extrap")

    passed = sum(r["ratio_mean"] <= 0.5 for r in sac)
    L += [
        "## (a) LJB lowers residual autocorrelation several-fold",
        "",
        "Ratio = ΣAutoCorr(MSE+LJB) / ΣAutoCorr(MSE), interpolating test set, channel mean. "
        "Rule: ratio <= 0.5 for every (system, model).",
        "",
        _table(sac, "ratio"),
        "",
        f"Verdict: {_verdict(passed, len(sac))} ({passed} of {len(sac)} pairs at least 2x lower)."
        + _median_note(sac, lambda x: x <= 0.5),
        "",
    ]
    L += [
        "Where the correlation goes: mean |pooled rho_k| along the look-forward axis of the "
        "LSTM, interpolating test set, for the penalized lags 1-5 and the unpenalized lags "
        "6-9 (mean over states and seeds).",
        "",
        "| system | loss | lags 1-5 | lags 6-9 |",
        "|---|---|---|---|",
    ]
    for s in systems:
        ljb = report.default_ljb_variant(s)
        for lv, label in (("mse", "MSE"), (ljb, "MSE+LJB")):
            acfs = [
                np.abs(np.array(m["splits"]["test_interp"]["acf_lookforward"]))
                for m in runs[s]
                if m.get("status") == "ok"
                and m["model_variant"] == "lstm"
                and m["loss_variant"] == lv
            ]
            if acfs:
                a = np.mean(acfs, axis=0)
                L.append(f"| {s} | {label} | {a[1:6].mean():.3f} | {a[6:].mean():.3f} |")
    L.append("")
    passed = sum(r["ratio_mean"] <= 1.2 for r in interp)
    L += [
        "## (b) LJB costs little interpolation RMSE",
        "",
        "Ratio = RMSE(MSE+LJB) / RMSE(MSE), interpolating test set, channel mean. Rule: ratio "
        "<= 1.2 for every pair.",
        "",
        _table(interp, "ratio"),
        "",
        f"Verdict: {_verdict(passed, len(interp))} ({passed} of {len(interp)} pairs within 20%)."
        + _median_note(interp, lambda x: x <= 1.2),
        "",
    ]
    passed = sum(r["ratio_mean"] < 0.95 for r in extrap)
    worse = sum(r["ratio_mean"] > 1.05 for r in extrap)
    v = (
        (
            "**reproduced**"
            if extrap and passed >= 0.75 * len(extrap) and not worse
            else "**partly reproduced**"
            if passed
            else "**not reproduced**"
        )
        if extrap
        else "not measured"
    )
    L += [
        "## (c) LJB improves extrapolation RMSE",
        "",
        "Ratio = RMSE(MSE+LJB) / RMSE(MSE), extrapolating test set (larger torques for the "
        "pendulum, faster PWM for the DC motor, higher releases for the double pendulum). "
        "Rule: ratio < 0.95 for >= 75% of pairs and none above 1.05.",
        "",
        _table(extrap, "ratio"),
        "",
        f"Verdict: {v} ({passed} of {len(extrap)} pairs better by 5% or more, {worse} worse by "
        "more than 5%)." + _median_note(extrap, lambda x: x < 0.95),
        "",
    ]
    d = claim_d(runs.get("double_pendulum", [])) if "double_pendulum" in systems else None
    L += ["## (d) LJB captures the unobserved second pendulum", ""]
    if d:
        ljb = report.default_ljb_variant("double_pendulum")
        L += [
            "1-step residuals of the LSTM on the double pendulum's interpolating test set "
            "(10,000 windows in time order): Ljung-Box p over seeds and states, and the share of "
            "ACF lags 1-40 inside the 95% white-noise band. Figure: "
            "`figures/double_pendulum_acf_lstm.png`.",
            "",
            "| LSTM | seeds | Ljung-Box p (min-max) | ACF lags inside band | ΣAutoCorr |",
            "|---|---|---|---|---|",
        ]
        for lv, label in (("mse", "MSE"), (ljb, "MSE+LJB")):
            r = d[lv]
            L.append(
                f"| {label} | {r['seeds']} | {r['min_p']:.2g} - {r['max_p']:.2g} | "
                f"{100 * r['inside']:.0f}% | {r['sumac']:.3f} |"
            )
        ok_d = (d[ljb]["all_white"] and not d["mse"]["all_white"]) or d[ljb]["inside"] >= 0.95
        L += ["", f"Verdict: {'**reproduced**' if ok_d else '**not reproduced**'}.", ""]
    else:
        L += ["Not measured (no double-pendulum LSTM runs).", ""]
    L += ["## (e) Dropout + LJB is best; L2 + LJB does not help (DC motor, LSTM)", ""]
    e_ext = claim_e(runs.get("dc_motor", []), "test_extrap") if "dc_motor" in systems else {}
    if len(e_ext) == 6:
        e_int = claim_e(runs["dc_motor"], "test_interp")
        names = {
            ("none", False): "LSTM",
            ("none", True): "LSTM (LJB)",
            ("dropout", False): "Dropout",
            ("dropout", True): "Dropout & LJB",
            ("l2", False): "L2Norm",
            ("l2", True): "L2Norm & LJB",
        }
        L += [
            "Dropout: input 0.1, recurrent 0.25; L2: 1e-3 (the paper's settings). Channel-mean "
            "RMSE and ΣAutoCorr; per-state tables: `tables/dc_motor_regularizers_*.md`.",
            "",
            "| variant | seeds | interp RMSE | interp ΣAC | extrap RMSE | extrap ΣAC |",
            "|---|---|---|---|---|---|",
        ]
        for key, label in names.items():
            L.append(
                f"| {label} | {e_ext[key]['seeds']} | {report._fmt(e_int[key]['rmse'])} | "
                f"{report._fmt(e_int[key]['sumac'])} | {report._fmt(e_ext[key]['rmse'])} | "
                f"{report._fmt(e_ext[key]['sumac'])} |"
            )
        best = min(e_ext, key=lambda k: e_ext[k]["rmse"])
        c1 = best == ("dropout", True)
        c2 = e_ext[("l2", True)]["rmse"] >= e_ext[("l2", False)]["rmse"]
        v = (
            "**reproduced**"
            if c1 and c2
            else "**partly reproduced**"
            if c1 or c2
            else "**not reproduced**"
        )
        L += [
            "",
            f"Verdict: {v}. Lowest extrapolation RMSE: {names[best]}; L2 + LJB "
            f"{'is not' if c2 else 'is'} better than L2 alone.",
            "",
        ]
    else:
        L += ["Not measured (the dropout / L2 runs are missing).", ""]
    L += ["## (f) Spatial whitening in the CIFAR-10 autoencoder", ""]
    rows = report.image_rows(report.load_runs(out, "cifar10"))
    by = {(r["noise"], r["loss"] != "mse"): r for r in rows}
    settings = [n for n in ("no", "yes") if (n, False) in by and (n, True) in by]
    if settings:
        L += [
            "Test set; see `tables/cifar10_test.md` (with PSNR, SSIM and the paper's numbers) "
            "and `figures/cifar10_reconstructions.png`. Data: " + rows[0]["data_source"] + ".",
            "",
            "| noise | MSE (MSE) | MSE (LJB) | Q2D (MSE) | Q2D (LJB) | PSNR (MSE) | PSNR (LJB) |",
            "|---|---|---|---|---|---|---|",
        ]
        q_ok = mse_ok = 0
        for n in settings:
            a, b = by[(n, False)], by[(n, True)]
            q_ok += b["ljb_q2d"] < a["ljb_q2d"]
            mse_ok += b["mse"] < a["mse"]
            L.append(
                f"| {n} | {report._fmt(a['mse'])} | {report._fmt(b['mse'])} | "
                f"{report._fmt(a['ljb_q2d'])} | {report._fmt(b['ljb_q2d'])} | "
                f"{a['psnr']:.2f} | {b['psnr']:.2f} |"
            )
        full = len(settings) == 2 and q_ok == 2 and mse_ok == 2
        v = "**reproduced**" if full else "**partly reproduced**" if q_ok else "**not reproduced**"
        L += [
            "",
            f"Verdict: {v} (Q2D lower with LJB in {q_ok} of {len(settings)} settings, MSE "
            f"lower in {mse_ok}). The paper's own Table 6 has MSE growing about 100x with LJB "
            "while its text says LJB improves reconstruction; the rule above follows the text.",
            "",
        ]
    else:
        L += ["Not measured (no CIFAR-10 runs with both losses).", ""]
    L += ["## Choosing the LJB weight (LSTM sweeps)", ""]
    for s in systems:
        rows = report.sweep_rows([m for m in runs[s] if m.get("status") == "ok"])
        if len(rows) <= 2:
            L.append(f"- {s}: no sweep run.")
            continue
        chosen = report.choose_weight(rows)
        base = next(r for r in rows if r["weight"] == 0)
        at = next(r for r in rows if r["weight"] == chosen)
        doubled = [
            r["weight"] for r in rows if r["test_interp_rmse"] >= 2 * base["test_interp_rmse"]
        ]
        grid = ", ".join(f"{r['weight']:g}" for r in rows)
        white = min(rows, key=lambda r: r["val_sum_autocorr"])
        L.append(
            f"- {s}: weights {grid} "
            f"({seed_text(rows)}); the "
            f"validation rule picks λ = {chosen:g}: interp RMSE x"
            f"{at['test_interp_rmse'] / base['test_interp_rmse']:.2f}, extrap RMSE x"
            f"{at['test_extrap_rmse'] / base['test_extrap_rmse']:.2f}, interp ΣAutoCorr x"
            f"{at['test_interp_sum_autocorr'] / base['test_interp_sum_autocorr']:.2f} vs λ = 0. "
            f"The whitest on validation, λ = {white['weight']:g}, gives interp RMSE x"
            f"{white['test_interp_rmse'] / base['test_interp_rmse']:.2f}, extrap RMSE x"
            f"{white['test_extrap_rmse'] / base['test_extrap_rmse']:.2f}, interp ΣAutoCorr x"
            f"{white['test_interp_sum_autocorr'] / base['test_interp_sum_autocorr']:.2f}. "
            + (
                f"Interpolation RMSE doubles from λ = {min(doubled):g}. "
                if doubled
                else "Interpolation RMSE never doubles on this grid. "
            )
            + f"Table `tables/{s}_ljb_weight.md`, figure `figures/{s}_ljb_weight.png`."
        )
    L += ["", "## Real DC motor/generator logs", ""] + dc_generator_section(runs["dc_generator"])
    L += [""] + stalled_section(runs)
    L += longer_training_section(out / "paper")
    L += [
        "",
        "## Not done here",
        "",
        "- The full paper profile (1000 epochs, 10 seeds, every system and model): needs a GPU "
        "or a long CPU run (`python sweep.py --profile paper --out results/paper ...`)"
        + ("; only the subset above was run." if (out / "paper" / "runs").is_dir() else "."),
        f"- With {seed_text(sac, 'pairs', '')} the paired p-values and intervals are wide; "
        "they are shown so that nobody reads more into a ratio than the seeds allow.",
        "",
    ]
    path = out / "REPRODUCTION.md"
    atomic_write_text(path, "\n".join(L))
    return path


def main(argv=None) -> int:
    p = argparse.ArgumentParser(prog="reproduction.py", description=__doc__.split("\n")[0])
    p.add_argument("--out", default="results", help="results root holding runs/")
    a = p.parse_args(argv)
    if not (Path(a.out) / "runs").is_dir():
        print(f"reproduction.py: error: {a.out}/runs not found", file=sys.stderr)
        return 2
    print(f"wrote {build(Path(a.out), f'python reproduction.py --out {a.out}')}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
