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


def test_each_seed_is_one_paired_row_and_the_summary_pairs_them(monkeypatch, capsys):
    """`--seeds 0-2` (a range, as train.py takes it): one row per seed, each tool fitted with
    that seed, and a summary row whose paired ratio is taken seed by seed."""
    b = bench()
    seen = []

    def ours(train, val, test, inputs, outputs, seed, options=None):
        seen.append(("ours", seed))
        return {"rmse": [1.0, 4.0, 3.0][seed], "train_seconds": 10.0, "epochs": 1}

    def deepsi(python, train, val, test, inputs, outputs, seed):
        seen.append(("deepsi", seed))
        return {"rmse": 2.0, "train_seconds": 20.0}

    monkeypatch.setattr(b, "ours", ours)
    monkeypatch.setattr(b, "deepsi", deepsi)
    assert b.main(["--deepsi-python", "python", "--seeds", "0-2"]) == 0
    assert seen == [(tool, s) for s in range(3) for tool in ("ours", "deepsi")]
    rows = [line for line in capsys.readouterr().out.splitlines() if line.startswith("| dc_")]
    assert len(rows) == 4  # three seeds and the summary
    assert rows[-1].split(" | ")[3:6] == ["3", "2", "1.50 (0.50, 2.00)"]


def test_ours_with_seeds_k_fits_k_seeds_of_its_own_beside_each_deepsi_seed(monkeypatch):
    """`--ours seeds=3` beside deepSI's seed s: Identifier(seeds=[3s, 3s+1, 3s+2]) and no seed=,
    so no two pairs share a seed; the row names what it kept."""
    import pandas as pd

    import whiten

    made = []

    class Fake:
        def __init__(self, **kw):
            made.append(kw)
            self.seeds_ = pd.DataFrame({"seed": [3, 4, 5, "mean"],
                                        "kept": [False, False, False, True]})  # fmt: skip

        def fit(self, *a, **kw):
            return self

        def simulate(self, frame):
            return frame

    monkeypatch.setattr(whiten, "Identifier", Fake)
    f = pd.DataFrame({"u": [0.0] * 30, "y": [1.0] * 30})
    r = bench().ours(f, f, f, ["u"], ["y"], 1, {"seeds": 3, "lr": 0.01})
    assert made == [{"formulation": "simulation", "seeds": [3, 4, 5], "lr": 0.01}]
    assert r["rmse"] == 0.0 and r["kept"] == " (kept: mean)"


def test_the_ensemble_is_the_mean_simulation_scored_as_one_model():
    """Three seeds whose errors cancel: RRSE 0.5, 1.0 and 0.5 on y = (1, -1, 1, -1), their mean
    is perfect; the kept seed is the lowest validation score's (the second, the worst on this
    part); NaN rows (outside the run) are left out."""
    y = np.array([[1.0], [-1.0], [1.0], [-1.0], [0.0]])
    a = np.array([[1.5], [-0.5], [1.5], [-0.5], [np.nan]])
    b = np.array([[0.0], [-2.0], [0.0], [-2.0], [np.nan]])
    perfect = y - (a + b - 2 * y)  # the three errors sum to zero
    r = bench("bench_ensemble").answers([a, b, perfect], y, val_scores=[0.3, 0.1, 0.2])
    assert r["per seed"] == pytest.approx([0.5, 1.0, 0.5])
    assert r["median seed"] == pytest.approx(0.5) and r["kept seed"] == pytest.approx(1.0)
    assert r["ensemble"] == pytest.approx(0.0, abs=1e-12)
