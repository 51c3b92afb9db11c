"""MSE against MSE+LJB paired by seed (`<system>_paired.md|csv`), and the runs that did not
train (judged on validation only)."""

from __future__ import annotations

import warnings
from collections import defaultdict

import numpy as np
import pandas as pd
from scipy import stats

from whiten.report.runs import fmt, model_label, write_file


def paired(runs, split, ljb_variant, metric="rmse"):
    """MSE vs LJB per model, paired by seed: ratio LJB/MSE of the channel-mean metric."""
    by, keys = defaultdict(dict), {}
    for m in runs:
        if m.get("status") == "ok" and split in m["splits"]:
            by[(m["model_variant"], m["loss_variant"])][m["seed"]] = float(
                np.mean(m["splits"][split][metric])
            )
            keys[(m["model_variant"], m["loss_variant"])] = m["key"]
    out = []
    for (mv, lv), seeds in sorted(by.items()):
        if lv != "mse" or (mv, ljb_variant) not in by:
            continue
        other = by[(mv, ljb_variant)]
        common = sorted(set(seeds) & set(other))
        if not common:
            continue
        a = np.array([seeds[s] for s in common])
        b = np.array([other[s] for s in common])
        ratio = b / a
        n = len(common)
        if n > 1:
            half = stats.t.ppf(0.975, n - 1) * ratio.std(ddof=1) / np.sqrt(n)
            with np.errstate(all="ignore"), warnings.catch_warnings():
                warnings.simplefilter("ignore", RuntimeWarning)  # identical differences
                p = float(stats.ttest_rel(b, a).pvalue) if np.any(a != b) else 1.0
        else:
            half, p = np.nan, np.nan
        out.append(
            {
                "key": keys[(mv, lv)],
                "model_variant": mv,
                "split": split,
                "metric": metric,
                "pairs": n,
                "mse_mean": a.mean(),
                "ljb_mean": b.mean(),
                "ratio_mean": ratio.mean(),
                "ratio_median": float(np.median(ratio)),
                "ratio_lo": ratio.mean() - half,
                "ratio_hi": ratio.mean() + half,
                "p_paired_t": p,
                "p_wilcoxon": float(stats.wilcoxon(b, a).pvalue)
                if n >= 6 and np.any(a != b)
                else np.nan,
            }
        )
    return out


STALL_FACTOR = 5.0  # a run whose validation error is this many times its group's median


def stalled_runs(runs, factor: float = STALL_FACTOR) -> list[dict]:
    """Runs that did not train, judged on the validation split only (never a test split).

    Within each (system, model variant, loss variant) group of at least 3 finished runs, a run
    is flagged when its channel-mean normalized validation RMSE exceeds `factor` x the group's
    median. The runs stay in every table; this list tells a reader which seeds drive a mean.
    """
    groups = defaultdict(list)
    for m in runs:
        if m.get("status") == "ok" and "val" in m["splits"]:
            groups[(m["system"], m["model_variant"], m["loss_variant"])].append(m)
    out = []
    for key, ms in sorted(groups.items()):
        if len(ms) < 3 or not all("rmse_norm" in m["splits"]["val"] for m in ms):
            continue
        val = np.array([np.mean(m["splits"]["val"]["rmse_norm"]) for m in ms])
        med = float(np.median(val))
        for m, v in zip(ms, val, strict=True):
            if v > factor * med:
                out.append(
                    {
                        "system": key[0],
                        "model_variant": key[1],
                        "loss_variant": key[2],
                        "seed": m["seed"],
                        "val_rmse_norm": float(v),
                        "group_median": med,
                        "epochs_run": m.get("epochs_run"),
                        "path": m.get("path"),
                    }
                )
    return out


def paired_tables(out, system, ljb, pairs, command, written):
    """<system>_paired.md|csv: MSE vs MSE+LJB paired by seed."""
    write_file(
        out / "tables" / f"{system}_paired.csv",
        pd.DataFrame(pairs).drop(columns="key").to_csv(index=False),
        written,
    )
    lines = [
        f"# {system}: MSE+LJB ({ljb}) vs MSE, paired by seed",
        "",
        f"Built by `{command}`. Ratio = LJB / MSE of the channel-mean metric; the "
        "interval is a 95% t-interval over seeds; p from a paired t-test (Wilcoxon "
        "signed-rank needs >= 6 pairs).",
        "",
        "| model | split | metric | pairs | MSE | LJB | ratio | 95% CI | p (t) | p (Wilcoxon) |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    for r in pairs:
        lines.append(
            f"| {model_label(r['key'])} | {r['split']} | {r['metric']} | {r['pairs']} | "
            f"{fmt(r['mse_mean'])} | {fmt(r['ljb_mean'])} | {r['ratio_mean']:.3f} | "
            f"[{fmt(r['ratio_lo'])}, {fmt(r['ratio_hi'])}] | {fmt(r['p_paired_t'])} | "
            f"{fmt(r['p_wilcoxon'])} |"
        )
    write_file(out / "tables" / f"{system}_paired.md", "\n".join(lines) + "\n", written)
