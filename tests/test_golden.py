"""The committed tables and REPRODUCTION.md are exactly what the report makes of the committed runs.

The runs' metrics.json (and config, history) files are copied into a temporary `results/`, the
report CLI rebuilds everything there, and every table and report must equal the committed file
byte for byte; the figures written must be the committed figure files (by name: PNG bytes depend
on the matplotlib build).
"""

import shutil
from pathlib import Path

import pytest

from report.__main__ import main as report_main

ROOT = Path(__file__).resolve().parents[1]
RESULTS = ROOT / "results"
ROOTS = [p.relative_to(ROOT) for p in (RESULTS, RESULTS / "paper") if (p / "runs").is_dir()]


def _copy_runs(dest: Path):
    for root in ROOTS:
        shutil.copytree(
            ROOT / root / "runs", dest / root / "runs", ignore=shutil.ignore_patterns("*.keras")
        )


@pytest.fixture(scope="module")
def rebuilt(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("golden")
    _copy_runs(tmp)
    cwd = Path.cwd()
    try:
        import os

        os.chdir(tmp)
        for root in sorted(ROOTS, key=lambda p: -len(p.parts)):  # results/paper first
            assert report_main(["--out", str(root)]) == 0
    finally:
        os.chdir(cwd)
    return tmp


def _committed(root: Path) -> list[Path]:
    files = sorted((ROOT / root / "tables").glob("*")) + [ROOT / root / "REPRODUCTION.md"]
    return [p.relative_to(ROOT) for p in files if p.is_file()]


@pytest.mark.parametrize("root", ROOTS, ids=str)
def test_tables_and_report_are_rebuilt_byte_for_byte(rebuilt, root):
    committed = _committed(root)
    assert committed, "nothing committed under " + str(root)
    made = sorted(p.relative_to(rebuilt) for p in (rebuilt / root / "tables").glob("*"))
    assert made == [p for p in committed if p.parent.name == "tables"]
    for rel in committed:
        assert (rebuilt / rel).read_text() == (ROOT / rel).read_text(), f"{rel} differs"


@pytest.mark.parametrize("root", ROOTS, ids=str)
def test_the_same_figures_are_drawn(rebuilt, root):
    names = lambda base: sorted(p.name for p in (base / root / "figures").glob("*.png"))  # noqa: E731
    expected = [n for n in names(ROOT) if n != "trajectories.png"]  # data_gen.plot draws that one
    assert names(rebuilt) == expected
