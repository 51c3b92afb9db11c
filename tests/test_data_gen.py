"""Datasets: physics, determinism, CSV round-trip, validation of bad files, windowing."""

import json
import math
import os
import warnings
from pathlib import Path

import gymnasium as gym
import numpy as np
import pandas as pd
import pytest

from whiten import data_gen
from whiten.data_gen import (
    DataError,
    dc_generator,
    dc_motor,
    double_pendulum,
    generate_dataset,
    load_splits,
    pendulum,
)
from whiten.data_gen import __main__ as cli
from whiten.data_gen.windows import Normalizer, WindowSpec, arrays, free_run, make_windows, segments

SMALL = {"train": 1200, "val": 600, "test_interp": 600, "test_extrap": 600}


# ---- pendulum -----------------------------------------------------------------------------------


def test_pendulum_csv_obeys_pendulum_v1_update():
    df = pendulum.generate("test_extrap", 1500, np.random.default_rng(0), noise=False)
    th = np.arctan2(df.sin_theta, df.cos_theta).to_numpy()
    thdot, u = df.theta_dot.to_numpy(), df.u.to_numpy()
    same = np.diff(df.t.to_numpy()) > 0  # consecutive rows of one episode
    pred = np.clip(thdot[:-1] + (3 * 10 / 2 * np.sin(th[:-1]) + 3.0 * u[:-1]) * 0.05, -8, 8)
    np.testing.assert_allclose(thdot[1:][same], pred[same], atol=2e-5)
    dth = np.angle(np.exp(1j * (th[1:] - th[:-1] - thdot[1:] * 0.05)))
    assert np.max(np.abs(dth[same])) < 2e-5
    assert np.abs(u).max() <= 2.0 and np.abs(u).max() > 1.5


def test_pendulum_noise_is_at_the_documented_level():
    clean = pendulum.generate("train", 1000, np.random.default_rng(1), noise=False)
    noisy = pendulum.generate("train", 1000, np.random.default_rng(1), noise=True)
    diff = (noisy - clean)[list(pendulum.OUTPUTS)].to_numpy()
    sigma = np.array([pendulum.NOISE_STD[c] for c in pendulum.OUTPUTS])
    np.testing.assert_allclose(diff.std(axis=0), sigma, rtol=0.15)
    assert np.abs(noisy.u).max() <= 0.5


def _period(x, dt):
    """Mean period from upward zero crossings (linear interpolation)."""
    x = np.asarray(x) - np.mean(x)
    idx = np.flatnonzero((x[:-1] < 0) & (x[1:] >= 0))
    times = (idx + x[idx] / (x[idx] - x[idx + 1])) * dt
    return np.mean(np.diff(times))


def test_pendulum_small_angle_period():
    env = gym.make("Pendulum-v1", max_episode_steps=2000)
    env.reset(seed=0)
    env.unwrapped.state = np.array([np.pi + 0.01, 0.0])  # theta = pi is hanging down
    sines = [env.step(np.array([0.0], dtype=np.float32))[0][1] for _ in range(1000)]
    omega, dt = np.sqrt(3 * 10 / 2), 0.05
    discrete = 2 * np.pi * dt / np.arccos(1 - (omega * dt) ** 2 / 2)  # semi-implicit Euler
    measured = _period(sines, dt)
    assert measured == pytest.approx(discrete, rel=2e-3)
    assert measured == pytest.approx(2 * np.pi / omega, rel=5e-3)


# ---- double pendulum ----------------------------------------------------------------------------


def test_double_pendulum_energy_conserved_over_20s():
    p = double_pendulum.PARAMS
    state0 = np.array([[np.pi / 2, np.pi / 2, 0.0, 0.0], [1.2, 2.0, 0.0, 0.0]])
    states = double_pendulum.simulate(state0, 2001)
    energy = double_pendulum.energy(states)
    drift = np.abs(energy - energy[0]).max() / (p["m1"] * p["g"] * p["l1"])
    assert drift < 1e-6
    assert np.ptp(states[:, 0, 1]) > 1.0  # the small pendulum really moves


def test_double_pendulum_small_angle_normal_mode_periods():
    p = double_pendulum.PARAMS
    m1, m2, l1, l2, g = p["m1"], p["m2"], p["l1"], p["l2"], p["g"]
    mass = np.array([[m1 * l1**2 + m2 * l1**2, m2 * l1 * l2], [m2 * l1 * l2, m2 * l2**2]])
    stiff = np.diag([(m1 + m2) * l1 * g, m2 * l2 * g])
    w2, vecs = np.linalg.eig(np.linalg.solve(mass, stiff))
    for k in range(2):
        amp = 1e-4 * vecs[:, k] / np.abs(vecs[:, k]).max()
        states = double_pendulum.simulate(np.array([[amp[0], amp[1], 0, 0]]), 3000)
        measured = _period(states[:, 0, np.argmax(np.abs(vecs[:, k]))], double_pendulum.DT)
        assert measured == pytest.approx(2 * np.pi / np.sqrt(w2[k]), rel=2e-3)


def test_double_pendulum_env_passes_check_env_without_warnings():
    from gymnasium.utils.env_checker import check_env

    env = gym.make("whiten/DoublePendulum-v0")
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        check_env(env.unwrapped, skip_render_check=True)
    assert env.spec.max_episode_steps == double_pendulum.EPISODE


def test_double_pendulum_env_matches_vectorized_simulation_and_is_deterministic():
    def rollout(seed):
        env = gym.make("whiten/DoublePendulum-v0")
        obs, _ = env.reset(seed=seed, options={"theta1": 80.0, "theta2": 95.0})
        out = [obs]
        for _ in range(50):
            out.append(env.step(env.action_space.sample())[0])
        return np.array(out), env.unwrapped.state

    a, state_a = rollout(3)
    b, _ = rollout(3)
    np.testing.assert_array_equal(a, b)
    ref = double_pendulum.simulate(np.deg2rad([[80.0, 95.0, 0, 0]]) * [1, 1, 0, 0], 51)
    np.testing.assert_allclose(
        a, double_pendulum.observe(ref[:, 0]).astype(np.float32), rtol=1e-5, atol=1e-5
    )
    np.testing.assert_allclose(state_a, ref[-1, 0], rtol=1e-12, atol=1e-12)  # 50 env steps


def test_double_pendulum_extrapolating_set_starts_outside_training_range():
    rng = np.random.default_rng(0)
    train = double_pendulum.generate("train", 4000, rng, noise=False)
    extrap = double_pendulum.generate("test_extrap", 4000, rng, noise=False)
    starts = lambda df: np.rad2deg(df.theta[df.t == 0].to_numpy())  # noqa: E731
    assert starts(train).max() <= 90.0 and starts(extrap).min() >= 100.0


# ---- DC motor -----------------------------------------------------------------------------------


def test_backlash_transmits_nothing_inside_the_play_and_never_pulls():
    a = dc_motor.PARAMS["a"]
    inside = np.linspace(-a, a, 101)
    assert np.all(dc_motor.gear_torque(inside, np.full(101, 5.0)) == 0.0)
    outside = np.array([1.5 * a, -1.5 * a])
    tg = dc_motor.gear_torque(outside, np.zeros(2))
    np.testing.assert_allclose(tg, dc_motor.PARAMS["k"] * np.array([0.5 * a, -0.5 * a]))
    # Separating fast: the damping term would pull, the clamp gives zero instead.
    assert dc_motor.gear_torque(np.array([1.01 * a]), np.array([-100.0]))[0] == 0.0


def test_load_lags_motor_on_direction_reversal():
    n = 400
    duty = np.where(np.arange(n) < 200, 1.0, -1.0)[:, None]
    p = dc_motor.PARAMS
    states = dc_motor.simulate(duty, dt=0.001, substeps=4)  # 1 ms resolution
    flip_motor = np.argmax(states[200:, 0, 1] < 0)
    flip_load = np.argmax(states[200:, 0, 3] < 0)
    assert flip_load > flip_motor + 2  # the load turns around later: it crosses the play first
    twist = states[:, 0, 0] / p["N"] - states[:, 0, 2]
    # Driven on the forward flank, then (on average: the light mesh damping lets it rattle) the
    # backward one.
    assert twist[150:200].mean() > p["a"] and twist[350:].mean() < -0.5 * p["a"]


def test_dc_motor_encoder_quantizes_theta():
    df = dc_motor.generate("train", 600, np.random.default_rng(0))
    step = 2 * np.pi / (4 * dc_motor.PARAMS["ppr"] * dc_motor.PARAMS["N"])
    counts = df.theta.to_numpy() / step
    np.testing.assert_allclose(counts, np.round(counts), atol=1e-5)
    assert np.ptp(df.theta) > 1.0  # it moves


def test_dc_motor_extrapolating_duty_switches_faster():
    rng = np.random.default_rng(0)
    switches = lambda df: np.mean(np.diff(df.u.to_numpy()) != 0)  # noqa: E731
    assert switches(dc_motor.generate("test_extrap", 2000, rng)) > 4 * switches(
        dc_motor.generate("train", 2000, rng)
    )


# ---- files, determinism, validation -------------------------------------------------------------


@pytest.mark.parametrize("system", data_gen.SIMULATED)
def test_same_seed_gives_byte_identical_files_and_round_trips(tmp_path, system):
    # train and val hold several episodes (500 samples) and a shorter last one; the test splits
    # are smaller than SMALL's, for time
    sizes = {"train": 1100, "val": 600, "test_interp": 200, "test_extrap": 200}
    a = generate_dataset(system, tmp_path / "a", seed=7, sizes=sizes)
    b = generate_dataset(system, tmp_path / "b", seed=7, sizes=sizes)
    for split in sizes:
        assert (a / f"{split}.csv").read_bytes() == (b / f"{split}.csv").read_bytes()
    frames = load_splits(system, a)
    direct = data_gen.SYSTEMS[system].generate("val", sizes["val"], data_gen.split_rng(7, "val"))
    assert {k: len(v) for k, v in frames.items()} == sizes
    np.testing.assert_allclose(frames["val"].to_numpy(), direct.to_numpy(), rtol=1e-8, atol=1e-12)
    other = data_gen.SYSTEMS[system].generate("val", sizes["val"], data_gen.split_rng(8, "val"))
    assert not np.allclose(other.to_numpy(), direct.to_numpy())  # another seed, another record


def _dataset(tmp_path):
    return generate_dataset("pendulum", tmp_path / "d", seed=0, sizes=SMALL)


@pytest.mark.parametrize(
    "corrupt,match",
    [
        (lambda p: p.write_text(p.read_text().replace("theta_dot", "omega", 1)), "columns"),
        (lambda p: p.write_text("\n".join(p.read_text().splitlines()[:100]) + "\n"), "truncated"),
        (lambda p: p.write_text(p.read_text().replace("\n0.05,", "\nnan,", 1)), "NaN or inf"),
        (lambda p: p.write_text(p.read_text().replace("\n0.05,", "\nabc,", 1)), "non-numeric"),
        (lambda p: p.unlink(), "not found"),
        (lambda p: p.write_bytes(b"\x00\xff\xfe garbage"), "val.csv"),
    ],
    ids=["columns", "truncated", "nan", "text", "missing", "garbage"],
)
def test_bad_files_rejected_with_one_line_naming_the_file(tmp_path, corrupt, match):
    folder = _dataset(tmp_path)
    corrupt(folder / "val.csv")
    with pytest.raises(DataError, match=match) as info:
        load_splits("pendulum", folder)
    assert "val.csv" in str(info.value) and "\n" not in str(info.value)


def test_cli_writes_dataset_and_refuses_to_overwrite(tmp_path, capsys):
    out = tmp_path / "pend"
    args = [
        "--system",
        "pendulum",
        "--out",
        str(out),
        "--train-size",
        "300",
        "--val-size",
        "200",
        "--test-interp-size",
        "200",
        "--test-extrap-size",
        "200",
    ]
    assert cli.main(args) == 0
    assert sorted(p.name for p in out.iterdir()) == [
        "meta.json",
        "test_extrap.csv",
        "test_interp.csv",
        "train.csv",
        "val.csv",
    ]
    before = (out / "train.csv").read_bytes()
    assert cli.main(args) == 2
    assert "already exists" in capsys.readouterr().err
    assert (out / "train.csv").read_bytes() == before
    assert cli.main(args + ["--force", "--seed", "1"]) == 0
    assert (out / "train.csv").read_bytes() != before
    assert cli.main(args[:4] + ["--train-size", "0"]) == 2
    assert not list(tmp_path.glob(".*"))  # no temporary folders left behind


# ---- windows ------------------------------------------------------------------------------------


def test_windows_hold_the_right_samples_and_never_straddle_episodes():
    df = pendulum.generate("train", 1200, np.random.default_rng(0))  # episodes of 500
    spec = WindowSpec(10, 10, True)
    w = make_windows(df, ("u",), pendulum.OUTPUTS, pendulum.DT, spec)
    assert segments(df.t.to_numpy(), pendulum.DT) == [(0, 500), (500, 1000), (1000, 1200)]
    assert len(w.start) == 3 * 0 + (500 - 19) * 2 + (200 - 19)
    i = 123
    t = w.start[i]
    y = df[list(pendulum.OUTPUTS)].to_numpy()
    np.testing.assert_array_equal(w.y_next[i], y[t + 1 : t + 11])
    np.testing.assert_array_equal(w.y_hist[i], y[t - 9 : t + 1])
    np.testing.assert_array_equal(w.u_future[i, :, 0], df.u.to_numpy()[t : t + 10])
    ends = np.array([500, 1000, 1200])
    for s in w.start:
        assert not np.any((s < ends) & (s + 10 >= ends)), "window crosses an episode end"
    norm = Normalizer.fit(w.y_next, df[["u"]].to_numpy())
    x, yy = arrays(w, norm, spec)
    assert x.shape == (len(w.start), 20, 5) and yy.shape == (len(w.start), 10, 3)
    np.testing.assert_allclose(yy.reshape(-1, 3).mean(0), 0, atol=1e-5)
    assert np.all(x[:, 10:, :3] == 0) and np.all(x[:, :10, 4] == 1) and np.all(x[:, 10:, 4] == 0)
    x_lit, _ = arrays(w, norm, WindowSpec(10, 10, False))
    assert x_lit.shape == (len(w.start), 10, 4)


def test_relative_channels_are_offset_by_the_last_observation():
    df = dc_motor.generate("train", 600, np.random.default_rng(0))
    w = make_windows(
        df, ("u",), dc_motor.OUTPUTS, dc_motor.DT, WindowSpec(), dc_motor.SYSTEM.relative
    )
    assert np.all(w.y_hist[:, -1, 0] == 0)  # theta relative to itself at t
    np.testing.assert_allclose(
        w.y_next[:, :, 0] + w.offset[:, None, 0],
        df.theta.to_numpy()[w.start[:, None] + np.arange(1, 11)],
    )
    np.testing.assert_array_equal(w.offset[:, 1], 0)  # theta_dot is absolute


def test_free_run_with_an_oracle_reproduces_the_series():
    """Feeding the true future back must give the true series back (checks the bookkeeping)."""
    df = dc_motor.generate("train", 500, np.random.default_rng(1))
    y = df[list(dc_motor.OUTPUTS)].to_numpy()
    u = df[["u"]].to_numpy()
    spec = WindowSpec()
    norm = Normalizer(np.array([0.5, -1.0]), np.array([2.0, 3.0]), np.array([0.0]), np.array([1.0]))
    rel = np.array([True, False])
    calls = []

    def oracle(x):
        k = len(calls)
        calls.append(x)
        t = spec.lb - 1 + k * spec.lf
        off = np.where(rel, y[t], 0.0)
        return ((y[t + 1 : t + 11] - off - norm.y_mean) / norm.y_std)[None]

    sim = free_run(oracle, y[:10], u[:200], norm, spec, rel, 190)
    np.testing.assert_allclose(sim, y[10:200], atol=1e-9)


# ---- real DC generator logs ---------------------------------------------------------------------


def test_dc_generator_loader_decimates_and_splits(tmp_path):
    n = 500 * 40 + 1
    pd.DataFrame({"x": np.repeat([0.0, 5.0], n // 2 + 1)[:n]}).to_csv(
        tmp_path / "x_cc.csv", index=False
    )
    pd.DataFrame({"y": np.arange(n, dtype=float)}).to_csv(tmp_path / "y_cc.csv", index=False)
    df = dc_generator.load(tmp_path)
    assert len(df) == 41 and df.y.iloc[1] == 500.0
    first, second = dc_generator.peers_split(tmp_path)
    assert len(first) == 20 and len(second) == 21
    sp = dc_generator.splits(tmp_path)
    assert [len(sp[k]) for k in ("train", "val", "test_interp")] == [16, 4, 21]


def test_dc_generator_missing_files_say_where_to_put_them(tmp_path):
    with pytest.raises(DataError, match="x_cc.csv") as info:
        dc_generator.load(tmp_path / "nowhere")
    assert "WHITEN_DC_GENERATOR_DIR" in str(info.value)


# The bytes every generator wrote before its numerics were shared (one RK4, one noise helper, one
# regime helper, one mass matrix): any change to what a seed produces shows up here.
GOLDEN_SIZES = {"train": 1200, "val": 600, "test_interp": 600, "test_extrap": 1100}
GOLDEN_SHA256 = {
    "pendulum": {
        "train": "74afda426ea58bae91ff4ae7aa3d40a84f86949044e6bbbe5b5a3135c71764c1",
        "test_extrap": "cbc6b1a010e07b125ddf1b57e6d03434328bb56e1ec6408a5d9e37a9c4e7ed8e",
    },
    "double_pendulum": {
        "train": "b861af919731eabbf06c7dc486a5912b1bfa109c1d4e7156418adbbc849cfb0b",
        "test_extrap": "4554a7f0a0a11bd03c93d5a2fe291e82b0a6feb9deba3eb3445cdb45951c9f81",
    },
    "dc_motor": {
        "train": "19e34234b52540759bae1b0d133e2027f33bd5a29788f569ff7bbe3de23b766d",
        "test_extrap": "f2399a53066f225f1b362afef8bb5deb9a12bcb11a980f2700ee3ada3083eeeb",
    },
}


@pytest.mark.parametrize("system", sorted(GOLDEN_SHA256))
def test_generators_write_the_same_bytes_as_before(system, tmp_path):
    from whiten.data_gen import generate_dataset

    generate_dataset(system, tmp_path / system, seed=3, sizes=GOLDEN_SIZES)
    sha = json.loads((tmp_path / system / "meta.json").read_text())["sha256"]
    assert {k: sha[k] for k in GOLDEN_SHA256[system]} == GOLDEN_SHA256[system]


def test_one_rk4_integrates_exactly_like_the_closed_form():
    from whiten.data_gen.system import rk4

    # y' = A y with A = [[0, 1], [-1, 0]] (a harmonic oscillator): RK4's step is the 4th-order
    # Taylor polynomial of exp(hA), and energy is conserved to O(h^5) per step.
    a = np.array([[0.0, 1.0], [-1.0, 0.0]])
    h = 0.1
    y = rk4(lambda s: s @ a.T, np.array([1.0, 0.0]), h)
    taylor = sum(np.linalg.matrix_power(h * a, k) / math.factorial(k) for k in range(5))
    np.testing.assert_allclose(y, taylor @ np.array([1.0, 0.0]), rtol=0, atol=1e-15)


def test_mass_matrix_is_shared_by_the_dynamics_the_energy_and_the_env():
    from whiten.data_gen import double_pendulum as dp

    rng = np.random.default_rng(0)
    state = rng.uniform(-2, 2, (5, 4))
    m11, m12, m22 = dp.mass_matrix(state)
    a1, a2 = dp.accelerations(state)
    # M [a1, a2] = f: check the accelerations against a direct solve with the same matrix.
    c2, m2, l1, g = dp.PARAMS["l2"], dp.PARAMS["m2"], dp.PARAMS["l1"], dp.PARAMS["g"]
    d = state[:, 0] - state[:, 1]
    f2 = m2 * l1 * c2 * np.sin(d) * state[:, 2] ** 2 - m2 * c2 * g * np.sin(state[:, 1])
    np.testing.assert_allclose(m12 * a1 + m22 * a2, f2, rtol=1e-12, atol=1e-12)
    # The env's torque term uses the same matrix: torque u on joint 1 gives M^-1 [u, 0].
    env = dp.DoublePendulumEnv()
    extra = env._dsdt(state[0], u=0.7) - env._dsdt(state[0], u=0.0)
    det = m11 * m22 - m12[0] ** 2  # m11, m22 do not depend on the state
    np.testing.assert_allclose(extra[2:], [m22 * 0.7 / det, -m12[0] * 0.7 / det], rtol=1e-12)


def test_the_shipped_dc_generator_record_needs_nothing_else(monkeypatch):
    from whiten.data_gen import dc_generator

    monkeypatch.delenv(dc_generator.ENV_VAR, raising=False)
    df = dc_generator.load()
    assert len(df) == 1000 and list(df.columns) == ["t", "u", "y"]
    assert set(np.unique(df["u"])) <= {0.0, 5.0} and df["y"].std() > 0
    splits = dc_generator.splits()
    assert [len(splits[s]) for s in ("train", "val", "test_interp")] == [400, 100, 500]
    assert (dc_generator.RECORD.parent / "LICENSE.dc_generator").is_file()


FULL_LOGS = os.environ.get("WHITEN_DC_GENERATOR_DIR", "")


@pytest.mark.skipif(
    not Path(FULL_LOGS, "x_cc.csv").is_file(),
    reason="set WHITEN_DC_GENERATOR_DIR to the full sysidentpy-data logs to run this",
)
@pytest.mark.parametrize("decimate", [500, 1000])
def test_the_shipped_record_equals_the_full_logs_decimated(decimate, monkeypatch):
    from whiten.data_gen import dc_generator

    full = dc_generator.load(FULL_LOGS, decimate)
    monkeypatch.delenv(dc_generator.ENV_VAR)
    pd.testing.assert_frame_equal(dc_generator.load(None, decimate), full)
