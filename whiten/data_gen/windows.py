"""CSV series -> (lookback, look-forward) windows, with normalization fitted on training data only.

A window starting at sample t (the last observed sample) holds:

- inputs: the past `lb` outputs y_{t-lb+1..t} and actuations u_{t-lb+1..t}; with `future_inputs`
  (the default) `lf` more rows follow, each carrying the actuation u_{t+j-1} that drives the
  system into y_{t+j}, with the output channels zeroed and a last "observed" flag channel set to 0
  (1 on the lookback rows). Shape `(lb [+ lf], n_outputs + n_inputs [+ 1])`.
- targets: y_{t+1..t+lf}, shape `(lf, n_outputs)`.

`future_inputs=False` is the paper-literal reading (eq. 2: past states and past actuation only),
where the unknown actuation over the horizon dominates multi-step errors.
Systems without inputs get lookback rows only either way.

Outputs listed as `relative` (an encoder angle that drifts without bound) are expressed relative
to y_t in both the lookback and the targets; errors on them are unchanged by that offset.

Windows never straddle two episodes: an episode ends wherever `t` does not advance by `dt`.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np


@dataclass(frozen=True)
class WindowSpec:
    lb: int = 10
    lf: int = 10
    future_inputs: bool = True


def segments(t: np.ndarray, dt: float):
    """Index ranges `[(start, stop), ...]` of contiguous episodes in a time column."""
    t = np.asarray(t, dtype=float)
    breaks = np.flatnonzero(np.abs(np.diff(t) - dt) > 1e-6 * max(dt, 1e-12)) + 1
    edges = np.concatenate([[0], breaks, [t.size]])
    return [(int(a), int(b)) for a, b in zip(edges[:-1], edges[1:], strict=True) if b > a]


@dataclass
class Normalizer:
    """Per-channel affine scaling fitted on training windows.

    Formula:
        y_norm = (y - y_mean) / y_std,   u_norm = (u - u_mean) / u_std
    y statistics come from the training targets (after the relative offset), u statistics from the
    training actuation series. A constant channel gets std 1.
    """

    y_mean: np.ndarray
    y_std: np.ndarray
    u_mean: np.ndarray
    u_std: np.ndarray

    @classmethod
    def fit(cls, raw_y: np.ndarray, u: np.ndarray):
        y = raw_y.reshape(-1, raw_y.shape[-1])
        u = u.reshape(-1, u.shape[-1]) if u.size else np.zeros((1, 0))
        y_std = y.std(axis=0)
        u_std = u.std(axis=0) if u.shape[1] else np.zeros(0)
        return cls(
            y.mean(axis=0),
            np.where(y_std > 0, y_std, 1.0),
            u.mean(axis=0) if u.shape[1] else np.zeros(0),
            np.where(u_std > 0, u_std, 1.0),
        )

    def to_dict(self) -> dict:
        return {k: np.asarray(v, dtype=float).tolist() for k, v in asdict(self).items()}


@dataclass
class Windows:
    """Raw (unnormalized) windows of one split plus what is needed to rebuild series from them."""

    y_hist: np.ndarray  # (N, lb, n_out), relative channels already offset
    u_hist: np.ndarray  # (N, lb, n_u)
    u_future: np.ndarray  # (N, lf, n_u): u_{t+j-1}, j = 1..lf
    y_next: np.ndarray  # (N, lf, n_out), relative channels already offset
    offset: np.ndarray  # (N, n_out): what was subtracted (y_t on relative channels, else 0)
    start: np.ndarray  # (N,) row index t of the last observed sample
    segment: np.ndarray  # (N,) episode number


def window_starts(t, dt, spec: WindowSpec, stride: int = 1):
    """`(start, segment)`: the row of the last observed sample of every full window, in time
    order, and its episode number (see the module docstring)."""
    starts, segs = [], []
    for seg, (a, b) in enumerate(segments(t, dt)):
        s = np.arange(a + spec.lb - 1, b - spec.lf, stride)
        starts.append(s)
        segs.append(np.full(s.size, seg))
    start = np.concatenate(starts) if starts else np.zeros(0, dtype=int)
    if start.size == 0:
        raise ValueError(f"no episode is longer than lb + lf = {spec.lb + spec.lf} samples")
    return start.astype(int), np.concatenate(segs)


def cut_windows(y, u, start, segment, spec: WindowSpec, rel, first=None) -> Windows:
    """The windows ending at rows `start` of the series y `(T, C)`, u `(T, U)`; `rel` is the
    `(C,)` mask of relative outputs. Only these windows are copied. With `first` (`(N,)`, the
    first row of each window's episode), look-back rows before it repeat it (`with_history`)."""
    hist = start[:, None] + np.arange(-spec.lb + 1, 1)[None, :]
    if first is not None:
        hist = np.maximum(hist, np.asarray(first)[:, None])
    fut = start[:, None] + np.arange(1, spec.lf + 1)[None, :]
    y_hist, y_next = y[hist], y[fut]
    offset = np.where(rel[None, :], y_hist[:, -1, :], 0.0)
    return Windows(
        y_hist=y_hist - offset[:, None, :],
        u_hist=u[hist],
        u_future=u[fut - 1],
        y_next=y_next - offset[:, None, :],
        offset=offset,
        start=start,
        segment=segment,
    )


def series_of(df, inputs, outputs, relative=()):
    """`(y (T, C), u (T, U), rel (C,))` float arrays of a split and the relative-output mask."""
    y = df[list(outputs)].to_numpy(dtype=float)
    u = df[list(inputs)].to_numpy(dtype=float) if inputs else np.zeros((len(df), 0))
    return y, u, np.array([c in relative for c in outputs], dtype=bool)


def make_windows(
    df, inputs, outputs, dt, spec: WindowSpec, relative=(), stride: int = 1
) -> Windows:
    """Cut every full window out of a split's DataFrame (see the module docstring)."""
    y, u, rel = series_of(df, inputs, outputs, relative)
    start, segment = window_starts(df["t"].to_numpy(), dt, spec, stride)
    return cut_windows(y, u, start, segment, spec, rel)


def with_history(w: Windows, df, inputs, outputs, dt, spec: WindowSpec, lb: int, relative=()):
    """The same windows (same last observed rows) with a look-back of `lb >= spec.lb` rows, for
    a model that reads more history than the windows carry (a peer of a long lag); the rows
    before an episode's first sample repeat it. Returns `(Windows, WindowSpec)`."""
    if lb <= spec.lb:
        return w, spec
    y, u, rel = series_of(df, inputs, outputs, relative)
    firsts = np.array([a for a, _ in segments(df["t"].to_numpy(), dt)])
    longer = WindowSpec(lb, spec.lf, spec.future_inputs)
    return cut_windows(y, u, w.start, w.segment, longer, rel, firsts[w.segment]), longer


def model_inputs(y_hist, u_hist, u_future, norm: Normalizer, spec: WindowSpec) -> np.ndarray:
    """Normalized model input `(N, T_in, F)` from raw window parts (see the module docstring)."""
    yh = (y_hist - norm.y_mean) / norm.y_std
    n = yh.shape[0]
    if u_hist.shape[-1] == 0:
        return yh.astype(np.float32)
    uh = (u_hist - norm.u_mean) / norm.u_std
    past = np.concatenate([yh, uh], axis=-1)
    if not spec.future_inputs:
        return past.astype(np.float32)
    uf = (u_future - norm.u_mean) / norm.u_std
    future = np.concatenate([np.zeros((n, spec.lf, yh.shape[-1])), uf], axis=-1)
    past = np.concatenate([past, np.ones((n, spec.lb, 1))], axis=-1)
    future = np.concatenate([future, np.zeros((n, spec.lf, 1))], axis=-1)
    return np.concatenate([past, future], axis=1).astype(np.float32)


def arrays(w: Windows, norm: Normalizer, spec: WindowSpec):
    """`(X, Y)` normalized float32 arrays for Keras."""
    x = model_inputs(w.y_hist, w.u_hist, w.u_future, norm, spec)
    y = ((w.y_next - norm.y_mean) / norm.y_std).astype(np.float32)
    return x, y


def free_run_predictor(model):
    """How a free run calls the model: Keras' compiled `predict_on_batch` where the model has one
    (an eager call of a recurrent model runs its time loop in Python; benchmarks/RESULTS.md
    measures both), else the model itself."""
    if hasattr(model, "predict_on_batch"):
        return model.predict_on_batch
    return lambda x: model(x, training=False)


@dataclass(frozen=True)
class Segment:
    """A stretch of a record a model is simulated over (`evaluate.free_run`): the measured
    look-back `y0` `(lb, C)`, the input `u` `(lb + steps, U)` from the look-back's first row,
    which outputs are relative (`(C,)` booleans), the samples to simulate after the look-back,
    and `start`, the record's row of the look-back's last sample (the instant the run starts
    from, as a window's `start`: where a model of the record's hidden states reads them)."""

    y0: np.ndarray
    u: np.ndarray
    relative: np.ndarray
    steps: int
    start: int = 0


class WindowPredictor:
    """A model of windows (a Keras window network, a peer, the one-step network run recursively)
    with the normalization it was trained with (`norm`), as every predictor is scored: its
    normalized windows as they are (`predict`), the windows of a record (`predict_windows`),
    and a free run of `lf` samples per call (module `free_run`). `saved` writes the files it
    is read back from (`model_files.Saved`)."""

    def __init__(self, model, norm: Normalizer, saved=None):
        self.model, self.norm, self.saved = model, norm, saved

    @property
    def look_back(self) -> int | None:
        """The rows the model reads before a window's first prediction: its own (a peer of a
        long lag), or None where that is the windows' lb."""
        return getattr(self.model, "look_back", None)

    def count_params(self) -> int:
        return int(self.model.count_params())

    def predict(self, x, batch_size=None) -> np.ndarray:
        """Normalized predictions `(N, lf, C)` of normalized model inputs `x`."""
        return self.model.predict(x, batch_size=batch_size, verbose=0)

    def predict_windows(self, w: Windows, spec: WindowSpec, batch_size=None) -> np.ndarray:
        """Normalized predictions `(N, lf, C)` of windows cut from a record (physical units)."""
        return self.predict(model_inputs(w.y_hist, w.u_hist, w.u_future, self.norm, spec),
                            batch_size)  # fmt: skip

    def free_run(self, seg: Segment, spec: WindowSpec) -> np.ndarray:
        """`(steps, C)` outputs simulated on the model's own predictions (module `free_run`)."""
        call = free_run_predictor(self.model)
        return free_run(call, seg.y0, seg.u, self.norm, spec, seg.relative, seg.steps)

    def save(self, folder) -> None:
        """Its model file and normalization.json into `folder` (`model_files.Saved`)."""
        self.saved.save(folder)


def free_run(predict, y0, u, norm: Normalizer, spec: WindowSpec, relative_mask, steps: int):
    """Simulate a model on its own predictions, lf samples per call.

    Args:
        predict: `f(X) -> Y_norm` for a batch of model inputs.
        y0: `(lb, n_out)` true outputs that start the simulation.
        u: `(lb + steps, n_u)` actuation over the run (rows aligned with y0 first).
        relative_mask: `(n_out,)` booleans for relative channels.
        steps: samples to simulate after y0.

    Returns:
        `(steps, n_out)` simulated outputs.
    """
    lb, lf = spec.lb, spec.lf
    hist = np.array(y0, dtype=float)
    out = []
    pos = lb - 1  # row of the last known sample in u
    while len(out) < steps:
        off = np.where(relative_mask, hist[-1], 0.0)
        u_hist = u[pos - lb + 1 : pos + 1]
        u_fut = u[pos : pos + lf]
        if u_fut.shape[0] < lf:  # past the end: repeat the last actuation
            pad = np.repeat(u[-1:], lf - u_fut.shape[0], axis=0) if u.shape[1] else u_fut
            u_fut = np.concatenate([u_fut, pad]) if u.shape[1] else np.zeros((lf, 0))
        x = model_inputs((hist - off)[None], u_hist[None], u_fut[None], norm, spec)
        y = np.asarray(predict(x))[0] * norm.y_std + norm.y_mean + off
        out.extend(y)
        hist = np.concatenate([hist, y])[-lb:]
        pos += lf
    return np.array(out[:steps])
