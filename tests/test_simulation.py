"""The simulation formulation: the model is the recursion of its formula, its state depends on the
look-back only, it saves and reloads, its free run is one call equal to a long window, and it
learns a known linear system to the noise level."""

import dataclasses
import json

import keras
import numpy as np
import pandas as pd
import pytest

from whiten import plan, simulation, train
from whiten.data_gen.windows import Normalizer, Segment, WindowSpec, model_inputs

LB, H, C, U = 4, 6, 2, 1


def window(seed=0, n=3, horizon=H):
    rng = np.random.default_rng(seed)
    return rng.normal(size=(n, LB + horizon, C + U + 1)).astype(np.float32)


@pytest.fixture(scope="module")
def model():
    keras.utils.set_random_seed(0)
    return simulation.build_simulation(LB, C, U, nx=3, width=8)


def mlp_numpy(layer, z):
    """A residual MLP by hand: W z + b + last(tanh(...tanh(z)))."""
    w, b = layer.linear.get_weights()
    h = z
    for hidden in layer.hidden:
        wh, bh = hidden.get_weights()
        h = np.tanh(h @ wh + bh)
    wl, bl = layer.last.get_weights()
    return z @ w + b + h @ wl + bl


def test_the_prediction_is_the_recursion_of_f_and_h(model):
    x = window()
    ss = model.get_layer("state_space")
    state = mlp_numpy(ss.encoder, x[:, :LB, : C + U].reshape(len(x), -1))
    by_hand = []
    for j in range(1, H + 1):
        by_hand.append(mlp_numpy(ss.h, state))  # y_{t+j} = h(x_{t+j})
        u_now = x[:, LB + j, C : C + U] if j < H else None  # row LB + j holds u_{t+j}
        if u_now is not None:
            state = mlp_numpy(ss.f, np.concatenate([state, u_now], axis=-1))
    np.testing.assert_allclose(model.predict(x, verbose=0), np.stack(by_hand, 1), atol=1e-5)


def test_the_state_depends_on_the_look_back_only(model):
    x = window(1)
    base = model.predict(x, verbose=0)
    future_y = x.copy()
    future_y[:, LB:, :C] = 99.0  # outputs after y_t (zero in real windows) never reach the state
    np.testing.assert_array_equal(model.predict(future_y, verbose=0), base)
    later_u = x.copy()
    later_u[:, LB + 3, C] += 1.0  # u_{t+3} drives y_{t+4} on, nothing before
    moved = model.predict(later_u, verbose=0)
    np.testing.assert_array_equal(moved[:, :3], base[:, :3])
    assert np.all(np.abs(moved[:, 3] - base[:, 3]) > 0)
    past = x.copy()
    past[:, 0, 0] += 1.0  # the oldest look-back output does move the state
    assert np.all(np.abs(model.predict(past, verbose=0)[:, 0] - base[:, 0]) > 0)


@pytest.mark.parametrize("seed", range(5))
def test_the_state_update_starts_stable(seed):
    """At initialization the state update's Jacobian at the origin (zero input, zero biases) has
    a spectral radius below 0.8 with the module's initializer; Keras' Glorot default puts it
    at 0.9-1.5, and a 50-step simulation then blows up before the first step of training."""
    keras.utils.set_random_seed(seed)
    nx = simulation.NX
    f = simulation.build_simulation(LB, 1, 1, nx=nx).get_layer("state_space").f
    eps = 1e-3
    z = np.concatenate([np.zeros((1, nx + 1)), eps * np.eye(nx + 1)[:nx]]).astype(np.float32)
    x_next = np.asarray(f(z))  # f(0) and f(eps e_i), i over the state's components
    jac = ((x_next[1:] - x_next[0]) / eps).T  # d x_{k+1} / d x_k
    assert max(abs(np.linalg.eigvals(jac))) < 0.8


def test_any_horizon_and_a_keras_round_trip(model, tmp_path):
    x = window(2, horizon=40)
    assert model.predict(x, verbose=0).shape == (3, 40, C)
    np.testing.assert_allclose(model.predict(x[:, : LB + H], verbose=0),
                               model.predict(x, verbose=0)[:, :H], atol=1e-6)  # fmt: skip
    model.save(tmp_path / "m.keras")
    again = keras.models.load_model(tmp_path / "m.keras", compile=False)
    np.testing.assert_allclose(again.predict(x, verbose=0), model.predict(x, verbose=0), atol=1e-6)


def test_the_unrolled_horizon_equals_the_compiled_loop(model):
    x = window(4, horizon=30)
    layer = model.get_layer("state_space")
    unrolled = model.predict(x, verbose=0)
    layer.unroll_up_to = 0  # every horizon through keras.ops.scan
    try:
        looped = keras.models.clone_model(model)
        looped.set_weights(model.get_weights())
        looped.get_layer("state_space").unroll_up_to = 0
        np.testing.assert_allclose(looped.predict(x, verbose=0), unrolled, atol=1e-5)
    finally:
        layer.unroll_up_to = simulation.UNROLL_UP_TO


def test_the_free_run_is_one_call_equal_to_a_long_window(model):
    rng = np.random.default_rng(3)
    steps = 200
    y0 = rng.normal(size=(LB, C)) + [[5.0, 0.0]]
    u = rng.normal(size=(LB + steps, U))
    norm = Normalizer(np.array([1.0, -1.0]), np.array([2.0, 0.5]), np.zeros(1), np.ones(1))
    rel = np.array([True, False])
    sim = simulation.SimulationPredictor(model, 10, norm).free_run(Segment(y0, u, rel, steps),
                                                                   WindowSpec(LB, 10))  # fmt: skip
    off = np.array([y0[-1, 0], 0.0])
    x = model_inputs((y0 - off)[None], u[None, :LB], u[None, LB - 1 : LB - 1 + steps], norm,
                     WindowSpec(LB, steps, True))  # fmt: skip
    expected = model.predict(x, verbose=0)[0] * norm.y_std + norm.y_mean + off
    np.testing.assert_allclose(sim, expected, rtol=1e-5, atol=1e-5)
    assert sim.shape == (steps, C)


def test_a_system_without_inputs_is_simulated_autonomously():
    """No input: look-back-only windows get the horizon rows, and the model runs f(x) alone."""
    keras.utils.set_random_seed(1)
    auto = simulation.build_simulation(LB, C, 0, nx=3, width=8)
    x = np.random.default_rng(5).normal(size=(4, LB, C)).astype(np.float32)
    pred = simulation.SimulationPredictor(auto, 7, None).predict(x)
    assert pred.shape == (4, 7, C)
    longer = simulation.with_horizon_rows(x, LB, 12)
    assert longer.shape == (4, LB + 12, C + 1) and np.all(longer[:, :LB, -1] == 1)
    np.testing.assert_allclose(auto.predict(longer, verbose=0)[:, :7], pred, atol=1e-5)


def second_order_log(n, noise, seed=0):
    """y(k) = 1.5 y(k-1) - 0.7 y(k-2) + u(k-1) + 0.5 u(k-2) (poles 0.84 at +-27 deg), measured
    with white noise; the input a random step sequence held for 5 samples."""
    rng = np.random.default_rng(seed)
    u = np.repeat(rng.uniform(-1, 1, n // 5 + 1), 5)[:n]
    x = np.zeros(n)
    for k in range(2, n):
        x[k] = 1.5 * x[k - 1] - 0.7 * x[k - 2] + u[k - 1] + 0.5 * u[k - 2]
    return pd.DataFrame(
        {"t": np.arange(n, dtype=float), "u": u, "y": x + noise * rng.normal(size=n)}
    )


def test_it_learns_a_linear_system_to_the_noise_level(tmp_path):
    noise = 0.3
    second_order_log(2000, noise).to_csv(tmp_path / "log.csv", index=False)
    args = ["--system", "csv", "--data", str(tmp_path / "log.csv"), "--inputs", "u", "--outputs",
            "y", "--formulation", "simulation", "--loss", "mse", "--seeds", "0", "--nx", "2",
            "--width", "16", "--horizon", "20", "--batch-size", "32", "--epochs", "15",
            "--es-patience", "8", "--lr", "0.003", "--out", str(tmp_path / "o"), "--quiet",
            "--no-references", "--no-report"]  # fmt: skip
    assert train.main(args) == 0
    run = next((tmp_path / "o/runs/log").glob("mlp-sim*/mse/seed0"))
    m = json.loads((run / "metrics.json").read_text())["splits"]["test_interp"]
    assert m["free_run"]["steps"] > 300
    assert m["free_run"]["rmse"][0] <= 1.5 * noise, m["free_run"]["rmse"]


# ---- a log's defaults: the formulations, the size rule, bad options --------------------------


@pytest.mark.parametrize(
    "n, batch, epochs, es",
    [(300, 16, 264, 52), (6000, 128, 107, 21), (13000, 256, 197, 19), (90000, 256, 29, 10)],
)
def test_the_size_rule_gives_a_small_log_thousands_of_steps(n, batch, epochs, es):
    from whiten.recipe import SIZED_GROWS_FROM, SIZED_GROWTH, SIZED_STEPS, training_budget

    rule = training_budget(n)
    assert (rule["batch_size"], rule["epochs"], rule["es_patience"]) == (batch, epochs, es)
    per_epoch = -(-n // rule["batch_size"])
    steps = rule["epochs"] * per_epoch
    assert steps >= SIZED_STEPS  # a 300-example log: 19 batches x 264 epochs, not a few dozen
    # above a 10,000-sample log's examples the steps grow with the log, up to twice as many
    want = SIZED_STEPS * min(max(n / SIZED_GROWS_FROM, 1), SIZED_GROWTH)
    assert want <= steps < max(want, 20 * per_epoch) + per_epoch
    # while the patience stays that of SIZED_STEPS steps: a run that stops early trains the same
    assert rule["es_patience"] == max(10, max(-(-SIZED_STEPS // per_epoch), 20) // 5)


@pytest.mark.parametrize(
    "n, batch, epochs",
    [(6000, 128, 107), (11585, 128, 107), (11586, 64, 107), (23500, 64, 55), (64000, 64, 20),
     (64001, 256, 40), (90000, 256, 29)],
)  # fmt: skip
def test_the_simulation_model_trains_at_batch_64_with_the_steps_it_buys(n, batch, epochs):
    from whiten.recipe import SIM_BATCH, SIM_STEPS_X, training_budget

    rule, sim = training_budget(n), training_budget(n, simulation=True)
    assert (sim["batch_size"], sim["epochs"]) == (batch, epochs)
    steps = lambda r: r["epochs"] * -(-n // r["batch_size"])  # noqa: E731
    if batch == rule["batch_size"]:
        assert sim == rule  # below batch 256 as the others; a long log keeps 256 (20 epochs)
    else:  # batch 64 where the others' is 256, with twice the steps: about the same time
        assert (rule["batch_size"], batch, SIM_STEPS_X) == (256, SIM_BATCH, 2)
        assert 2 * steps(rule) <= steps(sim) < 2 * steps(rule) + -(-n // batch)
        assert sim["es_patience"] == 10 and sim["lr_patience"] == 5


def test_a_log_defaults_to_the_simulation_and_one_step_mlps_sized_by_the_log(tmp_path):
    from whiten.command import parse_args
    from whiten.plan import sized

    second_order_log(900, 0.1).to_csv(tmp_path / "log.csv", index=False)
    base = ["--system", "csv", "--data", str(tmp_path / "log.csv"), "--inputs", "u",
            "--outputs", "y"]  # fmt: skip
    plans = plan.formulation_plans(parse_args(base))
    assert [(p.formulation, p.models, p.rollout) for p in plans] == [
        ("simulation", ("mlp",), False), ("onestep", ("mlp",), False)]  # fmt: skip
    both = ["--formulation", "simulation,onestep", "--model", "mlp"]
    for extra in (["--rollout"], [*both, "--rollout"]):  # it acts on the one-step formulation
        listed = plan.formulation_plans(parse_args([*base, *extra]))
        assert [(p.formulation, p.rollout) for p in listed] == [
            ("simulation", False), ("onestep", True)]  # fmt: skip
    assert (
        sized(plans[0], 500).resolved.batch_size == 16
        and sized(plans[0], 500).resolved.epochs == 157
    )
    assert (
        sized(parse_args([*base, "--batch-size", "64"]), 500).resolved.batch_size == 64
    )  # given: kept
    # on a longer log the simulation model's batch stops at 64, the one-step MLP's does not
    assert [sized(p, 23500).resolved.batch_size for p in plans] == [64, 256]
    simulated = parse_args(["--system", "pendulum", "--formulation", "simulation"])
    assert sized(simulated, 22000).resolved.batch_size == 64  # on a built-in system too
    for spelled in (" simulation,", "simulation,simulation"):  # one formulation, one spelling
        again = parse_args(["--system", "pendulum", "--formulation", spelled])
        assert (again.formulation, again.models) == ("simulation", ("mlp",))
        assert sized(again, 22000).resolved.batch_size == 64
    window = plan.formulation_plans(parse_args([*base, "--formulation", "window"]))
    assert window[0].models == ("dense", "rnn", "cnn", "lstm")  # the paper's, on request
    builtin = plan.formulation_plans(parse_args(["--system", "pendulum"]))
    assert [p.formulation for p in builtin] == ["window"] and sized(
        builtin[0], 500
    ).resolved.batch_size == 512


@pytest.mark.parametrize(
    "extra, message",
    [
        (["--nx", "0"], "--nx must be >= 1"),
        (["--workers", "0"], "--workers must be >= 1"),
        (["--horizon", "3"], "--horizon must be > --lags = 5"),
        (["--horizon", "1", "--loss", "mse"], "--horizon must be >= 2 (the state update"),
        (["--model", "dense"], "--formulation simulation trains --model mlp only"),
        (["--model", "mlp,tree"], "--model: unknown 'tree'; choose from mlp"),
        (["--no-future-inputs"], "needs the future inputs"),
        (
            ["--horizon", "600"],
            "train: its longest episode has 540 samples; --lb 10 + --horizon 600",
        ),
        (["--formulation", "simulation,tree"], "--formulation: unknown 'tree'"),
    ],
)
def test_bad_simulation_options_are_one_line_and_write_nothing(tmp_path, capsys, extra, message):
    second_order_log(900, 0.1).to_csv(tmp_path / "log.csv", index=False)
    log, out = str(tmp_path / "log.csv"), str(tmp_path / "o")
    args = ["--system", "csv", "--data", log, "--inputs", "u", "--outputs", "y", "--out", out,
            "--formulation", "simulation"]  # fmt: skip
    assert train.main([*args, *extra]) == 2
    err = capsys.readouterr().err
    assert message in err and err.count("\n") == 1
    assert not (tmp_path / "o").exists()


def test_a_sized_run_is_its_own_recipe_when_rerun(tmp_path):
    """The size rule's values are not options given: rerunning (or resuming) the same command
    finds no other recipe in the folder; a batch size given now that differs is one."""
    from whiten.command import parse_args
    from whiten.data_gen.io import write_json
    from whiten.run_folders import recipe, recipe_conflict, run_dir

    second_order_log(900, 0.1).to_csv(tmp_path / "log.csv", index=False)
    log, out = str(tmp_path / "log.csv"), str(tmp_path / "o")
    base = ["--system", "csv", "--data", log, "--inputs", "u", "--outputs", "y",
            "--formulation", "simulation", "--out", out]  # fmt: skip
    cfg = parse_args([*base, "--loss", "mse", "--seeds", "0"])
    (done,) = plan.expand(cfg, lambda _: 500)
    b = done.budget
    assert (b.batch_size, b.es_patience, b.lr_patience) == (16, 157, 8)  # the size rule's
    folder = run_dir(out, done)
    stored = {"batch_size": 16, "learning_rate": done.budget.lr, "es_patience": 157,
              "lr_patience": 8, "profile": "quick",
              "profile_settings": dataclasses.asdict(done.settings),
              "log": recipe(done)["log"], "select": "free_run",
              "check_every": done.budget.check_every,
              "plateau": recipe(done)["plateau"]}  # fmt: skip
    write_json(stored, folder / "config.json")
    assert recipe_conflict(out, done) is None
    assert recipe_conflict(out, plan.expand(cfg)[0], budget=False) is None  # before sizing
    other = parse_args([*base, "--loss", "mse", "--seeds", "0", "--batch-size", "64"])
    (other,) = plan.expand(other, lambda _: 500)
    assert "batch_size 16 (now 64)" in recipe_conflict(out, other)
