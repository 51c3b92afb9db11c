"""Models, the training CLI end to end (smoke profile), resume, determinism and bad input."""

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import keras
import numpy as np
import pytest

from whiten import checkpoint, cli, command, machine, plan, run_folders, train
from whiten.data_gen import generate_dataset
from whiten.models import MODELS, ModelConfig

ROOT = Path(__file__).resolve().parents[1]
SIZES = {"train": 800, "val": 400, "test_interp": 400, "test_extrap": 400}


@pytest.fixture(scope="session")
def pendulum_dir(tmp_path_factory):
    return generate_dataset("pendulum", tmp_path_factory.mktemp("data") / "pendulum", 0, SIZES)


def smoke_args(data_dir, out, *extra):
    return [
        "--system",
        "pendulum",
        "--profile",
        "smoke",
        "--data-dir",
        str(data_dir),
        "--out",
        str(out),
        "--quiet",
        "--no-references",  # the peers have their own tests (tests/test_peers.py)
        *extra,
    ]


@pytest.mark.parametrize("name", [m for m in MODELS if m != "autoencoder"])
def test_models_build_with_paper_sizes_and_map_shapes(name):
    model = MODELS[name](ModelConfig(), (20, 5), (10, 3))
    assert model.output_shape == (None, 10, 3)
    x = np.random.default_rng(0).standard_normal((4, 20, 5)).astype("float32")
    assert model(x).shape == (4, 10, 3)
    bns = [lay for lay in model.layers if isinstance(lay, keras.layers.BatchNormalization)]
    assert len(bns) == (0 if name in ("linear", "mlp") else 5)  # mlp: ours, not the paper's
    hidden = {
        "dense": keras.layers.Dense,
        "rnn": keras.layers.SimpleRNN,
        "cnn": keras.layers.Conv1D,
        "lstm": keras.layers.LSTM,
    }
    if name in hidden:
        layers = [lay for lay in model.layers if type(lay) is hidden[name] and lay.name != "head"]
        assert len(layers) == 5
        width = {"dense": "units", "rnn": "units", "lstm": "units", "cnn": "filters"}[name]
        assert {getattr(lay, width) for lay in layers} == {train_units(name)}
    # Only the head follows the last BatchNormalization: no normalization on the final layer.
    assert not isinstance(model.layers[-2], keras.layers.BatchNormalization) or name == "linear"


def test_the_mlp_is_a_linear_map_plus_its_tanh_layers():
    """`z -> W z + b + head(tanh(tanh(z)))` on the flattened window z, recomputed from the
    layers' weights; with the head zeroed the MLP is exactly the linear map (an ARX)."""
    model = MODELS["mlp"](ModelConfig(), (6, 3), (4, 2))
    x = np.random.default_rng(0).standard_normal((5, 6, 3)).astype("float32")
    z = x.reshape(5, -1)
    h1, h2 = (model.get_layer(f"dense_{i}").get_weights() for i in (0, 1))
    tanh_net = np.tanh(np.tanh(z @ h1[0] + h1[1]) @ h2[0] + h2[1])
    w, b = model.get_layer("linear").get_weights()
    hw, hb = model.get_layer("head").get_weights()
    np.testing.assert_allclose(
        model(x), (z @ w + b + tanh_net @ hw + hb).reshape(5, 4, 2), rtol=1e-5, atol=1e-5
    )
    model.get_layer("head").set_weights([0 * hw, 0 * hb])
    np.testing.assert_allclose(model(x), (z @ w + b).reshape(5, 4, 2), rtol=1e-5, atol=1e-6)


def train_units(name):
    return {"dense": 256, "rnn": 50, "lstm": 50, "cnn": 128}[name]


def test_regularizer_options_reach_the_layers():
    model = MODELS["lstm"](
        ModelConfig(dropout=0.1, recurrent_dropout=0.25, l2=1e-3), (10, 4), (10, 2)
    )
    lstm = [lay for lay in model.layers if isinstance(lay, keras.layers.LSTM)]
    assert all(lay.dropout == 0.1 and lay.recurrent_dropout == 0.25 for lay in lstm)
    assert all(lay.kernel_regularizer is not None for lay in lstm)
    assert len(model.losses) > 0  # L2 penalties are collected


def test_smoke_run_writes_a_complete_run_and_a_table(pendulum_dir, tmp_path, capsys):
    out = tmp_path / "res"
    assert train.main(smoke_args(pendulum_dir, out, "--model", "dense", "--loss", "mse+ljb")) == 0
    runs = sorted((out / "runs" / "pendulum" / "dense").glob("*/seed0"))
    assert [p.parent.name for p in runs] == ["mse", "mse+ljb-w0.001"]
    for run in runs:
        assert sorted(p.name for p in run.iterdir()) == [
            "config.json",
            "free_run_test_extrap.csv",  # each test split's free run (the compare figure)
            "free_run_test_interp.csv",
            "history.csv",
            "metrics.json",
            "model.keras",
            "normalization.json",
        ]
        m = json.loads((run / "metrics.json").read_text())
        assert m["status"] == "ok" and set(m["splits"]) == {"val", "test_interp", "test_extrap"}
        assert m["machine"] == machine.machine()  # where its digits come from
        s = m["splits"]["test_extrap"]
        assert len(s["rmse"]) == 3 and np.all(np.isfinite(s["rmse"]))
        assert np.array(s["rmse_per_step"]).shape == (10, 3)
        assert 0 <= min(s["onestep"]["lb_pvalue"]) <= 1
        cfg = json.loads((run / "config.json").read_text())
        assert cfg["model"] == "dense" and cfg["batch_size"] == 512
        model = keras.models.load_model(run / "model.keras")  # no custom_objects needed
        assert model.output_shape == (None, 10, 3)
    table = (out / "tables" / "pendulum_test_extrap.md").read_text()
    assert "| Dense (LJB) |" in table and "Paper, Table 2" in table
    assert not list(out.rglob("*.partial"))
    assert "done" in capsys.readouterr().out


def test_rerun_skips_finished_runs(pendulum_dir, tmp_path, capsys):
    args = smoke_args(pendulum_dir, tmp_path, "--model", "dense", "--loss", "mse", "--no-report")
    assert train.main(args) == 0
    metrics = tmp_path / "runs/pendulum/dense/mse/seed0/metrics.json"
    before = metrics.stat().st_mtime_ns
    capsys.readouterr()
    assert train.main(args) == 0
    assert "skip" in capsys.readouterr().out
    assert metrics.stat().st_mtime_ns == before
    # The same folder with another recipe is neither skipped as if it matched nor overwritten.
    assert train.main([*args, "--lr", "0.003"]) == 2
    err = capsys.readouterr().err.strip()
    assert "\n" not in err and "another recipe" in err and "learning_rate 0.01 (now 0.003)" in err
    assert metrics.stat().st_mtime_ns == before
    # Raising --epochs is not a new recipe: the finished run is still skipped.
    assert train.main([*args, "--epochs", "3"]) == 0
    assert "skip" in capsys.readouterr().out


def test_same_seed_gives_the_same_metrics_on_cpu(pendulum_dir, tmp_path):
    for name in ("a", "b"):
        args = smoke_args(
            pendulum_dir,
            tmp_path / name,
            "--model",
            "lstm",
            "--loss",
            "mse+ljb",
            "--no-baseline",
            "--no-report",
        )
        assert train.main(args) == 0
    ma, mb = (json.loads(next((tmp_path / n).rglob("metrics.json")).read_text()) for n in "ab")
    assert ma["splits"] == mb["splits"]
    args[args.index("--no-report")] = "--seeds=1"
    assert train.main([*args, "--no-report"]) == 0
    mc = json.loads(next((tmp_path / "b").rglob("seed1/metrics.json")).read_text())
    assert mc["seed"] == 1 and mc["splits"]["val"]["rmse"] != ma["splits"]["val"]["rmse"]


FORMULATIONS = [  # (run folder, options): the window formulation and the simulation model
    ("dense", ["--model", "dense"]),
    ("mlp-sim-T12", ["--formulation", "simulation", "--horizon", "12"]),
]


@pytest.mark.parametrize("folder, options", FORMULATIONS)
def test_nan_loss_marks_the_run_failed(pendulum_dir, tmp_path, folder, options):
    args = smoke_args(
        pendulum_dir,
        tmp_path,
        *options,
        "--loss",
        "mse",
        "--lr",
        "1e30",
        "--epochs",
        "2",
        "--no-report",
    )
    assert train.main(args) == 0
    m = json.loads((tmp_path / f"runs/pendulum/{folder}/mse/seed0/metrics.json").read_text())
    assert m["status"] == "failed" and "NaN" in m["reason"]


def start_train(args, stderr=subprocess.DEVNULL):
    """train.py in a child process, as a user would start it (to be killed by the test)."""
    env = dict(os.environ, TF_CPP_MIN_LOG_LEVEL="3")
    cmd = [sys.executable, "train.py", *args]
    return subprocess.Popen(cmd, cwd=ROOT, env=env, stdout=subprocess.DEVNULL, stderr=stderr)


@pytest.mark.parametrize("folder, options", FORMULATIONS)
def test_killed_run_resumes_from_its_last_epoch(pendulum_dir, tmp_path, capsys, folder, options):
    args = smoke_args(
        pendulum_dir,
        tmp_path,
        *options,
        "--loss",
        "mse",
        "--epochs",
        "400",
        "--es-patience",
        "1000",
        "--no-report",
    )
    proc = start_train(args)
    history = tmp_path / f"runs/pendulum/{folder}/mse/seed0.partial/history.csv"
    deadline = time.time() + 120
    while time.time() < deadline:
        if history.exists() and len(history.read_text().splitlines()) >= 4:
            break
        time.sleep(0.2)
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    rows_before = history.read_text().splitlines()
    done_before = len(rows_before) - 1
    assert done_before >= 3
    assert not (tmp_path / f"runs/pendulum/{folder}/mse/seed0").exists()  # no half-written run
    state_json = history.parent / "backup/state.json"
    state = json.loads(state_json.read_text())
    assert 0 < state["seconds"] < 120  # the finished epochs' training time, kept
    assert state["machines"] == [machine.machine()]
    other = {**machine.machine(), "cpu": "another CPU"}
    # as if they had taken long, on another machine
    state_json.write_text(json.dumps({**state, "seconds": 1e6, "machines": [other]}))
    # Resume with a short budget: it must pick up after the epochs already done, and say so.
    args[args.index("400")] = str(done_before + 2)
    assert train.main(args) == 0
    partial = history.parent
    assert f"resume {partial} after epoch {state['epoch']} of {done_before + 2}\n" in (
        capsys.readouterr().out
    )
    run = tmp_path / f"runs/pendulum/{folder}/mse/seed0"
    m = json.loads((run / "metrics.json").read_text())
    assert m["resumed"] is True
    assert 1e6 < m["train_seconds"] < 1e6 + 120  # the epochs before the kill count too
    assert (m["machines_before"], m["machine"]) == ([other], machine.machine())
    rows = (run / "history.csv").read_text().splitlines()
    epochs = [int(line.split(",")[0]) for line in rows[1:]]
    assert epochs == list(range(done_before + 2))  # continued, not restarted
    assert rows[: len(rows_before)] == rows_before  # the pre-kill rows, unchanged
    assert m["epochs_run"] == done_before + 2


def test_a_log_file_gets_one_line_per_epoch(pendulum_dir, tmp_path, capsys):
    args = smoke_args(pendulum_dir, tmp_path, "--model", "dense", "--loss", "mse", "--no-report")
    args.remove("--quiet")
    assert train.main(args) == 0  # stdout is captured: not a terminal
    out = capsys.readouterr().out
    assert "Epoch 1/2" in out and "Epoch 2/2" in out
    assert "\r" not in out and "\x1b" not in out and "━" not in out  # no live progress bar
    assert checkpoint.verbosity(command.parse_args(args).quiet) == 2
    assert checkpoint.verbosity(command.parse_args([*args, "--quiet"]).quiet) == 0


@pytest.mark.parametrize(
    "extra,match",
    [
        (["--system", "moon"], "invalid choice"),
        (["--model", "transformer"], "--model"),
        (["--loss", "mae"], "--loss"),
        (["--ljb-weight", "-1"], "--ljb-weight"),
        (["--lags", "10"], "--lags"),
        (["--seeds", "a-b"], "--seeds"),
        (["--dropout", "1.5"], "--dropout"),
        (["--formulation", "twostep"], "--formulation: unknown 'twostep'"),
        (["--process-noise", "-0.1"], "--process-noise"),
        (["--process-noise", "0.3"], "made with process noise 0, not 0.3"),  # the data's own
        (["--system", "dc_motor", "--process-noise", "0.1"], "pendulum option"),
        (["--model", "lstm", "--width", "128"], "--width acts on --model mlp only"),
        (["--rollout"], "--rollout acts on --formulation onestep"),
        (["--formulation", "window,simulation", "--rollout"], "--rollout acts on --formulation"),
        # an option that acts on none of the runs is refused, not dropped (ignored_options)
        (["--nx", "4"], "--nx acts on runs of --formulation simulation only"),
        (["--formulation", "onestep", "--horizon", "20"], "--horizon acts on runs of"),
        (["--loss", "mse", "--ljb-weight", "0.01"], "--ljb-weight acts on runs of an LJB"),
        (["--loss", "mse", "--estimator", "window"], "--estimator acts on runs of an LJB"),
        (["--model", "dense,mlp", "--recurrent-dropout", "0.25"], "--recurrent-dropout acts"),
        (
            ["--formulation", "simulation", "--dropout", "0.1"],
            "--dropout acts on runs of the time-series window and one-step networks other than "
            "linear only",
        ),
        (["--model", "linear", "--dropout", "0.1"], "--dropout acts on runs of"),
        (["--formulation", "simulation", "--l2", "1e-3"], "--l2 acts on runs of the time-series"),
        (["--system", "cifar10", "--l2", "1e-3"], "--l2 acts on runs of the time-series window"),
        (["--noise", "0.1"], "--noise acts on runs of --system cifar10 only"),
        (
            ["--system", "cifar10", "--formulation", "simulation", "--model", "autoencoder"],
            "--formulation simulation is for time series; --system cifar10 trains its autoencoder",
        ),
        (["--spatial-lag", "3"], "--spatial-lag acts on runs of an LJB loss on cifar10 only"),
        (["--loss", "mse", "--lags", "3"], "--lags acts on runs of an LJB loss on a time series"),
        (["--loss", "mse", "--lf", "1"], "--lf must be >= 2"),  # no lag-1 score to take
        (["--formulation", "onestep", "--rollout", "--lb", "1"], "--rollout needs --lb >= 2"),
        (
            ["--formulation", "onestep", "--rollout", "--no-future-inputs"],
            "--rollout recurses with the known future inputs",
        ),
    ],
)
def test_bad_invocations_exit_2_with_one_line(pendulum_dir, tmp_path, capsys, extra, match):
    assert train.main(smoke_args(pendulum_dir, tmp_path, *extra)) == 2
    err = capsys.readouterr().err.strip()
    assert match in err and len(err.splitlines()) == 1 and err.startswith("train.py: error:")
    assert not (tmp_path / "runs").exists()


@pytest.mark.parametrize(
    "argv",
    [
        ["--formulation", "onestep", "--model", "lstm", "--recurrent-dropout", "0.25"],
        ["--formulation", "window,simulation", "--model", "mlp", "--nx", "4", "--l2", "1e-3"],
        ["--model", "mlp,linear", "--dropout", "0.1", "--loss", "mse+ljb", "--estimator", "window"],
        ["--system", "cifar10", "--spatial-lag", "3"],  # on its MSE+LJB run
        ["--lf", "4", "--loss", "mse"],  # an MSE run's lags: none to check against --lf
    ],
)
def test_an_option_that_acts_on_one_of_the_runs_is_taken(argv):
    assert command.ignored_options(command.parse_args(argv)) == []


def test_every_run_is_scored_over_the_same_lags(pendulum_dir, tmp_path):
    """The tables' ΣAutoCorr and Ljung-Box Q sum lags 1-5 for every run: the MSE baseline of
    `--lags 3` (trained as the plain one: its loss has no lags) scores as the plain one does."""
    scores = []
    for out, loss in (("plain", ["--loss", "mse"]), ("l3", ["--loss", "mse+ljb", "--lags", "3"])):
        args = smoke_args(pendulum_dir, tmp_path / out, "--model", "dense", "--no-report", *loss)
        assert train.main(args) == 0
        run = tmp_path / out / "runs/pendulum/dense/mse/seed0"
        scores.append(json.loads((run / "metrics.json").read_text())["splits"]["test_interp"])
    plain, l3 = scores
    assert l3["rmse"] == plain["rmse"]  # the same training
    assert l3["sum_autocorr"] == plain["sum_autocorr"] and l3["ljb_q"] == plain["ljb_q"]
    cfg = command.parse_args(["--lf", "4", "--loss", "mse"])
    run = plan.expand(cfg)[0]
    assert run.window.score_lags == 3 == run_folders.RunKey.of(run).score_lags


def test_a_stored_command_is_read_again_without_the_check():
    """A run folder made before an option was refused keeps loading (predict.py, from_run)."""
    with pytest.raises(command.UsageError, match="--nx acts on runs of"):
        command.parse_args(["--nx", "4"])
    assert command.parse_args(["--nx", "4"], check=False).nx == 4


def test_missing_corrupt_data_and_unwritable_output_exit_2(pendulum_dir, tmp_path, capsys):
    empty = tmp_path / "empty"
    empty.mkdir()
    assert train.main(smoke_args(empty, tmp_path / "o1")) == 2
    assert "meta.json: file not found" in capsys.readouterr().err
    bad = tmp_path / "bad"
    bad.mkdir()
    for f in pendulum_dir.iterdir():
        (bad / f.name).write_bytes(f.read_bytes())
    (bad / "test_extrap.csv").write_text("t,u,cos_theta,sin_theta,theta_dot\n0,1,2,3,nan\n")
    assert train.main(smoke_args(bad, tmp_path / "o2")) == 2
    err = capsys.readouterr().err
    assert "test_extrap.csv" in err and len(err.strip().splitlines()) == 1
    blocker = tmp_path / "file"
    blocker.write_text("not a folder")
    assert train.main(smoke_args(pendulum_dir, blocker / "out")) == 2
    assert "not writable" in capsys.readouterr().err
    for o in ("o1", "o2"):
        assert not (tmp_path / o / "runs").exists()


def test_user_data_is_never_overwritten(pendulum_dir, tmp_path):
    before = {f.name: f.read_bytes() for f in pendulum_dir.iterdir()}
    assert (
        train.main(
            smoke_args(pendulum_dir, tmp_path, "--model", "dense", "--loss", "mse", "--no-report")
        )
        == 0
    )
    assert {f.name: f.read_bytes() for f in pendulum_dir.iterdir()} == before


def test_each_option_is_stated_once_in_the_config():
    """The parser is built from Config's fields: same defaults, every field has a flag."""
    import dataclasses

    parser = cli.build_parser(command.Config, "train.py", "")
    defaults = vars(parser.parse_args([]))
    fields = {
        f.name: f.default
        for f in dataclasses.fields(command.Config)
        if f.name not in ("argv", "sized_keys")
    }  # not options: what was given, and sized
    assert defaults == fields
    cfg = command.parse_args([])
    assert cfg == command.Config() and cfg.models == ("dense", "rnn", "cnn", "lstm")
    assert cfg.losses == ("mse", "mse+ljb") and cfg.resolved.seeds == (0, 1)
    assert command.parse_args(["--loss", "mse+ljb", "--no-baseline"]).losses == ("mse+ljb",)
    assert command.parse_args(["--loss", "mse+ljb"]).losses == ("mse", "mse+ljb")
    with pytest.raises(command.UsageError, match="--lags"):
        command.Config(lags=10)  # a Config built in code is validated too


def test_config_json_records_paths_as_given(pendulum_dir, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    rel = os.path.relpath(pendulum_dir, tmp_path)
    args = ["--system", "pendulum", "--profile", "smoke", "--data-dir", rel, "--out", "o"]
    assert train.main([*args, "--quiet", "--model", "dense", "--loss", "mse", "--no-report"]) == 0
    cfg = json.loads((tmp_path / "o/runs/pendulum/dense/mse/seed0/config.json").read_text())
    assert cfg["argv"][cfg["argv"].index("--out") + 1] == "o"
    assert cfg["run"]["data"]["data_dir"] == rel
    assert str(tmp_path) not in json.dumps(cfg)


def test_help_documents_every_flag():
    text = cli.build_parser(command.Config, "train.py", "").format_help()
    for flag in (
        "--system",
        "--model",
        "--loss",
        "--ljb-weight",
        "--lags",
        "--dropout",
        "--l2",
        "--seeds",
        "--profile",
        "--data-dir",
        "--out",
        "--no-future-inputs",
    ):
        assert flag in text
    assert cli.parse_seeds("0-3,7") == (0, 1, 2, 3, 7)


def test_autoencoder_has_the_papers_layer_sequence():
    from whiten.models.autoencoder import build_autoencoder

    model = build_autoencoder()
    assert model.output_shape == (None, 32, 32, 3)
    kinds = []
    for lay in model.layers[1:]:
        name = type(lay).__name__
        kinds.append(
            f"C{lay.filters}"
            if name == "Conv2D"
            else {"BatchNormalization": "BN", "MaxPooling2D": "P", "UpSampling2D": "U"}[name]
        )
    assert kinds == [
        "C64",
        "C64",
        "BN",
        "P",
        "C32",
        "C32",
        "BN",
        "P",
        "C16",
        "C16",
        "BN",
        "P",
        "C16",
        "C16",
        "BN",
        "U",
        "C32",
        "C32",
        "BN",
        "U",
        "C64",
        "C64",
        "BN",
        "U",
        "C3",
    ]
    convs = [lay for lay in model.layers if isinstance(lay, keras.layers.Conv2D)]
    assert {lay.kernel_size for lay in convs} == {(3, 3)}
    assert convs[-1].activation.__name__ == "sigmoid"
    assert {lay.activation.__name__ for lay in convs[:-1]} == {"relu"}


@pytest.mark.slow
def test_kills_at_random_instants_never_block_the_resume(pendulum_dir, tmp_path):
    """Kill -9 at random instants (start-up, mid-epoch, mid-checkpoint), then let the run
    finish: whatever state the kills left, it resumes. The instants follow the run's own
    progress (a random delay after its next epoch is written, or during its start-up), not the
    clock, so that a loaded machine, whose start-up alone may take 10 s, kills it as often
    mid-training as a quiet one. 200 epochs: a delay of up to 1 s covers at most about ten of a
    quiet machine's, so the run needs many attempts."""
    import random

    args = smoke_args(
        pendulum_dir,
        tmp_path,
        "--model",
        "dense",
        "--loss",
        "mse",
        "--no-report",
        "--epochs",
        "200",
        "--es-patience",
        "1000",
    )
    history = tmp_path / "runs/pendulum/dense/mse/seed0.partial/history.csv"

    def epochs_written():
        try:
            return len(history.read_text().splitlines())
        except OSError:  # not yet written, or renamed with its folder when the run finished
            return 0

    rng, killed, deadline = random.Random(0), 0, time.monotonic() + 900
    log, proc = tmp_path / "stderr.txt", None  # the last attempt's stderr, for a failure
    try:
        for attempt in range(40):
            with log.open("wb") as err:
                proc = start_train(args, stderr=err)
            if attempt % 4 == 0:  # during the start-up: imports, data, the model's first build
                time.sleep(rng.uniform(0.5, 3))
            else:  # past the next epoch, into the one after or its checkpoint
                before = epochs_written()
                while proc.poll() is None and epochs_written() <= before:
                    assert time.monotonic() < deadline, "no epoch written for too long"
                    time.sleep(0.02)
                time.sleep(rng.uniform(0, 1))
            if proc.poll() is not None:
                break  # it finished before its kill
            proc.kill()
            proc.wait()
            killed += 1
        else:  # every attempt was killed: the last one runs unkilled
            with log.open("wb") as err:
                proc = start_train(args, stderr=err)
        rc = proc.wait(timeout=max(1.0, deadline - time.monotonic()))
    finally:
        if proc is not None:
            proc.kill()  # a no-op for a process that has exited
    assert rc == 0, log.read_text()[-2000:]
    m = json.loads((tmp_path / "runs/pendulum/dense/mse/seed0/metrics.json").read_text())
    assert killed >= 10 and m["status"] == "ok" and m["epochs_run"] == 200
    assert m["resumed"] is True


def test_a_run_locked_by_another_process_is_refused(pendulum_dir, tmp_path, capsys):
    import fcntl

    args = smoke_args(pendulum_dir, tmp_path, "--model", "dense", "--loss", "mse", "--no-report")
    lock_path = tmp_path / "runs/pendulum/dense/mse/seed0.lock"
    lock_path.parent.mkdir(parents=True)
    with open(lock_path, "w") as held:
        fcntl.flock(held, fcntl.LOCK_EX | fcntl.LOCK_NB)  # another trainer holds this run
        assert train.main(args) == 2
    err = capsys.readouterr().err.strip()
    assert "\n" not in err and "being trained by another process" in err
    assert not (tmp_path / "runs/pendulum/dense/mse/seed0").exists()
    assert train.main(args) == 0  # once released, the run trains and its lock file is gone
    assert not lock_path.exists()
