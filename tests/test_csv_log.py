"""Your own log (`--system csv`): the same numbers as a built-in system, shapes, every bad log,
white residuals where the peer's structure is exact, predict.py, streamed training windows."""

import json
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from whiten import (
    command,
    core,
    diagnostics,
    plan,
    pools,
    predict,
    run_folders,
    sweep,
    tasks,
    train,
)
from whiten.data_gen import csv_log, dc_generator
from whiten.data_gen.windows import Normalizer, WindowSpec, arrays, make_windows, segments

RECORD = str(dc_generator.RECORD)


def arx_log(n=2000, seed=0, n_in=1, n_out=1, noise=0.05, t=True):
    """y_c(k) = 0.7 y_c(k-1) - 0.2 y_c(k-2) + sum_i b_ci u_i(k-1) + 0.1 y_other(k-1) + e_c(k),
    e white: an ARX(2) system, u random steps held 1-4 samples."""
    rng = np.random.default_rng(seed)
    hold = rng.integers(1, 5, size=n)
    u = np.repeat(rng.uniform(-1, 1, size=(n, n_in)), hold, axis=0)[:n]
    b = rng.uniform(0.3, 0.8, size=(n_out, n_in))
    y = np.zeros((n, n_out))
    e = noise * rng.standard_normal((n, n_out))
    for k in range(2, n):
        other = y[k - 1, ::-1] if n_out > 1 else 0.0
        y[k] = 0.7 * y[k - 1] - 0.2 * y[k - 2] + b @ u[k - 1] + 0.1 * other + e[k]
    df = pd.DataFrame({f"u{i + 1}": u[:, i] for i in range(n_in)})
    for c in range(n_out):
        df[f"y{c + 1}"] = y[:, c]
    if t:
        df.insert(0, "t", 0.01 * np.arange(n))
    df["note"] = "ignored"  # a column nobody asked for
    return df


def args(data, out, *extra, inputs="u1", outputs="y1", profile="smoke"):
    return [
        "--system", "csv", "--data", str(data), "--inputs", inputs, "--outputs", outputs,
        "--profile", profile, "--out", str(out), "--quiet", *extra,
    ]  # fmt: skip


def metrics(out, name, model, loss="mse", seed=0):
    path = Path(out) / "runs" / name / model / loss / f"seed{seed}" / "metrics.json"
    return json.loads(path.read_text())


# ---- the same numbers as a built-in system ------------------------------------------------------


def test_the_dc_generator_record_gives_the_built_in_systems_numbers(tmp_path):
    """The shipped record through --system csv (--split 0.4,0.1,0.5 is the built-in split) gives
    every metric of --system dc_generator: a network and both peers."""
    common = ["--model", "dense", "--loss", "mse", "--profile", "smoke", "--quiet", "--no-report"]
    built_in = tmp_path / "built_in"
    assert train.main(["--system", "dc_generator", "--out", str(built_in), *common]) == 0
    as_csv = tmp_path / "csv"
    argv = ["--system", "csv", "--data", RECORD, "--inputs", "u", "--outputs", "y"]
    argv += ["--split", "0.4,0.1,0.5", "--name", "dcg", "--out", str(as_csv), *common]
    assert train.main(argv) == 0
    for model in ("dense", "arx", "narx"):
        a = metrics(built_in, "dc_generator", model)
        b = metrics(as_csv, "dcg", model)
        assert a["splits"] == b["splits"], model
        assert b["system"] == "dcg"


def test_a_simulated_dataset_as_csv_files_gives_the_built_in_systems_numbers(tmp_path):
    """The pendulum's generated splits, episodes laid end to end with a gap in t (which starts an
    episode again), as four CSV files: the same windows, normalization and metrics as --system
    pendulum, for a network and for both peers (a log has no oracle)."""
    from whiten.data_gen import generate_dataset

    sizes = {"train": 600, "val": 300, "test_interp": 300, "test_extrap": 300}
    data = generate_dataset("pendulum", tmp_path / "pendulum", 0, sizes)
    files = {}
    for split in sizes:
        df = pd.read_csv(data / f"{split}.csv")
        episode = np.cumsum(np.r_[0, np.diff(df["t"]) < 0])
        df["t"] = df["t"] + episode * 1000.0  # each episode starts long after the previous one
        files[split] = tmp_path / f"log_{split}.csv"
        df.to_csv(files[split], index=False)
    common = ["--model", "dense", "--loss", "mse", "--profile", "smoke", "--quiet", "--no-report"]
    built_in = tmp_path / "built_in"
    argv = ["--system", "pendulum", "--data-dir", str(data), "--out", str(built_in), *common]
    assert train.main(argv) == 0
    as_csv = tmp_path / "csv"
    argv = ["--system", "csv", "--data", str(files["train"]), "--val", str(files["val"]),
            "--test", str(files["test_interp"]), "--test-extrap", str(files["test_extrap"]),
            "--inputs", "u", "--outputs", "cos_theta,sin_theta,theta_dot", "--name", "pend",
            "--lr", "0.01", "--out", str(as_csv), *common]  # fmt: skip
    assert train.main(argv) == 0  # (--lr: the pendulum's learning rate, not a log's)
    for model in ("dense", "arx", "narx"):
        a = metrics(built_in, "pendulum", model)["splits"]
        b = metrics(as_csv, "pend", model)["splits"]
        assert set(a) == set(b) == {"val", "test_interp", "test_extrap"}
        for split in a:
            diff = [k for k in a[split] if a[split][k] != b[split][k]]
            assert not diff, (model, split, diff)


def test_a_small_change_on_a_large_offset_is_not_constant(tmp_path):
    """The constant check is relative: millimetres on a 1e6 offset (1e-9 of it) are a signal,
    a change of 3e-13 of it (a few thousand float64 steps) is not."""
    df = arx_log(400)
    spec = csv_log.LogSpec("log", str(tmp_path / "log.csv"), ("u1",), ("y1",))
    df.assign(y1=1e6 + 1e-3 * df.y1).to_csv(tmp_path / "log.csv", index=False)
    _, f = csv_log.load(spec)
    assert np.ptp(f["train"]["y1"]) > 0
    df.assign(y1=1e6 + 3e-7 * (df.y1 > 0)).to_csv(tmp_path / "log.csv", index=False)
    with pytest.raises(csv_log.DataError, match="'y1' is constant up to 3e-07"):
        csv_log.load(spec)


def test_splits_follow_the_files_given(tmp_path):
    df = arx_log(1000)
    df.to_csv(tmp_path / "log.csv", index=False)
    df.iloc[:300].to_csv(tmp_path / "test.csv", index=False)
    df.iloc[:200].to_csv(tmp_path / "val.csv", index=False)
    spec = csv_log.LogSpec("log", str(tmp_path / "log.csv"), ("u1",), ("y1",))
    _, f = csv_log.load(spec)
    assert [len(f[s]) for s in ("train", "val", "test_interp")] == [600, 200, 200]
    assert f["val"]["t"].iloc[0] == pytest.approx(6.0)  # in time order
    _, f = csv_log.load(spec.__class__(**{**spec.__dict__, "test": str(tmp_path / "test.csv")}))
    assert [len(f[s]) for s in ("train", "val", "test_interp")] == [800, 200, 300]
    both = {**spec.__dict__, "test": str(tmp_path / "test.csv"), "val": str(tmp_path / "val.csv")}
    _, f = csv_log.load(spec.__class__(**both))
    assert [len(f[s]) for s in ("train", "val", "test_interp")] == [1000, 200, 300]
    _, f = csv_log.load(spec.__class__(**{**spec.__dict__, "val": str(tmp_path / "val.csv")}))
    assert [len(f[s]) for s in ("train", "val", "test_interp")] == [750, 200, 250]
    _, f = csv_log.load(spec.__class__(**{**spec.__dict__, "decimate": 4}))
    system, _ = csv_log.load(spec.__class__(**{**spec.__dict__, "decimate": 4}))
    assert sum(len(d) for d in f.values()) == 250 and system.dt == pytest.approx(0.04)


def test_a_gap_in_t_starts_an_episode(tmp_path):
    df = arx_log(600)
    df.loc[300:, "t"] += 5.0  # the logger was off for 5 s
    df["t"] += 1e-5 * np.sin(np.arange(600))  # and its clock jitters
    df.to_csv(tmp_path / "gap.csv", index=False)
    spec = csv_log.LogSpec(
        "gap", str(tmp_path / "gap.csv"), ("u1",), ("y1",), split=(0.8, 0.1, 0.1)
    )
    system, frames = csv_log.load(spec)
    w = make_windows(frames["train"], ("u1",), ("y1",), system.dt, WindowSpec())
    assert system.dt == pytest.approx(0.01, abs=1e-4)
    assert set(w.segment) == {0, 1}  # two episodes, no window across the gap
    crossing = (w.start - 9 < 300) & (w.start + 10 >= 300)
    assert not crossing.any()


@pytest.mark.parametrize("step, episodes", [(1.49, 1), (1.51, 2)])
def test_the_episode_gap_is_a_step_over_one_and_a_half_dt(tmp_path, step, episodes):
    """The module docstring's rule at its edge: one step of 1.49 dt is a late sample of the same
    episode (put back on the grid), one of 1.51 dt starts a new episode at that row."""
    df = arx_log(600)
    df.loc[300:, "t"] += (step - 1) * 0.01
    df.to_csv(tmp_path / "gap.csv", index=False)
    spec = csv_log.LogSpec(
        "gap", str(tmp_path / "gap.csv"), ("u1",), ("y1",), split=(0.8, 0.1, 0.1)
    )
    system, frames = csv_log.load(spec)
    assert system.dt == pytest.approx(0.01)
    t = frames["train"]["t"].to_numpy()
    cuts = segments(t, system.dt)
    assert cuts == ([(0, 480)] if episodes == 1 else [(0, 300), (300, 480)])
    w = make_windows(frames["train"], ("u1",), ("y1",), system.dt, WindowSpec())
    assert len(set(w.segment)) == episodes
    assert len(w.start) == 480 - 19 - 19 * (episodes - 1)  # lb + lf - 1 = 19 per episode


def test_several_inputs_and_outputs(tmp_path):
    arx_log(1500, n_in=2, n_out=2).to_csv(tmp_path / "mimo.csv", index=False)
    arx_log(300, seed=4, n_in=2, n_out=2).to_csv(tmp_path / "other.csv", index=False)
    out = tmp_path / "out"
    extrap = ["--test-extrap", str(tmp_path / "other.csv")]
    argv = args(tmp_path / "mimo.csv", out, "--model", "dense", *extrap, inputs="u1,u2",
                outputs="y1,y2")  # fmt: skip
    assert train.main(argv) == 0
    m = metrics(out, "mimo", "dense")
    s = m["splits"]["test_interp"]
    assert m["outputs"] == ["y1", "y2"]
    assert np.shape(s["rmse"]) == (2,) and np.shape(s["rmse_per_step"]) == (10, 2)
    assert np.shape(s["onestep"]["ccf_inputs"]) == (2, 2, 41)
    assert s["onestep"]["ccf_u"] == [per_input[0] for per_input in s["onestep"]["ccf_inputs"]]
    arx = metrics(out, "mimo", "arx")["splits"]["test_interp"]
    assert np.shape(arx["rmse"]) == (2,)
    report = (out / "reports" / "mimo" / "REPORT.md").read_text()
    assert "y1 RMSE" in report and "y2 RMSE" in report and "mimo.csv" in report
    assert "## Accuracy on the extrapolating test set" in report
    assert "## Does MSE+LJB beat MSE? (extrapolating test set" in report
    assert set(m["splits"]) == {"val", "test_interp", "test_extrap"}
    for name in ("mimo_test_interp.md", "mimo_paired.md", "mimo_test_interp_steps.md"):
        assert (out / "tables" / name).is_file()
    assert "`mimo_paired.md` (MSE vs MSE+LJB by seed)" in report  # window networks: pairs
    assert "ΣAutoCorr (sum of |ACF| at lags 1-5 along" in report
    for name in ("mimo_residual_acf.png", "mimo_input_ccf.png"):
        assert (out / "figures" / name).is_file()
    assert not (out / "REPRODUCTION.md").exists()  # the paper's claims: no runs of its systems


def test_a_time_column_of_another_name_is_the_time(tmp_path, capsys):
    """`--time time` reads that column as t, in the training and the test file: the same runs
    as the files with the column named t (their sampling time, their episodes), REPORT.md
    names it, predict.py reads a new file the same way, and the same command without --time
    is another recipe. A named time column a file lacks, or --time on a built-in system, is one
    line and exit code 2."""
    df = arx_log(1300, seed=5)
    df.loc[600:, "t"] += 3.0  # a gap: two episodes in the training file
    named = df.rename(columns={"t": "time"}).assign(t=2.0 * np.arange(len(df)))  # not time
    for name, frame in (("t", df), ("time", named)):
        frame.iloc[:1000].to_csv(tmp_path / f"{name}.csv", index=False)
        frame.iloc[1000:].to_csv(tmp_path / f"{name}-test.csv", index=False)
    found = {}
    for name, extra in (("t", ["--no-report"]), ("time", ["--time", "time"])):
        out = tmp_path / f"out-{name}"
        argv = args(tmp_path / f"{name}.csv", out, "--test", str(tmp_path / f"{name}-test.csv"),
                    "--name", "log", "--model", "linear", "--loss", "mse", "--no-references",
                    "--lf", "4", *extra)  # fmt: skip
        assert train.main(argv) == 0
        found[name] = metrics(out, "log", "linear-lb10-lf4")["splits"]
    assert found["time"] == found["t"]
    run = tmp_path / "out-time" / "runs" / "log" / "linear-lb10-lf4" / "mse" / "seed0"
    assert json.loads((run / "config.json").read_text())["log"]["dt"] == pytest.approx(0.01)
    report = (tmp_path / "out-time" / "reports" / "log" / "REPORT.md").read_text()
    assert "- sampling time: 0.01 (time unit of `time`, or samples)" in report
    assert "ΣAutoCorr (sum of |ACF| at lags 1-3 along" in report  # what --lf 4 scores
    table = (tmp_path / "out-time" / "tables" / "log_test_interp.md").read_text()
    assert "ΣAC: sum over lags 1-3 of" in table
    sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "scripts"))
    import backfill_run_keys  # rebuilds the key of an MSE run whose --lf is below the --lags

    stored = json.loads((run / "metrics.json").read_text())["key"]
    assert backfill_run_keys.key_of(run) == run_folders.RunKey.from_json(stored)
    assert predict.main(["--run", str(run), "--data", str(tmp_path / "time-test.csv"), "--out",
                         str(tmp_path / "ev")]) == 0  # fmt: skip
    for name in ("predictions_kstep.csv", "predictions_free_run.csv"):  # the log's own name
        frame = pd.read_csv(tmp_path / "ev" / name)
        assert frame.columns[0] == "time" and "t" not in frame.columns
        first = 1000 + (10 if name == "predictions_free_run.csv" else 0)  # after lb = 10
        assert frame["time"].iloc[0] == pytest.approx(named["time"].iloc[first])
    capsys.readouterr()
    again = argv[: argv.index("--time")]  # the same command without --time
    builtin = ["--system", "pendulum", "--time", "time", "--out", str(tmp_path / "o")]
    for argv, message in (
        (again, "was made with another recipe: log"),
        (args(tmp_path / "t.csv", tmp_path / "o", "--time", "time"), "no column 'time'"),
        (builtin, "--time is an option of --system csv"),
    ):
        assert train.main(argv) == 2
        err = capsys.readouterr().err
        assert message in err and len(err.strip().splitlines()) == 1, err
        assert not (tmp_path / "o").exists()


# ---- bad logs: one line, exit code 2, nothing written -------------------------------------------


def _write(path, text):
    path.write_text(text)
    return path


def _arx_file(n=400):
    """A BAD case's log: `arx_log(n)` written to a.csv in the case's folder."""
    return lambda d: arx_log(n).to_csv(d / "a.csv", index=False) or d / "a.csv"


BAD = {
    "missing": (lambda d: d / "nope.csv", [], "file not found"),
    "unreadable": (
        lambda d: (d / "bin.csv").write_bytes(b"\xff\xfe\x00\x81\x00" * 50) and d / "bin.csv",
        [],
        "not a readable CSV",
    ),
    "header only": (lambda d: _write(d / "a.csv", "t,u1,y1\n"), [], "0 data rows"),
    "absent column": (
        lambda d: _write(d / "a.csv", "t,u1,z\n0,1,2\n1,2,3\n"),
        [],
        "no column 'y1'; the file has t, u1, z",
    ),
    "non-numeric": (
        lambda d: _write(d / "a.csv", "u1,y1\n" + "1,2\n" * 3 + "1,abc\n" + "1,2\n" * 50),
        [],
        "non-numeric value 'abc' in column 'y1' at data row 4",
    ),
    "nan": (
        lambda d: _write(d / "a.csv", "u1,y1\n" + "1,2\n" * 4 + "1,nan\n" + "1,2\n" * 50),
        [],
        "NaN or inf in column 'y1' at data row 5",
    ),
    "inf": (
        lambda d: _write(d / "a.csv", "u1,y1\n" + "inf,2\n" + "1,2\n" * 50),
        [],
        "NaN or inf in column 'u1' at data row 1",
    ),
    "constant input": (
        lambda d: _write(d / "a.csv", "u1,y1\n" + "".join(f"1,{k % 7}\n" for k in range(200))),
        [],
        "input column 'u1' is constant",
    ),
    "constant output": (
        lambda d: _write(d / "a.csv", "u1,y1\n" + "".join(f"{k % 5},3\n" for k in range(200))),
        [],
        "output column 'y1' is constant",
    ),
    "constant up to rounding": (  # 3 and the next float64 after it: no change to learn
        lambda d: _write(
            d / "a.csv",
            "u1,y1\n" + "".join(f"{k % 5},{3 + (k % 2) * 4.44e-16!r}\n" for k in range(200)),
        ),
        [],
        "output column 'y1' is constant up to 4e-16",
    ),
    "t not increasing": (
        lambda d: _write(d / "a.csv", "t,u1,y1\n0,1,2\n1,2,3\n1,3,4\n2,1,1\n"),
        [],
        "column 't' does not increase at data row 3",
    ),
    "too short": (
        _arx_file(60),
        [],
        "fewer than one window (lb + lf = 20)",
    ),
    "too short after decimation": (
        _arx_file(),
        ["--decimate", "8"],
        "after decimation and splitting",
    ),
    "decimated to one training sample": (
        _arx_file(),
        ["--decimate", "300"],
        "the train part has 1 samples after decimation and splitting, fewer than 2",
    ),
    "a test part too short for the residual tests": (  # 21 windows of lb + lf, not 22
        _arx_file(),
        ["--test", "SHORT"],
        "the test_interp part gives 21 windows of lb + lf = 20 samples (its longest stretch "
        "has 40 samples); its residual tests need 22: at least 41 samples in one stretch, or a "
        "smaller --lb / --lf",
    ),
    "a default val part too short for the residual tests": (
        _arx_file(110),
        [],
        "the val part gives 3 windows",
    ),
    "outputs that name no column": (
        _arx_file(),
        ["--outputs", " , "],
        "--outputs ' , ' names no column",
    ),
    "a column named twice": (
        lambda d: _write(
            d / "a.csv", "u1,y1,u1\n" + "".join(f"{k % 5},{k % 7},1\n" for k in range(200))
        ),
        [],
        "column 'u1' appears more than once in the header",
    ),
    "values whose spread overflows": (
        lambda d: _write(
            d / "a.csv", "u1,y1\n" + "".join(f"{(-1) ** k * 1e300:g},{k % 7}\n" for k in range(200))
        ),
        [],
        "column 'u1' of the train part is too large for its statistics in float64",
    ),
    "split sum": (
        _arx_file(),
        ["--split", "0.5,0.2,0.2"],
        "fractions must sum to 1",
    ),
    "split empty part": (
        _arx_file(),
        ["--split", "0.8,0.2,0"],
        "none may be empty",
    ),
    "val columns differ": (
        _arx_file(),
        ["--val", "VAL"],
        "differ from the training file's",
    ),
    "test sampled otherwise": (
        _arx_file(),
        ["--test", "TEST"],
        "sampled every 0.02, the training file every 0.01",
    ),
    "a stem that cannot name a folder": (
        lambda d: arx_log(400).to_csv(d / "my log.csv", index=False) or d / "my log.csv",
        [],
        "the --data file's stem (the default --name) 'my log'",
    ),
    "a built-in name": (
        _arx_file(),
        ["--name", "pendulum"],
        "a built-in system has that name",
    ),
}


@pytest.mark.parametrize("case", list(BAD))
def test_a_bad_log_is_one_line_and_exit_2_and_writes_nothing(case, tmp_path, capsys):
    make, extra, message = BAD[case]
    data = make(tmp_path)
    other = arx_log(400)
    other.drop(columns="note").to_csv(tmp_path / "val.csv", index=False)
    other.assign(t=0.02 * np.arange(400)).to_csv(tmp_path / "test.csv", index=False)
    arx_log(40, seed=1).to_csv(tmp_path / "short.csv", index=False)
    files = {"VAL": "val.csv", "TEST": "test.csv", "SHORT": "short.csv"}
    extra = [str(tmp_path / files[x]) if x in files else x for x in extra]
    out = tmp_path / "out"
    assert train.main(args(data, out, "--model", "linear", *extra)) == 2
    err = capsys.readouterr().err
    assert message in err, err
    assert len(err.strip().splitlines()) == 1 and "Traceback" not in err
    assert not out.exists()


def test_options_of_a_log_need_system_csv():
    with pytest.raises(command.UsageError, match="--data is an option of --system csv"):
        command.parse_args(["--system", "pendulum", "--data", "x.csv"])
    with pytest.raises(command.UsageError, match="--system csv needs --outputs"):
        command.parse_args(["--system", "csv", "--data", "x.csv", "--inputs", "u"])


# ---- the whiteness test where the peer's structure is exact -------------------------------------


def test_arx_data_fitted_by_arx_leave_white_errors_independent_of_the_input(tmp_path):
    """ARX(2) data with white equation noise: the ARX peer's 1-step errors are that noise, so
    they pass the Ljung-Box test and the input cross-correlation test; the output itself does
    not pass (the test can fail)."""
    df = arx_log(4000, seed=3)
    df.to_csv(tmp_path / "arx.csv", index=False)
    cfg = command.parse_args(args(tmp_path / "arx.csv", tmp_path / "out", profile="quick"))
    base = plan.reference_base(cfg)
    train.run_references(base, tasks.make_task(base), train.Store(cfg.out))
    m = metrics(tmp_path / "out", "arx", "arx")
    one = m["splits"]["test_interp"]["onestep"]
    assert one["lb_pvalue"][0] > 0.05
    from whiten.report.log_report import ccf_pvalues

    assert ccf_pvalues(one)[0] > 0.05
    assert m["splits"]["test_interp"]["rrse_1step"][0] < 0.2
    _, p_output = diagnostics.ljung_box_test(df["y1"].to_numpy(), 5)
    assert p_output < 1e-6


# ---- predict.py ---------------------------------------------------------------------------------


@pytest.fixture(scope="module")
def trained(tmp_path_factory):
    """A dense run on files train / val / test (the test file short enough that the smoke
    profile scores every window of it)."""
    d = tmp_path_factory.mktemp("logs")
    df = arx_log(1350, seed=1)
    df.iloc[:800].to_csv(d / "train.csv", index=False)
    df.iloc[800:1100].to_csv(d / "val.csv", index=False)
    df.iloc[1100:].to_csv(d / "test.csv", index=False)
    out = d / "out"
    argv = args(d / "train.csv", out, "--val", str(d / "val.csv"), "--test", str(d / "test.csv"))
    assert train.main([*argv, "--model", "dense", "--loss", "mse", "--no-references"]) == 0
    return d, out / "runs" / "train" / "dense" / "mse" / "seed0"


def assert_kstep_csv_is_the_stored_rmse(k, stored, name):
    """Every horizon j of predictions_kstep.csv: the RMSE of `<name>_pred_<j>` against the
    measured column is the stored RMSE of step j, over as many rows as there are windows."""
    lf = len(stored["rmse_per_step"])
    for j in range(1, lf + 1):
        pred = k[f"{name}_pred_{j}"]
        assert pred.notna().sum() == stored["n_windows"], j
        rmse_j = np.sqrt(np.nanmean((k[name] - pred) ** 2))
        assert rmse_j == pytest.approx(stored["rmse_per_step"][j - 1][0], rel=1e-5), j


def test_predict_scores_a_run_on_a_new_log_as_training_did(trained, tmp_path):
    d, run = trained
    assert predict.main(["--run", str(run), "--data", str(d / "test.csv"), "--out",
                         str(tmp_path / "ev")]) == 0  # fmt: skip
    new = json.loads((tmp_path / "ev" / "metrics.json").read_text())["splits"]["test"]
    old = json.loads((run / "metrics.json").read_text())["splits"]["test_interp"]
    for key in ("rmse", "rmse_per_step", "sum_autocorr", "rrse_1step", "n_windows"):
        assert new[key] == old[key], key
    assert new["onestep"]["lb_pvalue"] == old["onestep"]["lb_pvalue"]
    assert new["free_run"]["steps"] == 250 - 10  # the whole file
    k = pd.read_csv(tmp_path / "ev" / "predictions_kstep.csv")
    assert list(k.columns) == ["t", "y1", *[f"y1_pred_{j}" for j in range(1, 11)]]
    assert_kstep_csv_is_the_stored_rmse(k, new, "y1")
    fr = pd.read_csv(tmp_path / "ev" / "predictions_free_run.csv")
    assert len(fr) == 240 and {"y1", "y1_sim"} <= set(fr.columns)
    rmse_sim = np.sqrt(np.mean((fr["y1"] - fr["y1_sim"]) ** 2))
    assert rmse_sim == pytest.approx(new["free_run"]["rmse"][0], rel=1e-5)
    assert fr["t"].iloc[0] == pytest.approx(k["t"].iloc[10])  # the first sample after lb = 10
    for name in ("residual_acf.png", "input_ccf.png", "compare.png"):
        assert (tmp_path / "ev" / name).is_file()


def test_predict_takes_a_peer_run(trained, tmp_path, capsys):
    """An ARX and a NARX run (fitted beside a `--delta` network, their log under a folder whose
    name has a space) through predict.py: the metrics they stored for the test file, every
    horizon of predictions_kstep.csv at its stored RMSE, the free run over the whole file. A
    peer run without its fitted model, an oracle run and a run its command does not make are
    refused in one line, nothing written."""
    d, _ = trained
    logs = tmp_path / "my logs"
    logs.mkdir()
    for name in ("train", "val", "test"):
        shutil.copy(d / f"{name}.csv", logs / f"{name}.csv")
    out = tmp_path / "out"
    files = ["--val", str(logs / "val.csv"), "--test", str(logs / "test.csv")]
    argv = args(logs / "train.csv", out, *files, "--model", "linear", "--loss", "mse")
    argv += ["--delta", "--no-report"]  # a network option that no peer takes
    assert train.main(argv) == 0
    for peer in ("arx", "narx"):
        run = out / "runs" / "train" / peer / "mse" / "seed0"
        ev = tmp_path / f"ev-{peer}"
        assert predict.main(["--run", str(run), "--data", str(logs / "test.csv"), "--out",
                             str(ev)]) == 0  # fmt: skip
        about = json.loads((ev / "metrics.json").read_text())
        new, old = about["splits"]["test"], metrics(out, "train", peer)["splits"]["test_interp"]
        assert (about["model"], about["loss"], about["seed"]) == (peer, "mse", 0)
        for key in ("rmse", "rmse_per_step", "rrse_1step", "n_windows"):
            assert new[key] == old[key], (peer, key)
        assert_kstep_csv_is_the_stored_rmse(pd.read_csv(ev / "predictions_kstep.csv"), new, "y1")
        fr = pd.read_csv(ev / "predictions_free_run.csv")  # the whole file (training: 40 steps)
        assert new["free_run"]["steps"] == len(fr) == 240
        rmse_sim = np.sqrt(np.mean((fr["y1"] - fr["y1_sim"]) ** 2))
        assert rmse_sim == pytest.approx(new["free_run"]["rmse"][0], rel=1e-5)

    def edited(name, change):  # a copy of the NARX run with one thing changed
        folder = tmp_path / name
        shutil.copytree(out / "runs" / "train" / "narx" / "mse" / "seed0", folder)
        config = json.loads((folder / "config.json").read_text())
        change(folder, config)
        (folder / "config.json").write_text(json.dumps(config))
        return folder

    refused = {
        "no peer.json": edited("bare", lambda f, c: (f / "peer.json").unlink()),
        "an oracle run": edited("oracle", lambda f, c: c.update(model="oracle_est")),
        "does not make this run": edited("other", lambda f, c: c["log"].update(outputs=["u1"])),
    }
    capsys.readouterr()
    for message, folder in refused.items():
        assert predict.main(["--run", str(folder), "--data", str(logs / "test.csv"), "--out",
                             str(tmp_path / "ev-refused")]) == 2  # fmt: skip
        err = capsys.readouterr().err
        assert message in err and len(err.strip().splitlines()) == 1, err
        assert not (tmp_path / "ev-refused").exists()


def test_predict_refuses_a_broken_run_or_an_out_it_cannot_write(trained, tmp_path, capsys):
    d, run = trained
    broken = {"not a run's JSON": "{'model': dense", "config.json names no system": "{}"}
    for message, text in broken.items():
        folder = tmp_path / "run"
        shutil.rmtree(folder, ignore_errors=True)
        shutil.copytree(run, folder)
        (folder / "config.json").write_text(text)
        assert predict.main(["--run", str(folder), "--data", str(d / "test.csv"), "--out",
                             str(tmp_path / "ev")]) == 2  # fmt: skip
        err = capsys.readouterr().err
        assert message in err and len(err.strip().splitlines()) == 1, err
    (tmp_path / "a_file").write_text("kept")
    out = tmp_path / "a_file" / "ev"
    assert predict.main(["--run", str(run), "--data", str(d / "test.csv"), "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert "not writable" in err and "not a folder" in err and len(err.strip().splitlines()) == 1
    assert (tmp_path / "a_file").read_text() == "kept" and not (tmp_path / "ev").exists()


@pytest.mark.parametrize(
    "change, message",
    [
        (lambda df: df.drop(columns="y1"), "no column 'y1'"),
        (lambda df: df.assign(t=0.03 * np.arange(len(df))), "sampled every 0.03"),
        (lambda df: df.iloc[:40], "new.csv gives 21 windows of lb + lf = 20 samples"),
        (  # every stretch between two gaps is shorter than one window
            lambda df: df.assign(t=0.01 * np.arange(len(df)) + 0.5 * (np.arange(len(df)) // 15)),
            "new.csv gives 0 windows",
        ),
    ],
)
def test_predict_refuses_a_log_unlike_the_runs_or_too_short(
    trained, tmp_path, capsys, change, message
):
    d, run = trained
    change(pd.read_csv(d / "test.csv")).to_csv(tmp_path / "new.csv", index=False)
    out = tmp_path / "ev"
    assert predict.main(["--run", str(run), "--data", str(tmp_path / "new.csv"), "--out",
                         str(out)]) == 2  # fmt: skip
    err = capsys.readouterr().err
    assert message in err and len(err.strip().splitlines()) == 1
    assert not out.exists()


# ---- long logs: streamed training windows -------------------------------------------------------


# The streamed statistics with the default chunk (one chunk holds this log) and with a chunk
# smaller than the log (several chunks summed, the last one short).
CHUNKS = pytest.mark.parametrize("chunk", [None, 97], ids=["one-chunk", "chunks-of-97"])


@CHUNKS
def test_streamed_batches_hold_the_in_memory_windows(tmp_path, chunk):
    from whiten import streaming

    df = arx_log(900, n_in=2, n_out=2)
    spec, rel = WindowSpec(10, 10), np.array([False, True])
    w = make_windows(df, ("u1", "u2"), ("y1", "y2"), 0.01, spec, relative=("y2",))
    norm = Normalizer.fit(w.y_next, df[["u1", "u2"]].to_numpy())
    y, u = df[["y1", "y2"]].to_numpy(), df[["u1", "u2"]].to_numpy()
    assert chunk is None or w.start.size > 5 * chunk
    kw = {"chunk": chunk} if chunk else {}
    streamed = streaming.fit_normalizer(y, u, w.start, spec, rel, **kw)
    for a, b in zip(norm.to_dict().values(), streamed.to_dict().values(), strict=True):
        np.testing.assert_allclose(a, b, rtol=1e-9, atol=1e-12)
    cut = streaming.window_batch(y, u, rel, norm, spec)
    data = streaming.WindowBatches(w.start, cut, batch_size=64, seed=5)
    x_all, y_all = arrays(w, norm, spec)
    row = {s: i for i, s in enumerate(w.start)}
    seen = []
    for i in range(len(data)):
        xb, yb = data[i]
        idx = [row[s] for s in data.pass_order(0)[i * 64 : (i + 1) * 64]]
        np.testing.assert_array_equal(xb, x_all[idx])
        np.testing.assert_array_equal(yb, y_all[idx])
        seen += idx
    assert sorted(seen) == list(range(len(w.start)))  # every window once per epoch
    first = data.pass_order(0).copy()
    data.set_epoch(1, 5)
    assert not np.array_equal(first, data.pass_order(1))
    data.set_epoch(0, 5)
    np.testing.assert_array_equal(first, data.pass_order(0))  # the same seed and pass: the same
    np.testing.assert_array_equal(data[0][1], data.cut(first[:64])[1])  # order, the batches too


def test_a_streamed_run_is_reproducible(tmp_path):
    arx_log(3000).to_csv(tmp_path / "long.csv", index=False)
    results = []
    for k in range(2):
        out = tmp_path / f"o{k}"
        argv = args(tmp_path / "long.csv", out, "--model", "dense", "--loss", "mse",
                    "--stream", "on", "--batch-size", "32", "--no-references")  # fmt: skip
        assert train.main(argv) == 0
        results.append(metrics(out, "long", "dense")["splits"])
        config = json.loads((out / "runs" / "long" / "dense" / "mse" / "seed0" / "config.json")
                            .read_text())  # fmt: skip
        assert config["stream"] == "on" and config["log"]["dt"] == pytest.approx(0.01)
    assert results[0] == results[1]


def test_sweep_takes_a_log(tmp_path):
    arx_log(600).to_csv(tmp_path / "mine.csv", index=False)
    a = sweep.parse_args(["--systems", "csv", "--models", "dense", "--profile", "smoke",
                          "--out", str(tmp_path / "o"), "--train-args",
                          f"--data {tmp_path / 'mine.csv'} --inputs u1 --outputs y1"])  # fmt: skip
    runs = sweep.plan(a)
    assert len(runs) == 2 and all("--data-dir" not in r for r in runs)
    assert {sweep.run_path(r).parts[-4] for r in runs} == {"mine"}


# ---- runs trained at once (--workers) -----------------------------------------------------------


def test_runs_trained_at_once_are_the_runs_of_one_process_and_reproduce(tmp_path, capfd):
    """`--workers 2`: the runs go to a pool of two processes (pools.py) that print one labelled
    line per epoch; they give the same numbers again when run again, and those of the runs made
    one by one in this process up to the last digits that the thread count changes."""
    arx_log(800).to_csv(tmp_path / "mine.csv", index=False)
    common = ["--formulation", "simulation,onestep", "--model", "mlp", "--horizon", "8",
              "--loss", "mse", "--seeds", "0", "--no-references", "--no-report",
              "--epochs", "3"]  # fmt: skip
    outs = {}
    for name, extra in (("pool", ["--workers", "2"]), ("again", ["--workers", "2"]),
                        ("here", ["--workers", "1", "--quiet"])):  # fmt: skip
        argv = [a for a in args(tmp_path / "mine.csv", tmp_path / name, *common, *extra)
                if name != "pool" or a != "--quiet"]  # fmt: skip
        capfd.readouterr()
        assert train.main(argv) == 0
        outs[name] = capfd.readouterr().out
    assert "mine mlp-sim-T8 mse seed 0: epoch 3/3, loss " in outs["pool"]
    assert "mine mlp-onestep-arxlin mse seed 0: epoch 1/3" in outs["pool"]
    # one run per worker (a worker's second job: the peers' test below)
    runs = [("mlp-sim-T8", "mse"), ("mlp-onestep-arxlin", "mse")]
    for model, loss in runs:
        pool, again, here = (metrics(tmp_path / k, "mine", model, loss)["splits"]
                             for k in ("pool", "again", "here"))  # fmt: skip
        assert pool == again
        threads = [json.loads((tmp_path / k / "runs/mine" / model / loss / "seed0/config.json")
                              .read_text())["cpu_threads"] for k in ("pool", "here")]  # fmt: skip
        # in a pool, one thread; here as well, unless TensorFlow was already running (the tests)
        assert threads[0] == pools.RUN_THREADS and threads[1] in (None, pools.RUN_THREADS)
        for split in pool:
            np.testing.assert_allclose(pool[split]["rmse"], here[split]["rmse"], rtol=1e-3)


def test_the_peers_are_made_in_the_pool_beside_the_networks(tmp_path, capfd, monkeypatch):
    """With `--workers 2` the peers' runs go to the pool's (spawned) workers first, so the lag
    search runs beside the networks instead of after them: the driver's own `run_references`
    is never called, the first peer starts before the network, and the peers give the
    numbers of those made in this process (where they follow the networks); a second call keeps
    them without starting a pool, also when their config.json was stored before a profile
    setting (the smoke profile's `hidden_layers`) existed."""
    arx_log(800).to_csv(tmp_path / "mine.csv", index=False)
    common = ["--model", "mlp", "--formulation", "onestep", "--loss", "mse", "--seeds", "0",
              "--no-report", "--epochs", "2"]  # fmt: skip

    def not_here(*a, **k):
        raise AssertionError("a reference was made in the driver")

    outs = {}
    for name, extra in (("pool", ["--workers", "2"]), ("here", ["--workers", "1"])):
        capfd.readouterr()
        with monkeypatch.context() as m:
            if name == "pool":
                m.setattr(train, "run_references", not_here)
            assert train.main(args(tmp_path / "mine.csv", tmp_path / name, *common, *extra)) == 0
        outs[name] = capfd.readouterr().out
    for name, peers_first in (("pool", True), ("here", False)):
        lines = outs[name].splitlines()
        first_ref = next(i for i, line in enumerate(lines) if line.startswith("[ref]"))
        last_run = max(i for i, line in enumerate(lines) if line.startswith("[1/1] mine"))
        assert (first_ref < last_run) == peers_first, name
    for peer in ("arx", "narx"):
        pool, here = (metrics(tmp_path / k, "mine", peer)["splits"] for k in ("pool", "here"))
        for split in pool:
            np.testing.assert_allclose(pool[split]["rmse"], here[split]["rmse"], rtol=1e-6)

    def no_pool(*a, **k):
        raise AssertionError("a pool was started for finished runs")

    peers = sorted((tmp_path / "pool/runs/mine").glob("[an]*x/mse/seed0/config.json"))
    assert len(peers) == 2
    for path in peers:
        config = json.loads(path.read_text())
        del config["profile_settings"]["hidden_layers"]  # as stored before the setting existed
        path.write_text(json.dumps(config))
    monkeypatch.setattr(train.pools, "pool", no_pool)
    capfd.readouterr()
    again = args(tmp_path / "mine.csv", tmp_path / "pool", *common, "--workers", "2")
    assert train.main(again) == 0
    assert "[ref]" not in capfd.readouterr().out


def test_a_peer_that_fails_in_the_pool_costs_no_network_its_training(tmp_path, monkeypatch):
    """A reference that raises in a pool worker (here one the oracle's registry does not know:
    a KeyError) is reported only after every network has finished: the
    network's run is complete, though the failing reference was the pool's second job and the
    network its third."""
    arx_log(800).to_csv(tmp_path / "mine.csv", index=False)
    monkeypatch.setattr(core, "reference_names", lambda task: ["arx", "no-such-peer"])
    argv = args(tmp_path / "mine.csv", tmp_path, "--model", "mlp", "--formulation", "onestep",
                "--loss", "mse", "--seeds", "0", "--no-report", "--epochs", "2",
                "--workers", "2")  # fmt: skip
    with pytest.raises(KeyError):
        train.main(argv)
    assert (tmp_path / "runs/mine/mlp-onestep-arxlin/mse/seed0/metrics.json").is_file()
    assert metrics(tmp_path, "mine", "arx")["splits"]


def test_a_network_that_fails_in_the_pool_ends_every_worker_at_once(tmp_path):
    """Unlike a reference's, a network's error is raised as it happens: the other network of
    the pool (300 epochs) is ended with it, not left to finish, when the first one fails (its log
    is gone when its worker reads it)."""
    import dataclasses

    from whiten.data_gen import DataError

    arx_log(800).to_csv(tmp_path / "mine.csv", index=False)
    cfg = command.parse_args(args(tmp_path / "mine.csv", tmp_path, "--model", "mlp",
                                 "--formulation", "onestep", "--loss", "mse", "--epochs", "300",
                                 "--workers", "2"))  # fmt: skip
    gone = plan.expand(dataclasses.replace(cfg, data=str(tmp_path / "gone.csv")))[0]
    (run,) = plan.expand(dataclasses.replace(cfg, seeds="1"))
    ref = train.reference_run(plan.reference_base(cfg), "narx")
    with pytest.raises(DataError):
        train.train_all([(gone, None), (run, None)], 2, train.Store(cfg.out), refs=[(ref, None)])
    assert not train.finished(train.run_dir(cfg.out, run))


def test_runs_train_on_every_cpu_by_default(monkeypatch):
    log = ["--system", "csv", "--data", "x.csv", "--inputs", "u", "--outputs", "y"]
    monkeypatch.setattr(command.os, "cpu_count", lambda: 8)
    assert command.parse_args(log).resolved.workers == 8
    assert command.parse_args([]).resolved.workers == 8  # a built-in system as well
    assert command.parse_args(["--profile", "paper"]).resolved.workers == 8
    assert command.parse_args([*log, "--profile", "smoke"]).resolved.workers == 1
    assert command.parse_args(["--system", "cifar10"]).resolved.workers == 1  # one dataset copy
    assert command.parse_args([*log, "--workers", "3"]).resolved.workers == 3


# ---- REPORT.md's rules ----------------------------------------------------------------------


def test_the_input_test_finds_an_input_left_in_the_errors():
    from whiten.report.log_report import ccf_pvalues

    rng = np.random.default_rng(0)
    u = rng.standard_normal(2000)
    white = rng.standard_normal(2000)
    leaky = white + 0.3 * np.roll(u, 3)  # the error still holds u(k-3)
    one = {"n": 2000, "lb_pvalue": [0.5, 0.5], "ccf_u": []}
    one["ccf_u"] = [list(diagnostics.ccf(e, u, 40)[0]) for e in (white, leaky)]
    p = ccf_pvalues(one)
    assert p[0] > 0.05 and p[1] < 1e-6


def test_the_model_to_use_is_chosen_on_validation_not_on_test():
    from tests.fakes import run_key
    from whiten.report.log_report import best
    from whiten.run_folders import RunKey

    def row(model, val, test):
        key = RunKey.from_json(run_key("mylog", model))
        return {"key": key, "val_score": val, "rmse": [test]}

    rows = [row("lstm", 0.2, 9.0), row("dense", 0.3, 1.0), row("arx", 0.5, 0.1),
            row("narx", 0.4, 5.0)]  # fmt: skip
    assert best(rows, network=True)["key"].model == "lstm"
    assert best(rows, network=False)["key"].model == "narx"


def test_width_sizes_a_logs_default_networks(tmp_path):
    """--width on a CSV log's default run (--model all, --formulation auto) is the MLP's, in
    both formulations it trains; a family that has no width refuses it."""
    from whiten.run_folders import RunKey

    arx_log(300).to_csv(tmp_path / "log.csv", index=False)
    cfg = command.parse_args(args(tmp_path / "log.csv", tmp_path / "out", "--width", "32"))
    runs = [r for r in plan.expand(cfg) if r.loss.name == "mse" and r.seed == 0]
    assert [RunKey.of(r).model_variant for r in runs] == ["mlp-sim-wd32", "mlp-onestep-arxlin-wd32"]
    with pytest.raises(command.UsageError, match="--width acts on --model mlp"):
        command.parse_args(args(tmp_path / "log.csv", tmp_path, "--model", "lstm", "--width", "32"))


def test_a_logs_one_step_mlp_starts_from_the_arx_fit_unless_told_not_to(tmp_path):
    """`--arx-linear` is on by default wherever a CSV log's one-step formulation trains the MLP
    (`command.arx_linear_default`), off for the simulation model, a family without that linear
    map and a built-in system; `--no-arx-linear` turns it off, and the API writes either flag
    back as train.py parses it."""
    from whiten import api as whiten
    from whiten.run_folders import RunKey

    arx_log(300).to_csv(tmp_path / "log.csv", index=False)

    def plans(*extra, data=tmp_path / "log.csv"):
        cfg = command.parse_args(args(data, tmp_path / "out", *extra))
        return {r.formulation: getattr(r.model, "arx_linear", False) for r in plan.expand(cfg)}

    assert plans() == {"simulation": False, "onestep": True}
    assert plans("--no-arx-linear") == {"simulation": False, "onestep": False}
    assert plans("--formulation", "onestep", "--model", "mlp") == {"onestep": True}
    assert plans("--formulation", "onestep", "--model", "dense") == {"onestep": False}
    assert plans("--formulation", "window", "--model", "mlp") == {"window": False}
    pendulum = ["--system", "pendulum", "--formulation", "onestep", "--model", "mlp"]
    assert not command.parse_args(pendulum).arx_linear
    assert command.parse_args([*pendulum, "--arx-linear"]).arx_linear
    cfg = command.parse_args(args(tmp_path / "log.csv", tmp_path, "--no-arx-linear"))
    assert RunKey.of(plan.expand(cfg)[-1]).model_variant == "mlp-onestep"
    onestep = args(tmp_path / "log.csv", tmp_path, "--formulation", "onestep", "--model", "mlp")
    for value in (True, False):
        flags = list(whiten._flags({"arx_linear": value}))
        assert command.parse_args([*onestep, *flags]).arx_linear is value
    assert list(whiten._flags({"arx_linear": None})) == []  # left out: the default


def test_in_a_model_list_the_arx_fit_goes_to_the_mlp_alone(tmp_path):
    """`--formulation onestep --model mlp,linear` on a log: the MLP starts from the ARX fit by
    default, as with `--model mlp`, and the linear model trains as it would alone."""
    arx_log(600).to_csv(tmp_path / "log.csv", index=False)
    argv = args(tmp_path / "log.csv", tmp_path, "--formulation", "onestep", "--model",
                "mlp,linear", "--loss", "mse", "--seeds", "0", "--no-references",
                "--no-report", "--epochs", "1")  # fmt: skip
    assert train.main(argv) == 0
    runs = sorted(p.parent.parent.name for p in (tmp_path / "runs/log").glob("*/mse/seed0"))
    assert runs == ["linear-onestep", "mlp-onestep-arxlin"]
    key = metrics(tmp_path, "log", "linear-onestep")["key"]
    assert key["arx_linear"] is False and key["model"] == "linear"


def test_a_run_stored_before_arx_linear_existed_loads_as_trained():
    """A one-step MLP run whose config.json has no `arx_linear` (format 1, made before the
    option) was trained without it: the migration predict.py and the API read every run by
    (`migration.run_of`) rebuilds it so, not with today's default for a log."""
    from whiten import migration

    folder = Path(__file__).resolve().parents[1] / "results/example_log/runs/dc_generator_log"
    stored = json.loads((folder / "mlp-onestep-arxlin/mse/seed0/config.json").read_text())
    assert migration.run_of(stored).model.arx_linear is True
    stored.pop("arx_linear")
    assert "format" not in stored and migration.run_of(stored).model.arx_linear is False


def test_predict_takes_a_built_in_systems_run_and_file(tmp_path):
    """A pendulum run (a one-step MLP of another width than the default, which its stored
    config must rebuild) scored on the pendulum's own test file (episodes where t restarts)
    gives the metrics the run stored for it."""
    from whiten.data_gen import generate_dataset

    sizes = {"train": 600, "val": 300, "test_interp": 200, "test_extrap": 200}
    data = generate_dataset("pendulum", tmp_path / "pendulum", 0, sizes)
    out = tmp_path / "out"
    argv = ["--system", "pendulum", "--data-dir", str(data), "--out", str(out), "--model",
            "mlp", "--formulation", "onestep", "--width", "16", "--loss", "mse", "--profile",
            "smoke", "--quiet", "--no-report", "--no-references"]  # fmt: skip
    assert train.main(argv) == 0
    run = out / "runs" / "pendulum" / "mlp-onestep-wd16" / "mse" / "seed0"
    ev = tmp_path / "ev"
    assert predict.main(["--run", str(run), "--data", str(data / "test_interp.csv"),
                         "--out", str(ev)]) == 0  # fmt: skip
    new = json.loads((ev / "metrics.json").read_text())["splits"]["test"]
    old = json.loads((run / "metrics.json").read_text())["splits"]["test_interp"]
    assert new["rmse"] == old["rmse"] and new["n_windows"] == old["n_windows"]


def test_a_changed_log_under_the_same_name_is_refused(tmp_path, capsys):
    arx_log(500).to_csv(tmp_path / "log.csv", index=False)
    argv = args(tmp_path / "log.csv", tmp_path / "out", "--model", "linear", "--loss", "mse",
                "--no-report")  # fmt: skip
    assert train.main(argv) == 0
    assert train.main(argv) == 0  # the same log again: finished runs are skipped
    assert "skip" in capsys.readouterr().out
    arx_log(500, seed=9).to_csv(tmp_path / "log.csv", index=False)
    assert train.main(argv) == 2
    err = capsys.readouterr().err
    assert "was made with another recipe: log" in err and len(err.strip().splitlines()) == 1
    peer = metrics(tmp_path / "out", "log", "arx")
    argv[argv.index("linear")] = "dense"  # no dense run yet: no clash, but the peers are stale
    assert train.main(argv) == 0
    assert metrics(tmp_path / "out", "log", "arx")["splits"] != peer["splits"]  # refitted


def test_a_log_is_known_by_its_contents_not_by_the_spelling_of_its_path(tmp_path, capsys):
    """The same file named by another path is the same log: its finished runs are skipped."""
    (tmp_path / "logs").mkdir()
    (tmp_path / "other").mkdir()
    arx_log(500).to_csv(tmp_path / "logs" / "log.csv", index=False)
    argv = args(tmp_path / "other" / ".." / "logs" / "log.csv", tmp_path / "out", "--model",
                "linear", "--loss", "mse", "--no-report")  # fmt: skip
    assert train.main(argv) == 0
    capsys.readouterr()
    argv[argv.index("--data") + 1] = str(tmp_path / "logs" / "log.csv")
    assert train.main(argv) == 0
    out = capsys.readouterr().out
    assert out.count("skip") >= 3, out  # the linear network and both peers: nothing refitted


@CHUNKS
def test_streamed_one_step_sequences_are_the_in_memory_ones(tmp_path, chunk):
    from whiten import onestep, streaming

    df = arx_log(700, n_in=2, n_out=2)
    system = csv_log.system(csv_log.LogSpec("x", "x.csv", ("u1", "u2"), ("y1", "y2")), 0.01, ())
    rel = np.array([False, True])
    xr, yr = onestep.sequences(df, system, ("y2",), 4, 10)
    start = onestep.sequence_starts(df, system, 4, 10)
    y, u = df[["y1", "y2"]].to_numpy(), df[["u1", "u2"]].to_numpy()
    scaler = onestep.OneStepScaler.fit(xr, yr, 2)
    assert chunk is None or start.size > 5 * chunk
    kw = {"chunk": chunk} if chunk else {}
    chunked = streaming.fit_sequence_scaler(y, u, rel, start, 4, 10, **kw)
    for a, b in zip(scaler.to_dict().values(), chunked.to_dict().values(), strict=True):
        np.testing.assert_allclose(a, b, rtol=1e-9, atol=1e-12)
    data = streaming.WindowBatches(start, streaming.sequence_batch(y, u, rel, scaler, 4, 10), 50)
    row = {s: i for i, s in enumerate(start)}
    xb, yb = data[3]
    idx = [row[s] for s in data.pass_order(0)[150:200]]
    np.testing.assert_array_equal(xb, scaler.inputs(xr[idx]))
    np.testing.assert_array_equal(yb, scaler.targets(yr[idx]))


def test_a_streamed_one_step_run_trains_and_is_reproducible(tmp_path):
    arx_log(2000).to_csv(tmp_path / "long.csv", index=False)
    results = []
    for k in range(2):
        out = tmp_path / f"o{k}"
        argv = args(tmp_path / "long.csv", out, "--model", "mlp", "--loss", "mse+ljb",
                    "--no-baseline", "--formulation", "onestep", "--stream", "on",
                    "--batch-size", "32", "--no-references", "--no-report")  # fmt: skip
        assert train.main(argv) == 0
        results.append(metrics(out, "long", "mlp-onestep-arxlin", "mse+ljb-w0.001")["splits"])
    assert results[0] == results[1]
    assert np.isfinite(results[0]["test_interp"]["rmse"]).all()


def test_predict_takes_a_simulation_run(trained, tmp_path):
    """A --formulation simulation run through predict.py, in a process of its own as a user runs
    it (its model's layers are found without train.py having imported them): the stored
    metrics again, every horizon's column of predictions_kstep.csv at its stored per-step RMSE,
    the one-call free run."""
    d, _ = trained
    out = tmp_path / "out"
    argv = args(d / "train.csv", out, "--val", str(d / "val.csv"), "--test", str(d / "test.csv"))
    argv += ["--formulation", "simulation", "--horizon", "12", "--nx", "3", "--width", "8"]
    assert train.main([*argv, "--loss", "mse", "--no-references"]) == 0
    run = out / "runs" / "train" / "mlp-sim-nx3-T12-wd8" / "mse" / "seed0"
    cmd = [sys.executable, "predict.py", "--run", str(run), "--data", str(d / "test.csv"),
           "--out", str(tmp_path / "ev")]  # fmt: skip
    done = subprocess.run(cmd, cwd=Path(__file__).parents[1], capture_output=True, text=True)
    assert done.returncode == 0, done.stderr[-2000:]
    new = json.loads((tmp_path / "ev" / "metrics.json").read_text())["splits"]["test"]
    old = json.loads((run / "metrics.json").read_text())["splits"]["test_interp"]
    for key in ("rmse", "rmse_per_step", "rrse_1step"):
        assert new[key] == old[key], key
    assert new["free_run"]["steps"] == 240 and new["free_run"]["finite"]  # the whole file
    assert_kstep_csv_is_the_stored_rmse(
        pd.read_csv(tmp_path / "ev" / "predictions_kstep.csv"), new, "y1"
    )


def test_a_logs_default_simulation_model_trains_three_seeds(tmp_path):
    """A CSV log's runs (quick profile, no --seeds): the simulation model's seeds 0-2, the
    one-step MLP's the profile's 0-1; a given --seeds or another profile decides for both."""
    arx_log(300).to_csv(tmp_path / "log.csv", index=False)

    def seeds(*extra):
        cfg = command.parse_args(args(tmp_path / "log.csv", tmp_path / "out", *extra))
        out = {}
        for r in plan.expand(cfg):
            out.setdefault((r.formulation, r.loss.name), []).append(r.seed)
        return out

    assert seeds("--profile", "quick") == {("simulation", "mse"): [0, 1, 2],
                                           ("simulation", "mse+ljb"): [0, 1, 2],
                                           ("onestep", "mse"): [0, 1],
                                           ("onestep", "mse+ljb"): [0, 1]}  # fmt: skip
    assert set(map(tuple, seeds("--profile", "quick", "--seeds", "4").values())) == {(4,)}
    assert set(map(tuple, seeds("--profile", "smoke").values())) == {(0,)}
    alone = ["--profile", "quick", "--formulation", "simulation", "--model", "mlp"]
    assert seeds(*alone)[("simulation", "mse")] == [0, 1, 2]  # chosen alone, the same
    one_step = ["--profile", "quick", "--formulation", "onestep", "--model", "mlp"]
    assert seeds(*one_step)[("onestep", "mse")] == [0, 1]
