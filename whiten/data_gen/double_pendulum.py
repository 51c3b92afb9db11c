"""A large pendulum carrying a small, unobserved second pendulum (gymnasium env + dataset).

The env is registered as `whiten/DoublePendulum-v0`. The dataset simulates many releases at once
with the same `rk4` and `dsdt` the env uses, vectorized over episodes.
"""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pandas as pd
from gymnasium import spaces

from whiten.data_gen.system import (
    Oracle,
    System,
    episode_lengths,
    fit_initial_state,
    measurement_noise,
    regime,
    rk4,
)

G = 9.81
PARAMS = {
    # Point masses: c_i = l_i (pivot to centre of mass), I_i = 0. The second pendulum is small
    # (10% of the mass, a quarter of the length) so it perturbs, but does not dominate, link 1.
    "m1": 1.0,
    "l1": 1.0,
    "m2": 0.1,
    "l2": 0.25,
    "g": G,
}
DT = 0.01  # sampling time, s
SUBSTEPS = 10  # RK4 steps of 1e-3 s per sample: energy error ~5e-12 of m g l over 20 s
EPISODE = 2000  # samples per release (20 s)
# Initial angles (degrees from the downward vertical), both links at rest. Interpolating sets are
# released between 60 and 90 degrees (the paper's release is 90); the extrapolating set starts
# higher, outside that range.
INIT_DEG = {"interp": (60.0, 90.0), "extrap": (100.0, 130.0)}
INIT_SPREAD_DEG = 30.0  # theta2(0) = theta1(0) + U(-30, 30) degrees
NOISE_STD = {"theta": 0.002, "theta_dot": 0.01, "theta_ddot": 0.05}
COLUMNS = ("t", "theta", "theta_dot", "theta_ddot")
OUTPUTS = ("theta", "theta_dot", "theta_ddot")


def _coefficients(p):
    c1, c2 = p["l1"], p["l2"]  # point masses
    return c1, c2, 0.0, 0.0


def mass_matrix(state, p=PARAMS):
    """Entries (M11, M12, M22) of the symmetric mass matrix for states `(..., 4)`.

    Formula (angles from the downward vertical):
        M11 = m1 c1^2 + I1 + m2 l1^2   M12 = m2 l1 c2 cos(t1 - t2)   M22 = m2 c2^2 + I2
    """
    c1, c2, i1, i2 = _coefficients(p)
    m1, m2, l1 = p["m1"], p["m2"], p["l1"]
    m11 = m1 * c1**2 + i1 + m2 * l1**2
    m12 = m2 * l1 * c2 * np.cos(state[..., 0] - state[..., 1])
    m22 = m2 * c2**2 + i2
    return m11, m12, m22


def accelerations(state, p=PARAMS):
    """Angular accelerations (a1, a2) for states `(..., 4)` = (t1, t2, w1, w2).

    Formula (M from `mass_matrix`):
        f1 = -m2 l1 c2 sin(t1 - t2) w2^2 - (m1 c1 + m2 l1) g sin t1
        f2 =  m2 l1 c2 sin(t1 - t2) w1^2 - m2 c2 g sin t2
        [a1, a2] = M^-1 [f1, f2]
    """
    c1, c2, _, _ = _coefficients(p)
    m1, m2, l1, g = p["m1"], p["m2"], p["l1"], p["g"]
    t1, t2, w1, w2 = state[..., 0], state[..., 1], state[..., 2], state[..., 3]
    d = t1 - t2
    m11, m12, m22 = mass_matrix(state, p)
    f1 = -m2 * l1 * c2 * np.sin(d) * w2**2 - (m1 * c1 + m2 * l1) * g * np.sin(t1)
    f2 = m2 * l1 * c2 * np.sin(d) * w1**2 - m2 * c2 * g * np.sin(t2)
    det = m11 * m22 - m12**2
    return (m22 * f1 - m12 * f2) / det, (m11 * f2 - m12 * f1) / det


def dsdt(state, p=PARAMS):
    a1, a2 = accelerations(state, p)
    return np.stack([state[..., 2], state[..., 3], a1, a2], axis=-1)


def energy(state, p=PARAMS):
    """Total mechanical energy (J) of states `(..., 4)`; zero for both links horizontal at rest."""
    c1, c2, _, _ = _coefficients(p)
    m1, m2, l1, g = p["m1"], p["m2"], p["l1"], p["g"]
    t1, t2, w1, w2 = state[..., 0], state[..., 1], state[..., 2], state[..., 3]
    m11, m12, m22 = mass_matrix(state, p)
    kinetic = 0.5 * m11 * w1**2 + 0.5 * m22 * w2**2 + m12 * w1 * w2
    return kinetic - (m1 * c1 + m2 * l1) * g * np.cos(t1) - m2 * c2 * g * np.cos(t2)


def simulate(state0, n: int, p=PARAMS, dt: float = DT, substeps: int = SUBSTEPS):
    """Integrate states `(E, 4)` for n samples; returns `(n, E, 4)` (row 0 is state0)."""
    state = np.asarray(state0, dtype=float)
    out = np.empty((n,) + state.shape)
    h = dt / substeps
    f = lambda s: dsdt(s, p)  # noqa: E731
    for i in range(n):
        out[i] = state
        for _ in range(substeps):
            state = rk4(f, state, h)
    return out


def observe(states, p=PARAMS):
    """Observation of the large pendulum only: (theta1, theta1_dot, theta1_ddot)."""
    a1, _ = accelerations(states, p)
    return np.stack([states[..., 0], states[..., 2], a1], axis=-1)


class DoublePendulumEnv(gym.Env):
    """
    ## Description
    A free double pendulum: a large link (mass `m1` at length `l1`) carries a small second
    pendulum (mass `m2` at length `l2`) at its tip, released from rest and swinging under gravity
    without friction. Only the large pendulum is observed; the small one is a hidden degree of
    freedom that perturbs it. Integrated with fixed-step RK4 (`substeps` steps per `dt`).

    ## Action Space
    `Box(-1, 1, (1,), float32)`: a torque on the first joint, scaled by `max_torque` (N m). The
    default `max_torque = 0` makes the system unactuated, as in the paper; the action is ignored.

    ## Observation Space
    | Num | Observation                    | Min  | Max | Unit    |
    |-----|--------------------------------|------|-----|---------|
    | 0   | theta: link-1 angle from down  | -1e4 | 1e4 | rad     |
    | 1   | theta_dot: link-1 velocity     | -1e3 | 1e3 | rad/s   |
    | 2   | theta_ddot: link-1 acceleration| -1e5 | 1e5 | rad/s^2 |
    Angles are not wrapped. The full state (t1, t2, w1, w2) is `env.unwrapped.state`.

    ## Starting State
    Both links at 90 degrees (horizontal), at rest. `reset(options={"theta1": deg, "theta2":
    deg})` releases from other angles (degrees from the downward vertical).

    ## Episode End
    Never terminates; truncated by `max_episode_steps` (2000 steps = 20 s at registration).

    ## Arguments
    `m1, l1, m2, l2, g` (SI units), `dt` (sampling time, s), `substeps` (RK4 steps per sample),
    `max_torque` (N m).

    ## Version History
    * v0: initial version.
    """

    metadata = {"render_modes": []}

    def __init__(
        self,
        m1=PARAMS["m1"],
        l1=PARAMS["l1"],
        m2=PARAMS["m2"],
        l2=PARAMS["l2"],
        g=G,
        dt=DT,
        substeps=SUBSTEPS,
        max_torque=0.0,
    ):
        self.params = {"m1": m1, "l1": l1, "m2": m2, "l2": l2, "g": g}
        self.dt, self.substeps, self.max_torque = dt, substeps, max_torque
        self.action_space = spaces.Box(-1.0, 1.0, shape=(1,), dtype=np.float32)
        high = np.array([1e4, 1e3, 1e5], dtype=np.float32)  # generous finite bounds (check_env)
        self.observation_space = spaces.Box(-high, high, dtype=np.float32)
        self.state = None

    def _dsdt(self, state, u=0.0):
        ds = dsdt(state, self.params)
        if u:
            # A torque on joint 1 enters the generalized forces as [u, 0].
            m11, m12, m22 = mass_matrix(state, self.params)
            det = m11 * m22 - m12**2
            ds = ds + np.array([0.0, 0.0, m22 * u / det, -m12 * u / det])
        return ds

    def _get_obs(self):
        return observe(self.state, self.params).astype(np.float32)

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        options = options or {}
        t1 = np.deg2rad(float(options.get("theta1", 90.0)))
        t2 = np.deg2rad(float(options.get("theta2", options.get("theta1", 90.0))))
        self.state = np.array([t1, t2, 0.0, 0.0])
        return self._get_obs(), {}

    def step(self, action):
        u = float(np.clip(np.asarray(action, dtype=float).ravel()[0], -1, 1)) * self.max_torque
        h = self.dt / self.substeps
        for _ in range(self.substeps):
            self.state = rk4(lambda s: self._dsdt(s, u), self.state, h)
        return self._get_obs(), 0.0, False, False, {}


gym.register(
    id="whiten/DoublePendulum-v0",
    entry_point="whiten.data_gen.double_pendulum:DoublePendulumEnv",
    max_episode_steps=EPISODE,
)


def _rollout(split: str, n: int, rng: np.random.Generator):
    """Release the split's pendulums: rows (t, link-1 observation), states (t1, t2, w1, w2)."""
    lengths = episode_lengths(n, EPISODE)
    lo, hi = INIT_DEG[regime(split)]
    t1 = rng.uniform(lo, hi, len(lengths))
    t2 = t1 + rng.uniform(-INIT_SPREAD_DEG, INIT_SPREAD_DEG, len(lengths))
    state0 = np.column_stack([np.deg2rad(t1), np.deg2rad(t2), np.zeros((len(lengths), 2))])
    states = simulate(state0, max(lengths))  # (steps, E, 4)
    obs = observe(states)
    rows = [
        np.column_stack([DT * np.arange(length), obs[:length, e]])
        for e, length in enumerate(lengths)
    ]
    kept = [states[:length, e] for e, length in enumerate(lengths)]
    return np.concatenate(rows), np.concatenate(kept)


def generate(split: str, n: int, rng: np.random.Generator, noise: bool = True) -> pd.DataFrame:
    """Release len(n / EPISODE) double pendulums from random angles and observe link 1."""
    data, _ = _rollout(split, n, rng)
    if noise:
        data[:, 1:] += measurement_noise(rng, n, NOISE_STD, OUTPUTS)
    return pd.DataFrame(data, columns=COLUMNS)


# ---- the oracle: the same RK4 simulator -----------------------------------------------------


def true_states(split: str, n: int, rng: np.random.Generator) -> np.ndarray:
    """(t1, t2, w1, w2) behind every row, the hidden small pendulum included."""
    return _rollout(split, n, rng)[1]


def predict(state, u_future, y_last=None, noise=True):
    """Noise-free observations of link 1 over the next k samples from states `(N, 4)`."""
    k = u_future.shape[1]
    return np.moveaxis(observe(simulate(state, k + 1)[1:]), 0, 1)


ESTIMATE_STARTS_DEG = (-20.0, 0.0, 20.0)  # theta2 - theta1 guesses for the hidden link


def estimate(y_hist, u_hist=None, noise=True):
    """Least squares through the simulator: the four initial states of the look-back (the hidden
    link included) that best explain the observed link 1, from a few guesses of the hidden angle
    (the best fit wins), then simulated to the last look-back sample."""
    lb = y_hist.shape[1]
    sigma = np.array([NOISE_STD[c] for c in OUTPUTS])

    def lookback(z):
        return np.moveaxis(observe(simulate(z, lb)), 0, 1)

    best, best_cost = None, None
    for offset in ESTIMATE_STARTS_DEG:
        t1, w1 = y_hist[:, 0, 0], y_hist[:, 0, 1]
        z0 = np.stack([t1, t1 + np.deg2rad(offset), w1, w1], axis=-1)
        z = fit_initial_state(lookback, z0, y_hist, sigma, iters=6)
        cost = np.sum(((lookback(z) - y_hist) / sigma) ** 2, axis=(1, 2))
        if best is None:
            best, best_cost = z, cost
        else:
            better = cost < best_cost
            best[better], best_cost[better] = z[better], cost[better]
    return simulate(best, lb)[-1]


def describe() -> dict:
    return {
        "env": "whiten/DoublePendulum-v0 (point masses, frictionless, unactuated)",
        "params": PARAMS,
        "dt": DT,
        "rk4_substeps": SUBSTEPS,
        "episode_samples": EPISODE,
        "excitation": {
            "kind": "release from rest; theta1 ~ U(lo, hi) deg, theta2 = theta1 + U(-30, 30) deg",
            "init_deg_interp": INIT_DEG["interp"],
            "init_deg_extrap": INIT_DEG["extrap"],
        },
        "observed": "large pendulum only: theta, theta_dot, theta_ddot",
        "noise_std": NOISE_STD,
        "oracle": "true states, hidden link included, re-simulated from the seed "
        "(data_gen.double_pendulum.true_states)",
    }


SYSTEM = System(
    name="double_pendulum",
    columns=COLUMNS,
    inputs=(),
    outputs=OUTPUTS,
    dt=DT,
    generate=generate,
    describe=describe,
    oracle=Oracle(
        true_states,
        predict,
        estimate,
        "least-squares fit of the look-back's initial state (hidden link included) through the "
        "simulator, from three guesses of the hidden angle",
    ),
)
