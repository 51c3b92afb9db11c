"""Every formulation's scored model keeps one contract (`formulations.Predictor`): a k-step
prediction is its one-step map applied k times where it has one, a free run of N samples is
the first N of a longer one (each sample from the samples before it alone), and a saved model
predicts as it did. Checked on the window network, the one-step MLP, the simulation model and
the ARX and NARX peers, through the Python API (physical units)."""

import numpy as np
import pytest

from tests.test_csv_log import arx_log
from whiten import Identifier, formulations

KINDS = {
    "window": dict(formulation="window", model="dense", profile="smoke"),
    "onestep": dict(formulation="onestep", profile="smoke"),
    "simulation": dict(formulation="simulation", profile="smoke", horizon=8),
    "arx": dict(model="arx"),
    "narx": dict(model="narx"),
}
ONE_STEP_MAPS = ("onestep", "arx", "narx")  # a k-step forecast by recursion of a one-step map


@pytest.fixture(scope="module")
def log():
    df = arx_log(n=1400, seed=5)
    return df.iloc[:800], df.iloc[800:1000], df.iloc[1000:].reset_index(drop=True)


@pytest.fixture(scope="module", params=list(KINDS))
def fitted(request, log):
    data, val, _ = log
    return request.param, Identifier(**KINDS[request.param]).fit(data, "u1", "y1", val=val)


def test_each_scored_model_is_a_predictor(fitted):
    """Each is its formulation's own predictor (the registry's entry), keeping the contract."""
    from whiten import onestep, peers, simulation
    from whiten.data_gen.windows import WindowPredictor

    kind, m = fitted
    assert isinstance(m._model, formulations.Predictor)
    assert m._model.look_back is None or m._model.look_back >= 1
    inner = {"window": "Functional", "onestep": onestep.OneStepPredictor,
             "arx": peers.PolynomialPeer, "narx": peers.PolynomialPeer}  # fmt: skip
    if kind == "simulation":
        assert type(m._model) is simulation.SimulationPredictor
    else:
        assert type(m._model) is WindowPredictor
        want = inner[kind]
        got = type(m._model.model)
        assert got.__name__ == want if isinstance(want, str) else got is want


def test_a_k_step_prediction_is_the_one_step_map_applied_k_times(fitted, log):
    """The prediction of sample s made k steps earlier equals k one-step predictions, each
    fed back in place of the measured output (the input stays measured)."""
    kind, m = fitted
    if kind not in ONE_STEP_MAPS:
        pytest.skip(f"{kind}: no one-step map of the outputs")
    _, _, test = log
    s, k = 120, 6
    direct = m.predict(test, steps=k)["y1"].iloc[s]
    fed = test.copy()
    for j in range(k - 1, 0, -1):  # samples s - j, each predicted one step from the ones before
        fed.loc[s - j, "y1"] = m.predict(fed, steps=1)["y1"].iloc[s - j]
    assert m.predict(fed, steps=1)["y1"].iloc[s] == pytest.approx(direct, rel=1e-5, abs=1e-7)


def test_a_free_run_of_n_samples_is_the_start_of_a_longer_one(fitted, log):
    _, m = fitted
    _, _, test = log
    long, short = m.simulate(test)["y1"], m.simulate(test.iloc[:150])["y1"]
    ran = short.notna().to_numpy()
    assert ran.sum() == 150 - 10  # after the look-back of lb = 10 samples
    np.testing.assert_allclose(short[ran], long.iloc[:150][ran], rtol=1e-5, atol=1e-7)
    # the first simulated sample is the one-step prediction from the measured look-back
    assert long.iloc[10] == pytest.approx(m.predict(test, steps=1)["y1"].iloc[10], rel=1e-5)


def test_a_saved_model_predicts_as_it_did(fitted, log, tmp_path):
    _, m = fitted
    _, _, test = log
    back = Identifier.load(m.save(tmp_path / "m.whiten"))
    np.testing.assert_array_equal(back.predict(test, steps=4), m.predict(test, steps=4))
    np.testing.assert_array_equal(back.simulate(test), m.simulate(test))
    assert back.metrics_ == m.metrics_


def test_a_saved_predictor_holds_its_normalization(fitted, log, tmp_path):
    """`Predictor.save` writes its model file and normalization.json, and `formulations.load`
    reads back a predictor of the same normalization that predicts and simulates as it did."""
    from whiten import evaluate
    from whiten.data_gen.windows import make_windows

    _, m = fitted
    model, run, system = m._model, m.config_, m._system
    model.save(tmp_path)
    assert (tmp_path / "normalization.json").is_file()
    back = formulations.load(tmp_path, run, system)
    assert type(back) is type(model)
    for field in ("y_mean", "y_std", "u_mean", "u_std"):
        np.testing.assert_array_equal(getattr(back.norm, field), getattr(model.norm, field))
    test = log[2].assign(t=np.arange(len(log[2]), dtype=float))
    spec = run.window.spec
    w = make_windows(test, system.inputs, system.outputs, 1.0, spec, run.window.relative(system))
    np.testing.assert_array_equal(back.predict_windows(w, spec), model.predict_windows(w, spec))
    scoring = evaluate.Scoring.of(run, system, free_run_steps=200)
    split = evaluate.Split(w, test)
    np.testing.assert_array_equal(evaluate.free_run(back, split, scoring)[1],
                                  evaluate.free_run(model, split, scoring)[1])  # fmt: skip
