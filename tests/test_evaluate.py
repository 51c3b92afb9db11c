"""evaluate.py against numbers worked out by hand: an integrator y(k+1) = y(k) + u(k)
and a model that knows the physics but adds a bias b to every prediction."""

import numpy as np
import pandas as pd
import pytest

import evaluate
from data_gen.windows import Normalizer, WindowSpec, make_windows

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
    metrics = evaluate.evaluate_split(
        BiasedPhysics(), w, df, NORM, SPEC, ("u",), ("y",), (), 2, free_run_steps=9
    )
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


def test_a_long_free_run_uses_the_compiled_model_and_agrees_with_the_eager_one():
    import keras

    from data_gen.windows import free_run
    from models import MODELS, ModelConfig

    keras.utils.set_random_seed(0)
    model = MODELS["rnn"](ModelConfig(), (20, 3), (10, 1))
    assert evaluate.free_run_predictor(model, 600) == model.predict_on_batch
    eager = evaluate.free_run_predictor(model, 500)
    assert eager != model.predict_on_batch
    rng = np.random.default_rng(0)
    norm = Normalizer(np.zeros(1), np.ones(1), np.zeros(1), np.ones(1))
    y0, u = rng.standard_normal((10, 1)), rng.standard_normal((110, 1))
    spec, mask = WindowSpec(10, 10), np.array([False])
    a = free_run(eager, y0, u, norm, spec, mask, 100)
    b = free_run(model.predict_on_batch, y0, u, norm, spec, mask, 100)
    np.testing.assert_allclose(a, b, rtol=1e-4, atol=1e-5)
