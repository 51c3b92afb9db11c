"""RunCheckpoint: a resumed run continues the same optimisation; no torn file blocks a resume."""

import json

import keras
import numpy as np

from whiten.checkpoint import STATE, RunCheckpoint

RNG = np.random.default_rng(0)
X = RNG.normal(size=(256, 4)).astype("float32")
Y = (X @ RNG.normal(size=(4, 2)) + 0.3 * RNG.normal(size=(256, 2))).astype("float32")
XV = RNG.normal(size=(128, 4)).astype("float32")
YV = (XV @ RNG.normal(size=(4, 2))).astype("float32")  # a different map: val stalls, LR drops


def build():
    keras.utils.set_random_seed(1)
    layers = [keras.Input((4,)), keras.layers.Dense(8, "tanh"), keras.layers.Dense(2)]
    model = keras.Sequential(layers)
    model.compile(keras.optimizers.Adam(0.05), "mse")
    return model


def fit(model, directory, epochs):
    plateau = keras.callbacks.ReduceLROnPlateau("val_loss", factor=0.5, patience=1)
    early = keras.callbacks.EarlyStopping("val_loss", patience=50, restore_best_weights=True)
    ckpt = RunCheckpoint(directory / "backup", directory / "history.csv", early, plateau)
    model.fit(
        X,
        Y,
        validation_data=(XV, YV),
        batch_size=64,
        epochs=epochs,
        shuffle=False,
        verbose=0,
        callbacks=[plateau, early, ckpt],
    )
    return ckpt, early, plateau


def test_resumed_run_equals_the_uninterrupted_one(tmp_path):
    straight = build()
    ck_a, es_a, lr_a = fit(straight, tmp_path / "a", 8)

    first = build()
    fit(first, tmp_path / "b", 4)  # "killed" after 4 epochs: a new process starts from disk
    resumed = build()
    ck_b, es_b, lr_b = fit(resumed, tmp_path / "b", 8)

    assert ck_b.resumed_from == 4
    for wa, wb in zip(straight.get_weights(), resumed.get_weights(), strict=True):
        np.testing.assert_array_equal(wa, wb)  # best weights restored at the end, identical
    assert int(straight.optimizer.iterations) == int(resumed.optimizer.iterations) == 8 * 4
    assert float(straight.optimizer.learning_rate) == float(resumed.optimizer.learning_rate)
    assert float(straight.optimizer.learning_rate) < 0.05  # the plateau schedule really acted
    assert (es_a.best_epoch, es_a.wait, es_a.best) == (es_b.best_epoch, es_b.wait, es_b.best)
    assert (lr_a.wait, lr_a.best) == (lr_b.wait, lr_b.best)
    np.testing.assert_array_equal(ck_a.history("val_loss"), ck_b.history("val_loss"))
    rows = (tmp_path / "b" / "history.csv").read_text().splitlines()
    assert rows[0].split(",")[:2] == ["epoch", "learning_rate"]
    assert [int(r.split(",")[0]) for r in rows[1:]] == list(range(8))


def test_torn_files_from_a_kill_do_not_block_the_resume(tmp_path):
    fit(build(), tmp_path, 3)
    backup = tmp_path / "backup"
    state = json.loads((backup / STATE).read_text())
    assert state["epoch"] == 3 and (backup / state["weights"]).is_file()
    # A kill while epoch 4 was being written: a torn weights file and a torn temporary state.
    (backup / "epoch00004.weights.h5").write_bytes(b"\x89HDF\r\n\x1a\n torn")
    (backup / f".{STATE}.x.tmp").write_text('{"epoch": 4, "weig')
    ckpt, _, _ = fit(build(), tmp_path, 5)
    assert ckpt.resumed_from == 3 and len(ckpt.rows) == 5
    assert sorted(p.name for p in backup.iterdir()) == sorted(
        {STATE, "epoch00005.weights.h5", json.loads((backup / STATE).read_text())["best_weights"]}
    )


def test_non_finite_monitor_values_survive_the_json_state(tmp_path):
    model = build()
    model.optimizer.build(model.trainable_variables)
    ckpt = RunCheckpoint(tmp_path / "backup", tmp_path / "h.csv", None, None)
    ckpt.set_model(model)
    ckpt.on_epoch_end(0, {"loss": float("nan"), "val_loss": float("inf")})
    again = RunCheckpoint(tmp_path / "backup", tmp_path / "h.csv", None, None)
    again.set_model(build())
    again.on_train_begin()
    assert np.isnan(again.history("loss")[0]) and again.history("val_loss")[0] == np.inf


def test_history_of_a_key_never_logged_is_nan(tmp_path):
    ckpt, _, _ = fit(build(), tmp_path, 2)
    assert np.all(np.isfinite(ckpt.history("val_loss")))
    assert np.all(np.isnan(ckpt.history("val_mae")))


def test_a_plateau_state_counted_on_another_quantity_is_not_restored():
    """A resumed run's plateau counters are restored only where they counted what the plateau
    monitors now: a state saved before the monitor was recorded counted a validation quantity,
    so the training-loss plateau of a run kept on its free run starts afresh."""
    from types import SimpleNamespace

    from whiten.checkpoint import _same_monitor

    on = lambda monitor: SimpleNamespace(monitor=monitor)  # noqa: E731
    assert _same_monitor({"monitor": "loss"}, on("loss"))
    assert not _same_monitor({"monitor": "val_free_run"}, on("loss"))
    assert not _same_monitor({}, on("loss"))  # an older state: a validation quantity
    assert _same_monitor({}, on("val_loss")) and _same_monitor({}, on("val_free_run"))
