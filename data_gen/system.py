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
