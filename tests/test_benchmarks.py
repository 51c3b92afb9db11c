"""The benchmarks' own arithmetic: bench_deepsi.py's paired summary (the medians and the paired
ratio's spread), bench_ensemble.py's three answers."""

import importlib.util
from pathlib import Path

import numpy as np
import pytest


def bench(name="bench_deepsi"):
    path = Path(__file__).resolve().parents[1] / "benchmarks" / f"{name}.py"
    spec = importlib.util.spec_from_file_location(name, path)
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


def test_the_ensemble_is_the_mean_simulation_scored_as_one_model():
    """Two seeds whose errors cancel: each has RRSE 0.5 on y = (1, -1, 1, -1), their mean is
    perfect; the kept seed is the lowest validation score's; NaN rows (outside the run) are
    left out."""
    y = np.array([[1.0], [-1.0], [1.0], [-1.0], [0.0]])
    a = np.array([[1.5], [-0.5], [1.5], [-0.5], [np.nan]])
    b = np.array([[0.5], [-1.5], [0.5], [-1.5], [np.nan]])
    r = bench("bench_ensemble").answers([a, b, y], y, val_scores=[0.3, 0.1, 0.2])
    assert r["per seed"] == pytest.approx([0.5, 0.5, 0.0])
    assert r["median seed"] == pytest.approx(0.5) and r["kept seed"] == pytest.approx(0.5)
    assert r["ensemble"] == pytest.approx(0.0, abs=1e-12)
