"""Tables, figures and REPRODUCTION.md, built only from the runs' `metrics.json` files.

    python -m report --out results                  # every system under results/runs
    python -m report --out results --system pendulum

`write(out, systems)` is the one writer that `train.py`, `sweep.py` and the CLI call: the tables and
figures of the given systems (`report.tables`, `report.figures`), then `REPRODUCTION.md` from every
run under `out` (`report.reproduction`). Modules: `runs` (loading, run keys, text helpers) ->
`figures` -> `tables` -> `claims` (one function per claim, one verdict rule) -> `references`
(the oracle, the peers, the DC generator) -> `reproduction` (the document); `log_report` (after
`tables`) writes the REPORT.md of a CSV log.
"""

from __future__ import annotations

from pathlib import Path

from whiten.recipe import ALL_SYSTEMS
from whiten.report import log_report, reproduction, tables
from whiten.report.runs import systems_with_runs


def write(out, systems=None, command: str | None = None) -> list[Path]:
    """Write the tables and figures of `systems` (default: every system with runs) under `out`,
    a `reports/<name>/REPORT.md` for each CSV log among them, then `out/REPRODUCTION.md` (when
    `out` holds runs of the paper's systems); returns the paths written."""
    out = Path(out)
    command = command or f"python -m report --out {out}"
    written = tables.build_tables(out, systems, command)
    for system in systems_with_runs(out) if systems is None else systems:
        if system not in ALL_SYSTEMS:  # a CSV log (`train.py --system csv`)
            written += log_report.write(out, system, command)
    if any(s in ALL_SYSTEMS for s in systems_with_runs(out)):  # the paper's systems
        written.append(reproduction.write(out, f"python -m report --out {out}"))
    return written


__all__ = ["write"]
