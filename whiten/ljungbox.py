"""The Ljung-Box statistic of residuals and their autocorrelation, in `keras.ops`: the math of
the LJB loss (`losses` wraps it in Keras losses).

Everything numeric here uses `keras.ops` only; it is tested on the TensorFlow and JAX backends
(`tests/test_backends.py`), not on PyTorch. The module knows nothing of systems or models.

Shapes follow the project's conventions: time-series residuals are `(batch, n, channels)` with `n`
the look-forward length; image residuals are `(batch, height, width, channels)`. The residual is
`e = y_true - y_pred`.

Two estimators of the lag-k correlation `rho_k`:

- ``"pooled"`` (default; our reading of the paper's eq. 5, "time-averaged correlations"): the lag-k
  products are summed over every sample and every position and normalized by the lag-0 sum, giving
  one `rho_k` per channel for the whole batch. It is *not* demeaned: a systematic bias is a
  correlation the paper wants gone too.
- ``"window"``: the classical statistic of each window on its own: the window is demeaned and
  normalized by its own lag-0 sum, exactly as `statsmodels.tsa.stattools.acf(adjusted=False)`.

The functions:

- `autocorrelation(residuals, lags, estimator)`: `rho_k`, k = 1..lags.
- `ljung_box(residuals, lags, estimator)`: Q = n (n+2) sum_k rho_k^2 / (n-k).
- `sum_autocorr(residuals, lags)`: the paper's "sum AutoCorr" table column.
- `spatial_autocorrelation`, `spatial_ljung_box`: the 2-D analogues for images.
"""

from __future__ import annotations

from keras import ops

ESTIMATORS = ("pooled", "window")


DEFAULT_EPSILON = 1e-8


def _check_lags(lags: int, n: int) -> None:
    if not isinstance(lags, int) or isinstance(lags, bool) or lags < 1:
        raise ValueError(f"lags must be a positive integer, got {lags!r}")
    if lags >= n:
        raise ValueError(f"lags ({lags}) must be smaller than the series length n ({n})")


def check_estimator(estimator: str) -> None:
    if estimator not in ESTIMATORS:
        raise ValueError(f"estimator must be one of {ESTIMATORS}, got {estimator!r}")


def autocorrelation(residuals, lags: int = 5, estimator: str = "pooled", epsilon=DEFAULT_EPSILON):
    """Lag-k autocorrelations of residuals along the time axis (axis 1).

    Formula (pooled, per channel m, sums over batch b and time t):
        rho_k = [sum_{b,t>=k} r_{b,t} r_{b,t-k} / (B n)] / [sum_{b,t} r_{b,t}^2 / (B n) + epsilon]

    Formula (window, per window b and channel m, with e = r - mean_t r):
        rho_k = [sum_{t>=k} e_t e_{t-k} / n] / [sum_t e_t^2 / n + epsilon]

    Both equal `statsmodels.tsa.stattools.acf(e, adjusted=False)[1:]` for one demeaned series
    (B = 1). `epsilon` is relative to the mean-square residual: it keeps zero residuals finite and
    switches the statistic off smoothly when residuals fall below `sqrt(epsilon)`.

    Args:
        residuals: `(batch, n, channels)` tensor.
        lags: largest lag L; must satisfy 1 <= L < n.
        estimator: `"pooled"` or `"window"`.
        epsilon: added to the mean-square denominator.

    Returns:
        `(lags, channels)` for `"pooled"`, `(batch, lags, channels)` for `"window"`.
    """
    check_estimator(estimator)
    r = ops.convert_to_tensor(residuals)
    if len(r.shape) != 3:
        raise ValueError(f"residuals must be (batch, n, channels), got shape {tuple(r.shape)}")
    n = r.shape[1]
    _check_lags(lags, n)
    if estimator == "window":
        r = r - ops.mean(r, axis=1, keepdims=True)
        axes = (1,)
    else:
        axes = (0, 1)
    denom = ops.mean(ops.square(r), axis=axes) + epsilon
    # Shifted-slice sums: exact and deterministic for small n and L. Each lag-k sum is divided by
    # the full count (B n or n), as statsmodels does, not by the overlap count.
    rhos = []
    for k in range(1, lags + 1):
        lagged = ops.sum(r[:, k:, :] * r[:, :-k, :], axis=axes) / n
        if estimator == "pooled":
            lagged = lagged / ops.cast(ops.shape(r)[0], r.dtype)
        rhos.append(lagged / denom)
    return ops.stack(rhos, axis=-2)


def ljung_box(residuals, lags: int = 5, estimator: str = "pooled", epsilon=DEFAULT_EPSILON):
    """Ljung-Box Q statistic of residuals along the time axis (axis 1).

    Formula:
        Q = n (n + 2) sum_{k=1..L} rho_k^2 / (n - k)

    with `rho_k` from `autocorrelation` (the paper's eq. 6 with its eq. 5 correlations) and n the
    length of the time axis (the look-forward length).

    Args:
        residuals: `(batch, n, channels)` tensor, `y_true - y_pred`.
        lags: L, 1 <= L < n (the paper uses 5 with n = 10).
        estimator: `"pooled"` (one Q per channel for the batch) or `"window"` (one per window).
        epsilon: see `autocorrelation`.

    Returns:
        `(channels,)` for `"pooled"`, `(batch, channels)` for `"window"`.

    Raises:
        ValueError: for lags outside 1..n-1, an unknown estimator or a tensor that is not 3-D.
    """
    r = ops.convert_to_tensor(residuals)
    rho = autocorrelation(r, lags, estimator, epsilon)
    n = r.shape[1]
    weights = ops.convert_to_tensor([1.0 / (n - k) for k in range(1, lags + 1)], dtype=rho.dtype)
    weights = ops.reshape(weights, (lags, 1))
    return n * (n + 2) * ops.sum(ops.square(rho) * weights, axis=-2)


def sum_autocorr(residuals, lags: int = 5, epsilon=DEFAULT_EPSILON):
    """The paper's "sum AutoCorr" table column, per channel.

    Formula:
        sum_autocorr = sum_{k=1..L} |rho_k|   (pooled estimator, along the look-forward axis)

    This is our reading of the paper: its tables say only "the sum AutoCorrelation of the residuals
    across output LookForward steps over 5 lags"; whether the sum is signed or absolute is not
    stated. We take absolute values (a signed sum could cancel to zero for correlated residuals)
    and the pooled estimator (the per-window one cannot approach the paper's values near 0.01).

    Args:
        residuals: `(batch, n, channels)`.
        lags: L, 1 <= L < n.

    Returns:
        `(channels,)`.
    """
    return ops.sum(ops.abs(autocorrelation(residuals, lags, "pooled", epsilon)), axis=0)


def _spatial_lags(max_lag: int, height: int, width: int):
    """Half-plane of 2-D lags {dy>0, |dx|<=K} U {dy=0, 1<=dx<=K} that overlap the image."""
    lags = [(0, dx) for dx in range(1, max_lag + 1)]
    lags += [(dy, dx) for dy in range(1, max_lag + 1) for dx in range(-max_lag, max_lag + 1)]
    return [(dy, dx) for dy, dx in lags if dy < height and abs(dx) < width]


def spatial_autocorrelation(
    residuals, max_lag: int = 2, estimator: str = "pooled", epsilon=DEFAULT_EPSILON
):
    """2-D autocorrelations of image residuals over a half-plane of lags.

    Formula (per channel; for `"window"` each image is demeaned first and sums run over one image,
    for `"pooled"` sums also run over the batch and nothing is demeaned):
        c(dy, dx) = sum_{i,j} e(i, j) e(i + dy, j + dx) / (H W)     (overlapping pixels only)
        rho(h) = c(h) / (c(0) + epsilon)
    for h in {dy > 0, |dx| <= K} U {dy = 0, 1 <= dx <= K} (2K(K+1) lags; c(h) = c(-h)).

    Args:
        residuals: `(batch, H, W, channels)`.
        max_lag: K >= 1. Lags that do not overlap the image (dy >= H or |dx| >= W) are dropped.
        estimator: `"pooled"` or `"window"`.
        epsilon: added to the mean-square denominator.

    Returns:
        `(rho, lags)`: rho is `(n_lags, channels)` (pooled) or `(batch, n_lags, channels)`
        (window); lags is the list of `(dy, dx)` in the same order.
    """
    check_estimator(estimator)
    r = ops.convert_to_tensor(residuals)
    if len(r.shape) != 4:
        raise ValueError(f"residuals must be (batch, H, W, channels), got shape {tuple(r.shape)}")
    if not isinstance(max_lag, int) or max_lag < 1:
        raise ValueError(f"max_lag must be a positive integer, got {max_lag!r}")
    height, width = r.shape[1], r.shape[2]
    lags = _spatial_lags(max_lag, height, width)
    if not lags:
        raise ValueError(f"no 2-D lag up to {max_lag} fits a {height}x{width} image")
    if estimator == "window":
        r = r - ops.mean(r, axis=(1, 2), keepdims=True)
        axes = (1, 2)
    else:
        axes = (0, 1, 2)
    denom = ops.mean(ops.square(r), axis=axes) + epsilon
    # All lags at once from the power spectrum (Wiener-Khinchin): zero-pad each image by the
    # largest lag so that the circular correlation does not wrap, then c = ifft2(|fft2(e)|^2).
    # The pooled estimator sums the spectra over the batch before the one inverse transform.
    # Exact up to rounding (float32: ~1e-4 relative on Q) and ~7x cheaper than one shifted
    # product per lag once gradients are counted (benchmarks/bench_ljb_term.py).
    pad_y = max(dy for dy, _ in lags)
    pad_x = max(abs(dx) for _, dx in lags)
    x = ops.pad(ops.transpose(r, (0, 3, 1, 2)), [[0, 0], [0, 0], [0, pad_y], [0, pad_x]])
    re, im = ops.fft2((x, ops.zeros_like(x)))
    power = re * re + im * im
    count = height * width
    if estimator == "pooled":
        power = ops.sum(power, axis=0)
        count = count * ops.cast(ops.shape(r)[0], r.dtype)
    cov, _ = ops.ifft2((power, ops.zeros_like(power)))  # (..., channels, H + pad_y, W + pad_x)
    padded_width = width + pad_x
    rho = ops.stack([cov[..., dy, dx % padded_width] for dy, dx in lags], axis=-2)
    return rho / count / ops.expand_dims(denom, -2), lags


def spatial_ljung_box(
    residuals, max_lag: int = 2, estimator: str = "pooled", epsilon=DEFAULT_EPSILON
):
    """2-D Ljung-Box statistic of image residuals.

    Formula:
        Q_2D = N (N + 2) sum_h rho(h)^2 / N_h,   N = H W,   N_h = (H - |dy|) (W - |dx|)

    with `rho(h)` from `spatial_autocorrelation`. For a 1 x n image it is the 1-D Ljung-Box
    statistic with L = K; under white noise it is close to chi-square with 2K(K+1) degrees of
    freedom.

    Returns:
        `(channels,)` for `"pooled"`, `(batch, channels)` for `"window"`.
    """
    rho, lags = spatial_autocorrelation(residuals, max_lag, estimator, epsilon)
    r = ops.convert_to_tensor(residuals)
    height, width = r.shape[1], r.shape[2]
    count = height * width
    inv = [1.0 / ((height - abs(dy)) * (width - abs(dx))) for dy, dx in lags]
    weights = ops.reshape(ops.convert_to_tensor(inv, dtype=rho.dtype), (len(lags), 1))
    return count * (count + 2) * ops.sum(ops.square(rho) * weights, axis=-2)
