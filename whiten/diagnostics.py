"""Residual-whiteness diagnostics for evaluation (NumPy, statsmodels, SciPy; not for training).

What a controls researcher checks after fitting a model (MATLAB `resid`, statsmodels): the residual
autocorrelation with a confidence band, the cross-correlation of residuals with the input, and the
Ljung-Box Q with its p-value. Plus `plot_acf`, which draws the ACF of several models side by side.
"""

from __future__ import annotations

import numpy as np
from scipy import stats
from statsmodels.stats.diagnostic import acorr_ljungbox
from statsmodels.tsa.stattools import acf as _sm_acf
from statsmodels.tsa.stattools import ccf as _sm_ccf

from whiten.data_gen.io import save_figure


def acf(e, nlags: int = 20, band: str = "white", alpha: float = 0.05):
    """Sample autocorrelation of a 1-D residual series with a confidence band.

    Formula:
        rho_k = sum_{t>=k} (e_t - mean)(e_{t-k} - mean) / sum_t (e_t - mean)^2   (statsmodels)
        band "white":    +- z_{1-alpha/2} / sqrt(N)
        band "bartlett": +- z_{1-alpha/2} sqrt((1 + 2 sum_{j<k} rho_j^2) / N)

    Args:
        e: residual series, shape `(N,)`.
        nlags: largest lag.
        band: "white" (white-noise null) or "bartlett" (MA(k-1) null, grows with k).
        alpha: two-sided level.

    Returns:
        `(rho, band)`: rho is `(nlags + 1,)` with rho[0] = 1; band is `(nlags + 1,)` half-widths.
    """
    e = np.asarray(e, dtype=float).ravel()
    n = e.size
    if n < nlags + 2:
        raise ValueError(f"series of length {n} is too short for {nlags} lags")
    rho = _sm_acf(e, nlags=nlags, adjusted=False, fft=n > 2000)
    z = stats.norm.ppf(1 - alpha / 2)
    if band == "white":
        width = np.full(nlags + 1, z / np.sqrt(n))
    elif band == "bartlett":
        cum = np.concatenate([[0.0, 0.0], np.cumsum(rho[1:] ** 2)])[: nlags + 1]  # sum_{j<k}
        width = z * np.sqrt((1 + 2 * cum) / n)
    else:
        raise ValueError(f"band must be 'white' or 'bartlett', got {band!r}")
    width[0] = 0.0
    return rho, width


def ccf(e, u, nlags: int = 20, alpha: float = 0.05):
    """Cross-correlation of residuals with the input, lags 0..nlags (u leading e).

    Formula:
        r_eu(k) = corr(e_{t+k}, u_t),  band +- z_{1-alpha/2} / sqrt(N)

    A model that has captured the input-output dynamics leaves residuals uncorrelated with past
    inputs (MATLAB judges output-error models mainly on this).

    Returns:
        `(r, band)`, both `(nlags + 1,)`.
    """
    e = np.asarray(e, dtype=float).ravel()
    u = np.asarray(u, dtype=float).ravel()
    if e.shape != u.shape:
        raise ValueError(f"e and u must have the same length, got {e.size} and {u.size}")
    if np.std(u) == 0 or np.std(e) == 0:
        return np.zeros(nlags + 1), np.full(nlags + 1, np.nan)
    r = _sm_ccf(e, u, adjusted=False, fft=True)[: nlags + 1]
    z = stats.norm.ppf(1 - alpha / 2)
    return r, np.full(nlags + 1, z / np.sqrt(e.size))


PREWHITEN_MAX_ORDER = 20  # AR orders tried for the input's prewhitening filter (AIC picks one)


def prewhitening_filter(u, max_order: int = PREWHITEN_MAX_ORDER) -> np.ndarray:
    """An AR model of a (training) input, order by AIC, least squares (statsmodels `AutoReg`):
    the filter that turns the input into its innovations.

    Formula:
        u_t - m = sum_{i=1..p} a_i (u_{t-i} - m) + w_t;   returns `[m, a_1, ..., a_p]`
    The order p in 0..maxlag minimizes the AIC of the fits on the same samples (the first
    maxlag held back), as statsmodels' `ar_select_order` chooses it, one `AutoReg` per order:
    `ar_select_order` itself needs ~10 GB and 40 s for 25,000 samples and 20 lags.
    """
    from statsmodels.tsa.ar_model import AutoReg

    u = np.asarray(u, dtype=float).ravel()
    m = float(u.mean())
    if np.std(u) == 0:
        return np.array([m])
    maxlag = min(max_order, u.size // 10)
    aic = [AutoReg(u - m, lags=p, trend="n", hold_back=maxlag).fit().aic
           for p in range(maxlag + 1)]  # fmt: skip
    order = int(np.argmin(aic))
    if order == 0:
        return np.array([m])
    a = AutoReg(u - m, lags=order, trend="n").fit().params
    return np.concatenate([[m], np.asarray(a, dtype=float)])


def prewhiten(x, coef) -> np.ndarray:
    """Apply a `prewhitening_filter` to a series: `w_t = (x_t - m) - sum_i a_i (x_{t-i} - m)`,
    t = p..N-1 (the first p samples have no full past and are dropped)."""
    x = np.asarray(x, dtype=float).ravel() - coef[0]
    a = np.asarray(coef[1:])
    p = a.size
    out = x[p:].copy()
    for i in range(1, p + 1):
        out -= a[i - 1] * x[p - i : x.size - i]
    return out


def prewhitened_ccf(e, u, coef, nlags: int = 20, alpha: float = 0.05):
    """`ccf` of residuals and input after both went through the input's prewhitening filter
    (Ljung's book, MATLAB `resid`): with a coloured input the raw cross-correlations are
    correlated with one another and N sum r^2 is not chi-square; after the filter the input is
    white and the test exact under independence. Returns `(r, band)` as `ccf`."""
    return ccf(prewhiten(e, coef), prewhiten(u, coef), nlags, alpha)


def ccf_per_output(onestep: dict) -> list:
    """The cross-correlations of a metrics.json `onestep` record, `[output][input] -> r(0..M)`
    (`ccf_inputs` with several inputs, else `ccf_u`, the only input's; [] without inputs)."""
    return onestep.get("ccf_inputs") or [[r] for r in onestep.get("ccf_u", [])]


def ljung_box_test(e, lags: int = 5):
    """Ljung-Box Q of a 1-D series and its p-value (statsmodels `acorr_ljungbox`).

    Formula:
        Q = N (N + 2) sum_{k=1..L} rho_k^2 / (N - k),   p = P(chi2_L > Q)

    Returns:
        `(Q, p)` as floats.
    """
    e = np.asarray(e, dtype=float).ravel()
    out = acorr_ljungbox(e, lags=[lags])
    return float(out["lb_stat"].iloc[0]), float(out["lb_pvalue"].iloc[0])


def pooled_acf(residuals, nlags: int):
    """Pooled lag-k correlation across windows (NumPy twin of `losses.autocorrelation`).

    Formula:
        rho_k = sum_{b,t>=k} r_{b,t} r_{b,t-k} / sum_{b,t} r_{b,t}^2

    Args:
        residuals: `(batch, n, channels)`.

    Returns:
        `(nlags + 1, channels)` with rho_0 = 1.
    """
    r = np.asarray(residuals, dtype=float)
    den = np.sum(r**2, axis=(0, 1))
    den = np.where(den > 0, den, np.inf)
    out = [np.ones(r.shape[2])]
    for k in range(1, nlags + 1):
        out.append(np.sum(r[:, k:] * r[:, :-k], axis=(0, 1)) / den)
    return np.stack(out)


def plot_acf(
    series: dict,
    path,
    title: str = "",
    nlags: int | None = None,
    lag0: bool = False,
    ylabel: str = "ACF",
):
    """Draw residual ACFs of several models side by side, one panel per model, and save a PNG.

    Args:
        series: `{label: (rho, band)}`; rho and band are `(nlags + 1,)` arrays (lag 0 is drawn
            but the y-axis is scaled to the other lags, as the paper's figures suppress lag 0).
        path: where the PNG goes (parent folders are made; written atomically).
        title: figure title.
        nlags: draw lags 0..nlags only.
        lag0: draw lag 0 too (a cross-correlation, where lag 0 is not 1 by definition).
        ylabel: the y-axis label ("CCF" for a cross-correlation).
    """
    import matplotlib

    matplotlib.use("Agg")
    fig = acf_figure(series, title, nlags, lag0, ylabel)
    return save_figure(fig, path, dpi=110)


def acf_figure(series: dict, title="", nlags=None, lag0=False, ylabel="ACF"):
    """The matplotlib figure `plot_acf` saves (same arguments, no path)."""
    import matplotlib.pyplot as plt

    labels = list(series)
    fig, axes = plt.subplots(
        len(labels), 1, figsize=(7, 2.2 * len(labels)), sharex=True, squeeze=False
    )
    ymax = 0.0
    for ax, label in zip(axes[:, 0], labels, strict=True):
        rho, width = (np.asarray(a, dtype=float) for a in series[label])
        if nlags is not None:
            rho, width = rho[: nlags + 1], width[: nlags + 1]
        ymax = max(ymax, draw_acf(ax, rho, width, label, lag0, ylabel))
    for ax in axes[:, 0]:
        ax.set_ylim(-1.15 * ymax - 1e-3, 1.15 * ymax + 1e-3)
    axes[0, 0].legend(loc="upper right", fontsize=8)
    axes[-1, 0].set_xlabel("lag (samples)" + ("" if lag0 else "; lag 0 suppressed"))
    if title:
        fig.suptitle(title, fontsize=10)
    return fig


def draw_acf(ax, rho, width, label, lag0=False, ylabel="ACF", color="C0", band=True,
             name=None) -> float:  # fmt: skip
    """One panel: the correlations `rho` at lags 0.. as stems (legend `name`), the band
    `±width` shaded (unless `band` is False: a second series on the panel); returns the
    panel's largest value (to share one y-scale)."""
    rho, width = np.asarray(rho, dtype=float), np.asarray(width, dtype=float)
    lags = np.arange(rho.size)
    first = 0 if lag0 else 1
    ax.vlines(lags[first:], 0, rho[first:], color=color, lw=2)
    ax.plot(lags[first:], rho[first:], "o", color=color, ms=3, label=name)
    if band:
        ax.fill_between(lags, -width, width, color="C1", alpha=0.25, step="mid",
                        label="95% band")  # fmt: skip
    ax.axhline(0, color="k", lw=0.6)
    ax.set_ylabel(ylabel)
    ax.set_title(label, fontsize=9, loc="left")
    finite = np.abs(rho[first:])[np.isfinite(rho[first:])]
    return max(float(finite.max()) if finite.size else 0.0, float(np.nanmax(width)))
