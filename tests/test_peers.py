"""Classical peers: ARX recovers a simulated ARX system, SysIdentPy's NARX finds a planted term,
the window prediction is a plain recursion, and peers go through the networks' metric code."""

import json

import numpy as np
import pandas as pd
import pytest

from tests.test_train import smoke_args
from whiten import core, peers, plan, train
from whiten.data_gen.system import System
from whiten.data_gen.windows import (
    Normalizer,
    WindowPredictor,
    WindowSpec,
    arrays,
    make_windows,
    model_inputs,
)


def simulate_arx(n, rng, a=(0.5, -0.2), b=(0.8, 0.3), c=0.05, cross=0.0):
    u = rng.uniform(-1, 1, n)
    y = np.zeros(n)
    for k in range(2, n):
        y[k] = a[0] * y[k - 1] + a[1] * y[k - 2] + b[0] * u[k - 1] + b[1] * u[k - 2] + c
        y[k] += cross * y[k - 1] * u[k - 1]
    return y, u


LAYOUT = peers.Layout(lb=10, lf=10, n_out=1, n_u=1, relative=(False,))


def test_arx_recovers_the_coefficients_of_an_arx_system():
    rng = np.random.default_rng(0)
    episodes = [(y[:, None], u[:, None]) for y, u in (simulate_arx(400, rng) for _ in range(3))]
    peer = peers.fit_arx(episodes, LAYOUT, lag=2)
    coef = dict(zip(peer.codes[0][:, 0].tolist(), peer.theta[0], strict=True))
    expected = {0: 0.05, 1001: 0.5, 1002: -0.2, 2001: 0.8, 2002: 0.3}
    assert coef == pytest.approx(expected, abs=1e-9)


def test_narx_finds_the_planted_polynomial_term():
    rng = np.random.default_rng(1)
    y, u = simulate_arx(3000, rng, cross=0.1)
    peer = peers.fit_narx([(y[:, None], u[:, None])], LAYOUT, lag=2, degree=2)
    terms = {
        tuple(sorted(row)): t for row, t in zip(peer.codes[0].tolist(), peer.theta[0], strict=True)
    }
    assert terms[(1001, 2001)] == pytest.approx(0.1, abs=1e-6)  # y(k-1) * u(k-1)
    assert terms[(0, 2001)] == pytest.approx(0.8, abs=1e-6) and len(terms) == 6


def test_window_prediction_is_the_recursion_with_the_known_future_input():
    rng = np.random.default_rng(2)
    y, u = simulate_arx(300, rng)
    peer = peers.fit_arx([(y[:, None], u[:, None])], LAYOUT, lag=2)
    t = 150  # the window's last observed sample
    spec = WindowSpec(10, 10, True)
    norm = Normalizer(np.zeros(1), np.ones(1), np.zeros(1), np.ones(1))
    x = model_inputs(y[None, t - 9 : t + 1, None], u[None, t - 9 : t + 1, None],
                     u[None, t : t + 10, None], norm, spec)  # fmt: skip
    by_hand = list(y[: t + 1])
    for k in range(t + 1, t + 11):
        by_hand.append(0.5 * by_hand[k - 1] - 0.2 * by_hand[k - 2] + 0.8 * u[k - 1]
                       + 0.3 * u[k - 2] + 0.05)  # fmt: skip
    np.testing.assert_allclose(peer(x)[0, :, 0], by_hand[t + 1 :], rtol=1e-5, atol=1e-5)
    np.testing.assert_allclose(by_hand[t + 1 :], y[t + 1 : t + 11], atol=1e-9)  # exact system


def test_drifting_outputs_are_modelled_by_their_increments():
    """An integrator y(k) = y(k-1) + 0.1 u(k-1) far from 0: windows see y relative to y_t."""
    rng = np.random.default_rng(3)
    u = rng.uniform(-1, 1, 2000)
    y = 1000.0 + np.concatenate([[0.0], np.cumsum(0.1 * u[:-1])])
    df = pd.DataFrame({"t": np.arange(2000.0), "u": u, "y": y})
    system = System("int", ("t", "u", "y"), ("u",), ("y",), 1.0, None, None, relative=("y",))
    spec = WindowSpec(10, 10, True)
    w = make_windows(df, ("u",), ("y",), 1.0, spec, relative=("y",))
    norm = Normalizer.fit(w.y_next, u[:, None])
    episodes = peers.training_series({"train": df}, "train", system, norm)
    layout = peers.Layout(10, 10, 1, 1, (True,))
    peer = peers.fit_arx(episodes, layout, lag=1)
    x, y_norm = arrays(w, norm, spec)
    np.testing.assert_allclose(peer(x), y_norm, atol=1e-4)


# A 2 x 2 ARX(2): each output reads the other's past (cross terms), both inputs, a constant.
# Names as `peers.describe` writes them; the coefficients of y_c(k) = sum coef * term + noise.
MIMO = {
    "y1": {"1": 0.05, "y1(k-1)": 0.5, "y1(k-2)": -0.2, "y2(k-1)": 0.3, "y2(k-2)": 0.0,
           "u1(k-1)": 0.8, "u1(k-2)": 0.0, "u2(k-1)": 0.0, "u2(k-2)": 0.2},
    "y2": {"1": -0.02, "y2(k-1)": 0.4, "y2(k-2)": 0.1, "y1(k-1)": 0.25, "y1(k-2)": -0.15,
           "u1(k-1)": -0.3, "u1(k-2)": 0.0, "u2(k-1)": 0.6, "u2(k-2)": 0.0},
}  # fmt: skip


def _term(name, sig, k):
    """The value of a term name ('1', 'y2(k-1)') at time k of the signals `sig`."""
    if name == "1":
        return 1.0
    signal, lag = name[:-5], int(name[-2])
    return sig[signal][k - lag]


def simulate_mimo(n, rng, noise=0.01):
    sig = {"u1": rng.uniform(-1, 1, n), "u2": rng.uniform(-1, 1, n), "y1": np.zeros(n),
           "y2": np.zeros(n)}  # fmt: skip
    for k in range(2, n):
        for out, coefs in MIMO.items():
            sig[out][k] = sum(c * _term(t, sig, k) for t, c in coefs.items())
            sig[out][k] += noise * rng.standard_normal()
    return pd.DataFrame({"t": np.arange(n, dtype=float), **sig})


def test_arx_recovers_a_mimo_system_with_its_cross_terms():
    """Two outputs, two inputs: `training_series` -> `fit_arx` -> `describe` gives every true
    coefficient (the other output's lags included), and the window forecast is the MIMO
    recursion with the fitted coefficients and the known future inputs."""
    df = simulate_mimo(3000, np.random.default_rng(4))
    system = System("mimo", ("t", "u1", "u2", "y1", "y2"), ("u1", "u2"), ("y1", "y2"), 1.0,
                    None, None)  # fmt: skip
    norm = Normalizer(np.zeros(2), np.ones(2), np.zeros(2), np.ones(2))
    episodes = peers.training_series({"train": df}, "train", system, norm)
    layout = peers.Layout(lb=10, lf=10, n_out=2, n_u=2, relative=(False, False))
    peer = peers.fit_arx(episodes, layout, lag=2)
    fitted = {}
    for d in peers.describe(peer, system.outputs, system.inputs):
        parts = [t.split(" * ") for t in d["terms"]]
        fitted[d["output"]] = {(p[1] if len(p) > 1 else "1"): float(p[0]) for p in parts}
    assert set(fitted) == set(MIMO)
    for out in MIMO:
        assert set(fitted[out]) == set(MIMO[out]), out
        assert fitted[out] == pytest.approx(MIMO[out], abs=0.01), out
    spec = WindowSpec(10, 10, True)
    sig = {c: df[c].to_numpy() for c in ("u1", "u2", "y1", "y2")}
    y, u = df[["y1", "y2"]].to_numpy(), df[["u1", "u2"]].to_numpy()
    for t in (100, 2000):  # the window's last observed sample
        x = model_inputs(y[None, t - 9 : t + 1], u[None, t - 9 : t + 1], u[None, t : t + 10],
                         norm, spec)  # fmt: skip
        hand = {c: v.copy() for c, v in sig.items()}
        for k in range(t + 1, t + 11):
            for out in MIMO:
                hand[out][k] = sum(c * _term(name, hand, k) for name, c in fitted[out].items())
        expected = np.stack([hand["y1"][t + 1 : t + 11], hand["y2"][t + 1 : t + 11]], axis=-1)
        np.testing.assert_allclose(peer(x)[0], expected, rtol=1e-4, atol=1e-4)
        np.testing.assert_allclose(expected, y[t + 1 : t + 11], atol=0.1)  # the log itself


@pytest.fixture(scope="module")
def peer_run(tmp_path_factory):
    from tests.test_train import SIZES
    from whiten.data_gen import generate_dataset

    root = tmp_path_factory.mktemp("peers")
    data = generate_dataset("pendulum", root / "data", 0, SIZES)
    args = [a for a in smoke_args(data, root / "out", "--model", "dense", "--loss", "mse")
            if a != "--no-references"]  # fmt: skip
    assert train.main([*args, "--no-report"]) == 0
    return root / "out" / "runs" / "pendulum", args


def test_peers_are_runs_with_the_networks_metrics(peer_run, capsys):
    runs, args = peer_run
    net = json.loads((runs / "dense/mse/seed0/metrics.json").read_text())
    for name in ("arx", "narx"):
        m = json.loads((runs / name / "mse/seed0/metrics.json").read_text())
        cfg = json.loads((runs / name / "mse/seed0/config.json").read_text())
        assert m["status"] == "ok" and m["model"] == name and m["n_params"] > 0
        for split in ("val", "test_interp", "test_extrap"):
            assert set(m["splits"][split]) == set(net["splits"][split])  # one metric code
            assert m["splits"][split]["n_windows"] == net["splits"][split]["n_windows"]
        scores = np.array([r["val_score"] for r in cfg["selection"]])  # picked on validation:
        first = int(np.flatnonzero(scores <= scores.min() * (1 + peers.LAG_TOL))[0])  # the
        chosen = cfg["selection"][first]  # shortest lag within LAG_TOL of the lowest error
        assert {k: chosen[k] for k in cfg["chosen"]} == cfg["chosen"]
    capsys.readouterr()
    assert train.main([*args, "--no-report"]) == 0  # again: the peers are kept, not refitted
    assert "skip   " + str(runs / "narx/mse/seed0") in capsys.readouterr().out


# ---- the lag search: a high-order log gets a high-order peer --------------------------------


def high_order_arx(order, n, seed=0, noise=0.05):
    """An ARX log of the given order: stable poles of radius 0.8-0.9 at spread angles, every
    input lag 1..order, equation noise. Returns (DataFrame t,u,y; a (order,), b (order,))."""
    rng = np.random.default_rng(seed)
    pairs, real = divmod(order, 2)
    roots = [r * np.exp(s * 1j * w) for r, w in zip(rng.uniform(0.8, 0.9, pairs),
             np.linspace(0.3, 2.8, pairs), strict=True) for s in (1, -1)]  # fmt: skip
    roots += [0.85] * real
    a = -np.real(np.poly(roots))[1:]  # y(k) = sum a_i y(k-i) + sum b_i u(k-i) + e(k)
    b = rng.uniform(-1, 1, order) / order
    u = rng.standard_normal(n)
    y = np.zeros(n)
    for k in range(order, n):
        y[k] = a @ y[k - order : k][::-1] + b @ u[k - order : k][::-1] + noise * rng.normal()
    return pd.DataFrame({"t": np.arange(n, dtype=float), "u": u, "y": y}), a, b


def true_free_run_rmse(df, a, b, first, lb=10):
    """The true model simulated over the test part as `evaluate` runs a free run: the first lb
    samples known, the earlier ones repeating the first."""
    order = a.size
    y, u = df["y"].to_numpy()[first:], df["u"].to_numpy()[first:]
    pad = order
    ys = np.concatenate([np.full(pad, y[0]), y[:lb]])
    us = np.concatenate([np.full(pad, u[0]), u])
    for k in range(pad + lb, pad + len(y)):
        ys = np.append(ys, a @ ys[k - order : k][::-1] + b @ us[k - order : k][::-1])
    return float(np.sqrt(np.mean((ys[pad + lb :] - y[lb:]) ** 2)))


@pytest.mark.parametrize("order", [2, 15])
def test_the_arx_lag_search_finds_the_order_of_the_log(tmp_path, order):
    from whiten import tasks
    from whiten.command import parse_args

    df, a, b = high_order_arx(order, 5000, seed=order)
    df.to_csv(tmp_path / "log.csv", index=False)
    log, out = str(tmp_path / "log.csv"), str(tmp_path / "o")
    cfg = parse_args(["--system", "csv", "--data", log, "--inputs", "u", "--outputs", "y",
                      "--split", "0.6,0.2,0.2", "--out", out])  # fmt: skip
    task = tasks.make_task(plan.reference_base(cfg))
    system = task.series["system"]
    layout = peers.Layout(10, 10, 1, 1, (False,))
    episodes = peers.training_series(task.series["frames"], "train", system, task.series["norm"])
    scorer = core.peer_scorer(plan.reference_base(cfg), task)
    peer, tried = peers.fit_best("arx", episodes, layout, scorer)
    assert abs(peer.settings["lag"] - order) <= (0 if order == 2 else 2)
    assert max(r["lag"] for r in tried) >= 2 * order  # searched past it, then stopped
    metrics = task.evaluate(task.scored(peer), tmp_path)["test_interp"]
    first = int(0.8 * len(df))
    ratio = metrics["free_run"]["rmse"][0] / true_free_run_rmse(df, a, b, first)
    assert ratio <= 1.2


def test_a_peer_of_a_lag_longer_than_the_window_reads_the_series_history():
    """lag 15 > lb 10: evaluate cuts the same windows with 15 rows (the episode's first sample
    repeated before it), so the k-step prediction is the recursion on the measured series."""
    from whiten import evaluate

    df, a, b = high_order_arx(15, 600, seed=5)
    spec = WindowSpec(10, 10, True)
    w = make_windows(df, ("u",), ("y",), 1.0, spec)
    norm = Normalizer(np.zeros(1), np.ones(1), np.zeros(1), np.ones(1))
    y, u = df["y"].to_numpy(), df["u"].to_numpy()
    episodes = [(y[:, None], u[:, None])]
    peer = peers.fit_arx(episodes, LAYOUT, lag=15)
    assert peer.look_back == 15
    keep = {}
    scoring = evaluate.Scoring(spec, ("u",), ("y",), (), lags=5, free_run_steps=50)
    evaluate.evaluate_split(WindowPredictor(peer, norm), evaluate.Split(w, df), scoring, keep=keep)
    coef = peer.theta[0]  # constant, y lags 1..15, u lags 1..15
    for n in (0, 3, 300):  # the first windows need samples before the episode's first one
        t = int(w.start[n])
        ys = np.concatenate([np.full(15, y[0]), y[: t + 1]])  # row 15 + k is sample k
        us = np.concatenate([np.full(15, u[0]), u])
        for k in range(t + 1, t + 11):
            i = 15 + k
            ys = np.append(ys, coef[0] + coef[1:16] @ ys[i - 15 : i][::-1]
                           + coef[16:] @ us[i - 15 : i][::-1])  # fmt: skip
        np.testing.assert_allclose(keep["pred_norm"][n, :, 0], ys[-10:], rtol=1e-4, atol=1e-4)
    # the free run starts from the first lb = 10 samples, padded to 15 by the first sample
    # (outputs and input alike), then runs the recursion on its own outputs
    ys = np.concatenate([np.full(5, y[0]), y[:10]])  # row 5 + k is sample k
    us = np.concatenate([np.full(5, u[0]), u])
    for k in range(10, 60):
        i = 5 + k
        ys = np.append(ys, coef[0] + coef[1:16] @ ys[i - 15 : i][::-1]
                       + coef[16:] @ us[i - 15 : i][::-1])  # fmt: skip
    np.testing.assert_allclose(keep["sim"][:, 0], ys[15:], rtol=1e-4, atol=1e-4)


def test_a_diverging_candidate_scores_inf_without_warnings(tmp_path):
    """The lag search scores candidates whose 10-step forecasts overflow (a NARX on a short log
    can): that is an inf score, not RuntimeWarnings printed to the user's terminal."""
    import warnings

    from whiten import tasks
    from whiten.command import parse_args

    df, _, _ = high_order_arx(2, 600, seed=1)
    df.to_csv(tmp_path / "log.csv", index=False)
    cfg = parse_args(["--system", "csv", "--data", str(tmp_path / "log.csv"), "--inputs", "u",
                      "--outputs", "y", "--out", str(tmp_path / "o")])  # fmt: skip
    task = tasks.make_task(plan.reference_base(cfg))
    episodes = peers.training_series(
        task.series["frames"], "train", task.series["system"], task.series["norm"]
    )
    peer = peers.fit_arx(episodes, LAYOUT, lag=1)
    peer.theta[0] = np.array([0.0, 1e40, 0.0])  # y_{k+1} = 1e40 y_k: overflows within 10 steps
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        value, _ = core.peer_scorer(plan.reference_base(cfg), task)(peer)
    assert value == np.inf


def test_train_py_fits_one_peer_alone(tmp_path):
    """`--model narx`: that peer's run folder and no other (no network, no other reference),
    seed 0 whatever `--seeds` (a peer is fitted by least squares: it has none)."""
    from tests.test_csv_log import arx_log

    arx_log(n=900, seed=2).to_csv(tmp_path / "log.csv", index=False)
    argv = ["--system", "csv", "--data", str(tmp_path / "log.csv"), "--inputs", "u1",
            "--outputs", "y1", "--model", "narx", "--seeds", "3", "--profile", "smoke", "--out",
            str(tmp_path / "out"), "--no-report", "--quiet"]  # fmt: skip
    assert train.main(argv) == 0
    runs = sorted(p.parent.relative_to(tmp_path / "out/runs")
                  for p in (tmp_path / "out/runs").rglob("metrics.json"))  # fmt: skip
    assert [str(r) for r in runs] == ["log/narx/mse/seed0"]
