"""The simulation formulation: a neural state-space model trained on its simulation error.

    python train.py --system dc_generator --formulation simulation --model mlp ...

SUBNET's structure (Beintema, Toth, Schoukens, "Deep subspace encoder", Automatica 2023; the
deepSI package): an encoder reads the look-back and gives the state, a state update and an
output map run it forward over the horizon, driven by the measured input.

Formula (window coordinates: outputs and inputs standardized with the training statistics of
`data_gen.windows.Normalizer`, relative outputs relative to y_t, as every window model sees them):
    x_{t+1}   = psi(y_{t-lb+1..t}, u_{t-lb+1..t})          encoder (na = nb = lb)
    y_hat_k   = h(x_k)                                      output map
    x_{k+1}   = f(x_k, u_k)                                 state update, k = t+1 .. t+H-1
    loss      = mean_{b,k,c} (y_k - y_hat_k)^2 over H = T steps (+ lambda * LJB of those
                residuals along the horizon, for MSE+LJB)
psi, f and h are residual MLPs (`residual_mlp`: a linear map plus a two-layer tanh MLP of width
`width`, deepSI's `MLP_res_net`). The model takes the window input of `data_gen.windows`
(`(lb + H, F)`, future-input rows included) for any horizon H: trained on windows of T steps,
scored on the lf-step windows of every other model, and run freely over a whole record in one
call (`SimulationPredictor.free_run`: encode once from the first lb samples, then simulate), a
compiled loop over time (`keras.ops.scan`), not a Python call per sample.
"""

from __future__ import annotations

from dataclasses import dataclass

import keras
import numpy as np
from keras import layers, ops

from whiten.data_gen.windows import WindowSpec, model_inputs
from whiten.recipe import MLP_WIDTH as WIDTH
from whiten.recipe import SIM_NX as NX

# A horizon known when the step is traced and at most this long is unrolled (the training
# windows: a static graph, faster on a CPU, see benchmarks/bench_simulation_step.py); a longer
# or unknown one (a free run over a record) is one compiled loop, `keras.ops.scan`.
UNROLL_UP_TO = 128
HIDDEN_LAYERS = 2  # of every residual MLP, as deepSI's (tanh); nx, T, width: recipe.SIM_*


def initializer():
    """Kernels drawn from U(-1/sqrt(fan_in), 1/sqrt(fan_in)), PyTorch's `nn.Linear` default and
    so deepSI's. Keras' Glorot default draws them about twice as wide: the state update's
    Jacobian at the origin then starts with a spectral radius of 0.9-1.5 (0.45-0.64 with this, 8
    seeds), a 50-step simulation blows up before training and the trained models are worse
    (benchmarks/RESULTS.md, "Our simulation model against deepSI's SUBNET")."""
    return keras.initializers.VarianceScaling(1 / 3, "fan_in", "uniform")


def residual_mlp(n_out: int, width: int, name: str):
    """A linear map plus a tanh MLP: `z -> W z + b + MLP(z)` (deepSI's `MLP_res_net`)."""
    return _ResidualMLP(n_out, width, name=name)


@keras.saving.register_keras_serializable(package="whiten")
class _ResidualMLP(layers.Layer):
    def __init__(self, n_out: int, width: int, **kwargs):
        super().__init__(**kwargs)
        self.n_out, self.width = n_out, width

        def dense(units, name, **kw):  # a fresh initializer each: biases zero, as deepSI's
            return layers.Dense(units, name=name, kernel_initializer=initializer(), **kw)

        self.linear = dense(n_out, "linear")
        self.hidden = [dense(width, f"hidden{i}", activation="tanh") for i in range(HIDDEN_LAYERS)]
        self.last = dense(n_out, "nonlinear")

    def build(self, input_shape):
        self.linear.build(input_shape)
        shape = input_shape
        for layer in self.hidden:
            layer.build(shape)
            shape = (*shape[:-1], self.width)
        self.last.build(shape)

    def call(self, z):
        h = z
        for layer in self.hidden:
            h = layer(h)
        return self.linear(z) + self.last(h)

    def get_config(self):
        return {**super().get_config(), "n_out": self.n_out, "width": self.width}


@keras.saving.register_keras_serializable(package="whiten")
class NeuralStateSpace(layers.Layer):
    """Window input `(B, lb + H, C + U + 1)` -> simulated outputs `(B, H, C)` (module formula).

    Row lb + j - 1 of the input (j = 1..H) carries u_{t+j-1} in its input channels; the encoder
    reads rows 0..lb-1 only (outputs and inputs), so nothing after y_t reaches the state."""

    def __init__(self, lb: int, n_out: int, n_u: int, nx: int = NX, width: int = WIDTH, **kw):
        super().__init__(**kw)
        self.lb, self.n_out, self.n_u, self.nx, self.width = lb, n_out, n_u, nx, width
        self.unroll_up_to = UNROLL_UP_TO
        self.encoder = residual_mlp(nx, width, "encoder")
        self.f = residual_mlp(nx, width, "state_update")
        self.h = residual_mlp(n_out, width, "output_map")

    def build(self, input_shape):
        self.encoder.build((None, self.lb * (self.n_out + self.n_u)))
        self.f.build((None, self.nx + self.n_u))
        self.h.build((None, None, self.nx))

    def encode(self, window):
        past = window[:, : self.lb, : self.n_out + self.n_u]
        return self.encoder(ops.reshape(past, (-1, self.lb * (self.n_out + self.n_u))))

    def call(self, window):
        x0 = self.encode(window)
        u = window[:, self.lb + 1 :, self.n_out : self.n_out + self.n_u]  # u_{t+1} .. u_{t+H-1}
        steps = u.shape[1]
        if steps is not None and steps <= self.unroll_up_to:  # training windows: unrolled
            states = [x0]
            for k in range(steps):
                states.append(self.f(ops.concatenate([states[-1], u[:, k]], axis=-1)))
            return self.h(ops.stack(states, axis=1))  # (B, H, C)

        def step(x, u_k):
            x_next = self.f(ops.concatenate([x, u_k], axis=-1))
            return x_next, x_next  # the states; h maps them all at once below

        _, xs = ops.scan(step, x0, ops.transpose(u, (1, 0, 2)))  # x_{t+2..t+H}: (H - 1, B, nx)
        states = ops.concatenate([x0[:, None, :], ops.transpose(xs, (1, 0, 2))], axis=1)
        return self.h(states)  # (B, H, C)

    def compute_output_shape(self, input_shape):
        t = input_shape[1]
        return (input_shape[0], None if t is None else t - self.lb, self.n_out)

    def get_config(self):
        return {**super().get_config(), "lb": self.lb, "n_out": self.n_out, "n_u": self.n_u,
                "nx": self.nx, "width": self.width}  # fmt: skip


def build_simulation(lb: int, n_out: int, n_u: int, nx: int = NX, width: int = WIDTH):
    """The Keras model: any horizon, `(None, lb + H, C + U + 1) -> (None, H, C)`."""
    inputs = keras.Input((None, n_out + n_u + 1), name="window")
    outputs = NeuralStateSpace(lb, n_out, n_u, nx, width, name="state_space")(inputs)
    return keras.Model(inputs, outputs, name="simulation")


def with_horizon_rows(x, lb: int, horizon: int) -> np.ndarray:
    """A system without inputs has look-back-only windows `(N, lb, C)`: give them the layout of
    the others, `(N, lb + horizon, C + 1)` (a flag channel, 1 on the look-back; horizon rows of
    zeros), so that the model knows how far to simulate. Other windows are returned as they are."""
    x = np.asarray(x, dtype=np.float32)
    if x.shape[1] != lb:
        return x
    n, _, c = x.shape
    past = np.concatenate([x, np.ones((n, lb, 1), np.float32)], axis=-1)
    return np.concatenate([past, np.zeros((n, horizon, c + 1), np.float32)], axis=1)


def training_spec(spec: WindowSpec, horizon: int) -> WindowSpec:
    """Training windows: the same look-back, T simulated steps, the future inputs known."""
    return WindowSpec(spec.lb, horizon, True)


@dataclass
class SimulationPredictor:
    """A trained simulation model as `evaluate` scores it, with the normalization it was trained
    with (`norm`): the window interface (`predict`, `predict_windows`) and a free run that
    encodes once and simulates the whole record in one compiled call. `saved` writes the files
    it is read back from (`model_files.Saved`)."""

    model: object  # keras.Model from `build_simulation`
    lf: int  # the horizon of look-back-only windows (a system without inputs)
    norm: object  # data_gen.windows.Normalizer
    saved: object = None
    batch_size: int = 2048

    def predict(self, x, batch_size=None):
        x = with_horizon_rows(x, self.model.get_layer("state_space").lb, self.lf)
        return np.asarray(self.model.predict(x, batch_size=batch_size or self.batch_size,
                                             verbose=0))  # fmt: skip

    def predict_windows(self, w, spec: WindowSpec, batch_size=None) -> np.ndarray:
        """Normalized predictions `(N, lf, C)` of windows cut from a record (physical units)."""
        return self.predict(model_inputs(w.y_hist, w.u_hist, w.u_future, self.norm, spec),
                            batch_size)  # fmt: skip

    def count_params(self) -> int:
        return self.model.count_params()

    @property
    def look_back(self) -> int:
        """The samples its encoder reads."""
        return self.model.get_layer("state_space").lb

    def free_run(self, seg, spec: WindowSpec) -> np.ndarray:
        """`(steps, C)` outputs simulated from the look-back `seg.y0` `(lb, C)` with the
        actuation `seg.u` `(lb + steps, U)` (rows aligned with y0 first): one call of the
        model (`data_gen.windows.Segment`)."""
        lb, y0, u, steps, norm = spec.lb, seg.y0, seg.u, seg.steps, self.norm
        off = np.where(seg.relative, y0[-1], 0.0)
        x = model_inputs((y0 - off)[None], u[None, :lb], u[None, lb - 1 : lb - 1 + steps], norm,
                         WindowSpec(lb, steps, True))  # fmt: skip
        x = with_horizon_rows(x, lb, steps)
        y = np.asarray(self.model.predict_on_batch(x))[0]
        return y * norm.y_std + norm.y_mean + off

    def save(self, folder) -> None:
        """Its model.keras and normalization.json into `folder` (`model_files.Saved`)."""
        self.saved.save(folder)
