"""What every system module provides: a `System` record, and the numerics they share (one RK4
step, the excitation, measurement noise, which regime a split belongs to)."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

SPLITS = ("train", "val", "test_interp", "test_extrap")
DEFAULT_SIZES = {"train": 25_000, "val": 10_000, "test_interp": 10_000, "test_extrap": 25_000}


@dataclass(frozen=True)
class System:
    """A system-identification dataset.

    Attributes:
        name: registry key.
        columns: CSV columns, `t` first.
        inputs: actuation columns (`u`), possibly empty.
        outputs: measured output columns (the model's states).
        dt: sampling time in seconds.
        generate: `generate(split, n, rng, noise=True) -> DataFrame` with `columns`.
        describe: `describe() -> dict` of parameters, noise and excitation for meta.json.
        relative: outputs that drift without bound (an encoder angle): windows express them
            relative to the last observed value.
        splits: the splits this system has.
        oracle: the system's own simulator for the oracle rows (`Oracle`), when it has one.
    """

    name: str
    columns: tuple
    inputs: tuple
    outputs: tuple
    dt: float
    generate: Callable
    describe: Callable
    relative: tuple = ()
    splits: tuple = field(default=SPLITS)
    oracle: Oracle | None = None


@dataclass(frozen=True)
class Oracle:
    """What perfect physics needs: the generator's noise-free states and its simulator.

    Attributes:
        true_states: `true_states(split, n, rng) -> (n, d)`: the state behind every row,
            re-simulated from the split's random stream exactly as `generate` made it (the noise
            is drawn last).
        predict: `predict(state (N, d), u_future (N, k, U), y_last (N, C), noise) -> (N, k, C)`:
            the measured outputs of the next k samples, started at `state` and driven by
            u_future (row j acts from sample j-1 to j); y_last is the last measured output.
        estimate: `estimate(y_hist (N, lb, C), u_hist (N, lb, U), noise) -> (N, d)`: a state at
            the last look-back sample from the noisy look-back alone.
        estimate_how: one line on how `estimate` works.
    """

    true_states: Callable
    predict: Callable
    estimate: Callable
    estimate_how: str


def piecewise_constant(rng, n: int, amplitude: float, hold_min: int, hold_max: int):
    """Random steps: levels ~ U(-amplitude, amplitude) held for U{hold_min..hold_max} samples."""
    out = np.empty(n)
    i = 0
    while i < n:
        hold = int(rng.integers(hold_min, hold_max + 1))
        out[i : i + hold] = rng.uniform(-amplitude, amplitude)
        i += hold
    return out


def episode_lengths(n: int, episode: int):
    """Split n samples into episodes of `episode` samples (the last one may be shorter)."""
    lengths = [episode] * (n // episode)
    if n % episode:
        lengths.append(n % episode)
    return lengths


def regime(split: str) -> str:
    """The excitation regime of a split: 'extrap' for test_extrap, 'interp' for the others."""
    return "extrap" if split == "test_extrap" else "interp"


def rk4(f, y, h):
    """One classical Runge-Kutta step of y' = f(y).

    Formula:
        k1 = f(y), k2 = f(y + h k1 / 2), k3 = f(y + h k2 / 2), k4 = f(y + h k3)
        y(t + h) = y + h (k1 + 2 k2 + 2 k3 + k4) / 6
    """
    k1 = f(y)
    k2 = f(y + 0.5 * h * k1)
    k3 = f(y + 0.5 * h * k2)
    k4 = f(y + h * k3)
    return y + h / 6.0 * (k1 + 2 * k2 + 2 * k3 + k4)


def measurement_noise(rng, n: int, noise_std: dict, outputs) -> np.ndarray:
    """Gaussian measurement noise `(n, len(outputs))`: column c has std `noise_std[outputs[c]]`."""
    sigma = np.array([noise_std[c] for c in outputs])
    return rng.normal(0.0, 1.0, (n, len(outputs))) * sigma


def fit_initial_state(simulate_obs, z0, y_obs, sigma, iters: int = 8, h: float = 1e-6):
    """Least-squares fit of initial states through a simulator, for many windows at once.

    Levenberg-Marquardt with forward-difference Jacobians, one damping factor per window; a step
    is kept only where it lowers that window's cost.

    Formula:
        z* = argmin_z sum_{i,c} ((simulate_obs(z)_{i,c} - y_obs_{i,c}) / sigma_c)^2

    Args:
        simulate_obs: `f(z (N, d)) -> (N, T, C)` predicted observations.
        z0: `(N, d)` starting guesses.
        y_obs: `(N, T, C)` observations.
        sigma: `(C,)` measurement noise standard deviations (weights).

    Returns:
        `(N, d)` fitted states.
    """
    z = np.array(z0, dtype=float)
    n, d = z.shape

    def residual(zz):
        with np.errstate(all="ignore"):
            r = ((simulate_obs(zz) - y_obs) / sigma).reshape(n, -1)
        return np.where(np.isfinite(r), r, 1e6)

    r = residual(z)
    cost = np.sum(r**2, axis=1)
    lam = np.full(n, 1e-3)
    eye = np.eye(d)
    for _ in range(iters):
        jac = np.stack([(residual(z + h * eye[i]) - r) / h for i in range(d)], axis=-1)
        jtj = np.einsum("nmi,nmj->nij", jac, jac)
        grad = np.einsum("nmi,nm->ni", jac, r)
        scale = np.einsum("nii->ni", jtj) + 1e-12
        a = jtj + lam[:, None, None] * scale[:, :, None] * eye
        step = -np.linalg.solve(a, grad[..., None])[..., 0]
        r_new = residual(z + step)
        cost_new = np.sum(r_new**2, axis=1)
        better = cost_new < cost
        z[better] += step[better]
        r[better], cost[better] = r_new[better], cost_new[better]
        lam = np.where(better, lam * 0.3, lam * 10.0)
    return z
