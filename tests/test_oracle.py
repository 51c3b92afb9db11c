"""The oracle: the true-state simulator reproduces the generator's clean rows exactly, its RMSE on
noise-free data is 0, the estimated state beats the last observation, and its metrics come from
the networks' metric code."""

import dataclasses
import json

import numpy as np
import pytest

from whiten import command, evaluate, oracle, plan, tasks
from whiten.data_gen import SYSTEMS, generate_dataset, split_rng

SIZES = {"train": 1000, "val": 500, "test_interp": 500, "test_extrap": 1000}


@pytest.mark.parametrize("name", ["pendulum", "double_pendulum", "dc_motor"])
@pytest.mark.parametrize("noise", [True, False], ids=["measured", "noise-free"])
def test_true_state_oracle_reproduces_the_clean_rows_exactly(name, noise):
    system = SYSTEMS[name]
    n = 1000
    clean = system.generate("test_extrap", n, split_rng(0, "test_extrap"), noise=False)
    measured = system.generate("test_extrap", n, split_rng(0, "test_extrap"), noise=noise)
    states = system.oracle.true_states("test_extrap", n, split_rng(0, "test_extrap"))
    y_clean = clean[list(system.outputs)].to_numpy()
    y_meas = measured[list(system.outputs)].to_numpy()
    u = measured[list(system.inputs)].to_numpy() if system.inputs else np.zeros((n, 0))
    rows = np.arange(20, 400, 13)  # inside the first episode of every system
    u_future = np.stack([u[t : t + 10] for t in rows])
    pred = system.oracle.predict(states[rows], u_future, y_meas[rows], noise)
    # Noise-free outputs are what the oracle predicts; the DC motor's encoder is a function of
    # the state, so its measured (quantized) outputs are predicted exactly too.
    target = y_meas if name == "dc_motor" else y_clean
    np.testing.assert_array_equal(pred, np.stack([target[t + 1 : t + 11] for t in rows]))


@pytest.fixture(scope="module", params=["pendulum", "double_pendulum", "dc_motor"])
def noise_free_task(request, tmp_path_factory):
    root = tmp_path_factory.mktemp(request.param)
    generate_dataset(request.param, root / "data", 0, SIZES, noise=False)
    cfg = command.parse_args(
        ["--system", request.param, "--profile", "smoke", "--data-dir", str(root / "data")]
    )
    return tasks.make_task(plan.reference_base(cfg))


def test_true_state_oracle_has_zero_error_on_noise_free_data(noise_free_task):
    """Zero up to the CSV files' 9 significant digits."""
    metrics = oracle.evaluate_all("true", noise_free_task)
    for split, m in metrics.items():
        scale = np.max(np.abs(noise_free_task.series["frames"][split].to_numpy()))
        assert np.max(m["rmse"]) < 1e-8 * scale, split
        assert m["free_run"]["steps"] > 0, split
        assert np.max(m["free_run"]["rmse"]) < 1e-8 * scale, split


def test_estimated_state_oracle_on_noise_free_data(noise_free_task):
    """A perfect look-back pins the state down where the system allows it: exactly for the
    pendulum (fully observed), almost for the double pendulum (hidden link) and the DC motor
    (the gear's play is seen only through the load's motion)."""
    series = noise_free_task.series
    name, split = series["system"].name, "test_interp"
    split_of = evaluate.Split(series["windows"][split], series["frames"][split])
    m = evaluate.evaluate_split(oracle.predictor("estimated", noise_free_task, split), split_of,
                                evaluate.Scoring.of(series["run"], series["system"]))  # fmt: skip
    truth_std = np.std(noise_free_task.series["windows"]["test_interp"].y_next, axis=(0, 1))
    ratio = np.array(m["rmse"]) / truth_std
    bound = {"pendulum": 1e-4, "double_pendulum": 0.05, "dc_motor": 0.05}[name]
    assert np.all(ratio < bound), ratio


def test_estimated_state_beats_the_last_observation_on_the_noisy_pendulum(tmp_path):
    from whiten.data_gen import pendulum

    n = 1000
    df = pendulum.generate("val", n, split_rng(1, "val"))
    states = pendulum.true_states("val", n, split_rng(1, "val"))
    y = df[list(pendulum.OUTPUTS)].to_numpy()
    u = df[["u"]].to_numpy()
    rows = np.arange(10, 490)
    z = pendulum.estimate(np.stack([y[t - 9 : t + 1] for t in rows]),
                          np.stack([u[t - 9 : t + 1] for t in rows]))  # fmt: skip
    wrap = lambda a: np.angle(np.exp(1j * a))  # noqa: E731
    fit = np.sqrt(np.mean(wrap(z[:, 0] - states[rows, 0]) ** 2))
    last = np.sqrt(np.mean(wrap(np.arctan2(y[rows, 1], y[rows, 0]) - states[rows, 0]) ** 2))
    assert fit < 0.5 * last


def test_oracle_runs_are_written_like_any_run(tmp_path):
    from whiten import train

    generate_dataset("pendulum", tmp_path / "data", 0, SIZES)
    args = ["--system", "pendulum", "--profile", "smoke", "--data-dir", str(tmp_path / "data")]
    args += ["--out", str(tmp_path / "out"), "--model", "dense", "--loss", "mse", "--quiet"]
    assert train.main(args) == 0
    runs = tmp_path / "out/runs/pendulum"
    net = json.loads((runs / "dense/mse/seed0/metrics.json").read_text())
    for name in ("oracle_true", "oracle_est"):
        m = json.loads((runs / name / "none/seed0/metrics.json").read_text())
        assert m["status"] == "ok" and m["loss"] == "none"
        assert set(m["splits"]["test_interp"]) == set(net["splits"]["test_interp"])
        # the true-state oracle's error is the measurement noise (0.01 per state)
        if name == "oracle_true":
            assert np.allclose(m["splits"]["test_interp"]["rmse"], 0.01, rtol=0.15)
    table = (tmp_path / "out/tables/pendulum_test_interp.md").read_text()
    rows = [line.split("|")[1].strip() for line in table.splitlines() if line.startswith("| ")]
    assert rows[1:5] == [
        "Oracle (true state)",
        "Oracle (estimated state)",
        "ARX",
        "NARX (SysIdentPy)",
    ]
    text = (tmp_path / "out/REPRODUCTION.md").read_text()
    assert "## How close to the best possible" in text and "| pendulum | Dense | MSE | 1 |" in text


def test_without_future_inputs_the_oracle_holds_the_last_observed_input():
    """--no-future-inputs: the window forecasts and the free run are the true-state simulator
    driven by the last observed actuation held over the horizon; the future actuation the
    windows carry changes nothing (while with the future inputs it does)."""
    from whiten.data_gen.windows import Normalizer, make_windows

    system, split, n = SYSTEMS["pendulum"], "val", 600
    df = system.generate(split, n, split_rng(0, split))
    meta = {"sizes": {split: n}, "seed": 0, "noise": True}
    states = oracle.split_states(system, meta, split)
    past = plan.reference_base(
        command.parse_args(["--system", "pendulum", "--profile", "smoke", "--no-future-inputs"])
    )
    w = make_windows(df, system.inputs, system.outputs, system.dt, past.window.spec)
    held = np.repeat(w.u_hist[:, -1:], 10, axis=1)
    pred = oracle.window_predictions("true", system, w, states, True, False)
    scrambled = dataclasses.replace(w, u_future=np.random.default_rng(0).permuted(w.u_future))
    np.testing.assert_array_equal(
        oracle.window_predictions("true", system, scrambled, states, True, False), pred
    )
    told = oracle.window_predictions("true", system, dataclasses.replace(w, u_future=held),
                                     states, True, True)  # fmt: skip
    np.testing.assert_array_equal(pred, told)  # = the future actuation being the held one
    future = oracle.window_predictions("true", system, w, states, True, True)
    assert np.max(np.abs(future - pred)) > 0.01  # the actuation matters over the horizon
    # The free run over the split's longest episode: from the true state at its lb-th sample,
    # u held at that sample's value for every step.
    norm = Normalizer(np.zeros(3), np.ones(3), np.zeros(1), np.ones(1))
    def scored(run):  # the true-state oracle on the split, as `oracle.evaluate_all` scores it
        model = oracle.OraclePredictor("true", system, states, True, run.window.future_inputs, norm)
        scoring = evaluate.Scoring.of(run, system)
        return evaluate.evaluate_split(model, evaluate.Split(w, df), scoring)

    m = scored(past)
    steps = past.settings.free_run_steps
    a, y, u, _, _ = evaluate.free_run_segment(
        df, past.window.spec, system.inputs, system.outputs, (), steps
    )
    u_run = np.full((1, steps, 1), u[9, 0])
    sim = system.oracle.predict(states[a + 9 : a + 10], u_run, y[None, 9], True)[0]
    rmse = np.sqrt(np.mean((sim - y[10 : 10 + steps]) ** 2, axis=0))
    assert m["free_run"]["steps"] == steps
    np.testing.assert_allclose(m["free_run"]["rmse"], rmse, rtol=1e-6)
    known = plan.reference_base(command.parse_args(["--system", "pendulum", "--profile", "smoke"]))
    full = scored(known)
    assert not np.allclose(full["free_run"]["rmse"], rmse, rtol=1e-3)  # the future inputs


@pytest.mark.parametrize("kind", ["true", "estimated"])
def test_the_oracle_keeps_the_predictor_contract(noise_free_task, kind):
    """Each variant is a `formulations.Predictor`: its free run of N samples is the first N of
    a longer one started at the same row, and its window predictions are the free run's
    first lf samples where a window starts at that row (the same simulator, the same state)."""
    from whiten import formulations
    from whiten.data_gen.windows import Segment

    series, split = noise_free_task.series, "test_interp"
    model = oracle.predictor(kind, noise_free_task, split)
    assert isinstance(model, formulations.Predictor) and model.count_params() == 0
    run, system = series["run"], series["system"]
    scoring = evaluate.Scoring.of(run, system, free_run_steps=60)
    spec, frame = scoring.spec, series["frames"][split]
    a, y, u, rel, steps = evaluate.free_run_segment(frame, spec, system.inputs, system.outputs,
                                                    scoring.relative, 60)  # fmt: skip
    start = a + spec.lb - 1
    long = model.free_run(Segment(y[: spec.lb], u, rel, steps, start), spec)
    short = model.free_run(Segment(y[: spec.lb], u[: spec.lb + 25], rel, 25, start), spec)
    np.testing.assert_allclose(short, long[:25], rtol=1e-9, atol=1e-12)
    w = series["windows"][split]
    (i,) = np.flatnonzero(w.start == start)
    pred = model.predict_windows(w, spec)[i] * model.norm.y_std + model.norm.y_mean
    np.testing.assert_allclose(pred + w.offset[i], long[: spec.lf], rtol=1e-6, atol=1e-9)
    with pytest.raises(TypeError, match="fits nothing"):
        model.save(None)


def test_the_oracle_without_future_inputs_holds_the_last_look_back_input():
    """`OraclePredictor(future_inputs=False)`: its free run is the simulator driven by the
    look-back's last input held (not the one after it: the input here changes at every
    sample), and its window predictions are `window_predictions`' held-input ones."""
    from whiten.data_gen.windows import Normalizer, Segment, WindowSpec, make_windows

    system, split, n = SYSTEMS["pendulum"], "val", 400
    df = system.generate(split, n, split_rng(0, split))
    states = oracle.split_states(system, {"sizes": {split: n}, "seed": 0, "noise": True}, split)
    norm = Normalizer(np.zeros(3), np.ones(3), np.zeros(1), np.ones(1))
    spec, start, steps = WindowSpec(10, 10, False), 49, 30
    y = df[list(system.outputs)].to_numpy()[start - 9 : start + 1]
    u = np.random.default_rng(1).uniform(-2, 2, size=(10 + steps, 1))  # a new value each sample
    held = oracle.OraclePredictor("true", system, states, True, False, norm)
    sim = held.free_run(Segment(y, u, np.zeros(3, bool), steps, start), spec)
    want = system.oracle.predict(states[start : start + 1], np.full((1, steps, 1), u[9, 0]),
                                 y[None, -1], True)[0]  # fmt: skip
    np.testing.assert_array_equal(sim, want)
    w = make_windows(df, system.inputs, system.outputs, system.dt, spec)
    np.testing.assert_array_equal(held.predict_windows(w, spec),
                                  oracle.window_predictions("true", system, w, states, True, False))
    told = oracle.OraclePredictor("true", system, states, True, True, norm)
    assert np.max(np.abs(told.predict_windows(w, spec) - held.predict_windows(w, spec))) > 0.01
