"""The Python API (`whiten.Identifier`) is the train.py / predict.py path on DataFrames."""

import json
import shlex
import zipfile
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from statsmodels.tsa.stattools import acf as sm_acf

from tests.test_csv_log import arx_log
from whiten import Identifier, InputError, peers, plan, train
from whiten.command import parse_args


def rmse(a, b):
    return float(np.sqrt(np.mean((np.asarray(a) - np.asarray(b)) ** 2)))


@pytest.fixture(scope="module")
def log():
    df = arx_log(n=1600, seed=3)
    return df.iloc[:1000], df.iloc[1000:1300], df.iloc[1300:].set_index(df.index[1300:] * 10)


@pytest.fixture(scope="module")
def fitted(log, tmp_path_factory):
    """A run kept in a results folder (`fit(out=...)`): its log files and run folder."""
    data, val, _ = log
    return Identifier(formulation="onestep", profile="smoke").fit(
        data, inputs="u1", outputs=["y1"], val=val, out=tmp_path_factory.mktemp("api")
    )


@pytest.fixture(scope="module")
def in_memory(log):
    """The same run fitted in memory."""
    data, val, _ = log
    return Identifier(formulation="onestep", profile="smoke").fit(
        data, inputs="u1", outputs=["y1"], val=val
    )


def test_fit_is_the_cli_run_on_the_same_files(log, fitted, in_memory, tmp_path):
    """`fit(out=...)` writes the frames as the log's files and trains them as train.py does:
    the same metrics, digit for digit; in memory, the same up to the CSV parser's rounding."""
    data, val, _ = log
    files = Path(fitted.config_.data.log.data).parent  # the log files fit wrote: the frames
    np.testing.assert_allclose(pd.read_csv(files / "data.csv")["y1"], data["y1"], atol=1e-15)
    assert pd.read_csv(files / "test.csv").equals(pd.read_csv(files / "val.csv"))
    argv = [
        "--system", "csv", "--data", str(files / "data.csv"), "--val", str(files / "val.csv"),
        "--test", str(files / "test.csv"), "--inputs", "u1", "--outputs", "y1", "--name", "log",
        "--model", "mlp", "--formulation", "onestep", "--loss", "mse", "--seeds", "0",
        "--profile", "smoke", "--out", str(tmp_path / "cli"), "--no-references", "--no-report",
        "--quiet",
    ]  # fmt: skip
    assert train.main(argv) == 0
    run = tmp_path / "cli/runs/log/mlp-onestep-arxlin/mse/seed0"
    cli = json.loads((run / "metrics.json").read_text())
    assert fitted.metrics_["splits"] == cli["splits"]
    assert fitted.metrics_["epochs_run"] == cli["epochs_run"]
    assert fitted.command.startswith("python train.py --system csv --data ")
    # the files' values are the frames' up to the CSV parser's last bit (pandas' "high"
    # converter): the metrics agree to that rounding, every key and count exactly
    assert_same_numbers(in_memory.metrics_["splits"], cli["splits"], rtol=1e-12)
    assert in_memory.metrics_["epochs_run"] == cli["epochs_run"]
    assert in_memory.command.startswith("python train.py --system csv --data fit(data=...) ")


def assert_same_numbers(a, b, rtol, path="") -> None:
    """Two JSON-like trees alike: the same keys, lengths and strings, numbers to `rtol`."""
    if isinstance(a, dict):
        assert isinstance(b, dict) and a.keys() == b.keys(), path
        for k in a:
            assert_same_numbers(a[k], b[k], rtol, f"{path}.{k}")
    elif isinstance(a, list):
        assert isinstance(b, list) and len(a) == len(b), path
        for i, (x, y) in enumerate(zip(a, b, strict=True)):
            assert_same_numbers(x, y, rtol, f"{path}[{i}]")
    elif isinstance(a, float) and not isinstance(b, bool):
        assert b == pytest.approx(a, rel=rtol, abs=1e-300, nan_ok=True), path
    else:
        assert a == b, path


@pytest.mark.parametrize("model", ["mlp", "narx"])
def test_fit_in_memory_writes_no_file(log, tmp_path, monkeypatch, model):
    """Neither the working folder nor the temporary folder gets a file from `fit`, a network's
    or a peer's; `save` writes the one file it is asked for, which loads to the same model."""
    import tempfile

    data, val, test = log
    work, tmp = tmp_path / "work", tmp_path / "tmp"
    work.mkdir(), tmp.mkdir()
    monkeypatch.chdir(work)
    monkeypatch.setattr(tempfile, "tempdir", str(tmp))
    kind = {"formulation": "onestep", "profile": "smoke"} if model == "mlp" else {}
    m = Identifier(model=model, **kind).fit(data, inputs="u1", outputs="y1", val=val)
    m.predict(test, steps=2), m.simulate(test), m.score(test)
    assert not list(work.rglob("*")) and not list(tmp.rglob("*"))
    assert m.history_ if model == "mlp" else m.history_ == []
    m.save(work / "m.whiten")
    assert [p.name for p in work.iterdir()] == ["m.whiten"] and not list(tmp.rglob("*"))
    back = Identifier.load(work / "m.whiten")
    assert back.predict(test, steps=3).equals(m.predict(test, steps=3))
    assert back.metrics_ == m.metrics_
    pd.testing.assert_frame_equal(pd.DataFrame(back.history_), pd.DataFrame(m.history_))


@pytest.mark.parametrize("steps", [1, 4, 10])
def test_predict_k_steps_is_the_scored_k_step_error(log, fitted, steps):
    _, _, test = log
    pred = fitted.predict(test, steps=steps)
    assert pred.index.equals(test.index) and list(pred.columns) == ["y1"]
    # a window is lb samples then lf predicted: sample t gets its k-step prediction from the
    # window ending k samples before it, which needs lf - k samples after t
    made = np.zeros(len(test), bool)
    made[10 + steps - 1 : len(test) - (10 - steps)] = True
    np.testing.assert_array_equal(pred["y1"].notna().to_numpy(), made)
    ok = pred["y1"].notna()
    stored = fitted.score(test)["rmse_per_step"][steps - 1][0]
    assert rmse(pred["y1"][ok], test["y1"][ok]) == pytest.approx(stored, rel=1e-5)


def test_simulate_is_the_scored_free_run(log, fitted):
    _, _, test = log
    sim = fitted.simulate(test)
    assert sim.index.equals(test.index)
    assert sim["y1"].iloc[:10].isna().all() and sim["y1"].iloc[10:].notna().all()  # lb = 10
    free = fitted.score(test)["free_run"]
    assert rmse(sim["y1"].iloc[10:], test["y1"].iloc[10:]) == pytest.approx(
        free["rmse"][0], rel=1e-5
    )
    # the first simulated sample is the 1-step prediction from the first window
    assert sim["y1"].iloc[10] == pytest.approx(fitted.predict(test, steps=1)["y1"].iloc[10])


@pytest.mark.parametrize("which", ["onestep", "narx"])
def test_predict_and_simulate_compute_no_metric(log, fitted, monkeypatch, which):
    """`predict` and `simulate` call the predictor alone (no metric, no free run for a k-step
    prediction, no window for a free run), and give what `score`'s path predicted."""
    from whiten import evaluate

    data, val, test = log
    m = fitted if which == "onestep" else Identifier(model="narx").fit(data, "u1", "y1", val=val)
    (_, kstep, free), _ = m._scored(test, "score(data)")  # every metric, and the frames
    pred, sim = m.predict(test, steps=4), m.simulate(test)

    def metric(*args, **kwargs):
        raise AssertionError("a metric was computed")

    for name in ("evaluate_split", "window_metrics", "free_run_scores"):
        monkeypatch.setattr(evaluate, name, metric)
    monkeypatch.setattr(evaluate, "free_run", metric)
    assert m.predict(test, steps=4).equals(pred)
    np.testing.assert_array_equal(pred["y1"], kstep["y1_pred_4"])
    monkeypatch.undo()
    monkeypatch.setattr(evaluate, "window_predictions", metric)
    for name in ("evaluate_split", "window_metrics", "free_run_scores"):
        monkeypatch.setattr(evaluate, name, metric)
    assert m.simulate(test).equals(sim)
    np.testing.assert_array_equal(sim["y1"].iloc[free.index], free["y1_sim"])


def test_an_in_memory_fit_keeps_what_the_run_store_keeps(log, fitted, in_memory):
    """The epoch kept is the lowest validation loss of the history; the smoke profile's
    validation windows (32) are scored; the training input's prewhitening reaches the
    metrics and `score`; the test part is the `test=` frame's, its free run that frame's."""
    from whiten.diagnostics import prewhitening_filter

    data, val, test = log
    val_loss = [r["val_loss"] for r in in_memory.history_]
    assert in_memory.metrics_["best_epoch"] == 1 + int(np.argmin(val_loss))
    splits = in_memory.metrics_["splits"]
    cap = in_memory.config_.settings.max_eval_windows
    assert splits["val"]["n_windows"] == cap < len(val) - 19  # the profile's, of 281
    onestep = splits["val"]["onestep"]
    assert "ccf_white" in onestep  # the training file's input (val is its own frame)
    np.testing.assert_allclose(onestep["prewhiten"][0],
                               prewhitening_filter(data["u1"].to_numpy(float)), atol=1e-8)
    assert "ccf_white" in in_memory.score(test)["onestep"]
    assert_same_numbers(in_memory.score(test), fitted.score(test), rtol=1e-9)
    m = Identifier(formulation="onestep", profile="smoke").fit(data, "u1", "y1", val=val,
                                                               test=test)  # fmt: skip
    free = m.metrics_["splits"]["test_interp"]["free_run"]
    sim = m.simulate(test)["y1"].iloc[10 : 10 + free["steps"]]
    assert rmse(sim, test["y1"].iloc[10 : 10 + free["steps"]]) == pytest.approx(free["rmse"][0])


def test_a_peers_chosen_lag_is_scored_on_the_validation_part(log):
    """The selection score of the lag kept is the geometric mean of the validation metrics the
    peer's metrics.json reports (k-step RMSE, free-run RRSE capped at 1)."""
    from whiten import peers

    data, val, _ = log
    m = Identifier(model="arx").fit(data, "u1", "y1", val=val)
    chosen = next(r for r in m._stored["selection"] if r["lag"] == m._stored["chosen"]["lag"])
    v = m.metrics_["splits"]["val"]
    want, _ = peers.selection_score(v["rmse_norm"], v["free_run"]["rrse"])
    assert chosen["val_score"] == pytest.approx(want, rel=1e-9)


def test_a_frame_too_short_is_named_as_its_argument(log):
    data, _, _ = log
    with pytest.raises(InputError, match=r"^fit\(val=\.\.\.\)"):
        Identifier(profile="smoke").fit(data.iloc[:6], "u1", "y1")


def test_a_refinement_that_does_worse_is_undone_in_memory(log, monkeypatch):
    """`rollout=True` whose second stage diverges (a learning rate 1e4 times the run's) keeps
    the teacher-forced weights: the same predictions as without the refinement, whose epochs
    are not `history_`'s (the first stage's, at the run's learning rate)."""
    from whiten import core

    data, val, test = log
    plain = Identifier(formulation="onestep", profile="smoke").fit(data, "u1", "y1", val=val)
    monkeypatch.setattr(core, "ROLLOUT_LR_FACTOR", 1e4)
    m = Identifier(formulation="onestep", profile="smoke", rollout=True).fit(
        data, "u1", "y1", val=val
    )
    assert m.metrics_["rollout"]["kept"] is False
    np.testing.assert_array_equal(m.predict(test, steps=3), plain.predict(test, steps=3))
    assert m.history_ == plain.history_
    lr = m.config_.budget.lr
    assert all(r["learning_rate"] == pytest.approx(lr) for r in m.history_)


def test_residuals_are_the_one_step_errors_and_their_acf(log, fitted):
    _, _, test = log
    r = fitted.residuals(test)
    e = r.errors["y1"].dropna()
    assert len(e) == len(test) - 10 - 9  # one per window (lb = lf = 10)
    assert e.index[0] == test.index[10]
    pred = fitted.predict(test, steps=1)["y1"]
    np.testing.assert_allclose(e, (test["y1"] - pred).loc[e.index], atol=1e-6)
    np.testing.assert_allclose(r.acf["y1"], sm_acf(e, nlags=len(r.acf) - 1), atol=1e-5)
    assert 0 <= r.ljung_box.loc["y1", "p_value"] <= 1
    fig = r.plot()
    assert len(fig.axes) == 2  # ACF and input CCF


@pytest.mark.parametrize("name", ["arx", "narx"])
def test_a_peer_through_the_api_saves_and_loads(log, tmp_path, name):
    data, val, test = log
    m = Identifier(model=name, profile="smoke").fit(data, inputs="u1", outputs="y1", val=val)
    assert m.metrics_["model"] == name
    m.save(tmp_path / "p.whiten")
    back = Identifier.load(tmp_path / "p.whiten")
    assert repr(back) == repr(m)
    pd.testing.assert_frame_equal(back.simulate(test), m.simulate(test))
    if name == "arx":  # the ARX(2) log: its coefficients are found (normalized units aside)
        assert m.score(test)["rrse_1step"][0] < 0.2


def test_save_and_load_give_the_same_predictions(log, fitted, tmp_path):
    _, _, test = log
    path = fitted.save(tmp_path / "sub" / "m.whiten")
    back = Identifier.load(path)
    pd.testing.assert_frame_equal(back.predict(test, steps=3), fitted.predict(test, steps=3))
    assert back.metrics_ == fitted.metrics_
    assert back.config_ == fitted.config_
    assert back.command == fitted.command.replace(f" --out {fitted._out}", "")  # not kept


def test_a_peer_round_trips_through_json(log):
    data, val, _ = log
    m = Identifier(model="arx", profile="smoke").fit(data, inputs="u1", outputs="y1", val=val)
    peer = m._model.model  # the fitted peer inside its predictor
    again = peers.from_json(json.loads(json.dumps(peers.to_json(peer))))
    x = np.random.default_rng(0).standard_normal((5, 20, 2)).astype("float32")
    np.testing.assert_array_equal(again(x), peer(x))


@pytest.mark.parametrize(
    "make, message",
    [
        (lambda d: Identifier(nx=0, profile="smoke").fit(d, "u1", "y1"), "--nx must be >= 1"),
        (lambda d: Identifier(bogus=1), "unknown option 'bogus'"),
        (
            lambda d: Identifier(formulation="onestep", horizon=20, profile="smoke").fit(
                d, "u1", "y1"
            ),
            "--horizon acts on runs of --formulation simulation only",
        ),
        (lambda d: Identifier().fit(d, "u9", "y1"), "fit(data=...): no column 'u9'"),
        (lambda d: Identifier().fit(d.assign(u1=1.0), "u1", "y1"), "fit(data=...): input"),
        (lambda d: Identifier().predict(d), "not fitted"),
        (lambda d: Identifier.load(__file__), "not a file written by Identifier.save"),
        (lambda d: Identifier(lb="10", profile="smoke").fit(d, "u1", "y1"), "the wrong type"),
        (
            lambda d: Identifier().fit(d.assign(u2=d.u1).rename(columns={"u2": "u1"}), "u1", "y1"),
            "fit(data=...): column 'u1' appears more than once",
        ),
    ],
    ids=["option", "unknown", "ignored", "column", "constant", "unfitted", "load", "type", "twice"],
)
def test_bad_input_is_a_one_line_value_error(log, make, message):
    data, _, _ = log
    with pytest.raises(ValueError, match=None) as info:
        make(data)
    assert isinstance(info.value, InputError)
    text = str(info.value)
    assert message in text and "\n" not in text and "whiten-" not in text  # no working folder


def test_save_load_and_a_short_log_are_one_line_value_errors(log, fitted, tmp_path):
    _, _, test = log
    with zipfile.ZipFile(tmp_path / "bare.whiten", "w") as z:  # a zip of other contents
        z.writestr("identifier.json", json.dumps({"identifier": {}}))
    cases = {
        "not a file written by Identifier.save": lambda: Identifier.load(tmp_path / "bare.whiten"),
        "a folder; give the path of the file to write": lambda: fitted.save(tmp_path),
        "not writable": lambda: fitted.save(tmp_path / "bare.whiten" / "m.whiten"),
        "its residual tests need 22: at least 41 samples": lambda: fitted.predict(test.iloc[:40]),
    }
    for message, call in cases.items():
        with pytest.raises(InputError) as info:
            call()
        assert message in str(info.value) and "\n" not in str(info.value), str(info.value)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["bare.whiten"]


def test_predict_refuses_a_horizon_past_lf(log, fitted):
    with pytest.raises(InputError, match="steps must be an integer in 1..lf = 10"):
        fitted.predict(log[2], steps=11)


def test_a_peer_is_the_cli_peer_and_refuses_the_networks_options(log, tmp_path):
    """`Identifier(model="arx")` is `train.py --model arx`: the same run (the references' data,
    none of the networks' options), the same metrics as the peer train.py fits beside the
    networks; an option that acts on networks only is refused in one line, as on the CLI."""
    data, val, _ = log
    m = Identifier(model="arx", profile="smoke", lb=12)
    m.fit(data, inputs="u1", outputs="y1", val=val, out=tmp_path / "api")
    files = tmp_path / "api" / "logs" / "log"
    argv = [
        "--system", "csv", "--data", str(files / "data.csv"), "--val", str(files / "val.csv"),
        "--test", str(files / "test.csv"), "--inputs", "u1", "--outputs", "y1", "--name", "log",
        "--model", "linear", "--loss", "mse", "--seeds", "0", "--profile", "smoke", "--lb", "12",
        "--out", str(tmp_path / "cli"), "--no-report", "--quiet",
    ]  # fmt: skip
    assert train.main(argv) == 0
    (path,) = (tmp_path / "cli/runs/log").glob("arx*/mse/seed0/metrics.json")
    cli = json.loads(path.read_text())
    assert m.metrics_["splits"] == cli["splits"]
    assert m.config_.budget is None and m.config_.model.name == "arx"
    assert "--model arx" in m.command and plan.expand(parse_args(shlex.split(m.command)[2:])) == [
        m.config_
    ]
    assert parse_args(shlex.split(m.command)[2:]).report is False  # the run alone, no tables
    for option, flag in (("delta", True), ("dropout", 0.1), ("width", 32), ("rollout", True),
                         ("nx", 4), ("lr", 0.01), ("batch_size", 8), ("epochs", 5),
                         ("es_patience", 3), ("lr_patience", 2), ("select", "loss"),
                         ("check_every", 10)):  # fmt: skip
        with pytest.raises(InputError) as info:
            Identifier(model="arx", profile="smoke", **{option: flag}).fit(data, "u1", "y1")
        assert "\n" not in str(info.value) and option.replace("_", "-") in str(info.value)


def test_a_run_folder_of_train_py_loads_as_an_identifier(log, fitted, tmp_path):
    """The run a log's REPORT.md names, a network's or a peer's, loads from its folder and
    predicts as the same run fitted through the API; a folder that is not a run is one line."""
    data, val, test = log
    files = Path(fitted.config_.data.log.data).parent
    argv = [
        "--system", "csv", "--data", str(files / "data.csv"), "--val", str(files / "val.csv"),
        "--test", str(files / "test.csv"), "--inputs", "u1", "--outputs", "y1", "--name", "log",
        "--model", "mlp", "--formulation", "onestep", "--loss", "mse", "--seeds", "0",
        "--profile", "smoke", "--out", str(tmp_path / "cli"), "--no-report", "--quiet",
    ]  # fmt: skip
    assert train.main(argv) == 0
    runs = tmp_path / "cli" / "runs" / "log"
    net = Identifier.from_run(runs / "mlp-onestep-arxlin" / "mse" / "seed0")
    pd.testing.assert_frame_equal(net.predict(test, steps=10), fitted.predict(test, steps=10))
    assert_made_by_its_command(net)
    narx = Identifier.from_run(runs / "narx" / "mse" / "seed0")
    api = Identifier(model="narx", profile="smoke").fit(data, inputs="u1", outputs="y1", val=val)
    assert repr(narx) == repr(api)
    pd.testing.assert_frame_equal(narx.simulate(test), api.simulate(test))
    with pytest.raises(InputError, match="no config.json"):
        Identifier.from_run(tmp_path)


def test_a_loaded_run_keeps_the_options_it_was_trained_with(log, fitted, tmp_path):
    """from_run gives the Identifier that fits the run: its options (here a CSV default's
    --rollout, a width and a look-back), not the defaults."""
    files = Path(fitted.config_.data.log.data).parent
    argv = [
        "--system", "csv", "--data", str(files / "data.csv"), "--val", str(files / "val.csv"),
        "--inputs", "u1", "--outputs", "y1", "--name", "log", "--formulation", "onestep",
        "--model", "mlp", "--rollout", "--width", "16", "--lb", "4", "--loss", "mse",
        "--batch=64",  # an abbreviation, which train.py's parser takes
        "--seeds", "0", "--profile", "smoke", "--out", str(tmp_path), "--no-report", "--quiet",
    ]  # fmt: skip
    assert train.main(argv) == 0
    net = Identifier.from_run(
        tmp_path / "runs/log/mlp-lb4-lf10-onestep-arxlin-rollout-wd16/mse/seed0"
    )
    assert repr(net) == repr(Identifier(formulation="onestep", loss="mse", lb=4, width=16,
                                        rollout=True, batch_size=64))  # fmt: skip
    assert net.options == {"lb": 4, "width": 16, "rollout": True, "batch_size": 64}
    arx = Identifier.from_run(tmp_path / "runs/log/arx-lb4-lf10/mse/seed0")  # fitted beside it
    assert arx.options == {"lb": 4}  # the network-only options dropped, and it trains none


def test_a_loaded_run_leaves_out_the_options_that_act_on_its_neighbours(log, fitted, tmp_path):
    """`--model mlp,linear --width 16 --dropout 0.1 --loss mse+ljb --ljb-weight 0.01`: the
    linear MSE baseline loads (its stored width, dropout and weight are the command's, which
    act on the MLP and the LJB runs) without them, predicts, and fits again."""
    files = Path(fitted.config_.data.log.data).parent
    argv = [
        "--system", "csv", "--data", str(files / "data.csv"), "--val", str(files / "val.csv"),
        "--inputs", "u1", "--outputs", "y1", "--name", "log", "--formulation", "window",
        "--model", "mlp,linear", "--width", "16", "--dropout", "0.1", "--loss", "mse+ljb",
        "--ljb-weight", "0.01", "--seeds", "0", "--profile", "smoke", "--out", str(tmp_path),
        "--no-references", "--no-report", "--quiet",
    ]  # fmt: skip
    assert train.main(argv) == 0
    linear = Identifier.from_run(tmp_path / "runs/log/linear/mse/seed0")  # no dropout in it
    assert linear.options == {} and linear.model == "linear"
    assert linear.predict(log[2], steps=1).notna().any().all()
    mlp = Identifier.from_run(tmp_path / "runs/log/mlp-do0.1-wd16/mse/seed0")
    assert mlp.options == {"width": 16, "dropout": 0.1}  # the baseline: no LJB weight
    ljb = Identifier.from_run(tmp_path / "runs/log/mlp-do0.1-wd16/mse+ljb-w0.01/seed0")
    assert ljb.options == {"width": 16, "dropout": 0.1, "ljb_weight": 0.01}
    data, val, _ = log
    assert mlp.fit(data, "u1", "y1", val=val) is mlp  # options that act: accepted again


def test_a_run_without_a_logs_default_gives_its_option(log, fitted, tmp_path):
    """A log's one-step MLP trained without the ARX start (`arx_linear=False`, against the log's
    default) loads with that option, and its command gives `--no-arx-linear`; one trained with
    the default gives neither (a run made before the option existed: test_csv_log)."""
    data, val, _ = log
    m = Identifier(formulation="onestep", profile="smoke", arx_linear=False)
    m.fit(data, "u1", "y1", val=val, out=tmp_path)
    back = Identifier.from_run(m._folder)
    assert back.options == {"arx_linear": False} and back.config_.model.arx_linear is False
    assert " --no-arx-linear" in back.command
    assert_made_by_its_command(back)
    assert fitted.options == {} and "arx-linear" not in fitted.command
    assert Identifier.load(m.save(tmp_path / "m.whiten")).options == {"arx_linear": False}


def test_fit_refuses_other_data_under_a_kept_logs_name(log, tmp_path):
    data, val, _ = log
    Identifier(model="arx", profile="smoke").fit(data, "u1", "y1", val=val, out=tmp_path)
    other = data.assign(y1=data["y1"] * 2)
    with pytest.raises(InputError, match="already holds a log of that name made from other data"):
        Identifier(model="narx", profile="smoke").fit(other, "u1", "y1", val=val, out=tmp_path)
    Identifier(model="narx", profile="smoke").fit(other, "u1", "y1", val=val, out=tmp_path,
                                                  name="other")  # fmt: skip


def test_a_time_column_in_epoch_seconds_keeps_its_samples(log):
    data, val, test = log
    shift = lambda f: f.assign(t=1.7e9 + f["t"])  # noqa: E731 (dt 0.01 s at 1.7e9 s)
    m = Identifier(model="arx", profile="smoke").fit(shift(data), "u1", "y1", val=shift(val))
    plain = Identifier(model="arx", profile="smoke").fit(data, "u1", "y1", val=val)
    assert m.metrics_["splits"] == plain.metrics_["splits"]
    pd.testing.assert_frame_equal(m.simulate(shift(test)), plain.simulate(test))


def test_the_fitted_config_is_the_sized_one(log, fitted, tmp_path):
    data, val, _ = log
    m = Identifier(formulation="simulation", epochs=3, horizon=8).fit(data, "u1", "y1", val=val,
                                                                      out=tmp_path / "out")
    assert m.config_.budget.batch_size == 16 and m.config_.budget.epochs == 3
    assert m.metrics_["epochs_run"] <= 3
    back = Identifier.load(m.save(tmp_path / "m.whiten"))
    assert back.config_ == m.config_
    assert Identifier.from_run(m._folder).options == {"epochs": 3, "horizon": 8}  # not the rule's


def test_a_run_made_under_an_older_size_rule_keeps_its_budget(log, tmp_path, monkeypatch):
    """A quick-profile run whose batch the size rule chose, loaded after the rule has changed
    (here: today's rule gives twice the batch): `command`, `from_run` and `load` give the budget
    it was trained with, so that today's train.py trains it as it was; under the rule it was
    made with, nothing is added."""
    from whiten import plan

    data, val, _ = log
    m = Identifier(formulation="onestep", profile="quick", epochs=1, es_patience=1,
                   lr_patience=1).fit(data, "u1", "y1", val=val, out=tmp_path)  # fmt: skip
    then = m.config_.budget.batch_size
    assert "--batch-size" not in m.command and "batch_size" not in m.options_
    assert_made_by_its_command(m)
    saved = m.save(tmp_path / "run.whiten")

    rule = plan.training_budget  # the size rule, where plan.expand applies it
    monkeypatch.setattr(
        plan, "training_budget", lambda n, simulation=False, checked=False, check_every=None: {
            **rule(n, simulation, checked, check_every),
            "batch_size": 2 * rule(n, simulation, checked, check_every)["batch_size"],
        },
    )  # fmt: skip
    assert f" --batch-size {then} " in m.command
    assert_made_by_its_command(m)  # under today's rule
    back = Identifier.from_run(m._folder)
    assert back.options == {"epochs": 1, "es_patience": 1, "lr_patience": 1, "batch_size": then}
    assert back.command == m.command
    assert Identifier.load(saved).options["batch_size"] == then


def test_an_older_rules_budget_is_given_to_that_run_alone(log, fitted, tmp_path, monkeypatch):
    """The command of a run trained under an older size rule by a command that made others
    too (a log's two formulations, two losses, two seeds) trains that run alone at its budget,
    and train.py takes it: the options of the command that act on none of that run (the
    one-step MLP's --dropout for the simulation model, --ljb-weight for an MSE run) are left
    out, as train.py would refuse them."""
    from whiten import plan

    files = Path(fitted.config_.data.log.data).parent
    argv = [
        "--system", "csv", "--data", str(files / "data.csv"), "--val", str(files / "val.csv"),
        "--inputs", "u1", "--outputs", "y1", "--name", "log", "--loss", "mse+ljb",
        "--ljb-weight", "0.01", "--dropout", "0.1", "--seeds", "0-1", "--epochs", "1",
        "--out", str(tmp_path), "--no-references", "--no-report", "--quiet",
    ]  # fmt: skip
    assert train.main(argv) == 0
    runs = tmp_path / "runs/log"
    folders = {
        ("onestep", "mse+ljb", 1): next(runs.glob("mlp-do0.1-onestep-arxlin/mse+ljb*/seed1")),
        ("simulation", "mse", 0): runs / "mlp-sim/mse/seed0",
    }
    for folder in folders.values():  # the command of that run alone
        assert_made_by_its_command(Identifier.from_run(folder))
    rule = plan.training_budget  # the size rule, where plan.expand applies it
    monkeypatch.setattr(
        plan, "training_budget", lambda n, simulation=False, checked=False, check_every=None: {
            **rule(n, simulation, checked, check_every),
            "batch_size": 2 * rule(n, simulation, checked, check_every)["batch_size"],
        },
    )  # fmt: skip
    for (formulation, loss, seed), folder in folders.items():
        net = Identifier.from_run(folder)
        run = assert_made_by_its_command(net)
        assert (run.formulation, run.loss.name, run.seed) == (formulation, loss, seed)
        onestep = formulation == "onestep"
        assert (getattr(run.model, "dropout", 0.0), getattr(run.model, "arx_linear", False)) == (
            0.1 if onestep else 0.0, onestep)  # fmt: skip


def test_the_other_models_of_an_mlp_list_load_without_its_mlp_options(log, fitted, tmp_path):
    """A one-step command of `--model mlp,linear` on a log starts the mlp from the ARX fit
    (`--arx-linear`, the log's default) and gives it `--width`; both act on the mlp alone, so
    the linear run loads (from_run, predict.py) as a run without them, and predicts as the
    same model fitted alone."""
    data, val, test = log
    files = Path(fitted.config_.data.log.data).parent
    argv = [
        "--system", "csv", "--data", str(files / "data.csv"), "--val", str(files / "val.csv"),
        "--inputs", "u1", "--outputs", "y1", "--name", "log", "--formulation", "onestep",
        "--model", "mlp,linear", "--width", "16", "--loss", "mse", "--seeds", "0",
        "--profile", "smoke", "--out", str(tmp_path), "--no-references", "--no-report",
        "--quiet",
    ]  # fmt: skip
    assert train.main(argv) == 0
    linear = Identifier.from_run(tmp_path / "runs/log/linear-onestep/mse/seed0")
    model = linear.config_.model
    assert (model.arx_linear, model.width, linear.options) == (False, 64, {})
    alone = Identifier(formulation="onestep", model="linear", profile="smoke").fit(
        data, "u1", "y1", val=val
    )
    np.testing.assert_allclose(linear.predict(test), alone.predict(test), rtol=1e-3, atol=1e-5)


def assert_made_by_its_command(m):
    """`m.command` makes the run `m` holds and no other (train.py's expansion, sized by its
    training windows); returns it."""
    from whiten import command, plan

    cfg = command.parse_args(m.command.split()[2:])
    n = m._stored["n_train_windows"]
    assert plan.expand(cfg, lambda _: n) == [m.config_]
    return m.config_


def test_compare_draws_each_models_free_run_and_fit(log, fitted):
    """`compare(df, other)`: the measured output against both free runs over the samples both
    simulate, each legend naming its model's fit, 100 (1 - the free run's RRSE of `score`)."""
    data, val, test = log
    peer = Identifier(model="arx", profile="smoke").fit(data, "u1", "y1", val=val)
    fig = fitted.compare(test, peer)
    full, zoom, err = fig.axes
    legend = [t.get_text() for t in zoom.get_legend().get_texts()]
    assert legend[0] == "measured" and len(legend) == 3
    for m, text in zip((fitted, peer), legend[1:], strict=True):
        fit = 100 * (1 - m.score(test)["free_run"]["rrse"][0])
        assert text.startswith(m._label()) and text.endswith(f"(fit {fit:.1f}%)")
    sim = fitted.simulate(test)["y1"]
    np.testing.assert_allclose(full.lines[1].get_ydata(), sim[sim.notna()])
    with pytest.raises(InputError, match="compare"):
        fitted.compare(test.drop(columns="y1"))


def test_seeds_keep_the_lowest_validation_score_and_report_the_spread(log, in_memory, tmp_path):
    """`seeds=`: each seed is the one-seed fit (seed 0's numbers are `in_memory`'s), the kept
    seed has the lowest validation score, and the spread is the test free run's median, min and
    max over the seeds; the table survives save and load."""
    data, val, test = log
    m = Identifier(formulation="onestep", profile="smoke", seeds=[1, 0, 2]).fit(
        data, inputs="u1", outputs=["y1"], val=val, test=test
    )
    table = m.seeds_.set_index("seed")
    assert list(table.index) == [1, 0, 2] and table["kept"].sum() == 1
    one = Identifier(formulation="onestep", profile="smoke", seed=0).fit(
        data, inputs="u1", outputs=["y1"], val=val, test=test
    )
    free = one.metrics_["splits"]["test_interp"]["free_run"]["rrse"]
    np.testing.assert_allclose(table.loc[0, "test_free_run_rrse"], free, rtol=1e-12)
    v = one.metrics_["splits"]["val"]
    score = peers.selection_score(v["rmse_norm"], v["free_run"]["rrse"])[0]
    assert table.loc[0, "val_score"] == pytest.approx(score, rel=1e-12)
    assert len(set(table["val_score"])) == 3  # the scores differ, so the choice is a real one
    kept = int(table["val_score"].idxmin())
    assert table.loc[kept, "kept"] and m.seed == kept
    assert m.metrics_["seed"] == kept  # the Identifier is the kept seed's run
    spread = m.seed_spread().loc["y1"]
    per_seed = np.array([r[0] for r in table["test_free_run_rrse"]])
    assert spread["median"] == pytest.approx(np.median(per_seed))
    assert (spread["min"], spread["max"]) == (per_seed.min(), per_seed.max())
    assert spread["kept"] == per_seed[list(table.index).index(kept)]
    assert spread["kept_fit_percent"] == pytest.approx(100 * (1 - spread["kept"]))
    back = Identifier.load(m.save(tmp_path / "m.whiten"))
    assert back.seed == kept and back.seeds_["val_score"].tolist() == m.seeds_["val_score"].tolist()
    assert back.seed_spread().equals(m.seed_spread())


@pytest.mark.parametrize("seeds", [1, 0, "0-2", [0, 0], [0, -1], True, 2.5, [0, 1.0]])
def test_bad_seeds_are_a_one_line_value_error(seeds):
    with pytest.raises(InputError, match=r"^Identifier: seeds=.*a number of seeds"):
        Identifier(seeds=seeds)


def test_seed_spread_needs_seeds(in_memory):
    with pytest.raises(InputError, match="fit with seeds="):
        in_memory.seed_spread()


def test_seeds_with_a_seed_or_for_a_peer_are_refused():
    assert Identifier(seeds=np.int64(2)).seeds == [0, 1]
    for kwargs in ({"seed": 3}, {"model": "arx"}):
        with pytest.raises(InputError, match="seeds= trains a network's seeds in place of seed="):
            Identifier(seeds=2, **kwargs)


def test_a_seed_that_fails_is_the_worst_not_the_end(log, monkeypatch):
    """A seed whose loss became NaN scores inf and the others are kept; only every seed failing
    raises."""
    data, val, _ = log
    fit = Identifier.fit

    def fails_for_odd_seeds(self, *args, **kwargs):
        if self.seeds is None and self.seed % 2:
            raise RuntimeError("the run failed: loss became NaN/inf at epoch 1")
        return fit(self, *args, **kwargs)

    monkeypatch.setattr(Identifier, "fit", fails_for_odd_seeds)
    m = Identifier(formulation="onestep", profile="smoke", seeds=[1, 0]).fit(
        data, inputs="u1", outputs=["y1"], val=val
    )
    table = m.seeds_.set_index("seed")
    assert table.loc[1, "val_score"] == float("inf") and table.loc[0, "kept"] and m.seed == 0
    assert m.seed_spread().loc["y1", "seeds"] == 1  # the failed seed has no free run
    with pytest.raises(RuntimeError, match="loss became NaN"):
        Identifier(formulation="onestep", profile="smoke", seeds=[1, 3]).fit(
            data, inputs="u1", outputs=["y1"], val=val
        )


def test_a_first_fit_sets_train_pys_threads(tmp_path):
    """In a fresh process, `fit` leaves TensorFlow on `pools.RUN_THREADS` intra-op threads and
    one inter-op thread, as train.py trains (its numbers depend on them)."""
    import subprocess
    import sys

    root = Path(__file__).resolve().parents[1]
    code = (
        "import tensorflow as tf\n"
        "from tests.test_csv_log import arx_log\n"
        "from whiten import Identifier, pools\n"
        "Identifier(formulation='onestep', profile='smoke').fit(arx_log(n=600, seed=3), 'u1',"
        " 'y1')\n"
        "t = tf.config.threading\n"
        "print(t.get_intra_op_parallelism_threads(), t.get_inter_op_parallelism_threads(),"
        " pools.RUN_THREADS)\n"
    )
    done = subprocess.run([sys.executable, "-c", code], cwd=root, capture_output=True, text=True,
                          check=False)  # fmt: skip
    assert done.returncode == 0, done.stderr[-2000:]
    intra, inter, run_threads = map(int, done.stdout.split()[-3:])
    assert (intra, inter) == (run_threads, 1)
