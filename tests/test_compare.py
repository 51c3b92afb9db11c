"""The compare figure and the fit %: the fit is MATLAB's `compare` formula (a hand computation,
100 for a perfect simulation, 0 for the mean, 100 (1 - RRSE)), the figure has the whole run, the
zoom and the error per output and names each model's fit, and what the run store keeps is the
evaluation's own free run."""

import json

import numpy as np
import pandas as pd
import pytest

from whiten import compare, evaluate


def test_the_fit_is_matlab_compares_formula():
    y = np.array([[1.0, 2.0], [3.0, -1.0], [2.0, 0.5], [6.0, 4.0]])
    sim = np.array([[1.5, 2.0], [2.0, -0.5], [2.5, 0.0], [5.0, 3.0]])
    by_hand = [100 * (1 - np.sqrt(0.25 + 1 + 0.25 + 1) / np.sqrt(4 + 0 + 1 + 9)),
               100 * (1 - np.sqrt(0 + 0.25 + 0.25 + 1) / np.sqrt(0.625**2 + 2.375**2 + 0.875**2
                                                                 + 2.625**2))]  # fmt: skip
    np.testing.assert_allclose(compare.fit_of(y, sim), by_hand)
    np.testing.assert_allclose(compare.fit_of(y, y), [100, 100])
    np.testing.assert_allclose(compare.fit_of(y, np.broadcast_to(y.mean(axis=0), y.shape)), [0, 0])
    rrse = evaluate._rrse(y - sim, y)  # the tables' RRSE of the same samples
    np.testing.assert_allclose(compare.fit_percent(rrse), by_hand)
    assert compare.fit_percent(None) is None


def frames(n=700, outputs=("a", "b")):
    rng = np.random.default_rng(0)
    t = np.arange(n) * 0.5
    measured = pd.DataFrame({"t": t, **{o: np.sin(t / (3 + i)) for i, o in enumerate(outputs)}})
    sims = {}
    for k, label in enumerate(("net", "peer")):
        noise = (k + 1) * 0.1 * rng.standard_normal((n, len(outputs)))
        sims[label] = pd.DataFrame({f"{o}_sim": measured[o] + noise[:, i]
                                    for i, o in enumerate(outputs)})  # fmt: skip
    return measured, sims


def test_the_figure_has_the_run_the_zoom_and_the_error_per_output(tmp_path):
    measured, sims = frames()
    fig = compare.figure(measured, sims, ["a", "b"], tmp_path / "c.png", "title")
    assert (tmp_path / "c.png").is_file()
    axes = fig.axes
    assert len(axes) == 3 * 2  # per output: the whole run, the zoom, the error
    for c, name in enumerate(("a", "b")):
        full, zoom, err = axes[3 * c : 3 * c + 3]
        whole = full.lines[0].get_xdata()
        assert len(whole) == 700 and len(zoom.lines[0].get_xdata()) == compare.ZOOM
        assert err.get_ylabel() == "error" and len(err.lines) >= 2
        net_error = measured[name] - sims["net"][f"{name}_sim"]
        np.testing.assert_allclose(err.lines[0].get_ydata(), net_error)
        legend = [t.get_text() for t in zoom.get_legend().get_texts()]
        for label, frame in sims.items():
            fit = compare.fit_of(measured[[name]], frame[[f"{name}_sim"]])[0]
            assert f"{label} (fit {fit:.1f}%)" in legend
    short, _ = frames(n=120, outputs=("a",))  # a record shorter than the zoom: all of it
    fig = compare.figure(short, {"net": frames(n=120, outputs=("a",))[1]["net"]}, ["a"])
    assert len(fig.axes[1].lines[0].get_xdata()) == 120


def test_the_run_store_keeps_the_evaluations_free_run(tmp_path):
    """A run folder's free_run_test_interp.csv is the test free run its metrics.json scores."""
    from tests.test_csv_log import arx_log
    from whiten import train

    arx_log(n=900, seed=4).to_csv(tmp_path / "log.csv", index=False)
    argv = ["--system", "csv", "--data", str(tmp_path / "log.csv"), "--inputs", "u1",
            "--outputs", "y1", "--formulation", "onestep", "--model", "mlp", "--loss", "mse",
            "--profile", "smoke",
            "--out", str(tmp_path / "out"), "--quiet"]  # fmt: skip
    assert train.main(argv) == 0
    runs = tmp_path / "out" / "runs" / "log"
    for name in ("mlp-onestep-arxlin", "arx"):
        folder = runs / name / "mse" / "seed0"
        free = compare.read_free_run(folder, "test_interp")
        stored = json.loads((folder / "metrics.json").read_text())["splits"]["test_interp"]
        assert len(free) == stored["free_run"]["steps"]
        rmse = np.sqrt(np.mean((free["y1"] - free["y1_sim"]) ** 2))
        assert rmse == pytest.approx(stored["free_run"]["rmse"][0], rel=1e-6)
    report = (tmp_path / "out" / "reports" / "log" / "REPORT.md").read_text()
    assert "## The measured output and the free runs" in report
    assert "figures/log_compare.png" in report
    assert (tmp_path / "out/figures/log_compare.png").is_file()
    assert "fit % free run" in report


def test_the_figure_names_a_seed_of_a_network_but_not_of_a_mean_or_a_peer():
    """A mean's label names its seeds already ("mean of 3 seeds"), a peer has one fit."""
    from pathlib import Path

    from whiten.report.log_compare import _compare_label
    from whiten.run_folders import RunKey

    runs = Path(__file__).parent.parent / "results/example_log/runs/dc_generator_log"

    def row(folder):
        key = RunKey.from_json(json.loads((runs / folder / "metrics.json").read_text())["key"])
        return {"key": key, "kept_run": f"runs/dc_generator_log/{folder}", "kept_seed": key.seed}

    assert _compare_label(row("mlp-sim/mse/seed1")) == "MLP [sim] seed 1"  # as predict.py's
    assert _compare_label(row("mlp-sim-mean3/mse/seed0-2")) == "MLP [sim], mean of 3 seeds"
    assert _compare_label(row("arx/mse/seed0")) == "ARX"
