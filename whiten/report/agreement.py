"""Whether a reproduction agrees with the committed runs: `python -m report --compare mine`.

Every run of MINE that the reference root (`--out`, default `results`) also holds (the same
`runs/<system>/<model>/<loss>/seed<N>` folder) is compared on every test split's RMSE per output
and free-run RMSE per output:

- **exact**: every seed's values equal to the reference run's to 1e-6 relative (the peers and
  the oracle on any machine, the networks on the machine that made them: one CPU thread per
  run, any `--workers`);
- **within the seeds' spread**: the mean over the seeds compared of each value differs from the
  reference's mean over the same seeds by no more than the range (max - min) all the
  reference's seeds of that model and loss span (another CPU changes a network's last digits,
  and so its whole path: a table cell then moves by what its seeds decide);
- **outside**: some value differs by more (with one reference seed, any difference).

One row per system, model, loss and split, in the order of the reference's tables.
"""

from __future__ import annotations

import warnings
from pathlib import Path

import numpy as np

from whiten.machine import describe, trained_on
from whiten.recipe import ORACLES, PEERS
from whiten.report.runs import fmt, load_runs, row_label

RTOL = 1e-6
UNRECORDED = "not recorded"


def values(split: dict) -> np.ndarray:
    """The values compared of one split's metrics: RMSE and free-run RMSE, per output."""
    free = split.get("free_run", {}).get("rmse") or [np.nan] * len(split["rmse"])
    return np.array([*split["rmse"], *free], dtype=float)


def _by_folder(root: Path) -> dict:
    out = {}
    for m in load_runs(root):
        if m.get("status") == "ok":
            out[str(Path(m["path"]).relative_to(root))] = m
    return out


def agreement(mine: Path, ref: Path) -> list[dict]:
    """One row per (system, model, loss, test split) of the runs both roots hold: how many of
    MINE's seeds equal the reference's, and whether the mean over those seeds of each value is
    within the range the reference's seeds span of the reference's mean over the same seeds."""
    mine_runs, ref_runs = _by_folder(Path(mine)), _by_folder(Path(ref))
    groups: dict = {}
    for folder, m in ref_runs.items():
        groups.setdefault(str(Path(folder).parent), []).append(m)
    rows = []
    for group, seeds in sorted(groups.items()):
        pairs = [(mine_runs[f], r) for f, r in ((str(Path(group) / Path(r["path"]).name), r)
                 for r in seeds) if f in mine_runs]  # fmt: skip
        if not pairs:
            continue
        for split in (s for s in seeds[0]["splits"] if s.startswith("test")):
            rows.append(_row(group, seeds, pairs, split))
    return rows


def _row(group, seeds, pairs, split) -> dict:
    with np.errstate(all="ignore"), warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)  # a free run that diverged: NaN
        spread = np.array([values(r["splits"][split]) for r in seeds])
        span = np.nanmax(spread, axis=0) - np.nanmin(spread, axis=0)
        a = np.array([values(m["splits"][split]) for m, _ in pairs])
        b = np.array([values(r["splits"][split]) for _, r in pairs])
        exact = sum(np.allclose(x, y, rtol=RTOL, atol=0, equal_nan=True)
                    for x, y in zip(a, b, strict=True))  # fmt: skip
        gap = np.abs(np.nanmean(a, axis=0) - np.nanmean(b, axis=0))
        outside = int(np.sum(gap > span) + np.sum(np.isnan(a).any(0) != np.isnan(b).any(0)))
        worst = float(np.nanmax(np.abs(a - b) / np.abs(b), initial=0.0))
    return {"group": group, "key": seeds[0]["key"], "split": split, "compared": len(pairs),
            "reference_seeds": len(seeds), "exact": int(exact), "values": int(a.shape[1]),
            "outside": outside, "worst": worst}  # fmt: skip


def verdict(row: dict) -> str:
    if row["exact"] == row["compared"]:
        return "exact"
    return "within the seeds' spread" if not row["outside"] else "outside"


def markdown(rows: list[dict], mine, ref) -> str:
    lines = [
        f"# {mine} against {ref}",
        "",
        "Test RMSE and free-run RMSE per output of every run both hold: exact (every seed's "
        "values to 1e-6 relative), within the seeds' spread (the mean over the seeds compared "
        "differs from the reference's mean over the same seeds by no more than the range all "
        "the reference's seeds span), or outside it (some value differs by more).",
        "",
        "| run | split | seeds compared | seeds exact | values outside the spread | largest "
        "difference | verdict |",
        "|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        lines.append(
            f"| {r['group']} ({row_label(r['key'])}) | {r['split']} | {r['compared']} of "
            f"{r['reference_seeds']} | {r['exact']} | {r['outside']} of {r['values']} | "
            f"{fmt(r['worst'])} | "
            f"{verdict(r)} |"
        )
    counts = {v: sum(verdict(r) == v for r in rows) for v in ("exact", "within the seeds' spread",
                                                             "outside")}  # fmt: skip
    lines += ["", ", ".join(f"{n} {v}" for v, n in counts.items()) + f" of {len(rows)} rows."]
    return "\n".join(lines + ["", *machine_lines(Path(mine), Path(ref))]) + "\n"


def machines(root: Path) -> set[str]:
    """The machines (`whiten.machine.describe`) that a root's networks (not the peers nor the
    oracle, which give the same numbers anywhere) record in their metrics.json, and
    `UNRECORDED` for those that record none (runs made before machines were recorded); a run
    resumed on another machine names each (`whiten.machine.trained_on`)."""
    return {describe(x) if x else UNRECORDED for m in load_runs(root)
            if m.get("model") not in PEERS + ORACLES for x in trained_on(m)}  # fmt: skip


def machine_lines(mine: Path, ref: Path) -> list[str]:
    """Where each root's networks trained, and what that lets a reader expect: the same
    machine only where every network of both roots records one and the same."""
    a, b = machines(mine), machines(ref)
    where = "; ".join(f"{root}: {'; '.join(sorted(m)) or UNRECORDED}"
                      for root, m in ((mine, a), (ref, b)))  # fmt: skip
    if len(a) == 1 and a == b and UNRECORDED not in a:
        expect = ("The same CPU, instruction sets and TensorFlow: a network row that is not exact "
                  "differs for another reason than the machine.")  # fmt: skip
    else:
        expect = ("Not known to be the same CPU, instruction sets and TensorFlow: expect the peers "
                  "and the oracle exact, the networks within their seeds' spread.")  # fmt: skip
    return [f"Networks trained on {where}. {expect}"]
