"""Residual diagnostics: bands, Ljung-Box p-values, input cross-correlation, the ACF plot."""

import numpy as np
import pytest
from scipy import stats
from statsmodels.tsa.stattools import acf as sm_acf

from whiten import diagnostics, losses


def ar1(n, phi, rng):
    e = rng.standard_normal(n)
    x = np.zeros(n)
    for t in range(1, n):
        x[t] = phi * x[t - 1] + e[t]
    return x


def test_acf_matches_statsmodels_and_bands_have_the_textbook_width():
    rng = np.random.default_rng(0)
    x = ar1(4000, 0.5, rng)
    rho, white = diagnostics.acf(x, 10)
    np.testing.assert_allclose(rho, sm_acf(x, nlags=10, fft=False), atol=1e-10)
    np.testing.assert_allclose(white[1:], 1.959964 / np.sqrt(4000), rtol=1e-6)
    _, bart = diagnostics.acf(x, 10, band="bartlett")
    assert (
        bart[1] == pytest.approx(white[1]) and np.all(np.diff(bart[1:]) >= 0) and bart[5] > white[5]
    )


def test_ljung_box_p_value_separates_white_from_correlated():
    rng = np.random.default_rng(1)
    q_w, p_w = diagnostics.ljung_box_test(rng.standard_normal(3000), 5)
    q_a, p_a = diagnostics.ljung_box_test(ar1(3000, 0.3, rng), 5)
    assert p_w > 0.01 and p_a < 1e-10 and q_a > q_w
    assert stats.chi2.sf(q_a, 5) == pytest.approx(p_a, rel=1e-12)  # p = P(chi2_5 > Q)


def test_ccf_finds_the_lag_at_which_the_input_drives_the_residual():
    rng = np.random.default_rng(2)
    u = rng.standard_normal(5000)
    e = np.roll(u, 3) + 0.5 * rng.standard_normal(5000)
    r, band = diagnostics.ccf(e, u, 10)
    assert np.argmax(np.abs(r)) == 3 and abs(r[3]) > 10 * band[3]


def test_pooled_acf_is_the_numpy_twin_of_the_loss_estimator():
    rng = np.random.default_rng(3)
    r = rng.standard_normal((20, 10, 2))
    ref = np.asarray(losses.autocorrelation(r, 9, "pooled", epsilon=0.0))
    np.testing.assert_allclose(diagnostics.pooled_acf(r, 9)[1:], ref, rtol=1e-6)


def test_plot_acf_writes_a_png(tmp_path):
    rng = np.random.default_rng(4)
    series = {
        name: diagnostics.acf(x, 20)
        for name, x in (("white", rng.standard_normal(500)), ("AR(1)", ar1(500, 0.8, rng)))
    }
    path = diagnostics.plot_acf(series, tmp_path / "sub" / "acf.png", title="test")
    assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert not list(tmp_path.rglob("*.tmp.png"))


# ---- the input-independence test, prewhitened ---------------------------------------------------


def _ccf_p(r, n):
    return float(stats.chi2.sf(n * np.sum(np.square(r)), len(r)))


def test_prewhitening_recovers_the_input_filter():
    rng = np.random.default_rng(0)
    u = 3.0 + ar1(5000, 0.9, rng)
    coef = diagnostics.prewhitening_filter(u)
    assert coef[0] == pytest.approx(3.0, abs=0.3)
    assert coef[1] == pytest.approx(0.9, abs=0.02) and np.all(np.abs(coef[2:]) < 0.05)
    w = diagnostics.prewhiten(u, coef)
    assert abs(diagnostics.acf(w, 5)[0][1]) < 0.03  # the innovations are white


@pytest.mark.parametrize("kind", ["white", "ar2", "ar1", "steps"])
def test_the_prewhitening_order_is_the_one_statsmodels_ar_select_order_picks(kind):
    """The same AIC order as `ar_select_order` (one `AutoReg` per order on the same held-back
    samples), for white, AR and 0/5 V step inputs (the DC generator's kind)."""
    from statsmodels.tsa.ar_model import ar_select_order

    rng = np.random.default_rng(7)
    n = 1500
    u = {
        "white": rng.standard_normal(n),
        "ar2": np.convolve(rng.standard_normal(n + 50), [1.0, 0.6, 0.3])[50 : n + 50],
        "ar1": ar1(n, 0.7, rng),
        "steps": np.repeat(rng.choice([0.0, 5.0], n // 9 + 1), 9)[:n],
    }[kind]
    coef = diagnostics.prewhitening_filter(u)
    x = u - u.mean()
    expected = max(ar_select_order(x, maxlag=20, ic="aic", trend="n").ar_lags or [0])
    assert coef.size - 1 == expected


def test_the_prewhitened_ccf_test_is_exact_for_a_coloured_input():
    """Coloured input, errors coloured but independent of it: the raw test rejects, the
    prewhitened one does not; an input leak is caught either way."""
    rng = np.random.default_rng(1)
    n, lags = 4000, 40
    u = ar1(n, 0.95, rng)
    e = ar1(n, 0.9, np.random.default_rng(2))  # independent of u
    coef = diagnostics.prewhitening_filter(u)
    raw = _ccf_p(diagnostics.ccf(e, u, lags)[0], n)
    white = _ccf_p(diagnostics.prewhitened_ccf(e, u, coef, lags)[0], n - coef.size + 1)
    assert raw < 0.01 < 0.05 < white
    leak = np.random.default_rng(3).standard_normal(n)
    leak[2:] += 0.3 * u[:-2]  # u(t-2) left in the errors
    assert _ccf_p(diagnostics.prewhitened_ccf(leak, u, coef, lags)[0], n) < 1e-6
