"""The one-step formulation: teacher-forced sequences line up with the series, the recursive
k-step forecast equals a hand-rolled recursion, and a run trains and is scored like any other."""

import json

import numpy as np
import pandas as pd
import pytest

from tests.test_train import smoke_args
from whiten import command, core, onestep, plan, train
from whiten.data_gen.system import System
from whiten.data_gen.windows import Normalizer, WindowSpec, arrays, make_windows

SYSTEM = System("toy", ("t", "u", "y"), ("u",), ("y",), 1.0, None, None)
LB, LF = 3, 4


def toy(n=60, seed=0):
    rng = np.random.default_rng(seed)
    u = rng.uniform(-1, 1, n)
    y = np.zeros(n)
    for k in range(n - 1):
        y[k + 1] = 0.9 * y[k] + 0.5 * u[k]
    return pd.DataFrame({"t": np.arange(n, dtype=float), "u": u, "y": y})


def test_sequences_are_consecutive_teacher_forced_one_step_samples():
    df = toy()
    x, y = onestep.sequences(df, SYSTEM, (), LB, LF, stride=5)
    assert x.shape == (len(range(0, 60 - LB - LF + 1, 5)), LF, LB, 2) and y.shape[1:] == (LF, 1)
    s, i = 2, 3  # sequence 2 starts at one-step sample 10, i.e. at time k = 10 + LB - 1
    k = 5 * s + i + LB - 1
    np.testing.assert_array_equal(x[s, i, :, 0], df.y[k - LB + 1 : k + 1])  # measured history
    np.testing.assert_array_equal(x[s, i, :, 1], df.u[k - LB + 1 : k + 1])  # u_k drives y_k+1
    assert y[s, i, 0] == df.y[k + 1]
    xr, yr = onestep.sequences(df, SYSTEM, ("y",), LB, LF)  # relative: minus y_k
    np.testing.assert_allclose(yr[0, 0, 0], df.y[LB] - df.y[LB - 1])
    assert xr[0, 0, -1, 0] == 0.0


def test_sequences_are_runs_of_one_step_samples_inside_each_episode():
    df = toy(80)
    df.loc[40:, "t"] += 10.0  # two episodes
    x, y = onestep.sequences(df, SYSTEM, ("y",), LB, LF)
    ref_x, ref_y = [], []
    for a, b in ((0, 40), (40, 80)):
        xs, ys = onestep.one_step_samples(
            df.y.to_numpy()[a:b, None], df.u.to_numpy()[a:b, None], np.array([True]), LB
        )
        for s in range(len(xs) - LF + 1):
            ref_x.append(xs[s : s + LF])
            ref_y.append(ys[s : s + LF])
    np.testing.assert_array_equal(x, np.array(ref_x))
    np.testing.assert_array_equal(y, np.array(ref_y))


class ExactCore:
    """The toy's one-step map y_k+1 = 0.9 y_k + 0.5 u_k, on scaled inputs and targets."""

    def __init__(self, scaler):
        self.s = scaler

    def __call__(self, x, training=False):
        y_k = x[:, -1, 0] * self.s.hist_std[0] + self.s.hist_mean[0]
        u_k = x[:, -1, 1] * self.s.u_std[0] + self.s.u_mean[0]
        return ((0.9 * y_k + 0.5 * u_k - self.s.target_mean[0]) / self.s.target_std[0])[
            :, None, None
        ]

    def predict(self, x, batch_size=None, verbose=0):
        return self(x)

    def predict_on_batch(self, x):  # a free run's call
        return self(x)


def test_recursive_forecast_equals_a_hand_rolled_recursion():
    df = toy()
    xr, yr = onestep.sequences(df, SYSTEM, (), LB, LF)
    scaler = onestep.OneStepScaler.fit(xr, yr, 1)
    spec = WindowSpec(LB, LF, True)
    w = make_windows(df, ("u",), ("y",), 1.0, spec)
    norm = Normalizer.fit(w.y_next, df[["u"]].to_numpy())
    x, _ = arrays(w, norm, spec)
    predictor = onestep.OneStepPredictor(ExactCore(scaler), scaler, norm, LB, LF, np.array([False]))
    got = predictor(x) * norm.y_std + norm.y_mean
    for n, t in enumerate(w.start):
        y_hat = df.y[t]
        for j in range(LF):  # feed each prediction back, with the known u_{t+j}
            y_hat = 0.9 * y_hat + 0.5 * df.u[t + j]
            np.testing.assert_allclose(got[n, j, 0], y_hat, rtol=1e-5, atol=1e-6)


def test_free_run_of_the_recursive_forecast_is_the_systems_own_simulation():
    """The scored one-step model's free run (`WindowPredictor`: lf samples per call, each fed
    back) over a whole record is the toy simulated from its first lb samples, sample for sample."""
    from whiten.data_gen.windows import Segment, WindowPredictor

    df = toy(n=120)
    xr, yr = onestep.sequences(df, SYSTEM, (), LB, LF)
    scaler = onestep.OneStepScaler.fit(xr, yr, 1)
    spec = WindowSpec(LB, LF, True)
    w = make_windows(df, ("u",), ("y",), 1.0, spec)
    norm = Normalizer.fit(w.y_next, df[["u"]].to_numpy())
    core = onestep.OneStepPredictor(ExactCore(scaler), scaler, norm, LB, LF, np.array([False]))
    predictor = WindowPredictor(core, norm)
    steps = 110  # not a multiple of lf: the last call is cut
    u = df[["u"]].to_numpy()[: LB + steps]
    sim = predictor.free_run(Segment(df[["y"]].to_numpy()[:LB], u, np.array([False]), steps), spec)
    assert sim.shape == (steps, 1)
    y_hat, ref = df.y[LB - 1], []
    for k in range(LB - 1, LB - 1 + steps):  # on its own outputs from y_{lb-1}: u alone drives it
        y_hat = 0.9 * y_hat + 0.5 * df.u[k]
        ref.append(y_hat)
    np.testing.assert_allclose(sim[:, 0], ref, rtol=1e-5, atol=1e-6)
    np.testing.assert_allclose(sim[:, 0], df.y[LB : LB + steps], rtol=1e-5, atol=1e-6)
    x = arrays(w, norm, spec)[0]  # the windows of the record, as they are
    assert predictor.look_back == LB and predictor.predict(x).shape == (len(x), LF, 1)
    np.testing.assert_array_equal(predictor.predict_windows(w, spec), predictor.predict(x))


def drifting(n=80, seed=1):
    """An encoder angle far from 0: y_k+1 = y_k + 0.5 (y_k - y_k-1) + 0.1 u_k (it drifts)."""
    rng = np.random.default_rng(seed)
    u = rng.uniform(-1, 1, n)
    y = np.full(n, 100.0)
    for k in range(1, n - 1):
        y[k + 1] = y[k] + 0.5 * (y[k] - y[k - 1]) + 0.1 * u[k]
    return pd.DataFrame({"t": np.arange(n, dtype=float), "u": u, "y": y})


class DriftCore:
    """The drifting toy's one-step map in relative coordinates: the look-back relative to y_k,
    the target y_k+1 - y_k = 0.5 (y_k - y_k-1) + 0.1 u_k, on scaled inputs and targets."""

    def __init__(self, scaler):
        self.s = scaler

    def __call__(self, x, training=False):
        rel = x[:, :, 0] * self.s.hist_std[0] + self.s.hist_mean[0]  # y_i - y_k
        u_k = x[:, -1, 1] * self.s.u_std[0] + self.s.u_mean[0]
        step = 0.5 * (rel[:, -1] - rel[:, -2]) + 0.1 * u_k
        return ((step - self.s.target_mean[0]) / self.s.target_std[0])[:, None, None]

    def predict(self, x, batch_size=None, verbose=0):
        return self(x)

    def predict_on_batch(self, x):  # a free run's call
        return self(x)


def test_recursive_forecast_of_a_relative_output_equals_a_hand_rolled_recursion():
    """A relative (drifting) output: the network sees and predicts increments, the forecast is
    back in the windows' coordinates (relative to y_t); plus y_t, the measured future."""
    df = drifting()
    assert df.y.iloc[-1] - df.y.iloc[0] != pytest.approx(0.0, abs=0.5)  # it does drift
    xr, yr = onestep.sequences(df, SYSTEM, ("y",), LB, LF)
    scaler = onestep.OneStepScaler.fit(xr, yr, 1)
    spec = WindowSpec(LB, LF, True)
    w = make_windows(df, ("u",), ("y",), 1.0, spec, relative=("y",))
    norm = Normalizer.fit(w.y_next, df[["u"]].to_numpy())
    x, _ = arrays(w, norm, spec)
    predictor = onestep.OneStepPredictor(DriftCore(scaler), scaler, norm, LB, LF, np.array([True]))
    got = predictor(x) * norm.y_std + norm.y_mean  # relative to y_t
    np.testing.assert_allclose(got + w.offset[:, None, :], w.y_next + w.offset[:, None, :],
                               atol=1e-5)  # fmt: skip
    for n, t in enumerate(w.start):
        prev, y_hat = df.y[t - 1], df.y[t]
        for j in range(LF):  # feed each prediction back, with the known u_{t+j}
            prev, y_hat = y_hat, y_hat + 0.5 * (y_hat - prev) + 0.1 * df.u[t + j]
            np.testing.assert_allclose(got[n, j, 0], y_hat - df.y[t], rtol=1e-5, atol=1e-5)


def test_rollout_scores_the_simulation_error_of_a_hand_rolled_recursion(tmp_path):
    """`--rollout`'s training model, minus the teacher-forced targets, times their std, is the
    core's own recursion from each sequence's first look-back minus the measured outputs, for an
    absolute and a relative output; it saves and loads with its core."""
    import keras

    from whiten import formulations

    rng = np.random.default_rng(0)
    n, lb, steps = 120, 3, 5
    y = np.stack([np.sin(np.arange(n) / 7), 100 + np.cumsum(rng.normal(size=n))], axis=1)
    u = rng.normal(size=(n, 1))
    rel = np.array([False, True])
    start = np.arange(lb - 1, n - steps - 1, 4)
    xr, yr = onestep.cut_sequences(y, u, rel, start, lb, steps)
    scaler = onestep.OneStepScaler.fit(xr, yr, 2)
    keras.utils.set_random_seed(0)
    inputs = keras.Input((lb, 3))
    h = keras.layers.Dense(8, activation="tanh")(keras.layers.Flatten()(inputs))
    core = keras.Model(inputs, keras.layers.Reshape((1, 2))(keras.layers.Dense(2)(h)))
    model = onestep.rollout_model(core, steps, scaler, rel)
    got = (np.asarray(model(scaler.inputs(xr))) - scaler.targets(yr)) * scaler.target_std
    for i, k0 in enumerate(start):
        traj = list(y[k0 - lb + 1 : k0 + 1])
        for j in range(steps):  # each prediction fed back, the measured inputs
            hist = np.array(traj[-lb:])
            offset = np.where(rel, hist[-1], 0.0)
            raw = np.concatenate([hist - offset, u[k0 + j - lb + 1 : k0 + j + 1]], axis=-1)
            step = np.asarray(core(scaler.inputs(raw[None])))[0, 0]
            traj.append(step * scaler.target_std + scaler.target_mean + offset)
        np.testing.assert_allclose(got[i], np.array(traj[lb:]) - y[k0 + 1 : k0 + steps + 1],
                                   rtol=1e-4, atol=2e-4)  # fmt: skip
    assert np.abs(got[:, 1:]).max() > np.abs(got[:, 0]).max()  # the error builds up
    model.save(tmp_path / "model.keras")
    loaded = formulations.load_model(tmp_path / "model.keras")
    np.testing.assert_allclose(
        np.asarray(loaded(scaler.inputs(xr))), np.asarray(model(scaler.inputs(xr))), atol=1e-6
    )
    x1 = scaler.inputs(xr[:, 0])
    np.testing.assert_allclose(
        np.asarray(onestep.core_of(loaded)(x1)), np.asarray(core(x1)), atol=1e-6
    )


@pytest.mark.parametrize(
    "extra, folder", [((), "mlp-onestep"), (("--rollout",), "mlp-onestep-rollout")]
)
def test_a_one_step_run_is_trained_and_scored(tmp_path, extra, folder):
    from tests.test_train import SIZES
    from whiten.data_gen import generate_dataset

    data = generate_dataset("pendulum", tmp_path / "data", 0, SIZES)
    args = smoke_args(data, tmp_path / "out", "--model", "mlp", "--formulation", "onestep", *extra)
    assert train.main([*args, "--loss", "mse+ljb", "--no-report"]) == 0
    runs = tmp_path / "out/runs/pendulum" / folder
    for loss in ("mse", "mse+ljb-w0.001"):
        m = json.loads((runs / loss / "seed0/metrics.json").read_text())
        assert m["status"] == "ok" and m["splits"]["test_interp"]["n_windows"] > 0
        assert len(m["splits"]["test_interp"]["rmse_per_step"]) == 10
        assert m["splits"]["val"]["free_run"]["steps"] > 0
    norm = json.loads((runs / "mse/seed0/normalization.json").read_text())
    assert set(norm) == {"windows", "one_step"}
    for loss in ("mse", "mse+ljb-w0.001"):  # the second stage, its history, no leftovers
        folder = runs / loss / "seed0"
        m = json.loads((folder / "metrics.json").read_text())
        assert ("rollout" in m) == bool(extra)
        assert (folder / "history_rollout.csv").is_file() == bool(extra)
        assert not [p.name for p in folder.iterdir() if p.name.startswith(("backup", "first"))]
        if extra:
            r = m["rollout"]
            assert r["kept"] == (r["val_loss_refined"] < r["val_loss_teacher_forced"])
            assert 1 <= r["best_epoch"] <= r["epochs_run"]
            assert r["epochs_run"] == len((folder / "history_rollout.csv").read_text().split()) - 1


def test_delta_outputs_are_relative_and_references_use_the_plain_windows(tmp_path):
    from tests.test_train import SIZES
    from whiten import command, tasks
    from whiten.data_gen import generate_dataset

    data = generate_dataset("pendulum", tmp_path / "data", 0, SIZES)
    cfg = command.parse_args(["--profile", "smoke", "--data-dir", str(data), "--delta"])
    w = tasks.make_task(plan.expand(cfg)[0]).series["windows"]["val"]
    np.testing.assert_array_equal(w.y_hist[:, -1], 0.0)  # every output relative to y_t
    args = [a for a in smoke_args(data, tmp_path / "out", "--model", "dense", "--loss", "mse")
            if a != "--no-references"]  # fmt: skip
    assert train.main([*args, "--delta", "--no-report"]) == 0
    runs = tmp_path / "out/runs/pendulum"
    assert (runs / "dense-delta/mse/seed0/metrics.json").is_file()
    assert (runs / "oracle_est/none/seed0/metrics.json").is_file()  # not oracle_est-delta
    assert [p.name for p in runs.glob("*-delta")] == ["dense-delta"]  # no reference in delta


def test_width_sizes_the_one_step_mlp_and_names_its_folder(tmp_path):
    import keras

    from tests.test_train import SIZES
    from whiten.data_gen import generate_dataset

    data = generate_dataset("pendulum", tmp_path / "data", 0, SIZES)
    args = smoke_args(data, tmp_path / "out", "--model", "mlp", "--formulation", "onestep")
    assert train.main([*args, "--loss", "mse", "--width", "16", "--no-report"]) == 0
    (saved,) = (tmp_path / "out/runs/pendulum/mlp-onestep-wd16/mse/seed0").glob("*.keras")
    model = keras.models.load_model(saved, compile=False)
    dense = [lay for lay in model._flatten_layers() if lay.name.startswith("dense_")]
    assert [lay.units for lay in dense] == [16, 16]


class Killed(BaseException):
    """The process dying (no `except Exception` catches it)."""


def test_a_rollout_run_killed_while_refining_resumes_in_its_second_stage(
    tmp_path, monkeypatch, capsys
):
    """Killed right after the refinement's second epoch was committed: the rerun does not
    train the first stage again (its weights and history are kept), continues the second
    from its checkpoint (the epochs before the kill unchanged, no epoch twice), says so, and
    publishes one run with both histories, the training seconds of both stages in every
    process, and no checkpoint files."""
    from tests.test_train import SIZES
    from whiten import checkpoint
    from whiten.data_gen import generate_dataset

    data = generate_dataset("pendulum", tmp_path / "data", 0, SIZES)
    args = smoke_args(data, tmp_path / "out", "--model", "mlp", "--formulation", "onestep",
                      "--rollout", "--loss", "mse", "--epochs", "4", "--es-patience", "100",
                      "--no-report")  # fmt: skip
    real_fit, stages = core.fit_stage, []

    def counted(*a, **kw):
        stages.append(a[5])  # the stage's name (fit_stage(run, lr, model, task, folder, stage))
        return real_fit(*a, **kw)

    real_end = checkpoint.RunCheckpoint.on_epoch_end

    def dies_after_two_refining_epochs(self, epoch, logs=None):
        real_end(self, epoch, logs)
        if self.directory.name == "backup_rollout" and epoch == 1 and len(stages) == 2:
            raise Killed

    monkeypatch.setattr(core, "fit_stage", counted)
    monkeypatch.setattr(checkpoint.RunCheckpoint, "on_epoch_end", dies_after_two_refining_epochs)
    with pytest.raises(Killed):
        train.main(args)
    partial = tmp_path / "out/runs/pendulum/mlp-onestep-rollout/mse/seed0.partial"
    assert (partial / core.FIRST_STAGE).is_file() and (partial / "backup_rollout").is_dir()
    first_history = (partial / "history.csv").read_text()
    refined_before = (partial / "history_rollout.csv").read_text().splitlines()
    assert len(refined_before) == 3  # header and epochs 0, 1
    for backup, seconds in (("backup", 1e6), ("backup_rollout", 1e7)):  # as if they took long
        state = json.loads((partial / backup / "state.json").read_text())
        (partial / backup / "state.json").write_text(json.dumps({**state, "seconds": seconds}))
    capsys.readouterr()
    assert train.main(args) == 0
    out = capsys.readouterr().out
    assert f"resume {partial}: its first stage's 4 epochs are done\n" in out
    assert f"resume {partial} rollout after epoch 2 of 4\n" in out
    assert stages == ["", "rollout", "rollout"]  # the first stage was not fitted again
    run = partial.with_name("seed0")
    m = json.loads((run / "metrics.json").read_text())
    assert m["status"] == "ok" and m["resumed"] is True and m["epochs_run"] == 4
    assert 1.1e7 < m["train_seconds"] < 1.1e7 + 300
    assert (run / "history.csv").read_text() == first_history
    refined = (run / "history_rollout.csv").read_text().splitlines()
    assert refined[:3] == refined_before
    assert [int(r.split(",")[0]) for r in refined[1:]] == [0, 1, 2, 3]
    assert m["rollout"]["epochs_run"] == 4
    assert not [p.name for p in run.iterdir() if p.name.startswith(("backup", "first"))]


def test_a_refinement_that_does_worse_gives_back_the_teacher_forced_network(tmp_path, monkeypatch):
    """At a learning rate that wrecks it, the second stage's validation loss never beats the
    teacher-forced weights': those are kept, so the run scores exactly as the same run without
    --rollout (same seed, same first stage)."""
    from tests.test_train import SIZES
    from whiten.data_gen import generate_dataset

    data = generate_dataset("pendulum", tmp_path / "data", 0, SIZES)
    args = smoke_args(data, tmp_path / "out", "--model", "mlp", "--formulation", "onestep",
                      "--loss", "mse", "--no-report")  # fmt: skip
    assert train.main(args) == 0
    monkeypatch.setattr(core, "ROLLOUT_LR_FACTOR", 1e4)
    assert train.main([*args, "--rollout"]) == 0
    runs = tmp_path / "out/runs/pendulum"
    plain, refined = (json.loads((runs / f / "mse/seed0/metrics.json").read_text())
                      for f in ("mlp-onestep", "mlp-onestep-rollout"))  # fmt: skip
    r = refined["rollout"]
    assert r["kept"] is False and r["val_loss_teacher_forced"] is not None
    assert r["val_loss_refined"] is None or r["val_loss_refined"] >= r["val_loss_teacher_forced"]
    assert refined["splits"] == plain["splits"]


def test_the_references_beside_a_rollout_run_use_the_plain_windows(tmp_path):
    """train.py and sweep.py fit the peers and the oracle beside a --rollout run, in the
    window formulation and without the option (which only a one-step network takes)."""
    from tests.test_train import SIZES
    from whiten import sweep
    from whiten.data_gen import generate_dataset

    data = generate_dataset("pendulum", tmp_path / "data", 0, SIZES)
    args = [a for a in smoke_args(data, tmp_path / "out", "--model", "mlp", "--loss", "mse",
                                  "--formulation", "onestep", "--rollout", "--no-report")
            if a != "--no-references"]  # fmt: skip
    assert train.main(args) == 0
    runs = tmp_path / "out/runs/pendulum"
    assert (runs / "mlp-onestep-rollout/mse/seed0/metrics.json").is_file()
    assert (runs / "oracle_est/none/seed0/metrics.json").is_file()
    assert sorted(p.name for p in runs.glob("*rollout*")) == ["mlp-onestep-rollout"]
    before = sorted(p.relative_to(runs) for p in runs.rglob("metrics.json"))
    sweep.run_references([args])  # the sweep's references: the same folders, already there
    assert sorted(p.relative_to(runs) for p in runs.rglob("metrics.json")) == before


def test_a_rollout_run_loads_in_a_fresh_process(tmp_path):
    """A --rollout run's model.keras holds the training wrapper (`Rollout`): a new process loads
    it through `formulations.load_model` with nothing imported first, as predict.py does."""
    import subprocess
    import sys

    import keras

    from tests.test_train import ROOT

    scaler = onestep.OneStepScaler(*(np.ones(1),) * 6)
    inputs = keras.Input((3, 2))
    core = keras.Model(inputs, keras.layers.Reshape((1, 1))(keras.layers.Dense(1)(
        keras.layers.Flatten()(inputs))))  # fmt: skip
    onestep.rollout_model(core, 4, scaler, [True]).save(tmp_path / "model.keras")
    code = (
        "from whiten import formulations, onestep; m = formulations.load_model('model.keras'); "
        "print(type(m.get_layer('one_step')).__name__, onestep.core_of(m).count_params())"
    )
    env = {"PYTHONPATH": str(ROOT), "TF_CPP_MIN_LOG_LEVEL": "3", "PATH": "/usr/bin:/bin"}
    out = subprocess.run([sys.executable, "-c", code], cwd=tmp_path, env=env,
                         capture_output=True, text=True, check=True)  # fmt: skip
    assert out.stdout.split() == ["Rollout", "7"]  # the core's 6 weights and a bias


def test_least_squares_linear_recovers_a_linear_map_from_batches():
    """The normal equations summed over batches give the map that made the data, the same for
    one batch as for three, the bias unpenalized."""
    rng = np.random.default_rng(0)
    x = rng.normal(size=(900, LB, 2)).astype(np.float32)
    w_true = rng.normal(size=(LB * 2, 3))
    y = x.reshape(900, -1) @ w_true + np.array([0.5, -1.0, 2.0])
    w, b = onestep.least_squares_linear([(x, y)])
    np.testing.assert_allclose(w, w_true, atol=1e-4)
    np.testing.assert_allclose(b, [0.5, -1.0, 2.0], atol=1e-4)
    w3, b3 = onestep.least_squares_linear([(x[i : i + 300], y[i : i + 300]) for i in (0, 300, 600)])
    np.testing.assert_allclose(w3, w, atol=1e-5)
    np.testing.assert_allclose(b3, b, atol=1e-5)


def test_least_squares_linear_is_the_ridge_solution_with_an_unpenalized_bias():
    """With a ridge large enough to matter, the fit is the closed-form ridge solution on the
    centered samples, W = (Zc'Zc + ridge N I)^-1 Zc'yc and b = mean(y) - mean(z)'W, which
    leaves the bias unpenalized; and the default ridge is the one that `--arx-linear` uses."""
    rng = np.random.default_rng(3)
    n = 200
    x = (rng.normal(size=(n, LB, 2)) + 1.5).astype(np.float32)  # off-centre: the bias matters
    y = x.reshape(n, -1) @ rng.normal(size=(LB * 2, 2)) + rng.normal(size=(n, 2)) + 3.0
    w, b = onestep.least_squares_linear([(x[:120], y[:120]), (x[120:], y[120:])], ridge=0.5)
    z = x.reshape(n, -1).astype(float)
    zc, yc = z - z.mean(0), y - y.mean(0)
    w_ref = np.linalg.solve(zc.T @ zc + 0.5 * n * np.eye(z.shape[1]), zc.T @ yc)
    np.testing.assert_allclose(w, w_ref, atol=1e-5)
    np.testing.assert_allclose(b, y.mean(0) - z.mean(0) @ w_ref, atol=1e-5)
    assert np.abs(w_ref).sum() < 0.8 * np.abs(np.linalg.lstsq(zc, yc, rcond=None)[0]).sum()
    default = onestep.least_squares_linear.__defaults__[0]
    assert default == onestep.ARX_RIDGE == 1e-6


def test_least_squares_linear_keeps_nearly_collinear_regressors_small():
    """An input held over samples makes its lags nearly equal: the fit gives them small
    coefficients, whose sum is the held input's gain, and a float32 network runs them as
    float64 does."""
    rng = np.random.default_rng(1)
    held = np.repeat(rng.normal(size=400), 10)  # 4,000 samples, each value held 10 steps
    u = held + 1e-4 * rng.normal(size=held.size)
    x = np.stack([u[2:], u[1:-1], u[:-2]], axis=1)[:, :, None]  # (N, 3 lags, 1)
    y = (0.8 * held[2:] + 0.05 * rng.normal(size=held.size - 2))[:, None]
    w, b = onestep.least_squares_linear([(x, y)])
    assert np.abs(w).max() < 1.0
    np.testing.assert_allclose(w.sum(), 0.8, atol=0.01)  # the gain of the held input
    z = x.reshape(len(x), -1)
    np.testing.assert_allclose(z.astype(np.float32) @ w + b, z @ w.astype(float) + b, atol=1e-5)


def test_an_arx_linear_run_trains_only_the_nonlinear_part_on_the_least_squares_fit(tmp_path):
    """`--arx-linear`: before training the network is the least-squares one-step predictor of
    its training samples; after training its linear map is still that fit and its tanh branch
    has learned something; the run's folder says so, and other families are refused."""
    import keras

    from tests.test_train import SIZES
    from whiten import formulations, models, tasks
    from whiten.data_gen import generate_dataset

    data = generate_dataset("pendulum", tmp_path / "data", 0, SIZES)
    args = smoke_args(data, tmp_path / "out", "--model", "mlp", "--formulation", "onestep")
    (run, *_) = plan.expand(command.parse_args([*args, "--arx-linear"]))
    task = tasks.make_task(run)
    w, b = onestep.least_squares_linear([(task.x, task.y)])
    keras.utils.set_random_seed(0)
    core = onestep.core_of(task.model(models.MODELS["mlp"], run.model))
    z = task.x[:, 0].reshape(len(task.x), -1)
    np.testing.assert_allclose(np.asarray(core(task.x[:, 0]))[:, 0], z @ w + b, atol=1e-5)

    assert train.main([*args, "--arx-linear", "--loss", "mse", "--no-report"]) == 0
    folder = tmp_path / "out/runs/pendulum/mlp-onestep-arxlin/mse/seed0"
    trained = onestep.core_of(formulations.load_model(folder / "model.keras"))
    w_run, b_run = trained.get_layer("linear").get_weights()
    np.testing.assert_allclose(w_run, w, atol=1e-6)
    np.testing.assert_allclose(b_run, b, atol=1e-6)
    assert np.abs(trained.get_layer("head").get_weights()[0]).max() > 0
    key = json.loads((folder / "metrics.json").read_text())["key"]
    assert key["arx_linear"] is True and key["formulation"] == "onestep"


@pytest.mark.parametrize(
    "extra, says",
    [(("--model", "dense", "--formulation", "onestep"), "--model mlp only"),
     (("--model", "mlp", "--formulation", "window"), "--formulation onestep")],
)  # fmt: skip
def test_arx_linear_outside_the_one_step_mlp_is_refused_before_anything_is_written(
    tmp_path, capsys, extra, says
):
    out = tmp_path / "out"
    assert train.main(smoke_args(tmp_path / "data", out, *extra, "--arx-linear")) == 2
    err = capsys.readouterr().err.strip()
    assert says in err and len(err.splitlines()) == 1
    assert not out.exists()


def test_an_arx_linear_fit_on_streamed_samples_equals_the_one_on_arrays(tmp_path, monkeypatch):
    """A log streamed from its series (`--stream on`, cut in several batches) gets the
    least-squares fit of the same training samples as one held in memory."""
    from tests.test_train import SIZES
    from whiten import models, tasks
    from whiten.data_gen import generate_dataset
    from whiten.formulations import window

    monkeypatch.setattr(window, "FIT_BATCH", 50)
    data = generate_dataset("pendulum", tmp_path / "data", 0, SIZES)
    args = smoke_args(data, tmp_path / "out", "--model", "mlp", "--formulation", "onestep")
    fits = []
    for stream in ("off", "on"):
        (run, *_) = plan.expand(command.parse_args([*args, "--arx-linear", "--stream", stream]))
        task = tasks.make_task(run)
        assert (task.stream is None) == (stream == "off")
        core = onestep.core_of(task.model(models.MODELS["mlp"], run.model))
        fits.append(core.get_layer("linear").get_weights())
    for a, b in zip(*fits, strict=True):
        np.testing.assert_allclose(a, b, atol=1e-4)


def test_an_arx_linear_run_keeps_its_fit_through_the_rollout_stage(tmp_path):
    """`--arx-linear --rollout`: the second stage refines the tanh layers only; the linear map
    of the saved network is still the least-squares fit of the training samples."""
    from tests.test_train import SIZES
    from whiten import formulations, tasks
    from whiten.data_gen import generate_dataset

    data = generate_dataset("pendulum", tmp_path / "data", 0, SIZES)
    args = [*smoke_args(data, tmp_path / "out", "--model", "mlp", "--formulation", "onestep"),
            "--arx-linear", "--rollout"]  # fmt: skip
    task = tasks.make_task(plan.expand(command.parse_args(args))[0])
    w, b = onestep.least_squares_linear([(task.x, task.y)])
    assert train.main([*args, "--loss", "mse", "--no-report"]) == 0
    folder = tmp_path / "out/runs/pendulum/mlp-onestep-arxlin-rollout/mse/seed0"
    m = json.loads((folder / "metrics.json").read_text())
    assert m["rollout"]["epochs_run"] >= 1
    core = onestep.core_of(formulations.load_model(folder / "model.keras"))
    w_run, b_run = core.get_layer("linear").get_weights()
    np.testing.assert_allclose(w_run, w, atol=1e-6)
    np.testing.assert_allclose(b_run, b, atol=1e-6)


def test_a_killed_arx_linear_run_resumes_to_the_numbers_of_one_never_killed(tmp_path, monkeypatch):
    """An `--arx-linear` run killed after its second epoch resumes from its checkpoint with
    the linear map still the least-squares fit and still frozen: every epoch's losses, the
    weights and the test numbers are those of the same run trained without a kill."""
    from tests.test_train import SIZES
    from whiten import checkpoint, formulations
    from whiten.data_gen import generate_dataset

    data = generate_dataset("pendulum", tmp_path / "data", 0, SIZES)
    common = ("--model", "mlp", "--formulation", "onestep", "--arx-linear", "--loss", "mse",
              "--epochs", "4", "--es-patience", "100", "--no-report")  # fmt: skip
    assert train.main(smoke_args(data, tmp_path / "whole", *common)) == 0
    real_end = checkpoint.RunCheckpoint.on_epoch_end

    def dies_after_two_epochs(self, epoch, logs=None):
        real_end(self, epoch, logs)
        if epoch == 1:
            raise Killed

    cut = smoke_args(data, tmp_path / "cut", *common)
    with monkeypatch.context() as m:
        m.setattr(checkpoint.RunCheckpoint, "on_epoch_end", dies_after_two_epochs)
        with pytest.raises(Killed):
            train.main(cut)
    assert train.main(cut) == 0
    runs = [tmp_path / k / "runs/pendulum/mlp-onestep-arxlin/mse/seed0" for k in ("whole", "cut")]
    whole, resumed = (json.loads((r / "metrics.json").read_text()) for r in runs)
    assert resumed["resumed"] is True and whole["epochs_run"] == resumed["epochs_run"] == 4
    assert resumed["splits"] == whole["splits"]
    history = [(r / "history.csv").read_text() for r in runs]
    assert history[1] == history[0]  # every epoch's losses, those after the kill too
    cores = [onestep.core_of(formulations.load_model(r / "model.keras")) for r in runs]
    for a, b in zip(*(c.get_weights() for c in cores), strict=True):
        np.testing.assert_array_equal(a, b)
    assert not cores[1].get_layer("linear").trainable
