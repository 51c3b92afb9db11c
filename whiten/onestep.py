"""The one-step formulation: a network predicts the next sample from a short look-back; k-step
predictions and free runs come from running it recursively, as for the classical peers.

    python train.py --system dc_generator --formulation onestep --model dense ...

Training samples are sequences of S = lf consecutive one-step predictions, teacher-forced (each
step sees the measured look-back), so a sample's residuals e_{k+1}, ..., e_{k+S} run along time:
the LJB term of MSE+LJB then acts on consecutive one-step residuals, the axis of the classical
whiteness test (the window formulation's LJB acts along the look-forward horizon instead).

A one-step input at time k is the look-back y_{k-lb+1..k} and u_{k-lb+1..k} (u_k drives y_{k+1}),
shape `(lb, n_outputs + n_inputs)`; its target is y_{k+1}. Outputs listed as relative (and every
output with `--delta`) are expressed relative to y_k in both. Inputs and targets are standardized
with statistics of the training split only (`OneStepScaler`, saved in normalization.json).
For evaluation, `OneStepPredictor` takes the window input of `data_gen.windows` and returns the
recursive lf-step forecast, so `evaluate.evaluate_split` scores it like any window model.

`--arx-linear` fixes the residual MLP's linear map to the least-squares one-step (ARX) fit of the
training samples (`least_squares_linear`, set by `fix_linear` before training), so the network
is that ARX plus what its tanh layers learn on top of it.

`--rollout` adds a second stage (`core.refine`): the trained core inside `rollout_model`, which
feeds each prediction back over the S steps of the same sequences (`Rollout`), so the loss on
the same targets becomes the scaled simulation error (output-error refinement).
"""

from __future__ import annotations

import functools
from dataclasses import asdict, dataclass

import numpy as np

from whiten.data_gen.windows import segments


@dataclass
class OneStepScaler:
    """Standardization of one-step inputs and targets (training statistics; std 1 if constant)."""

    hist_mean: np.ndarray  # (C,) look-back outputs (relative ones relative to y_k)
    hist_std: np.ndarray
    u_mean: np.ndarray  # (U,)
    u_std: np.ndarray
    target_mean: np.ndarray  # (C,) y_{k+1} (relative ones minus y_k)
    target_std: np.ndarray

    @classmethod
    def fit(cls, x_raw: np.ndarray, y_raw: np.ndarray, n_out: int) -> OneStepScaler:
        def stats(a):
            a = a.reshape(-1, a.shape[-1])
            std = a.std(axis=0)
            return a.mean(axis=0), np.where(std > 0, std, 1.0)

        hm, hs = stats(x_raw[..., :n_out])
        um, us = stats(x_raw[..., n_out:]) if x_raw.shape[-1] > n_out else (np.zeros(0),) * 2
        tm, ts = stats(y_raw)
        return cls(hm, hs, um, us, tm, ts)

    def inputs(self, x_raw):
        c = self.hist_mean.size
        y = (x_raw[..., :c] - self.hist_mean) / self.hist_std
        u = (x_raw[..., c:] - self.u_mean) / self.u_std
        return np.concatenate([y, u], axis=-1).astype(np.float32)

    def targets(self, y_raw):
        return ((y_raw - self.target_mean) / self.target_std).astype(np.float32)

    def to_dict(self) -> dict:
        return {k: np.asarray(v, dtype=float).tolist() for k, v in asdict(self).items()}


# The ridge of `least_squares_linear`, per sample, on standardized regressors: small enough to
# leave a well-posed fit as it is (the one-step residuals of the DC motor's fit agree with
# ridge 0 to 4 digits), and it keeps the normal equations definite where regressors are nearly
# collinear (an input held over 10 samples, as the DC motor's). Solved instead by a plain
# least-squares call on the stacked samples, the DC motor's fit had coefficients up to 7e4 that
# cancel in float64, and the float32 network ran them into a recursion 2,000x the oracle's
# error; from the normal equations with this ridge they are at most 1.4 (with ridge 0 there,
# the pseudo-inverse's cut-off gave the same fit).
ARX_RIDGE = 1e-6


def least_squares_linear(batches, ridge: float = ARX_RIDGE):
    """The ridge least-squares one-step linear predictor of standardized samples: for inputs
    z_n (a look-back, flattened) and targets y_n of every batch `(x (N, ..., lb, F), y (N, ...,
    C))`,

        (W, b) = argmin  sum_n ||y_n - W^T z_n - b||^2 + ridge * N * ||W||^2,

    solved from the normal equations accumulated over the batches (the bias is not
    penalized). Returns `W (lb * F, C)` and `b (C,)`, float32."""
    gram = cross = None
    n = 0
    for x, y in batches:
        z = np.asarray(x, float).reshape(-1, int(np.prod(x.shape[-2:])))
        z = np.concatenate([z, np.ones((len(z), 1))], axis=1)
        t = np.asarray(y, float).reshape(len(z), -1)
        gram = z.T @ z if gram is None else gram + z.T @ z
        cross = z.T @ t if cross is None else cross + z.T @ t
        n += len(z)
    penalty = ridge * n * np.eye(len(gram))
    penalty[-1, -1] = 0.0
    theta = np.linalg.lstsq(gram + penalty, cross, rcond=None)[0]  # ridge 0: singular
    return theta[:-1].astype(np.float32), theta[-1].astype(np.float32)


def fix_linear(core, weights, bias):
    """`--arx-linear`: the residual MLP `core`'s linear map set to `(weights, bias)` and frozen,
    its tanh branch's output layer started at zero, so that the untrained network is exactly
    that linear predictor and training fits only the nonlinear part on top of it."""
    linear = core.get_layer("linear")
    linear.set_weights([weights, bias])
    linear.trainable = False
    head = core.get_layer("head")
    head.set_weights([np.zeros_like(w) for w in head.get_weights()])
    return core


def one_step_samples(y, u, rel, lb):
    """All one-step (input, target) pairs of one episode, raw: `(n, lb, C + U)`, `(n, C)`."""
    k = np.arange(lb - 1, len(y) - 1)
    hist = k[:, None] + np.arange(-lb + 1, 1)[None, :]
    offset = np.where(rel, y[k], 0.0)
    x = np.concatenate([y[hist] - offset[:, None, :], u[hist]], axis=-1)
    return x, y[k + 1] - offset


def sequences(df, system, relative, lb: int, length: int, stride: int = 1):
    """Sequences of `length` consecutive one-step samples inside each episode, raw:
    `(N, length, lb, C + U)` and `(N, length, C)`."""
    y = df[list(system.outputs)].to_numpy(float)
    u = df[list(system.inputs)].to_numpy(float) if system.inputs else np.zeros((len(df), 0))
    rel = np.array([o in relative for o in system.outputs])
    start = sequence_starts(df, system, lb, length, stride)
    return cut_sequences(y, u, rel, start, lb, length)


def sequence_starts(df, system, lb: int, length: int, stride: int = 1) -> np.ndarray:
    """Row k0 of the last look-back sample of every sequence's first one-step sample (sample j
    of the sequence ends at row k0 + j and predicts row k0 + j + 1), inside each episode."""
    starts = []
    for a, b in segments(df["t"].to_numpy(), system.dt):
        if b - a >= lb + length:
            starts.append(np.arange(a + lb - 1, b - length, stride))
    if not starts:
        raise ValueError(f"no episode is longer than lb + lf = {lb + length} samples")
    return np.concatenate(starts).astype(int)


def cut_sequences(y, u, rel, start, lb: int, length: int):
    """The sequences starting at rows `start` of the series (see `sequence_starts`), raw:
    `(N, length, lb, C + U)` and `(N, length, C)`; only these are copied."""
    k = start[:, None] + np.arange(length)[None, :]  # (N, length): the last look-back row
    hist = k[..., None] + np.arange(-lb + 1, 1)  # (N, length, lb)
    offset = np.where(rel, y[k], 0.0)  # (N, length, C)
    x = np.concatenate([y[hist] - offset[:, :, None, :], u[hist]], axis=-1)
    return x, y[k + 1] - offset


def sequence_model(core, length: int):
    """The training model: the one-step `core` applied at every step of a sequence,
    `(length, lb, F) -> (length, C)`."""
    import keras
    from keras import layers

    lb, f = core.input_shape[1:]
    inputs = keras.Input((length, lb, f))
    x = layers.TimeDistributed(core, name="one_step")(inputs)  # (length, 1, C)
    outputs = layers.Reshape((length, core.output_shape[-1]), name="sequence")(x)
    return keras.Model(inputs, outputs, name=f"{core.name}_onestep")


def rollout_model(core, length: int, scaler: OneStepScaler, relative):
    """The training model of `--rollout`: the one-step `core` run on its own predictions over
    a sequence, `(length, lb, F) -> (length, C)`, scored against the teacher-forced targets
    (`Rollout`), so the loss is the simulation error over `length` steps."""
    import keras

    lb, f = core.input_shape[1:]
    inputs = keras.Input((length, lb, f))
    outputs = _rollout_layer()(core, scaler, relative, name="one_step")(inputs)
    return keras.Model(inputs, outputs, name=f"{core.name}_rollout")


def core_of(model):
    """The one-step network inside a `sequence_model` or a `rollout_model`."""
    return model.get_layer("one_step").layer


def __getattr__(name):
    if name == "Rollout":  # the Keras layer, defined (and registered) on first use
        return _rollout_layer()
    raise AttributeError(name)


@functools.cache
def _rollout_layer():
    import keras
    from keras import ops

    @keras.saving.register_keras_serializable(package="whiten")
    class Rollout(keras.layers.Wrapper):
        """A teacher-forced sequence `(B, S, lb, C + U)` (scaled: `OneStepScaler.inputs`) ->
        `(B, S, C)`: the core run on its own predictions from the first look-back, in the
        coordinates of the teacher-forced targets, so that the loss on those targets is the
        scaled simulation error (output-error, "parallel" training).

            h_0 = the measured look-back of sample 0 (relative outputs relative to y_k0)
            y^_{k0+j+1} = core(h_j, u-look-back of sample j) + o_j,  j = 0 .. S-1
            h_{j+1} = h_j shifted by one row, y^_{k0+j+1} appended
            out_j = (y^_{k0+j+1} - m_j - target_mean) / target_std

        where o_j = y^_{k0+j} (predicted) and m_j = y_{k0+j} (measured) for a relative output,
        0 for the others; m_j is summed from the measured look-backs' last increments. Then
        out_j - target_j = (y^_{k0+j+1} - y_{k0+j+1}) / target_std: the simulation error."""

        def __init__(self, layer, scaler, relative, **kwargs):
            super().__init__(layer, **kwargs)
            if isinstance(scaler, dict):
                scaler = OneStepScaler(**{k: np.asarray(v) for k, v in scaler.items()})
            self.scaler = scaler
            self.relative = [bool(r) for r in np.asarray(relative)]

        def build(self, input_shape):
            if not self.layer.built:
                self.layer.build((input_shape[0], *input_shape[2:]))
            self.built = True

        def call(self, x):
            s, c = self.scaler, len(self.relative)
            rel = ops.convert_to_tensor(np.asarray(self.relative, "float32"))
            hm, hs, tm, ts = (ops.convert_to_tensor(np.asarray(a, "float32")) for a in (
                s.hist_mean, s.hist_std, s.target_mean, s.target_std))  # fmt: skip
            steps, lb = x.shape[1], x.shape[2]
            hist = x[:, 0, :, :c] * hs + hm  # raw; relative outputs relative to y_k0
            measured = ops.zeros_like(hist[:, -1])  # m_0 = 0 (relative ones)
            out = []
            for j in range(steps):
                if j and lb > 1:  # y_{k0+j} - y_{k0+j-1} = -(row lb-2 of sample j)
                    measured = measured - (x[:, j, lb - 2, :c] * hs + hm)
                offset = rel * hist[:, -1]
                inputs = ops.concatenate([(hist - offset[:, None] - hm) / hs, x[:, j, :, c:]], -1)
                y_next = self.layer(inputs)[:, 0] * ts + tm + offset
                out.append((y_next - rel * measured - tm) / ts)
                hist = ops.concatenate([hist[:, 1:], y_next[:, None]], axis=1)
            return ops.stack(out, axis=1)

        def compute_output_shape(self, input_shape):
            return (input_shape[0], input_shape[1], len(self.relative))

        def get_config(self):
            return {**super().get_config(), "scaler": self.scaler.to_dict(),
                    "relative": self.relative}  # fmt: skip

    return Rollout


@dataclass
class OneStepPredictor:
    """A one-step network run recursively over each window (the interface of a window model)."""

    core: object  # keras.Model (lb, C + U) -> (1, C)
    scaler: OneStepScaler
    window_norm: object  # data_gen.windows.Normalizer of the window inputs and targets
    lb: int
    lf: int
    relative: np.ndarray  # (C,) booleans: outputs expressed relative to y_k
    batch_size: int = 4096

    @property
    def look_back(self) -> int:
        return self.lb

    def count_params(self) -> int:
        return self.core.count_params()

    def predict(self, x, batch_size=None, verbose=0):
        return self(x)

    def predict_on_batch(self, x):
        """`self(x)` with the network's compiled predict function (free runs)."""
        return self(x, compiled=True)

    def __call__(self, x, training=False, compiled=False):
        """Normalized recursive forecasts `(N, lf, C)` for normalized window inputs."""
        x = np.asarray(x, dtype=float)
        wn, c = self.window_norm, self.relative.size
        u_dim = wn.u_mean.size
        y = x[:, : self.lb, :c] * wn.y_std + wn.y_mean  # window coordinates
        u_hist = x[:, : self.lb, c : c + u_dim] * wn.u_std + wn.u_mean
        if x.shape[1] == self.lb + self.lf:  # row j of the future holds u_{t+j-1}
            u_next = x[:, self.lb + 1 :, c : c + u_dim] * wn.u_std + wn.u_mean
        else:  # paper-literal inputs: hold the last actuation
            u_next = np.repeat(u_hist[:, -1:], self.lf - 1, axis=1)
        u = np.concatenate([u_hist, u_next], axis=1)  # u_{t-lb+1} .. u_{t+lf-1}
        out = []
        for j in range(self.lf):
            hist = y[:, -self.lb :]
            last = hist[:, -1]
            offset = np.where(self.relative, last, 0.0)
            raw = np.concatenate([hist - offset[:, None], u[:, j : j + self.lb]], axis=-1)
            pred = self._core(self.scaler.inputs(raw), compiled)[:, 0]
            y_next = pred * self.scaler.target_std + self.scaler.target_mean + offset
            out.append(y_next)
            y = np.concatenate([y, y_next[:, None]], axis=1)
        forecast = np.stack(out, axis=1)
        return ((forecast - wn.y_mean) / wn.y_std).astype(np.float32)

    def _core(self, x, compiled=False):
        if compiled:
            return np.asarray(self.core.predict_on_batch(x))
        if len(x) > 64:
            return np.asarray(self.core.predict(x, batch_size=self.batch_size, verbose=0))
        return np.asarray(self.core(x, training=False))
