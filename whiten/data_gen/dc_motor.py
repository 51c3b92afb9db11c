"""A 12 V DC gearmotor with gear backlash and a quantizing encoder, driven by PWM with polarity.

The paper's rig (a 3D-printed shaft with deliberate backlash) is not public, so this simulates a
plausible one (parameters in `PARAMS`, each with its unit). State x = (theta_m, omega_m, theta_l,
omega_l): motor angle and speed, load angle and speed. The current is quasi-static,
i = (V - Ke omega_m) / R, since L / R = 0.5 ms is much shorter than the 10 ms sample.

Formula:
    V = d Vs                                   (duty d in [-1, 1], PWM averaged)
    Jm dwm/dt = Kt i - bm wm - tg / N
    Jl dwl/dt = tg - bl wl - tc tanh(wl / eps)
    D = thm / N - thl
    tg = 0 if |D| <= a, else k (D - a sign D) + c dD/dt, clamped so the gear never pulls
         (tg has the sign of D - a sign D or is 0)                        (Modelica ElastoBacklash)

Measured: the load angle through an encoder with 4 * PPR * N counts per output revolution
(quantized), and the load speed as the backward difference of that quantized angle. Episodes run in
parallel, vectorized, with RK4 substeps.
"""

from __future__ import annotations

import numpy as np
import pandas as pd

from whiten.data_gen.system import (
    Oracle,
    System,
    episode_lengths,
    fit_initial_state,
    piecewise_constant,
    regime,
    rk4,
)

PARAMS = {
    "Vs": 12.0,  # supply, V
    "R": 2.0,  # armature resistance, ohm
    "L": 1e-3,  # armature inductance, H (L/R << dt: current treated as quasi-static)
    "Kt": 0.02,  # torque constant, N m / A
    "Ke": 0.02,  # back-EMF constant, V s / rad
    "Jm": 2e-6,  # motor inertia, kg m^2
    "bm": 1e-6,  # motor viscous friction, N m s / rad
    "N": 30.0,  # gear ratio
    "Jl": 2e-4,  # load inertia, kg m^2
    "bl": 2e-4,  # load viscous friction, N m s / rad
    "k": 5.0,  # gear mesh stiffness, N m / rad
    "c": 0.01,  # gear mesh damping, N m s / rad
    "a": float(np.deg2rad(1.0)),  # half the backlash play, rad (total play 2 degrees)
    "tc": 0.01,  # Coulomb friction on the load, N m
    "eps": 0.05,  # tanh smoothing of Coulomb friction, rad/s
    "ppr": 12,  # encoder pulses per motor revolution (x4 quadrature, x N at the output)
}
DT = 0.01  # sampling time, s
SUBSTEPS = 20  # RK4 steps of 5e-4 s per sample (h*158 rad/s = 0.08; h*1000 /s friction = 0.5)
EPISODE = 500  # samples per episode (5 s); episodes run in parallel
# Duty held for a number of samples: exactly 10 (10 Hz PWM updates) when interpolating, 1..3
# samples (33..100 Hz, 50 Hz on average) for the extrapolating set: "up to 100 Hz", about the
# paper's tenfold increase in switching frequency.
HOLD = {"interp": (10, 10), "extrap": (1, 3)}
COLUMNS = ("t", "u", "theta", "theta_dot")
OUTPUTS = ("theta", "theta_dot")


def gear_torque(delta, ddelta, p=PARAMS):
    """Transmitted torque of the elasto-backlash element for twist delta and its rate."""
    a, k, c = p["a"], p["k"], p["c"]
    excess = np.where(delta > a, delta - a, np.where(delta < -a, delta + a, 0.0))
    tg = k * excess + c * ddelta * (excess != 0)
    # Clamp: in contact the mesh can push but never pull.
    return np.where(excess > 0, np.maximum(tg, 0.0), np.where(excess < 0, np.minimum(tg, 0.0), 0.0))


def dsdt(state, duty, p=PARAMS):
    """Time derivative of states `(..., 4)` under duty `(...)`."""
    thm, wm, thl, wl = state[..., 0], state[..., 1], state[..., 2], state[..., 3]
    current = (duty * p["Vs"] - p["Ke"] * wm) / p["R"]
    n = p["N"]
    tg = gear_torque(thm / n - thl, wm / n - wl, p)
    dwm = (p["Kt"] * current - p["bm"] * wm - tg / n) / p["Jm"]
    dwl = (tg - p["bl"] * wl - p["tc"] * np.tanh(wl / p["eps"])) / p["Jl"]
    return np.stack([wm, dwm, wl, dwl], axis=-1)


def simulate(duty, p=PARAMS, dt: float = DT, substeps: int = SUBSTEPS, state0=None):
    """Integrate episodes in parallel. duty `(n, E)` -> states `(n, E, 4)` at the sample times.

    Row i is the state at t_i; duty[i] acts on [t_i, t_{i+1}). Starts at rest with the gear
    centred in its play unless `state0` `(E, 4)` is given.
    """
    n, episodes = duty.shape
    state = np.zeros((episodes, 4)) if state0 is None else np.array(state0, dtype=float)
    out = np.empty((n, episodes, 4))
    h = dt / substeps
    for i in range(n):
        out[i] = state
        f = lambda s, d=duty[i]: dsdt(s, d, p)  # noqa: E731
        for _ in range(substeps):
            state = rk4(f, state, h)
    return out


def encoder(theta_load, p=PARAMS):
    """Quantize a load angle to the encoder's 4 * PPR * N counts per output revolution."""
    step = 2 * np.pi / (4 * p["ppr"] * p["N"])
    return np.round(theta_load / step) * step


def _rollout(split: str, n: int, rng: np.random.Generator):
    """Simulate n samples as parallel 5 s episodes: rows (t, duty) and states (n, 4) per row."""
    lengths = episode_lengths(n, EPISODE)
    hold = HOLD[regime(split)]
    duty = np.zeros((max(lengths), len(lengths)))
    for e, length in enumerate(lengths):
        duty[:length, e] = piecewise_constant(rng, length, 1.0, *hold)
    states = simulate(duty)
    rows = [np.column_stack([DT * np.arange(k), duty[:k, e]]) for e, k in enumerate(lengths)]
    kept = [states[:k, e] for e, k in enumerate(lengths)]
    return np.concatenate(rows), np.concatenate(kept), lengths


def measure(states, noise: bool, theta_before=None):
    """The measured (theta, theta_dot) of consecutive states `(..., k, 4)`: with `noise`, the
    encoder angle and its backward difference (`theta_before`: the measured angle one sample
    before the first state; 0 speed at the first sample without it), else the true load angle
    and speed."""
    theta = states[..., 2]
    if not noise:
        return np.stack([theta, states[..., 3]], axis=-1)
    theta = encoder(theta)
    before = theta[..., :1] if theta_before is None else theta_before[..., None]
    speed = np.diff(np.concatenate([before, theta], axis=-1), axis=-1) / DT
    return np.stack([theta, speed], axis=-1)


def generate(split: str, n: int, rng: np.random.Generator, noise: bool = True) -> pd.DataFrame:
    """Simulate n samples as parallel 5 s episodes; `noise=False` turns off the quantization."""
    rows, states, lengths = _rollout(split, n, rng)
    parts, start = [], 0
    for length in lengths:
        parts.append(measure(states[start : start + length], noise))
        start += length
    return pd.DataFrame(np.column_stack([rows, np.concatenate(parts)]), columns=COLUMNS)


# ---- the oracle: the same simulator ---------------------------------------------------------


def true_states(split: str, n: int, rng: np.random.Generator) -> np.ndarray:
    """(theta_m, omega_m, theta_l, omega_l) behind every row, the gear's play included."""
    return _rollout(split, n, rng)[1]


def predict(state, u_future, y_last=None, noise=True):
    """The measured outputs of the next k samples from states `(N, 4)` and duties `(N, k, 1)`.

    The encoder's quantization is a function of the state, so from the true state this is exact;
    the speed of the first sample differences against the last measured angle `y_last[:, 0]`.
    """
    duty = np.concatenate([u_future[:, :, 0].T, np.zeros((1, len(state)))])
    states = np.moveaxis(simulate(duty, state0=state)[1:], 0, 1)  # (N, k, 4)
    return measure(states, noise, None if y_last is None else y_last[:, 0])


def estimate(y_hist, u_hist, noise=True):
    """Least squares through the simulator: the four initial states of the look-back (motor
    angle and speed included, so the gear's play) whose load angle and speed best explain the
    measured ones (weights: the encoder's quantization noise), then simulated to the last
    look-back sample. Starts from the first observation with the gear in contact on the side the
    load moves to."""
    n = PARAMS["N"]
    step = 2 * np.pi / (4 * PARAMS["ppr"] * n)
    sigma = np.array([step / np.sqrt(12), step / DT / np.sqrt(6)])  # uniform quantization
    duty = np.concatenate([u_hist[:, :-1, 0].T, np.zeros((1, len(y_hist)))])

    def lookback(z):
        states = np.moveaxis(simulate(duty, state0=z), 0, 1)
        return states[..., 2:4]

    theta, speed = y_hist[:, 0, 0], y_hist[:, 0, 1]
    z0 = np.stack([n * (theta + PARAMS["a"] * np.sign(speed)), n * speed, theta, speed], axis=-1)
    z = fit_initial_state(lookback, z0, y_hist, sigma, iters=10)
    return simulate(duty, state0=z)[-1]


def describe() -> dict:
    return {
        "model": "DC motor + elasto-backlash gear + Coulomb/viscous load, quasi-static current",
        "params": PARAMS,
        "dt": DT,
        "rk4_substeps": SUBSTEPS,
        "episode_samples": EPISODE,
        "excitation": {
            "kind": "PWM duty with polarity, levels ~ U(-1, 1), piecewise constant",
            "hold_samples_interp": HOLD["interp"],
            "hold_samples_extrap": HOLD["extrap"],
        },
        "noise": "encoder quantization of theta (4*ppr*N counts/rev); theta_dot = diff(theta)/dt",
        "relative": ["theta"],
        "oracle": "true states, gear play included, re-simulated from the seed "
        "(data_gen.dc_motor.true_states)",
    }


SYSTEM = System(
    name="dc_motor",
    columns=COLUMNS,
    inputs=("u",),
    outputs=OUTPUTS,
    dt=DT,
    generate=generate,
    describe=describe,
    relative=("theta",),
    oracle=Oracle(
        true_states,
        predict,
        estimate,
        "least-squares fit of the look-back's initial state (gear play included) through the "
        "simulator",
    ),
)
