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


PLATEAU_THRESHOLD = 0.01  # a check improves on the best training loss when 1% below it
PLATEAU_FLOOR = 1 / 16  # the rate is halved at most four times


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
    """The run's plateau halving. The simulation model kept on its free run (`select`
    "free_run") halves the rate when its *training* loss has not fallen by
    `PLATEAU_THRESHOLD` (relative) for `lr_patience` checks, down to `PLATEAU_FLOOR` times
    `lr`: the free-run check is too noisy to time a halving, the training loss says when the
    rate is too high to go on descending. Any other run halves on its validation loss, Keras'
    absolute threshold, no floor."""
    if budget.select == "free_run":
        return RelativePlateau("loss", PLATEAU_THRESHOLD, factor=0.5, patience=budget.lr_patience,
                               min_lr=lr * PLATEAU_FLOOR)  # fmt: skip
    return keras.callbacks.ReduceLROnPlateau(budget.monitor, factor=0.5,
                                             patience=budget.lr_patience, mode="min")  # fmt: skip
