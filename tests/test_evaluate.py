"""evaluate.py against numbers worked out by hand: an integrator y(k+1) = y(k) + u(k)
and a model that knows the physics but adds a bias b to every prediction."""

import numpy as np
import pandas as pd
import pytest

from whiten import evaluate
from whiten.data_gen.windows import (
    Normalizer,
    Segment,
    WindowPredictor,
    WindowSpec,
    make_windows,
)

LB, LF, B = 2, 3, 0.5
SPEC = WindowSpec(LB, LF, True)
NORM = Normalizer(np.array([10.0]), np.array([2.0]), np.array([0.0]), np.array([1.0]))


class BiasedPhysics:
    """Predicts y_t + cumsum(u) + B from the (normalized) window: physical units inside."""

    def predict(self, x, batch_size=None, verbose=0):
        return self(x)

    def __call__(self, x, training=False):
        x = np.asarray(x, dtype=float)
        y_t = x[:, LB - 1, 0] * NORM.y_std[0] + NORM.y_mean[0]  # de-normalized
        u = x[:, LB:, 1] * NORM.u_std[0] + NORM.u_mean[0]  # u_t .. u_{t+lf-1}
        pred = y_t[:, None] + np.cumsum(u, axis=1) + B
        return ((pred - NORM.y_mean[0]) / NORM.y_std[0])[:, :, None].astype(np.float32)


@pytest.fixture
def case():
    rng = np.random.default_rng(0)
    u = np.round(rng.uniform(-1, 1, 30), 3)
    y = 10.0 + np.concatenate([[0.0], np.cumsum(u[:-1])])
    df = pd.DataFrame({"t": np.arange(30.0), "u": u, "y": y})
    w = make_windows(df, ("u",), ("y",), 1.0, SPEC)
    scoring = evaluate.Scoring(SPEC, ("u",), ("y",), (), lags=2, free_run_steps=9)
    model = WindowPredictor(BiasedPhysics(), NORM)
    metrics = evaluate.evaluate_split(model, evaluate.Split(w, df), scoring)
    return df, w, metrics


def test_per_step_rmse_in_physical_units(case):
    _, w, m = case
    assert m["n_windows"] == 30 - LB - LF + 1
    np.testing.assert_allclose(m["rmse_per_step"], [[B]] * LF, rtol=1e-6)  # 0.5 physical,
    np.testing.assert_allclose(m["rmse"], [B], rtol=1e-6)
    np.testing.assert_allclose(m["rmse_norm"], [B / 2.0], rtol=1e-5)  # 0.25 normalized
    np.testing.assert_allclose(m["err_std"], [0.0], atol=1e-6)  # a constant error


def test_rrse_by_hand(case):
    _, w, m = case
    first = w.y_next[:, 0, 0]
    expected = np.sqrt(len(first) * B**2 / np.sum((first - first.mean()) ** 2))
    np.testing.assert_allclose(m["rrse_1step"], [expected], rtol=1e-6)
    last = w.y_next[:, -1, 0]
    expected = np.sqrt(len(last) * B**2 / np.sum((last - last.mean()) ** 2))
    np.testing.assert_allclose(m["rrse_lf"], [expected], rtol=1e-6)


def test_sum_autocorr_of_a_constant_error_by_hand(case):
    """e = -B at every step: pooled rho_1 = 2 B^2 / 3 B^2, rho_2 = B^2 / 3 B^2 (lags 1-2)."""
    _, _, m = case
    np.testing.assert_allclose(m["sum_autocorr"], [2 / 3 + 1 / 3], rtol=1e-6)
    np.testing.assert_allclose(np.array(m["acf_lookforward"])[:, 0], [1, 2 / 3, 1 / 3], rtol=1e-6)


def test_free_run_segment_and_its_error_by_hand(case):
    """Three calls of lf = 3 steps; each starts from the last (biased) prediction, so the bias
    adds up: errors B, B, B, 2B, 2B, 2B, 3B, 3B, 3B."""
    df, _, m = case
    fr = m["free_run"]
    assert fr["steps"] == 9 and fr["finite"]
    np.testing.assert_allclose(fr["rmse"], [B * np.sqrt((3 + 12 + 27) / 9)], rtol=1e-5)
    segment = evaluate.free_run_segment(df, SPEC, ("u",), ("y",), (), 9)
    first, y, u, _, steps = segment
    assert first == 0 and y.shape == (LB + 9, 1) and u.shape == (LB + 9, 1) and steps == 9
    assert evaluate.free_run_segment(df, SPEC, ("u",), ("y",), (), 100)[4] == 30 - LB
    assert evaluate.free_run_segment(df.iloc[: LB + LF - 1], SPEC, ("u",), ("y",), (), 9) is None


def test_a_free_run_calls_the_compiled_model_and_agrees_with_the_eager_one():
    import keras

    from whiten.data_gen.windows import free_run, free_run_predictor
    from whiten.models import MODELS, ModelConfig

    keras.utils.set_random_seed(0)
    model = MODELS["rnn"](ModelConfig(), (20, 3), (10, 1))
    assert free_run_predictor(model) == model.predict_on_batch
    calls = []
    plain = free_run_predictor(lambda x, training: calls.append(training) or x[:, :10, :1])
    assert plain(np.zeros((1, 20, 3))).shape == (1, 10, 1) and calls == [False]
    rng = np.random.default_rng(0)
    norm = Normalizer(np.zeros(1), np.ones(1), np.zeros(1), np.ones(1))
    y0, u = rng.standard_normal((10, 1)), rng.standard_normal((110, 1))
    spec, mask = WindowSpec(10, 10), np.array([False])
    a = free_run(lambda x: model(x, training=False), y0, u, norm, spec, mask, 100)
    b = free_run(free_run_predictor(model), y0, u, norm, spec, mask, 100)
    np.testing.assert_allclose(a, b, rtol=1e-4, atol=1e-5)

    class Spy:  # how a scored window model's free run calls it: compiled, lf samples a call
        def __init__(self):
            self.calls = []

        def __call__(self, x, training=False):
            self.calls.append("eager")
            return np.zeros((len(x), 10, 1), np.float32)

        def predict_on_batch(self, x):
            self.calls.append("compiled")
            return np.zeros((len(x), 10, 1), np.float32)

    spy = Spy()
    seg = Segment(y0, u, mask, 25)
    assert WindowPredictor(spy, norm).free_run(seg, spec).shape == (25, 1)
    assert spy.calls == ["compiled"] * 3


# ---- every window metric against an independent computation -----------------------------------


def by_hand_corr(e, u, lags):
    """corr(e_{t+k}, u_t), k = 0..lags (statsmodels' unadjusted estimator): means removed, one
    normalization N sigma_e sigma_u for every lag."""
    de, du = e - e.mean(), u - u.mean()
    n = e.size
    return np.array([de[k:] @ du[: n - k] for k in range(lags + 1)]) / (n * de.std() * du.std())


@pytest.fixture
def reference():
    """Two outputs, y2 a drifting one (relative, far from 0), a coloured input; errors
    correlated along the horizon, the first output's 1-step errors holding u(t-2)."""
    from whiten import diagnostics

    rng = np.random.default_rng(7)
    n = 600
    u = np.zeros(n)
    for k in range(1, n):
        u[k] = 0.7 * u[k - 1] + rng.standard_normal()
    y1 = np.zeros(n)
    for k in range(1, n):
        y1[k] = 0.6 * y1[k - 1] + 0.4 * u[k - 1] + 0.1 * rng.standard_normal()
    y2 = 500.0 + np.cumsum(0.05 * u)
    df = pd.DataFrame({"t": np.arange(n, dtype=float), "u": u, "y1": y1, "y2": y2})
    spec = WindowSpec(3, 4, True)
    w = make_windows(df, ("u",), ("y1", "y2"), 1.0, spec, relative=("y2",))
    err = np.zeros(w.y_next.shape)
    err[:, 0] = rng.standard_normal((len(w.start), 2)) * [0.2, 0.05]
    for j in range(1, 4):  # AR(1) along the look-forward axis
        err[:, j] = 0.6 * err[:, j - 1] + rng.standard_normal((len(w.start), 2)) * [0.2, 0.05]
    err[:, 0, 0] += 0.3 * u[w.start - 2]
    norm = Normalizer(np.array([1.0, 0.5]), np.array([2.0, 0.3]), np.zeros(1), np.ones(1))
    pred_norm = (w.y_next - err - norm.y_mean) / norm.y_std
    coef = diagnostics.prewhitening_filter(u)
    m = evaluate.window_metrics(w, pred_norm, norm, 3, [coef])
    return df, w, err, coef, m


def test_rmse_and_rrse_of_a_relative_output_against_numpy(reference):
    df, w, err, _, m = reference
    per_step = np.sqrt(np.mean(err**2, axis=0))  # (lf, C)
    np.testing.assert_allclose(m["rmse_per_step"], per_step, rtol=1e-6, atol=1e-8)
    np.testing.assert_allclose(m["rmse"], per_step.mean(axis=0), rtol=1e-6, atol=1e-8)
    for c, name in enumerate(("y1", "y2")):  # RRSE against the measured series itself
        for key, j in (("rrse_1step", 1), ("rrse_lf", 4)):
            y = df[name].to_numpy()[w.start + j]  # the absolute output, not relative to y_t
            expected = np.sqrt(np.sum(err[:, j - 1, c] ** 2) / np.sum((y - y.mean()) ** 2))
            assert m[key][c] == pytest.approx(expected, rel=1e-6), (key, name)
    rel = w.y_next[:, 0, 1]  # y2(t+1) - y2(t): its RRSE would be another number
    in_window = np.sqrt(np.sum(err[:, 0, 1] ** 2) / np.sum((rel - rel.mean()) ** 2))
    assert in_window > 10 * m["rrse_1step"][1]


def test_sum_autocorr_and_the_one_step_acf_against_numpy_and_statsmodels(reference):
    from statsmodels.tsa.stattools import acf

    _, w, err, _, m = reference
    den = np.sum(err**2, axis=(0, 1))
    rho = [np.sum(err[:, k:] * err[:, :-k], axis=(0, 1)) / den for k in (1, 2, 3)]
    np.testing.assert_allclose(m["sum_autocorr"], np.sum(np.abs(rho), axis=0), rtol=1e-5)
    assert min(m["sum_autocorr"]) > 0.3  # the AR(1) along the horizon shows
    one = m["onestep"]
    assert one["n"] == len(w.start)
    for c in range(2):
        e1 = err[:, 0, c]
        np.testing.assert_allclose(one["acf"][c], acf(e1, nlags=40, adjusted=False), atol=1e-7)
        d = e1 - e1.mean()
        r = np.array([d[k:] @ d[: d.size - k] for k in range(1, 6)]) / (d @ d)
        q = d.size * (d.size + 2) * np.sum(r**2 / (d.size - np.arange(1, 6)))
        assert one["lb_q"][c] == pytest.approx(q, rel=1e-5)


def test_the_residual_input_cross_correlation_and_its_statistic_by_hand(reference):
    from scipy import stats

    from whiten.report.log_residuals import ccf_pvalues

    df, w, err, coef, m = reference
    one = m["onestep"]
    u_t = df["u"].to_numpy()[w.start]  # the last look-back sample, u leading the errors
    taps = np.concatenate([[1.0], -coef[1:]])  # w_t = x_t - m - sum a_i (x_{t-i} - m)
    uw = np.convolve(u_t - coef[0], taps, mode="valid")
    p = []
    for c in range(2):
        e1 = err[:, 0, c]
        np.testing.assert_allclose(one["ccf_u"][c], by_hand_corr(e1, u_t, 40), atol=1e-7)
        ew = np.convolve(e1 - coef[0], taps, mode="valid")
        r = by_hand_corr(ew, uw, 40)
        np.testing.assert_allclose(one["ccf_white"][c][0], r, atol=1e-7)
        p.append(stats.chi2.sf(ew.size * np.sum(r**2), 41))
    assert one["n_white"] == [len(w.start) - (coef.size - 1)]
    assert int(np.argmax(np.abs(one["ccf_white"][0][0]))) == 2  # the planted u(t-2)
    np.testing.assert_allclose(ccf_pvalues(one), p, rtol=1e-6, atol=1e-300)
    assert p[0] < 1e-6 < 0.05 < p[1]


def test_the_fewest_windows_keep_every_residual_test_defined(reference):
    """`MIN_WINDOWS` windows with an input filter of the largest order: the Ljung-Box test is
    finite and the prewhitened cross-correlation keeps a pair of samples (its lag 0, finite);
    one window fewer would leave the filter a single sample, and no correlation."""
    from whiten import diagnostics

    _, w, err, _, _ = reference
    order = diagnostics.PREWHITEN_MAX_ORDER
    coef = np.concatenate([[0.0], np.full(order, 0.5 / order)])
    norm = Normalizer(np.array([1.0, 0.5]), np.array([2.0, 0.3]), np.zeros(1), np.ones(1))

    def onestep(n):
        keep = slice(0, n)
        part = type(w)(**{k: getattr(w, k)[keep] for k in w.__dataclass_fields__})
        pred_norm = (part.y_next - err[keep] - norm.y_mean) / norm.y_std
        return evaluate.window_metrics(part, pred_norm, norm, 3, [coef])["onestep"]

    m = onestep(evaluate.MIN_WINDOWS)
    assert m["n_white"] == [2] and np.all(np.isfinite(m["lb_pvalue"]))
    assert all(len(r[0]) == 1 and np.isfinite(r[0][0]) for r in m["ccf_white"])
    assert evaluate.MIN_WINDOWS > evaluate.LB_LAGS  # Ljung-Box over its lags: defined
    assert onestep(evaluate.MIN_WINDOWS - 1)["n_white"] == [1]
    m = onestep(200)  # a part of normal size: every lag of the ACF, after the filter too
    assert all(len(r[0]) == evaluate.ACF_LAGS + 1 for r in m["ccf_white"])


def test_a_relative_outputs_free_run_adds_its_last_value_back(case):
    """A model of windows relative to y_t (y_{t+j} - y_t = u_t + ... + u_{t+j-1}, the
    integrator's own increments) simulates the record itself once each call's last value is
    added back: the relative mask of the segment is what puts the level (about 10) back."""

    class RelativePhysics:
        def predict(self, x, batch_size=None, verbose=0):
            u = x[:, LB:, 1] * NORM.u_std[0] + NORM.u_mean[0]  # u_t .. u_{t+lf-1}
            pred = np.cumsum(u, axis=1)  # relative to y_t
            return ((pred - NORM.y_mean[0]) / NORM.y_std[0])[:, :, None].astype(np.float32)

        def __call__(self, x, training=False):
            return self.predict(x)

    df, _, _ = case
    y, u, steps = df[["y"]].to_numpy(), df[["u"]].to_numpy(), 16
    seg = Segment(y[:LB], u[: LB + steps], np.array([True]), steps)
    sim = WindowPredictor(RelativePhysics(), NORM).free_run(seg, SPEC)
    np.testing.assert_allclose(sim, y[LB : LB + steps], rtol=1e-5, atol=1e-5)
