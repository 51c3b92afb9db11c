"""`python -m report --compare mine`: a copy of the committed runs agrees exactly, a seed moved
so that the seeds' mean moves by less than the range they span is within the spread, one that
moves it by more is outside."""

import json
import shutil
from pathlib import Path

from whiten.report import agreement
from whiten.report.__main__ import main as report_main

REF = Path(__file__).resolve().parents[1] / "results" / "example_log"
RUN = "runs/dc_generator_log/mlp-sim/mse"


def _scale(root: Path, seed: str, factor: float):
    path = root / RUN / seed / "metrics.json"
    m = json.loads(path.read_text())
    m["splits"]["test_interp"]["rmse"] = [x * factor for x in m["splits"]["test_interp"]["rmse"]]
    path.write_text(json.dumps(m))


def test_a_reproduction_is_exact_within_the_spread_or_outside(tmp_path, capsys):
    mine = tmp_path / "mine"
    shutil.copytree(REF / "runs", mine / "runs")
    rows = {r["group"]: r for r in agreement.agreement(mine, REF)}
    assert rows and all(agreement.verdict(r) == "exact" for r in rows.values())
    names = sorted(f.name for f in (REF / RUN).glob("seed*"))
    seeds = {s: json.loads((REF / RUN / s / "metrics.json").read_text())["splits"]["test_interp"]
             ["rmse"][0] for s in names}  # fmt: skip
    low, high = min(seeds.values()), max(seeds.values())
    moved = max(seeds, key=seeds.get)  # the highest seed, a little lower
    _scale(mine, moved, 1 - 0.5 * (high - low) / high)
    row = {r["group"]: r for r in agreement.agreement(mine, REF)}[RUN]
    assert len(names) >= 2 and (row["exact"], row["outside"]) == (len(names) - 1, 0)
    assert agreement.verdict(row) == "within the seeds' spread"
    _scale(mine, moved, 1 + 8 * (high - low) / high)  # its mean now moves by more than the range
    row = {r["group"]: r for r in agreement.agreement(mine, REF)}[RUN]
    assert agreement.verdict(row) == "outside" and row["outside"] == 1
    assert report_main(["--compare", str(mine), "--out", str(REF)]) == 0
    assert "| outside |" in capsys.readouterr().out
    assert report_main(["--compare", str(tmp_path / "none"), "--out", str(REF)]) == 2
