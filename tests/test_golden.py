"""The committed tables and REPRODUCTION.md are exactly what the report makes of the committed runs.

The runs' metrics.json (and config, history) files are copied into a temporary `results/`, the
report CLI rebuilds everything there, and every table, REPRODUCTION.md and CSV log's REPORT.md
must equal the committed file byte for byte; the figures written must be the committed figure
files (by name: PNG bytes depend on the matplotlib build).
"""

import shutil
from pathlib import Path

import pytest

from whiten.report.__main__ import main as report_main

ROOT = Path(__file__).resolve().parents[1]
RESULTS = ROOT / "results"
# results/example_log: the CSV path's defaults on the shipped DC-generator record, with its
# REPORT.md (scripts/reproduce_quick.sh makes it)
ROOTS = [
    p.relative_to(ROOT)
    for p in (RESULTS, RESULTS / "paper", RESULTS / "example_log")
    if (p / "runs").is_dir()
]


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
    files += sorted((ROOT / root / "reports").glob("*/REPORT.md"))  # a CSV log's
    return [p.relative_to(ROOT) for p in files if p.is_file()]


def test_a_csv_logs_report_is_among_the_golden_files():
    assert any(p.name == "REPORT.md" for root in ROOTS for p in _committed(root))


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
    names = lambda base: sorted(  # noqa: E731
        str(p.relative_to(base / root))
        for pattern in ("figures/*.png", "reports/*/*.png")
        for p in (base / root).glob(pattern)
    )
    expected = [n for n in names(ROOT) if n != "figures/trajectories.png"]  # data_gen.plot's
    assert names(rebuilt) == expected


def test_no_committed_report_holds_an_unformatted_placeholder():
    """A string that lost its f-prefix leaves `{NAME:g}` in the text; the byte-for-byte test
    cannot see it, since the committed file then carries the same placeholder."""
    import re

    placeholder = re.compile(r"\{[A-Za-z_][A-Za-z0-9_.]*(:[^{}]*)?\}")
    texts = [p for root in ROOTS for p in (ROOT / root).rglob("*.md") if "runs" not in p.parts]
    assert texts
    found = {str(p.relative_to(ROOT)): m.group(0) for p in texts
             for m in [placeholder.search(p.read_text())] if m}  # fmt: skip
    assert not found, found


def test_every_table_a_committed_report_names_exists():
    """A CSV log's REPORT.md points its reader at table files by name: each exists (a log whose
    networks are not window models has no `<log>_paired.md`, and its report must not name one)."""
    import re

    reports = [p for root in ROOTS for p in _committed(root) if p.name == "REPORT.md"]
    for rel in reports:
        root = ROOT / rel.parents[2]  # <root>/reports/<log>/REPORT.md
        named = re.findall(r"`([\w.<>-]+_[\w<>]+\.md)`", (ROOT / rel).read_text())
        assert named, rel
        files = [n.replace("<split>", s) for n in named for s in ("val", "test_interp")]
        missing = [n for n in dict.fromkeys(files) if not (root / "tables" / n).is_file()]
        assert not missing, f"{rel} names {missing}"
