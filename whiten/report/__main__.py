"""python -m report --out results [--system S ...]: rebuild tables, figures and REPRODUCTION.md."""

from __future__ import annotations

import sys
from dataclasses import dataclass
from pathlib import Path

from whiten import report
from whiten.cli import UsageError, from_argv, opt
from whiten.data_gen.io import InputError


@dataclass(frozen=True)
class ReportConfig:
    out: str = opt("results", "results root holding runs/")
    system: str | None = opt(None, "only these systems' tables (a comma list)", type=str)


def main(argv=None) -> int:
    try:
        cfg = from_argv(ReportConfig, argv, "python -m report", report.__doc__.split("\n")[0])
        if not (Path(cfg.out) / "runs").is_dir():
            raise UsageError(f"{cfg.out}/runs not found; train first (python train.py)")
    except UsageError as exc:
        print(f"report: error: {exc}", file=sys.stderr)
        return 2
    systems = [s.strip() for s in cfg.system.split(",")] if cfg.system else None
    command = f"python -m report --out {cfg.out}" + (f" --system {cfg.system}" if systems else "")
    try:
        written = report.write(Path(cfg.out), systems, command)
    except InputError as exc:  # a run file the report cannot read (e.g. one without its key)
        print(f"report: error: {exc}", file=sys.stderr)
        return 2
    for path in written:
        print(f"wrote {path}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
