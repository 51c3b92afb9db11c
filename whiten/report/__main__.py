"""python -m report --out results [--system S ...]: rebuild tables, figures and REPRODUCTION.md;
python -m report --compare mine [--out results]: does a reproduction agree with the committed
runs (`report.agreement`)?"""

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
    compare: str | None = opt(
        None,
        "a results root to check against --out, run by run (exact, within the seeds' spread, or "
        "outside): prints a table, writes nothing",
        type=str,
    )


def main(argv=None) -> int:
    try:
        cfg = from_argv(ReportConfig, argv, "python -m report", report.__doc__.split("\n")[0])
        for root in (cfg.out, cfg.compare) if cfg.compare else (cfg.out,):
            if not (Path(root) / "runs").is_dir():
                raise UsageError(f"{root}/runs not found; train first (python train.py)")
    except UsageError as exc:
        print(f"report: error: {exc}", file=sys.stderr)
        return 2
    if cfg.compare:
        from whiten.report import agreement

        rows = agreement.agreement(Path(cfg.compare), Path(cfg.out))
        if not rows:
            print(f"report: error: {cfg.compare} holds no run of {cfg.out}", file=sys.stderr)
            return 2
        print(agreement.markdown(rows, cfg.compare, cfg.out), end="")
        return 0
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
