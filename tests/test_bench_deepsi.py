"""benchmarks/bench_deepsi.py's paired summary: the medians and the paired ratio's spread."""

import importlib.util
from pathlib import Path

import pytest


def bench():
    path = Path(__file__).resolve().parents[1] / "benchmarks" / "bench_deepsi.py"
    spec = importlib.util.spec_from_file_location("bench_deepsi", path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_the_paired_ratio_is_taken_seed_by_seed():
    """Seed by seed ratios 2, 0.5, 1, 4, 1 (median 1, min 0.5, max 4), though the ratio of the
    medians is 2 / 1.2 ~ 1.67: the pairing is what is summarized."""
    t = bench().paired_summary([2.0, 1.0, 1.2, 4.0, 3.0], [1.0, 2.0, 1.2, 1.0, 3.0])
    assert (t["ours"], t["deepsi"]) == (2.0, 1.2)
    assert (t["ratio"], t["ratio_min"], t["ratio_max"]) == pytest.approx((1.0, 0.5, 4.0))


def test_the_seeds_option_takes_ranges(capsys):
    with pytest.raises(SystemExit):  # no --deepsi-python: refused before anything is fitted
        bench().main(["--seeds", "0-4"])
    assert "--deepsi-python" in capsys.readouterr().err
