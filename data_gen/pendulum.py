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

from data_gen.system import (
    System,
    episode_lengths,
    measurement_noise,
    piecewise_constant,
    regime,
)

DT = 0.05
EPISODE = 500  # samples per episode (25 s)
AMPLITUDE = {"interp": 0.5, "extrap": 2.0}  # the paper's torque ranges, N m
HOLD = (1, 20)  # torque held for 1..20 samples (0.05..1 s)
NOISE_STD = {"cos_theta": 0.01, "sin_theta": 0.01, "theta_dot": 0.01}
COLUMNS = ("t", "u", "cos_theta", "sin_theta", "theta_dot")
OUTPUTS = ("cos_theta", "sin_theta", "theta_dot")


def generate(split: str, n: int, rng: np.random.Generator, noise: bool = True) -> pd.DataFrame:
    """Roll out Pendulum-v1 for n samples under the split's excitation."""
    amplitude = AMPLITUDE[regime(split)]
    env = gym.make("Pendulum-v1", max_episode_steps=EPISODE, g=10.0)
    rows = []
    for length in episode_lengths(n, EPISODE):
        obs, _ = env.reset(seed=int(rng.integers(2**31)))
        u = piecewise_constant(rng, length, amplitude, *HOLD)
        ep = np.empty((length, 3))
        for i in range(length):
            ep[i] = obs
            if i + 1 < length:
                obs, *_ = env.step(np.array([u[i]], dtype=np.float32))
        t = DT * np.arange(length)
        rows.append(np.column_stack([t, u.astype(np.float32), ep]))
    env.close()
    data = np.concatenate(rows)
    if noise:
        data[:, 2:] += measurement_noise(rng, n, NOISE_STD, OUTPUTS)
    return pd.DataFrame(data, columns=COLUMNS)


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
    }


SYSTEM = System(
    name="pendulum",
    columns=COLUMNS,
    inputs=("u",),
    outputs=OUTPUTS,
    dt=DT,
    generate=generate,
    describe=describe,
)
