"""What keeps the simulation model's weights: its free run over the validation part.

deepSI's protocol (docs/training.md): the model is simulated freely over the whole
validation part after every `check_every` gradient steps (one epoch of `core.fit_stage`), and
that error, not the T-step loss, decides the weights kept and when training stops. The T-step
validation loss re-encodes every window from the true past, so it does not see a model that
drifts over a record.
"""

from __future__ import annotations

import keras


class FreeRunCheck(keras.callbacks.Callback):
    """Log `val_free_run` = `error(model)` after each epoch, for the callbacks after it
    (ReduceLROnPlateau and EarlyStopping monitor it; `RunCheckpoint` records it).

    `error`: `Task.free_run_error`, the evaluation's free run over the validation part (mean
    RRSE over the outputs; inf, the worst, where it diverges). Place it before the callbacks
    that read it: Keras hands every callback the same logs."""

    def __init__(self, error):
        super().__init__()
        self.error = error

    def on_epoch_end(self, epoch, logs=None):
        if logs is not None:
            logs["val_free_run"] = self.error(self.model)


class RelativePlateau(keras.callbacks.ReduceLROnPlateau):
    """ReduceLROnPlateau with a relative threshold: an epoch's `monitor` value (positive)
    improves on the best when `value < best * (1 - threshold)`; after `patience` epochs
    without an improvement the rate is halved (`factor`), never below `min_lr`.

    Keras' own `min_delta` is absolute: on a log whose normalized loss is about 1e-3, its
    default 1e-4 counts a model still improving by a few percent a check as stalled."""

    def __init__(self, monitor: str, threshold: float, **kwargs):
        super().__init__(monitor, mode="min", **kwargs)
        self.threshold = threshold

    def _is_improvement(self, value, best):
        return best is None or bool(value < best * (1.0 - self.threshold))


def plateau(budget, lr: float) -> keras.callbacks.ReduceLROnPlateau:
    """The run's plateau halving, as its budget states it (`runspec.Budget`: `lr_monitor`,
    `lr_patience`, `lr_threshold`, absolute or `lr_relative`, and `lr_floor` times `lr`). The
    simulation model kept on its free run halves on its *training* loss with a relative
    threshold and a floor (`plan.budget_of`); any other run on its validation loss, Keras'
    absolute threshold, no floor."""
    b = budget
    common = dict(factor=0.5, patience=b.lr_patience, min_lr=lr * b.lr_floor)
    if b.lr_relative:
        return RelativePlateau(b.lr_monitor, b.lr_threshold, **common)
    return keras.callbacks.ReduceLROnPlateau(b.lr_monitor, mode="min", min_delta=b.lr_threshold,
                                             **common)  # fmt: skip
