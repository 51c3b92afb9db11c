"""The compare section of a CSV log's REPORT.md: the test file's measured output against the free
runs of the model to use and of the best peer (`whiten.compare.figure`, MATLAB's `compare`), from
the free runs their run folders keep (`whiten.compare.read_free_run`)."""

from __future__ import annotations

from pathlib import Path

from whiten import compare
from whiten.compare import read_free_run
from whiten.report.log_residuals import SPLIT, figure
from whiten.report.runs import row_label
from whiten.run_folders import seeds_label


def compare_figure(out: Path, system: str, rows_: list, log: dict):
    """`figures/<system>_compare.png`: the test file's measured output against the free runs
    of the kept seeds of `rows_` (REPORT.md's rows: the model to use, then the best of the
    other kind) (`whiten.compare.figure`), from the free runs their run folders keep; None
    where none keeps one (runs made before the run store kept them)."""
    sims = {}
    for r in rows_:
        frame = read_free_run(out / r["kept_run"], SPLIT)
        if frame is not None:
            sims[_compare_label(r)] = frame
    if not sims:
        return None
    outputs = rows_[0]["outputs"]
    common = set.intersection(*(set(f["t"].round(12)) for f in sims.values()))
    sims = {k: f[f["t"].round(12).isin(common)].reset_index(drop=True) for k, f in sims.items()}
    measured = next(iter(sims.values()))[["t", *outputs]]
    path = out / "figures" / f"{system}_compare.png"
    title = f"{system}: the test file, measured and simulated"
    compare.figure(measured, sims, outputs, path, title, log.get("time"))
    return path


def _compare_label(row) -> str:
    """A network's label and its kept seed ("seed 1", as predict.py and the API name it); a
    peer's, or a mean's (which names its seeds already), alone."""
    key = row["key"]
    if not key.network or key.members:
        return row_label(key)
    return f"{row_label(key)} {seeds_label(row['kept_seed'])}"


def compare_section(rows_: list, figures) -> list[str]:
    path = figures.get("compare")
    lines = ["## The measured output and the free runs", ""]
    if not path:
        return [*lines, "No run here keeps its test free run (runs made before the run store "
                "kept `free_run_test_interp.csv`); train them again to draw it.", ""]  # fmt: skip
    names = " and ".join(f"`{r['kept_run']}/`" for r in rows_)
    lines += [
        f"The test file's measured output against the free run of {names} (the model to use "
        "first): each simulated from the true first window only, then on its own outputs and "
        "the measured input. Fit = 100 (1 - ||y - ŷ|| / ||y - ȳ||) %, as MATLAB's `compare` "
        "(100 perfect, 0 no better than the mean); below, a zoom of the first "
        f"{compare.ZOOM} samples and the error.",
        "",
        *figure(figures, "compare"),
    ]
    return lines
