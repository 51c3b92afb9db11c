"""Gymnasium `Pendulum-v1` driven by random piecewise-constant torques.

The paper trains with |u| <= 0.5 (interpolating) and tests extrapolation with |u| <= 2.0 (the full
actuator range). Row i of the CSV holds the observation at `t_i` and the torque `u_i` applied from
`t_i` to `t_{i+1}` (Pendulum-v1's semi-implicit Euler step with dt = 0.05 s, g = 10). Episodes of
`EPISODE` samples start from Pendulum-v1's own random reset (theta ~ U(-pi, pi), theta_dot ~ U(-1,
1)); `t` restarts at 0 in each episode, which is how windows know not to straddle two of them.
Gaussian measurement noise of standard deviation `NOISE_STD` is added to each observation.
"""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pandas as pd

from whiten.data_gen.system import (
    Oracle,
    System,
    episode_lengths,
    fit_initial_state,
    measurement_noise,
    piecewise_constant,
    regime,
)

DT = 0.05
G, M, L = 10.0, 1.0, 1.0  # Pendulum-v1 with g = 10 (its default mass and length)
MAX_TORQUE, MAX_SPEED = 2.0, 8.0  # Pendulum-v1's limits
EPISODE = 500  # samples per episode (25 s)
AMPLITUDE = {"interp": 0.5, "extrap": 2.0}  # the paper's torque ranges, N m
HOLD = (1, 20)  # torque held for 1..20 samples (0.05..1 s)
NOISE_STD = {"cos_theta": 0.01, "sin_theta": 0.01, "theta_dot": 0.01}
COLUMNS = ("t", "u", "cos_theta", "sin_theta", "theta_dot")
OUTPUTS = ("cos_theta", "sin_theta", "theta_dot")


def _rollout(split: str, n: int, rng: np.random.Generator, process_noise: float = 0.0):
    """Pendulum-v1 for n samples of the split's excitation: rows (t, u, obs), states (th, thdot).

    `process_noise` > 0 adds a disturbance torque w ~ N(0, process_noise^2) N m to the actuation
    at every step (clipped with it to Pendulum-v1's +-2 N m); the CSV records u only, so no model
    and no oracle knows w. Its draws come from a stream spawned from `rng` (which draws nothing
    from `rng` itself), so the releases and torques are those of the same seed without it.
    """
    amplitude = AMPLITUDE[regime(split)]
    disturbance = rng.spawn(1)[0] if process_noise else None
    env = gym.make("Pendulum-v1", max_episode_steps=EPISODE, g=G)
    rows, states = [], []
    for length in episode_lengths(n, EPISODE):
        obs, _ = env.reset(seed=int(rng.integers(2**31)))
        u = piecewise_constant(rng, length, amplitude, *HOLD)
        ep, st = np.empty((length, 3)), np.empty((length, 2))
        for i in range(length):
            ep[i], st[i] = obs, env.unwrapped.state
            if i + 1 < length:
                w = disturbance.normal(0.0, process_noise) if disturbance else 0.0
                obs, *_ = env.step(np.array([u[i] + w], dtype=np.float32))
        t = DT * np.arange(length)
        rows.append(np.column_stack([t, u.astype(np.float32), ep]))
        states.append(st)
    env.close()
    return np.concatenate(rows), np.concatenate(states)


def generate(
    split: str, n: int, rng: np.random.Generator, noise: bool = True, process_noise: float = 0.0
) -> pd.DataFrame:
    """Roll out Pendulum-v1 for n samples under the split's excitation (see `_rollout`)."""
    data, _ = _rollout(split, n, rng, process_noise)
    if noise:
        data[:, 2:] += measurement_noise(rng, n, NOISE_STD, OUTPUTS)
    return pd.DataFrame(data, columns=COLUMNS)


# ---- the oracle: Pendulum-v1's own step, vectorized ---------------------------------------------


def true_states(
    split: str, n: int, rng: np.random.Generator, process_noise: float = 0.0
) -> np.ndarray:
    """(theta, theta_dot) behind every row, exactly as `generate` simulated them (with the
    disturbance, when there was one: the true state has it; the oracle's prediction does not)."""
    return _rollout(split, n, rng, process_noise)[1]


def step(state, u):
    """Pendulum-v1's semi-implicit Euler step for states `(N, 2)` and torques `(N,)`.

    The same operations in the same precision as gymnasium's `PendulumEnv.step` (the torque term
    in float32, the rest in float64), so a true state reproduces the generator's rows exactly.
    """
    th, thdot = state[:, 0], state[:, 1]
    u = np.clip(np.asarray(u, dtype=np.float32), -MAX_TORQUE, MAX_TORQUE)
    newthdot = thdot + (3 * G / (2 * L) * np.sin(th) + 3.0 / (M * L**2) * u) * DT
    newthdot = np.clip(newthdot, -MAX_SPEED, MAX_SPEED)
    return np.stack([th + newthdot * DT, newthdot], axis=-1)


def observe(state, float32: bool = True) -> np.ndarray:
    """(cos theta, sin theta, theta_dot), rounded to float32 as Pendulum-v1 reports them."""
    th, thdot = state[..., 0], state[..., 1]
    obs = np.stack([np.cos(th), np.sin(th), thdot], axis=-1)
    return obs.astype(np.float32).astype(float) if float32 else obs


def predict(state, u_future, y_last=None, noise=True, float32: bool = True):
    """Noise-free observations of the next k samples from states `(N, 2)`."""
    out = []
    for j in range(u_future.shape[1]):
        state = step(state, u_future[:, j, 0])
        out.append(observe(state, float32))
    return np.stack(out, axis=1)


def estimate(y_hist, u_hist, noise=True):
    """Least squares through the simulator: the initial state of the look-back that best explains
    its noisy observations (weights 1 / NOISE_STD), then simulated to the last look-back sample."""
    first = y_hist[:, 0]
    z0 = np.stack([np.arctan2(first[:, 1], first[:, 0]), first[:, 2]], axis=-1)
    sigma = np.array([NOISE_STD[c] for c in OUTPUTS]) if noise else np.full(3, 0.01)

    def lookback(z):  # float64 throughout: the fit differentiates it numerically
        obs = [observe(z, False)[:, None], predict(z, u_hist[:, :-1], float32=False)]
        return np.concatenate(obs, axis=1)

    z = fit_initial_state(lookback, z0, y_hist, sigma)
    for j in range(u_hist.shape[1] - 1):
        z = step(z, u_hist[:, j, 0])
    return z


def describe() -> dict:
    return {
        "env": "gymnasium Pendulum-v1 (g=10, m=l=1, dt=0.05, max_torque=2, max_speed=8)",
        "gymnasium_version": gym.__version__,
        "episode_samples": EPISODE,
        "excitation": {
            "kind": "piecewise-constant torque, levels ~ U(-A, A), hold ~ U{1..20} samples",
            "amplitude_interp": AMPLITUDE["interp"],
            "amplitude_extrap": AMPLITUDE["extrap"],
        },
        "noise_std": NOISE_STD,
        "oracle": "true states re-simulated from the seed (data_gen.pendulum.true_states)",
    }


SYSTEM = System(
    name="pendulum",
    columns=COLUMNS,
    inputs=("u",),
    outputs=OUTPUTS,
    dt=DT,
    generate=generate,
    describe=describe,
    oracle=Oracle(
        true_states,
        predict,
        estimate,
        "least-squares fit of the look-back's initial state through the simulator",
    ),
)
