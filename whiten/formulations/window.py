"""The window formulation (the paper's): a network maps a window of lb past samples (and the
lf future inputs) to the next lf outputs. Its training data is the base of every time-series
formulation: windows per split, the normalizer fitted on training data only, every
`train_stride`-th training window (the profile's); a log with more training samples than
`STREAM_ABOVE` (or `--stream on`) trains from `streaming.WindowBatches`, which cuts each batch
from the series instead of holding every window.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from whiten.data_gen import DataError
from whiten.data_gen.windows import (
    Normalizer,
    WindowPredictor,
    arrays,
    make_windows,
    series_of,
    window_starts,
)
from whiten.model_files import Saved
from whiten.recipe import STREAM_ABOVE
from whiten.runspec import RunSpec


@dataclass
class Task:
    """What one run needs from its data: Keras arrays, and how to evaluate a trained model."""

    x: np.ndarray | None  # training inputs; None when they are streamed
    y: np.ndarray | None
    xv: np.ndarray
    yv: np.ndarray
    outputs: list
    normalization: dict
    evaluate: Callable  # evaluate(model, folder) -> {split: metrics}; may write files into folder
    series: dict | None = None  # time series: the splits, the system, the Normalizer (for peers)
    build: Callable | None = None  # build(builder, net) -> keras.Model; None: the default
    stream: object | None = None  # streaming.WindowBatches of the training windows, or None
    refine: Callable | None = None  # refine(model) -> the second stage's model (--rollout), or None
    scoring: Callable | None = None  # scoring(model) -> its Predictor (the formulation's)
    # free_run_error(model) -> the validation free run's error (`evaluate.free_run_error`): what
    # keeps the simulation model's weights (`--select free-run`); None for an image
    free_run_error: Callable | None = None

    @property
    def n_train(self) -> int:
        return len(self.y) if self.stream is None else int(self.stream.start.size)

    def model(self, builder, net):
        """The Keras model of a run's `net` (its `runspec` model), made by `builder`."""
        if self.build:
            return self.build(builder, net)
        shapes = self.stream.shapes if self.stream else (self.x.shape[1:], self.y.shape[1:])
        return builder(model_config(net), *shapes)

    def fit_data(self, seed: int, batch_size: int, steps: int | None = None) -> dict:
        """The training part of `model.fit`'s arguments for one run (`callbacks` to add).
        `steps`: epochs of that many batches (`streaming.WindowBatches`, in memory too), not
        one pass each."""
        from whiten import streaming

        if self.stream is None and steps is None:
            return {"x": self.x, "y": self.y, "batch_size": batch_size, "shuffle": True,
                    "callbacks": []}  # fmt: skip
        if self.stream is None:
            x, y = self.x, self.y
            data = streaming.WindowBatches(np.arange(len(y)), lambda rows: (x[rows], y[rows]),
                                           batch_size, seed, steps)  # fmt: skip
        else:
            data = self.stream
            data.batch_size, data.steps = batch_size, steps
        return {"x": data, "shuffle": False, "callbacks": [streaming.EpochOrder(data, seed)]}

    def scored(self, model):
        """The trained model as `evaluate` scores it (its formulation's `Predictor`); an image
        model as it is."""
        return model if self.scoring is None else self.scoring(model)


def model_config(net):
    """The builders' `ModelConfig` of a run's network (`runspec.WindowNet` / `OneStepNet`; the
    autoencoder's takes none)."""
    from whiten.models import ModelConfig

    if not hasattr(net, "dropout"):
        return ModelConfig()
    layers = {"hidden_layers": net.hidden_layers} if net.hidden_layers else {}
    return ModelConfig(dropout=net.dropout, recurrent_dropout=net.recurrent_dropout, l2=net.l2,
                       width=net.width, **layers)  # fmt: skip


def time_series_task(run: RunSpec, system, frames: dict) -> Task:
    """Windows per split, the normalizer (training data only), Keras arrays; the evaluation of
    every split is added by `tasks.make_task`."""
    profile, spec, rel = run.settings, run.window.spec, run.window.relative(system)
    windows, stream = {}, None
    for split, df in frames.items():
        try:
            if split == "train" and streamed(run, df):  # only the start rows
                start, _ = window_starts(df["t"].to_numpy(), system.dt, spec)
                continue
            windows[split] = make_windows(df, system.inputs, system.outputs, system.dt, spec, rel)
        except ValueError as exc:
            raise DataError(f"{split}: {exc}") from None
    if "train" not in windows:
        from whiten import streaming

        y_s, u_s, mask = series_of(frames["train"], system.inputs, system.outputs, rel)
        norm = streaming.fit_normalizer(y_s, u_s, start, spec, mask)
        start = start[:: profile.train_stride][: profile.max_train_windows]
        cut = streaming.window_batch(y_s, u_s, mask, norm, spec)
        batch = run.budget.batch_size if run.budget else FIT_BATCH  # a reference trains none
        stream = streaming.WindowBatches(start, cut, batch)
        x = y = None
    else:
        train = windows["train"]
        u_train = (
            frames["train"][list(system.inputs)].to_numpy(float)
            if system.inputs
            else np.zeros((1, 0))
        )
        norm = Normalizer.fit(train.y_next, u_train)
        x, y = arrays(train, norm, spec)
        x, y = x[:: profile.train_stride], y[:: profile.train_stride]
        if profile.max_train_windows:
            x, y = x[: profile.max_train_windows], y[: profile.max_train_windows]
    xv, yv = arrays(windows["val"], norm, spec)
    if profile.max_eval_windows:
        xv, yv = xv[: profile.max_eval_windows], yv[: profile.max_eval_windows]

    series = {"frames": frames, "system": system, "norm": norm, "windows": windows, "run": run}
    return Task(x, y, xv, yv, list(system.outputs), norm.to_dict(), None, series, stream=stream)


def streamed(run: RunSpec, train) -> bool:
    """Whether the training windows are streamed (`--stream`; auto: a training part of more
    than `STREAM_ABOVE` samples)."""
    stream = run.data.stream
    if stream == "auto":
        return len(train) > STREAM_ABOVE
    return stream == "on"


FIT_BATCH = 4096  # samples cut at a time from a streamed series for a fit over all of them


def training_batches(stream, x, y):
    """The training samples `(x, y)` in batches: the arrays, or cut from the series when they
    are streamed (in their order, not an epoch's)."""
    if stream is None:
        return [(x, y)]
    n, size = stream.start.size, FIT_BATCH
    return (stream.cut(stream.start[i : i + size]) for i in range(0, n, size))


def _normalizer(d: dict) -> Normalizer:
    return Normalizer(**{k: np.asarray(v) for k, v in d.items()})


def window_predictor(run: RunSpec, system, model, normalization: dict) -> WindowPredictor:
    """A window model (or a peer) is scored as it is; its free run: `lf` samples per call."""
    saved = Saved(model, normalization)
    return WindowPredictor(model, _normalizer(normalization), saved)
