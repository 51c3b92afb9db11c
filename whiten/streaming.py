"""Training windows cut batch by batch from the series, for logs too long to copy every window.

A window of lb + lf samples over C outputs and U inputs is (lb + lf) x (C + U + 1) numbers, so
holding every training window costs about 20-60x the log itself (a one-step sequence, lf x lb x
(C + U)). `WindowBatches` (a `keras.utils.PyDataset`) keeps the series and the windows' start
rows only, and cuts and normalizes one mini-batch at a time with the very functions that make the
in-memory arrays (`window_batch`: `data_gen.windows.cut_windows` and `arrays`; `sequence_batch`:
`onestep.cut_sequences` and the `OneStepScaler`): a batch holds exactly what the arrays would
hold at those rows.

Order: every pass visits the windows in the permutation `default_rng([seed, pass])`; the
`EpochOrder` callback gives the epoch's number at its start (an epoch is one pass, or `steps`
batches: the simulation model's interval between validation checks), so a run is the same for
the same seed, and a resumed run sees the batches it would have seen. (Windows held in memory
are shuffled by Keras' own generator, unless they train in epochs of `steps` batches, which
are these: the two paths give different, each reproducible, numbers.)
"""

from __future__ import annotations

import keras
import numpy as np

from whiten import onestep
from whiten.data_gen.windows import Normalizer, arrays, cut_windows

CHUNK = 8192  # windows per step of the streamed normalizer fit


def chunked_moments(start, parts, chunk: int = CHUNK) -> list:
    """`[(mean, std), ...]` per array of `parts(rows)` over every row of `start`, accumulated in
    float64 `chunk` rows at a time; each array is `(..., channels)`, statistics per channel
    over everything else; a constant channel gets std 1 (as the in-memory fits do)."""
    sums = None
    for i in range(0, start.size, chunk):
        flat = [a.reshape(-1, a.shape[-1]) for a in parts(start[i : i + chunk])]
        step = [(f.sum(axis=0), np.square(f).sum(axis=0), f.shape[0]) for f in flat]
        sums = step if sums is None else [tuple(a + b for a, b in zip(s, t, strict=True))
                                          for s, t in zip(sums, step, strict=True)]  # fmt: skip
    out = []
    for total, sq, n in sums:
        mean = total / n
        std = np.sqrt(np.maximum(sq / n - mean**2, 0.0))
        out.append((mean, np.where(std > 0, std, 1.0)))
    return out


def fit_normalizer(y, u, start, spec, rel, chunk: int = CHUNK) -> Normalizer:
    """`Normalizer.fit` over the windows ending at `start`, without holding them all: the y
    statistics of every window's targets (`chunked_moments`, `chunk` windows at a time), the u
    statistics of the actuation series."""
    [(mean, std)] = chunked_moments(
        start, lambda rows: [cut_windows(y, u, rows, rows, spec, rel).y_next], chunk
    )
    u_norm = Normalizer.fit(np.zeros((1, 1, y.shape[1])), u if u.shape[1] else np.zeros((1, 0)))
    return Normalizer(mean, std, u_norm.u_mean, u_norm.u_std)


def fit_sequence_scaler(
    y, u, rel, start, lb: int, length: int, chunk: int = CHUNK
) -> onestep.OneStepScaler:
    """`OneStepScaler.fit` over the sequences starting at `start`, `chunk` sequences at a time."""

    def parts(rows):
        x, t = onestep.cut_sequences(y, u, rel, rows, lb, length)
        return x[..., : y.shape[1]], x[..., y.shape[1] :], t

    (hm, hs), (um, us), (tm, ts) = chunked_moments(start, parts, chunk)
    return onestep.OneStepScaler(hm, hs, um, us, tm, ts)


def window_batch(y, u, rel, norm: Normalizer, spec):
    """`cut(rows) -> (X, Y)`: the normalized windows ending at `rows` (as `arrays` gives them)."""
    return lambda rows: arrays(cut_windows(y, u, rows, rows, spec, rel), norm, spec)


def sequence_batch(y, u, rel, scaler, lb: int, length: int):
    """`cut(rows) -> (X, Y)`: the scaled one-step sequences starting at `rows`."""

    def cut(rows):
        x, t = onestep.cut_sequences(y, u, rel, rows, lb, length)
        return scaler.inputs(x), scaler.targets(t)

    return cut


class WindowBatches(keras.utils.PyDataset):
    """Mini-batches `cut(rows)` of the windows (or sequences) at rows `start`, in the order of
    (seed, pass) (see the module docstring). An epoch is one pass over them, or, with `steps`,
    that many batches of an endless sequence of passes: batch i of epoch e is the global step
    g = e * steps + i, batch g mod P of pass g div P (P batches a pass), so that an epoch may end
    anywhere in a pass and a resumed run still sees the batches it would have seen."""

    def __init__(self, start, cut, batch_size: int, seed: int = 0, steps: int | None = None):
        super().__init__()
        self.start, self.cut, self.batch_size = np.asarray(start), cut, int(batch_size)
        self.steps = steps
        self._cached = (None, None)  # ((seed, pass), its order): one assignment, for threads
        self.set_epoch(0, seed)

    def set_epoch(self, epoch: int, seed: int):
        """Visit the windows in the order of (seed, epoch) from now on."""
        self._epoch, self._seed = epoch, seed

    @property
    def per_pass(self) -> int:
        """Batches of one pass over the windows."""
        return -(-self.start.size // self.batch_size)

    def pass_order(self, p: int):
        """The windows' start rows in the order of pass p (of the seed set last)."""
        at, order = self._cached
        if at != (self._seed, p):
            rng = np.random.default_rng([self._seed, p])
            order = self.start[rng.permutation(self.start.size)]
            self._cached = ((self._seed, p), order)
        return order

    def __len__(self) -> int:
        return self.steps or self.per_pass

    def __getitem__(self, i):
        p, j = divmod(self._epoch * len(self) + i, self.per_pass)
        return self.cut(self.pass_order(p)[j * self.batch_size : (j + 1) * self.batch_size])

    @property
    def shapes(self):
        """(input shape, target shape) of one window or sequence."""
        x, y = self[0]
        return x.shape[1:], y.shape[1:]


class EpochOrder(keras.callbacks.Callback):
    """Give a `WindowBatches` its run's seed and each epoch's number before the epoch starts."""

    def __init__(self, data: WindowBatches, seed: int):
        super().__init__()
        self.data, self.seed = data, seed

    def on_epoch_begin(self, epoch, logs=None):
        self.data.set_epoch(epoch, self.seed)
