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
