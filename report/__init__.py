"""Tables, figures and REPRODUCTION.md, built only from the runs' `metrics.json` files.

    python -m report --out results                  # every system under results/runs
    python -m report --out results --system pendulum

`write(out, systems)` is the one writer that `train.py`, `sweep.py` and the CLI call: the tables and
figures of the given systems (`report.tables`, `report.figures`), then `REPRODUCTION.md` from every
run under `out` (`report.reproduction`). Modules: `runs` (loading, run keys, text helpers) ->
`figures` -> `tables` -> `claims` (one function per claim, one verdict rule) -> `references`
(the oracle, the peers, the DC generator) -> `reproduction` (the document).
"""

from __future__ import annotations

from pathlib import Path

from report import reproduction, tables


def write(out, systems=None, command: str | None = None) -> list[Path]:
    """Write the tables and figures of `systems` (default: every system with runs) under `out`,
    then `out/REPRODUCTION.md`; returns the paths written."""
    out = Path(out)
    command = command or f"python -m report --out {out}"
    written = tables.build_tables(out, systems, command)
    written.append(reproduction.write(out, f"python -m report --out {out}"))
    return written


__all__ = ["write"]
