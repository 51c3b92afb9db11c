"""The LJB loss against NumPy and statsmodels references, its gradients, robustness and saving.

Backend-agnostic except where marked: `tests/test_backends.py` reruns this file on JAX.
"""

import keras
import numpy as np
import pytest
from keras import ops
from statsmodels.stats.diagnostic import acorr_ljungbox

from whiten import losses

BACKEND = keras.backend.backend()
# float64 inputs stay float64 on TensorFlow; JAX computes in float32 by default.
RTOL = 1e-6 if BACKEND == "tensorflow" else 5e-5
tf_only = pytest.mark.skipif(BACKEND != "tensorflow", reason="uses TensorFlow gradients")


def np_pooled_q(r, lags):
    """Independent reference: explicit loops over samples, positions and lags."""
    b, n, c = r.shape
    q = np.zeros(c)
    for m in range(c):
        den = sum(r[i, t, m] ** 2 for i in range(b) for t in range(n))
        for k in range(1, lags + 1):
            num = sum(r[i, t, m] * r[i, t - k, m] for i in range(b) for t in range(k, n))
            q[m] += (num / den) ** 2 / (n - k)
    return n * (n + 2) * q


def np_window_q(r, lags):
    b, n, c = r.shape
    e = r - r.mean(axis=1, keepdims=True)
    q = np.zeros((b, c))
    for k in range(1, lags + 1):
        rho = (e[:, k:] * e[:, :-k]).sum(1) / (e**2).sum(1)
        q += rho**2 / (n - k)
    return n * (n + 2) * q


def to_np(x):
    return np.asarray(ops.convert_to_numpy(x))


@pytest.mark.parametrize("estimator", ["pooled", "window"])
@pytest.mark.parametrize("n,lags", [(10, 5), (50, 10), (200, 3)])
def test_equals_statsmodels_for_one_demeaned_series(estimator, n, lags):
    rng = np.random.default_rng(n)
    e = np.cumsum(rng.standard_normal(n)) * 0.1 + rng.standard_normal(n)
    e = e - e.mean()
    ref = acorr_ljungbox(e, lags=[lags])["lb_stat"].iloc[0]
    q = to_np(losses.ljung_box(e.reshape(1, n, 1), lags, estimator, epsilon=0.0))
    np.testing.assert_allclose(q.ravel()[0], ref, rtol=1e-5)


def test_pooled_equals_numpy_reference_on_random_batches():
    rng = np.random.default_rng(1)
    r = rng.standard_normal((7, 10, 3)) + 0.3 * rng.standard_normal((7, 1, 3))
    q = to_np(losses.ljung_box(r, 5, "pooled", epsilon=0.0))
    assert q.shape == (3,)
    np.testing.assert_allclose(q, np_pooled_q(r, 5), rtol=RTOL)


def test_window_equals_numpy_reference_per_window():
    rng = np.random.default_rng(2)
    r = rng.standard_normal((6, 10, 2))
    q = to_np(losses.ljung_box(r, 4, "window", epsilon=0.0))
    assert q.shape == (6, 2)
    np.testing.assert_allclose(q, np_window_q(r, 4), rtol=RTOL)


@pytest.mark.parametrize("estimator", ["pooled", "window"])
def test_scale_invariant(estimator):
    rng = np.random.default_rng(3)
    r = rng.standard_normal((16, 10, 2))
    q1 = to_np(losses.ljung_box(r, 5, estimator, epsilon=0.0))
    q2 = to_np(losses.ljung_box(1e3 * r, 5, estimator, epsilon=0.0))
    q3 = to_np(losses.ljung_box(1e-3 * r, 5, estimator, epsilon=0.0))
    np.testing.assert_allclose(q2, q1, rtol=1e-5)
    np.testing.assert_allclose(q3, q1, rtol=1e-4)


def test_white_noise_small_and_ar1_large():
    rng = np.random.default_rng(4)
    white = rng.standard_normal((512, 10, 1))
    ar = np.zeros_like(white)
    for t in range(10):
        ar[:, t] = (0.8 * ar[:, t - 1] if t else 0.0) + white[:, t]
    q_white = float(to_np(losses.ljung_box(white))[0])
    q_ar = float(to_np(losses.ljung_box(ar))[0])
    # Under white noise each pooled rho_k has variance about 1/(B n): Q is about
    # n(n+2) * sum 1/((n-k) B n) ~ 0.02; AR(1) with phi = 0.8 gives rho_1 ~ 0.8 alone.
    assert q_white < 0.05
    assert q_ar > 5.0
    assert q_ar > 100 * q_white


def test_sum_autocorr_is_sum_of_absolute_pooled_rho():
    rng = np.random.default_rng(5)
    r = rng.standard_normal((9, 10, 2))
    s = to_np(losses.sum_autocorr(r, 5, epsilon=0.0))
    den = (r**2).sum((0, 1))
    ref = sum(np.abs((r[:, k:] * r[:, :-k]).sum((0, 1)) / den) for k in range(1, 6))
    np.testing.assert_allclose(s, ref, rtol=RTOL)


def test_bad_lags_raise_value_error():
    r = np.zeros((2, 10, 1), dtype="float32")
    for lags in (10, 11, 0, -1):
        with pytest.raises(ValueError, match="lags"):
            losses.ljung_box(r, lags)
    with pytest.raises(ValueError, match="estimator"):
        losses.ljung_box(r, 3, "bogus")
    with pytest.raises(ValueError):
        losses.LjungBoxLoss(ljb_weight=-1.0)


@pytest.mark.parametrize(
    "make",
    [
        lambda rng: np.zeros((8, 10, 2)),
        lambda rng: np.full((8, 10, 2), 3.0),
        lambda rng: 1e15 * rng.standard_normal((8, 10, 2)),
        lambda rng: 1e-20 * rng.standard_normal((8, 10, 2)),
    ],
    ids=["zero", "constant", "huge", "tiny"],
)
@pytest.mark.parametrize("estimator", ["pooled", "window"])
def test_degenerate_residuals_give_finite_loss(make, estimator):
    rng = np.random.default_rng(6)
    y_true = make(rng).astype("float32")
    y_pred = np.zeros_like(y_true)
    loss = losses.LjungBoxLoss(ljb_weight=1.0, estimator=estimator)
    assert np.isfinite(float(to_np(loss(y_true, y_pred))))


@tf_only
@pytest.mark.parametrize("scale", [0.0, 1.0, 1e15, 1e-20], ids=["zero", "unit", "huge", "tiny"])
@pytest.mark.parametrize("estimator", ["pooled", "window"])
def test_degenerate_residuals_give_finite_gradients(scale, estimator):
    import tensorflow as tf

    rng = np.random.default_rng(7)
    y_true = tf.constant((scale * rng.standard_normal((8, 10, 2))).astype("float32"))
    y_pred = tf.Variable(tf.zeros_like(y_true))
    loss = losses.LjungBoxLoss(ljb_weight=1.0, estimator=estimator)
    with tf.GradientTape() as tape:
        value = loss(y_true, y_pred)
    grad = tape.gradient(value, y_pred).numpy()
    assert np.all(np.isfinite(grad))


def assert_gradient_matches_central_differences(loss, y_true, y_pred0, h=1e-6):
    """TensorFlow's gradient of loss(y_true, y_pred) at y_pred0 vs float64 central differences."""
    import tensorflow as tf

    def f(p):
        return float(loss(tf.constant(y_true), tf.constant(p)).numpy())

    y_pred = tf.Variable(y_pred0)
    with tf.GradientTape() as tape:
        value = loss(tf.constant(y_true), y_pred)
    grad = tape.gradient(value, y_pred).numpy()
    fd = np.zeros_like(y_pred0)
    for idx in np.ndindex(*y_pred0.shape):
        up, dn = y_pred0.copy(), y_pred0.copy()
        up[idx] += h
        dn[idx] -= h
        fd[idx] = (f(up) - f(dn)) / (2 * h)
    np.testing.assert_allclose(grad, fd, rtol=1e-5, atol=1e-8)


@tf_only
@pytest.mark.parametrize("estimator", ["pooled", "window"])
@pytest.mark.parametrize("form", ["paper", "scaled"])
def test_gradient_equals_float64_finite_differences(estimator, form):
    rng = np.random.default_rng(8)
    y_true = rng.standard_normal((4, 10, 2))
    y_pred0 = 0.5 * rng.standard_normal((4, 10, 2))
    loss = losses.LjungBoxLoss(ljb_weight=0.3, estimator=estimator, form=form, dtype="float64")

    assert_gradient_matches_central_differences(loss, y_true, y_pred0)


def test_loss_value_is_mse_plus_weighted_mean_q():
    rng = np.random.default_rng(9)
    y_true = rng.standard_normal((32, 10, 3)).astype("float32")
    y_pred = (0.9 * y_true + 0.1 * rng.standard_normal((32, 10, 3))).astype("float32")
    e = (y_true - y_pred).astype("float64")
    mse = np.mean(e**2)
    q = np_pooled_q(e, 5).mean()
    paper = float(to_np(losses.LjungBoxLoss(0.25)(y_true, y_pred)))
    scaled = float(to_np(losses.LjungBoxLoss(0.25, form="scaled")(y_true, y_pred)))
    np.testing.assert_allclose(paper, mse + 0.25 * q, rtol=1e-4)
    np.testing.assert_allclose(scaled, mse * (1 + 0.25 * q), rtol=1e-4)
    plain = float(to_np(losses.get_loss("mse")(y_true, y_pred)))
    np.testing.assert_allclose(plain, mse, rtol=1e-5)


def test_get_loss_names_and_config_round_trip():
    loss = losses.get_loss("mse+ljb", ljb_weight=0.5, lags=3, estimator="window")
    assert isinstance(loss, losses.LjungBoxLoss)
    assert (loss.ljb_weight, loss.lags, loss.estimator, loss.form) == (0.5, 3, "window", "paper")
    assert losses.get_loss("mse+ljb-scaled").form == "scaled"
    assert isinstance(losses.get_loss("mse+ljb", spatial=True), losses.SpatialLjungBoxLoss)
    with pytest.raises(ValueError, match="unknown loss"):
        losses.get_loss("mae")
    clone = losses.LjungBoxLoss.from_config(loss.get_config())
    assert clone.get_config() == loss.get_config()
    restored = keras.losses.deserialize(keras.losses.serialize(loss))
    assert isinstance(restored, losses.LjungBoxLoss) and restored.lags == 3
    assert "dtype" not in loss.get_config()


def _tiny_model():
    inputs = keras.Input((10, 2))
    x = keras.layers.Flatten()(inputs)
    x = keras.layers.Dense(20)(x)
    x = keras.layers.Reshape((10, 2))(x)
    return keras.Model(inputs, x)


def test_keras_save_load_round_trip_without_custom_objects(tmp_path):
    keras.utils.set_random_seed(0)
    rng = np.random.default_rng(10)
    x = rng.standard_normal((64, 10, 2)).astype("float32")
    y = np.roll(x, 1, axis=1)
    model = _tiny_model()
    model.compile("adam", losses.LjungBoxLoss(0.1, lags=4))
    model.fit(x, y, epochs=1, batch_size=32, verbose=0)
    path = tmp_path / "m.keras"
    model.save(path)
    reloaded = keras.models.load_model(path)
    np.testing.assert_array_equal(reloaded.predict(x, verbose=0), model.predict(x, verbose=0))
    assert isinstance(reloaded.loss, losses.LjungBoxLoss)
    assert reloaded.loss.lags == 4


@pytest.mark.parametrize("spatial", [False, True])
def test_trains_under_jit_compile(spatial):
    keras.utils.set_random_seed(0)
    rng = np.random.default_rng(11)
    if spatial:
        inputs = keras.Input((8, 8, 3))
        outputs = keras.layers.Conv2D(3, 3, padding="same")(inputs)
        model = keras.Model(inputs, outputs)
        x = rng.standard_normal((32, 8, 8, 3)).astype("float32")
    else:
        model = _tiny_model()
        x = rng.standard_normal((32, 10, 2)).astype("float32")
    model.compile(
        "adam", losses.get_loss("mse+ljb", 0.1, lags=2, spatial=spatial), jit_compile=True
    )
    hist = model.fit(x, x, epochs=2, batch_size=16, verbose=0)
    assert np.all(np.isfinite(hist.history["loss"]))


# ---- 2-D -------------------------------------------------------------------------------------


def np_fft_autocov(e):
    """Zero-padded FFT autocovariance of one 2-D image (independent of direct slicing)."""
    h, w = e.shape
    f = np.fft.fft2(e, s=(2 * h - 1, 2 * w - 1))
    return np.real(np.fft.ifft2(f * np.conj(f)))


@pytest.mark.parametrize("max_lag", [1, 3])
def test_spatial_window_equals_zero_padded_fft(max_lag):
    rng = np.random.default_rng(12)
    r = rng.standard_normal((3, 9, 11, 2))
    rho, lags = losses.spatial_autocorrelation(r, max_lag, "window", epsilon=0.0)
    rho = to_np(rho)
    assert len(lags) == 2 * max_lag * (max_lag + 1)
    for b in range(3):
        for c in range(2):
            e = r[b, :, :, c] - r[b, :, :, c].mean()
            cov = np_fft_autocov(e)
            for i, (dy, dx) in enumerate(lags):
                # c(h) = sum e(i,j) e(i+dy, j+dx) sits at index (-dy, -dx) of ifft(F conj F).
                ref = cov[-dy % cov.shape[0], -dx % cov.shape[1]] / cov[0, 0]
                np.testing.assert_allclose(rho[b, i, c], ref, rtol=1e-5, atol=1e-6)
    q = to_np(losses.spatial_ljung_box(r, max_lag, "window", epsilon=0.0))
    n = 9 * 11
    ref_q = (
        n
        * (n + 2)
        * sum(rho[:, i] ** 2 / ((9 - abs(dy)) * (11 - abs(dx))) for i, (dy, dx) in enumerate(lags))
    )
    np.testing.assert_allclose(q, ref_q, rtol=RTOL)


@pytest.mark.parametrize("estimator", ["pooled", "window"])
def test_spatial_of_one_row_image_equals_1d(estimator):
    rng = np.random.default_rng(13)
    r = rng.standard_normal((5, 10, 2))
    q1 = to_np(losses.ljung_box(r, 4, estimator, epsilon=0.0))
    q2 = to_np(losses.spatial_ljung_box(r[:, None], 4, estimator, epsilon=0.0))
    np.testing.assert_allclose(q2, q1, rtol=RTOL)


def test_spatial_white_noise_near_chi_square_mean():
    rng = np.random.default_rng(14)
    r = rng.standard_normal((400, 32, 32, 1))
    q = to_np(losses.spatial_ljung_box(r, 2, "window"))
    # Q_2D is close to chi-square with 2K(K+1) = 12 degrees of freedom under white noise.
    assert 11.0 < q.mean() < 13.5
    smooth = r + np.roll(r, 1, axis=1) + np.roll(r, 1, axis=2)
    assert to_np(losses.spatial_ljung_box(smooth, 2, "window")).mean() > 100


def test_spatial_pooled_equals_loop_reference():
    rng = np.random.default_rng(15)
    r = rng.standard_normal((3, 5, 6, 2))
    rho, lags = losses.spatial_autocorrelation(r, 2, "pooled", epsilon=0.0)
    rho = to_np(rho)
    for i, (dy, dx) in enumerate(lags):
        num = np.zeros(2)
        for b in range(3):
            for y in range(5):
                for x in range(6):
                    if 0 <= y + dy < 5 and 0 <= x + dx < 6:
                        num += r[b, y, x] * r[b, y + dy, x + dx]
        np.testing.assert_allclose(rho[i], num / (r**2).sum((0, 1, 2)), rtol=RTOL)


def test_spatial_loss_finite_on_constant_images():
    y = np.full((4, 8, 8, 3), 0.5, dtype="float32")
    value = losses.SpatialLjungBoxLoss(1.0)(y, np.zeros_like(y))
    assert np.isfinite(float(to_np(value)))


@tf_only
@pytest.mark.parametrize("estimator", ["pooled", "window"])
def test_spatial_gradient_equals_float64_finite_differences(estimator):
    rng = np.random.default_rng(16)
    y_true = rng.standard_normal((2, 5, 6, 2))
    y_pred0 = 0.5 * rng.standard_normal((2, 5, 6, 2))
    loss = losses.SpatialLjungBoxLoss(ljb_weight=0.3, estimator=estimator, dtype="float64")

    assert_gradient_matches_central_differences(loss, y_true, y_pred0)


@tf_only
@pytest.mark.parametrize("scale", [0.0, 1.0, 1e15, 1e-20], ids=["zero", "unit", "huge", "tiny"])
def test_spatial_degenerate_residuals_give_finite_gradients(scale):
    import tensorflow as tf

    rng = np.random.default_rng(17)
    y_true = tf.constant((scale * rng.standard_normal((4, 8, 8, 3))).astype("float32"))
    y_pred = tf.Variable(tf.zeros_like(y_true))
    with tf.GradientTape() as tape:
        value = losses.SpatialLjungBoxLoss(1.0)(y_true, y_pred)
    assert np.isfinite(float(value)) and np.all(np.isfinite(tape.gradient(value, y_pred).numpy()))


def test_spatial_float32_agrees_with_float64():
    rng = np.random.default_rng(18)
    r = rng.standard_normal((64, 32, 32, 3))
    r[:, 1:] += 0.5 * r[:, :-1]  # correlated, as a blurred reconstruction's residual
    for estimator in ("pooled", "window"):
        q64 = to_np(losses.spatial_ljung_box(r, 2, estimator))
        q32 = to_np(losses.spatial_ljung_box(r.astype("float32"), 2, estimator))
        np.testing.assert_allclose(q32, q64, rtol=5e-4)


@pytest.mark.parametrize("form", ["paper", "scaled"])
@pytest.mark.parametrize("estimator", ["pooled", "window"])
def test_zero_residuals_give_exactly_the_mse(estimator, form):
    y = np.random.default_rng(10).standard_normal((8, 10, 2)).astype("float32")
    loss = losses.LjungBoxLoss(ljb_weight=5.0, estimator=estimator, form=form)
    assert float(to_np(loss(y, y))) == 0.0


@pytest.mark.parametrize("form", ["paper", "scaled"])
def test_constant_residuals_give_exactly_the_mse_with_the_window_estimator(form):
    """A constant residual is white once demeaned (window: Q = 0, loss = MSE = c^2); the pooled
    estimator is not demeaned on purpose and penalizes the bias as a correlation (Q > 0)."""
    y_pred = np.random.default_rng(11).standard_normal((8, 10, 2)).astype("float32")
    y_true = y_pred + np.float32(0.5)
    mse = float(to_np(losses.get_loss("mse")(y_true, y_pred)))
    window = losses.LjungBoxLoss(ljb_weight=5.0, estimator="window", form=form)
    assert float(to_np(window(y_true, y_pred))) == pytest.approx(mse, rel=1e-6, abs=0)
    assert mse == pytest.approx(0.25, rel=1e-5)
    pooled = losses.LjungBoxLoss(ljb_weight=5.0, estimator="pooled", form=form)
    assert float(to_np(pooled(y_true, y_pred))) > 10 * mse
