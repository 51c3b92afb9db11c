"""The Ljung-Box (LJB) whitening loss of Ramakrishnan, Jackson & Evans, in `keras.ops`.

It uses `keras.ops` only (tested on the TensorFlow and JAX backends) and knows nothing of
systems or models. The statistic, its shapes and its two estimators of `rho_k` ("pooled", the
paper's eq. 5 as we read it, and "window", statsmodels' per-window ACF) are `whiten.ljungbox`.

The public functions:

- the statistic (`ljungbox`, re-exported here): `autocorrelation`, `ljung_box`, `sum_autocorr`,
  `spatial_autocorrelation`, `spatial_ljung_box`.
- `LjungBoxLoss`, `SpatialLjungBoxLoss`: MSE + weight * mean over channels of Q, serializable.
- `get_loss(name, ...)` and `LOSSES`: the one place a CLI string becomes a loss.
"""

from __future__ import annotations

import keras
from keras import ops

from whiten.ljungbox import (
    DEFAULT_EPSILON,
    ESTIMATORS,
    autocorrelation,
    check_estimator,
    ljung_box,
    spatial_autocorrelation,
    spatial_ljung_box,
    sum_autocorr,
)

__all__ = [
    "autocorrelation", "ljung_box", "sum_autocorr", "spatial_autocorrelation", "spatial_ljung_box",
    "LjungBoxLoss", "SpatialLjungBoxLoss", "get_loss", "LOSSES", "ESTIMATORS", "FORMS",
]  # fmt: skip
FORMS = ("paper", "scaled")


def _per_sample_mse(y_true, y_pred):
    err = ops.square(y_true - y_pred)
    return ops.mean(ops.reshape(err, (ops.shape(err)[0], -1)), axis=-1)

def _combine(mse, q, weight: float, form: str):
    """Per-sample loss from the per-sample MSE `(batch,)` and Q (`(channels,)` or `(batch, C)`)."""
    q = ops.mean(q, axis=-1)  # mean over channels: scalar (pooled) or (batch,) (window)
    if form == "paper":
        return mse + weight * q
    return mse * (1.0 + weight * q)

def _check_form(form: str, weight: float) -> None:
    if form not in FORMS:
        raise ValueError(f"form must be one of {FORMS}, got {form!r}")
    if weight < 0:
        raise ValueError(f"ljb_weight must be >= 0, got {weight}")

class _MSEPlusStatistic(keras.losses.Loss):
    """What both LJB losses share: the weight, the form, the estimator and the MSE combination.

    A subclass names its statistic of the residuals in `statistic` and adds its lag argument.
    """

    def __init__(self, ljb_weight, estimator, form, epsilon, reduction, name, dtype):
        super().__init__(name=name, reduction=reduction, dtype=dtype)
        check_estimator(estimator)
        _check_form(form, ljb_weight)
        self.ljb_weight = float(ljb_weight)
        self.estimator = estimator
        self.form = form
        self.epsilon = float(epsilon)

    def statistic(self, residuals):
        raise NotImplementedError

    def call(self, y_true, y_pred):
        q = self.statistic(y_true - y_pred)
        return _combine(_per_sample_mse(y_true, y_pred), q, self.ljb_weight, self.form)

    def get_config(self):
        return {
            "name": self.name,
            "reduction": self.reduction,
            "ljb_weight": self.ljb_weight,
            "estimator": self.estimator,
            "form": self.form,
            "epsilon": self.epsilon,
        }


@keras.saving.register_keras_serializable(package="whiten")

class LjungBoxLoss(_MSEPlusStatistic):
    """MSE plus the Ljung-Box statistic of the residuals along the look-forward axis.

    Formula (form="paper", the paper's objective):
        loss_b = mean_{t,m} e_{b,t,m}^2 + ljb_weight * mean_m Q_m
    Formula (form="scaled", our variant: the LJB term weighted by the MSE, so its gradient does
    not grow as 1/||e|| when residuals shrink):
        loss_b = mean_{t,m} e_{b,t,m}^2 * (1 + ljb_weight * mean_m Q_m)

    Q is `ljung_box(y_true - y_pred, lags, estimator)`. With the pooled estimator Q is one number
    per batch; it is added to every sample so that Keras' "sum_over_batch_size" reduction returns
    MSE + weight * Q.

    Args:
        ljb_weight: lambda >= 0.
        lags: L < look-forward length.
        estimator: `"pooled"` or `"window"`.
        form: `"paper"` or `"scaled"`.
        epsilon: see `autocorrelation`.
    """

    def __init__(
        self,
        ljb_weight: float = 1.0,
        lags: int = 5,
        estimator: str = "pooled",
        form: str = "paper",
        epsilon: float = DEFAULT_EPSILON,
        reduction="sum_over_batch_size",
        name="ljung_box_loss",
        dtype=None,
    ):
        super().__init__(ljb_weight, estimator, form, epsilon, reduction, name, dtype)
        self.lags = int(lags)

    def statistic(self, residuals):
        return ljung_box(residuals, self.lags, self.estimator, self.epsilon)

    def get_config(self):
        return {**super().get_config(), "lags": self.lags}


@keras.saving.register_keras_serializable(package="whiten")

class SpatialLjungBoxLoss(_MSEPlusStatistic):
    """MSE plus the 2-D Ljung-Box statistic of image residuals.

    Formula (form="paper"):
        loss_b = mean_{i,j,c} e_{b,i,j,c}^2 + ljb_weight * mean_c Q2D_c
    Formula (form="scaled"):
        loss_b = mean_{i,j,c} e_{b,i,j,c}^2 * (1 + ljb_weight * mean_c Q2D_c)

    with `Q2D = spatial_ljung_box(y_true - y_pred, max_lag, estimator)`; the other arguments are
    those of `LjungBoxLoss`.
    """

    def __init__(
        self,
        ljb_weight: float = 1.0,
        max_lag: int = 2,
        estimator: str = "pooled",
        form: str = "paper",
        epsilon: float = DEFAULT_EPSILON,
        reduction="sum_over_batch_size",
        name="spatial_ljung_box_loss",
        dtype=None,
    ):
        super().__init__(ljb_weight, estimator, form, epsilon, reduction, name, dtype)
        self.max_lag = int(max_lag)

    def statistic(self, residuals):
        return spatial_ljung_box(residuals, self.max_lag, self.estimator, self.epsilon)

    def get_config(self):
        return {**super().get_config(), "max_lag": self.max_lag}


# The one place a CLI string becomes a loss. "mse+ljb" is the paper's objective; "mse+ljb-scaled"
# is our MSE-weighted variant (see LjungBoxLoss). Image losses use the 2-D statistic.

LOSSES = ("mse", "mse+ljb", "mse+ljb-scaled")

def get_loss(
    name: str,
    ljb_weight: float = 1.0,
    lags: int = 5,
    estimator: str = "pooled",
    spatial: bool = False,
):
    """Build the loss named on the command line.

    Args:
        name: one of `LOSSES`.
        ljb_weight: lambda for the LJB term (ignored for "mse").
        lags: L for 1-D losses, K (largest 2-D lag) for spatial ones.
        estimator: `"pooled"` or `"window"`.
        spatial: build the 2-D (image) version.

    Raises:
        ValueError: for an unknown name or bad parameters.
    """
    if name not in LOSSES:
        raise ValueError(f"unknown loss {name!r}; choose one of {', '.join(LOSSES)}")
    if name == "mse":
        return keras.losses.MeanSquaredError()
    form = "scaled" if name.endswith("-scaled") else "paper"
    if spatial:
        return SpatialLjungBoxLoss(ljb_weight, lags, estimator, form)
    return LjungBoxLoss(ljb_weight, lags, estimator, form)


if __name__ == "__main__":  # a short demo: white noise vs an AR(1) residual
    import numpy as np

    rng = np.random.default_rng(0)
    white = rng.standard_normal((512, 10, 1)).astype("float32")
    ar = np.zeros_like(white)
    for t in range(10):
        ar[:, t] = (0.8 * ar[:, t - 1] if t else 0) + white[:, t]
    for label, e in (("white noise", white), ("AR(1), phi=0.8", ar)):
        q = float(ljung_box(e)[0])
        s = float(sum_autocorr(e)[0])
        print(f"{label:16s} pooled Q = {q:8.3f}   sum|rho_1..5| = {s:.3f}")
