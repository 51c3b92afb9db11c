"""Sweeps on both executors: same tables, resume by skipping, failures reported and kept."""

import importlib.util

import pytest

from tests.test_train import SIZES
from whiten import sweep
from whiten.data_gen import generate_dataset


@pytest.fixture(scope="module")
def data_root(tmp_path_factory):
    root = tmp_path_factory.mktemp("data")
    generate_dataset("pendulum", root / "pendulum", 0, SIZES)
    return root


def args(data_root, out, *extra):
    return [
        "--systems",
        "pendulum",
        "--models",
        "dense",
        "--losses",
        "mse,mse+ljb",
        "--seeds",
        "0",
        "--profile",
        "smoke",
        "--data-root",
        str(data_root),
        "--out",
        str(out),
        *extra,
    ]


def tables(out):
    return {p.name: p.read_text() for p in sorted((out / "tables").glob("*.csv"))}


def test_local_sweep_runs_skips_and_reports(data_root, tmp_path, capsys):
    out = tmp_path / "local"
    assert sweep.main(args(data_root, out, "--workers", "2")) == 0
    text = capsys.readouterr().out
    assert "done 2, skipped 0, failed 0" in text
    assert (out / "runs/pendulum/dense/mse+ljb-w0.001/seed0/metrics.json").is_file()
    assert "pendulum_test_extrap.csv" in tables(out)
    assert sweep.main(args(data_root, out, "--no-report")) == 0
    assert "done 0, skipped 2, failed 0" in capsys.readouterr().out
    # Another profile into the same folders: refused before anything runs.
    assert sweep.main(args(data_root, out, "--no-report", "--profile", "quick")) == 2
    assert "another recipe: profile smoke (now quick)" in capsys.readouterr().err


def test_failed_run_is_retried_once_and_reported(data_root, tmp_path, capsys, monkeypatch):
    def in_process(todo, workers, progress):  # the pool itself: the test above, test_pools.py
        return [progress(sweep.execute(argv)) for argv in todo]

    monkeypatch.setattr(sweep, "run_local", in_process)
    out = tmp_path / "fail"
    extra = ["--losses", "mse", "--train-args", "--lr 1e30 --epochs 2", "--workers", "1"]
    assert sweep.main(args(data_root, out, *extra)) == 1
    text = capsys.readouterr().out
    assert "failed 1" in text
    assert "failed" in (out / "tables" / "pendulum_failed.md").read_text()


def test_a_failed_run_is_tried_exactly_twice_and_a_good_one_once(data_root, tmp_path, monkeypatch):
    calls = []
    real = sweep.train.main
    monkeypatch.setattr(sweep.train, "main", lambda argv: calls.append(argv) or real(argv))
    bad, good = (
        sweep.plan(sweep.parse_args(args(data_root, tmp_path / n, "--losses", "mse", *extra)))[0]
        for n, extra in (("bad", ["--train-args", "--lr 1e30 --epochs 2"]), ("good", []))
    )
    result = sweep.execute(bad)
    assert result["status"] == "failed" and result["attempts"] == 2 and len(calls) == 2
    calls.clear()
    result = sweep.execute(good)
    assert result["status"] == "ok" and result["attempts"] == 1 and len(calls) == 1


def test_bad_sweep_exits_2_before_running(data_root, tmp_path, capsys):
    assert sweep.main(args(data_root, tmp_path, "--models", "gpt")) == 2
    assert "--models" in capsys.readouterr().err
    assert not (tmp_path / "runs").exists()


@pytest.mark.slow  # Ray's start is a minute or two of a CI run: pytest -m slow runs it
@pytest.mark.skipif(importlib.util.find_spec("ray") is None, reason="Ray is not installed")
def test_ray_sweep_gives_the_same_tables_as_local(data_root, tmp_path):
    one = ("--losses", "mse+ljb")  # one run each way: Ray's start is most of the time
    assert sweep.main(args(data_root, tmp_path / "local", "--workers", "1", *one)) == 0
    assert sweep.main(args(data_root, tmp_path / "ray", "--executor", "ray", *one)) == 0
    assert tables(tmp_path / "ray") == tables(tmp_path / "local")


@pytest.mark.slow  # a killed run's resume: tests/test_train.py::test_killed_run_resumes_*
def test_interrupted_sweep_loses_only_the_run_in_flight(data_root, tmp_path):
    import json
    import os
    import signal
    import subprocess
    import sys
    import time

    out = tmp_path / "killed"
    base = args(data_root, out, "--losses", "mse", "--workers", "1", "--no-report")
    slow = ["--train-args", "--epochs 400 --es-patience 1000"]
    proc = subprocess.Popen(
        [sys.executable, "sweep.py", *base, *slow],
        cwd=sweep.ROOT,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
        start_new_session=True,
        env=dict(os.environ, TF_CPP_MIN_LOG_LEVEL="3"),
    )
    history = out / "runs/pendulum/dense/mse/seed0.partial/history.csv"
    deadline = time.time() + 120
    while time.time() < deadline and not (
        history.exists() and len(history.read_text().splitlines()) >= 3
    ):
        time.sleep(0.2)
    os.killpg(proc.pid, signal.SIGKILL)
    proc.wait()
    assert not (out / "runs/pendulum/dense/mse/seed0/metrics.json").exists()
    assert sweep.main([*base, "--train-args", "--epochs 4 --es-patience 1000"]) == 0
    m = json.loads((out / "runs/pendulum/dense/mse/seed0/metrics.json").read_text())
    assert m["status"] == "ok" and m["resumed"] is True


def test_the_dropout_regularizer_gives_recurrent_dropout_to_recurrent_families_only(
    data_root, tmp_path
):
    """The paper's dropout study (0.1, recurrent 0.25) on a dense and an LSTM: train.py refuses
    an option that acts on none of its runs, so the dense run gets no recurrent dropout."""
    a = args(data_root, tmp_path, "--regularizers", "dropout")
    a[3] = "dense,lstm"  # --models
    plan = sweep.plan(sweep.parse_args(a))  # every run validated by train.py's parser
    given = {argv[argv.index("--model") + 1]: argv for argv in plan}
    assert set(given) == {"dense", "lstm"}
    assert "--dropout" in given["dense"] and "--recurrent-dropout" not in given["dense"]
    assert given["lstm"][given["lstm"].index("--recurrent-dropout") + 1] == "0.25"


def test_cifar10_runs_are_planned_per_system_and_run(data_root, tmp_path, capsys):
    from tests.test_cifar10 import fake_batches

    fake_batches(tmp_path / "cifar", n=20)
    cifar = ["--cifar-dir", str(tmp_path / "cifar"), "--train-args=--allow-unverified-pickle"]
    mixed = args(data_root, tmp_path / "out", *cifar, "--noise", "0,0.1")
    mixed[1], mixed[3] = "pendulum,cifar10", "dense,autoencoder"  # --systems, --models
    plan = sweep.plan(sweep.parse_args(mixed))
    pairs = [(argv[argv.index("--system") + 1], argv[argv.index("--model") + 1]) for argv in plan]
    assert pairs.count(("pendulum", "dense")) == 2 and pairs.count(("cifar10", "autoencoder")) == 4
    assert {argv[argv.index("--noise") + 1] for argv in plan if "--noise" in argv} == {"0.0", "0.1"}

    bad = args(data_root, tmp_path / "bad", "--models", "lstm")
    bad[1] = "cifar10"
    assert sweep.main(bad) == 2
    assert "no model for cifar10" in capsys.readouterr().err

    only = args(data_root, tmp_path / "out", *cifar, "--models", "all", "--workers", "1",
                "--losses", "mse+ljb")  # fmt: skip
    only[1] = "cifar10"
    assert sweep.main(only) == 0
    assert "done 1, skipped 0, failed 0" in capsys.readouterr().out
    runs = tmp_path / "out/runs/cifar10/autoencoder"
    assert (runs / "mse+ljb-w1e-05/seed0/metrics.json").is_file()  # the image system's weight
    assert "Paper, Table 6" in (tmp_path / "out/tables/cifar10_test.md").read_text()


def test_workers_exit_when_the_sweep_driver_is_killed(data_root, tmp_path):
    import os
    import signal
    import subprocess
    import sys
    import time

    out = tmp_path / "orphans"
    base = args(data_root, out, "--losses", "mse", "--workers", "1", "--no-report")
    proc = subprocess.Popen(
        [sys.executable, "sweep.py", *base, "--train-args", "--epochs 400 --es-patience 1000"],
        cwd=sweep.ROOT,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
        env=dict(os.environ, TF_CPP_MIN_LOG_LEVEL="3"),
    )
    history = out / "runs/pendulum/dense/mse/seed0.partial/history.csv"
    deadline = time.time() + 120
    while time.time() < deadline and not history.exists():
        time.sleep(0.2)
    workers = []
    for pid in os.listdir("/proc"):
        try:
            cmd = open(f"/proc/{pid}/cmdline", "rb").read().decode(errors="replace")
            ppid = int(open(f"/proc/{pid}/stat").read().rsplit(")", 1)[1].split()[1])
        except (OSError, ValueError, IndexError):
            continue
        if ppid == proc.pid and "multiprocessing-fork" in cmd:
            workers.append(int(pid))
    assert workers, "no pool worker found"
    proc.send_signal(signal.SIGKILL)  # the driver only, as `kill -9 <pid>` would
    proc.wait()
    deadline = time.time() + 15
    alive = workers
    while alive and time.time() < deadline:
        time.sleep(0.5)
        alive = [p for p in alive if os.path.exists(f"/proc/{p}") and _not_zombie(p)]
    assert not alive, f"workers {alive} outlived the driver"


def _not_zombie(pid):
    try:
        return open(f"/proc/{pid}/stat").read().rsplit(")", 1)[1].split()[0] != "Z"
    except OSError:
        return False
