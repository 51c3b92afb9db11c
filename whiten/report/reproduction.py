"""`REPRODUCTION.md`: every claim of the paper, the numbers measured here, a verdict.

Built only from `metrics.json` files, like every table. Each claim is one function returning a
`Claim` (title, rule, table, verdict); every verdict comes from `verdict()`, by a fixed rule stated
next to the claim, so that they are not picked after the numbers are seen:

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

from pathlib import Path

from whiten.data_gen.io import atomic_write_text
from whiten.recipe import DEFAULT_BATCH_SIZE, DEFAULT_LJB_WEIGHT, PROFILES
from whiten.report.claims import CLAIMS, SIMULATED_SYSTEMS, Results, ratio_rows
from whiten.report.oracle_rows import oracle_section
from whiten.report.paired import STALL_FACTOR, stalled_runs
from whiten.report.references import (
    best_formulation_claims,
    dc_generator_section,
    not_white_section,
    peer_section,
)
from whiten.report.runs import finished, fmt, model_label, model_rank, ordinal, plural
from whiten.report.sweep import choose_weight, sweep_rows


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
        for mv in sorted(cols[0], key=lambda mv: model_rank(cols[0][mv]["key"])):
            cells = [f"{c[mv]['ratio_mean']:.3f}" if mv in c else "-" for c in cols]
            label = model_label(cols[0][mv]["key"])
            lines.append(f"| {s} | {label} | {cols[0][mv]['pairs']} | " + " | ".join(cells) + " |")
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
        "they are shown so that a ratio is not read as more than its seeds allow."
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
    lines += best_formulation_claims(res).lines()
    lines += dc_generator_section(res)
    lines += stalled_section(res)
    lines += longer_training_section(res.out)
    lines += not_done_section(res, res.ratios("test_interp", "sum_autocorr"))
    return "\n".join(lines)


def write(out: Path, command: str) -> Path:
    path = Path(out) / "REPRODUCTION.md"
    atomic_write_text(path, build(out, command))
    return path
