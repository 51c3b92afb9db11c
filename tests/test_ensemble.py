"""The mean of several seeds' models (`whiten.ensemble`): one predictor, kept in its own run folder
by train.py, chosen on validation by REPORT.md like any row, run by predict.py and the API."""

import gc
import json
import shutil
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from tests.test_csv_log import arx_log
from whiten import Identifier, api, machine, means, predict, report, train
from whiten.ensemble import MeanPredictor, averaged, member_dir
from whiten.run_folders import RunKey, seeds_text
from whiten.tasks import Task

MEAN = Path("runs/log/mlp-sim-mean2/mse/seed0-1")


class Constant:
    """A fake member: every prediction is `value`."""

    norm, look_back = None, 3

    def __init__(self, value, params=5):
        self.value, self.params = value, params

    def predict_windows(self, w, spec, batch_size=None):
        return np.full((4, 2, 1), self.value)

    def free_run(self, segment, spec):
        return np.full((6, 1), self.value)

    def count_params(self):
        return self.params


def test_the_mean_predictor_is_the_mean_of_its_members():
    p = MeanPredictor([Constant(1.0), Constant(2.0, 7), Constant(6.0)], (0, 1, 2))
    assert np.all(p.predict_windows(None, None) == 3.0) and p.predict_windows(None, None).shape == (
        4, 2, 1)  # fmt: skip
    assert np.all(p.free_run(None, None) == 3.0)
    assert p.count_params() == 17 and p.look_back == 3
    p = MeanPredictor([Constant(1.0), Constant(np.inf)], (0, 1))
    assert not np.isfinite(p.free_run(None, None)).any()  # a diverged member: the mean diverges
    with pytest.raises(ValueError, match="two members"):
        MeanPredictor([Constant(1.0)], (0,))


def test_seeds_text_is_what_seeds_reads():
    from whiten.cli import parse_seeds

    for seeds in [(0, 1, 2), (0, 3, 5), (4,), (2, 3)]:
        assert parse_seeds(seeds_text(seeds)) == seeds
    assert seeds_text((0, 1, 2)) == "0-2"


@pytest.fixture(scope="module")
def store(tmp_path_factory):
    """A CSV log's simulation model, seeds 0-1, MSE, through train.py (with its peers)."""
    root = tmp_path_factory.mktemp("ens")
    df = arx_log(n=900, seed=5)
    df.to_csv(root / "log.csv", index=False)
    argv = ["--system", "csv", "--data", str(root / "log.csv"), "--inputs", "u1", "--outputs",
            "y1", "--name", "log", "--formulation", "simulation", "--loss", "mse", "--seeds",
            "0-1", "--profile", "smoke", "--out", str(root / "out"), "--quiet"]  # fmt: skip
    assert train.main(argv) == 0
    return root, argv


def test_train_py_keeps_the_mean_of_the_seeds_simulations(store):
    """The mean's folder holds its members' models (the seeds' own files), and its stored free
    run is the mean of theirs, sample by sample."""
    root, _ = store
    out = root / "out"
    mean = out / MEAN
    metrics = json.loads((mean / "metrics.json").read_text())
    assert metrics["members"] == [0, 1] and RunKey.from_json(metrics["key"]).members == 2
    seeds = [out / "runs/log/mlp-sim/mse" / f"seed{k}" for k in (0, 1)]
    for k, seed in enumerate(seeds):
        own = member_dir(mean, k) / "model.keras"
        assert own.read_bytes() == (seed / "model.keras").read_bytes()
    free = [pd.read_csv(f / "free_run_test_interp.csv") for f in [mean, *seeds]]
    np.testing.assert_allclose(free[0]["y1_sim"], (free[1]["y1_sim"] + free[2]["y1_sim"]) / 2,
                               rtol=1e-6, atol=1e-9)  # fmt: skip
    params = [json.loads((f / "metrics.json").read_text())["n_params"] for f in seeds]
    assert metrics["n_params"] == sum(params)


def test_a_kept_mean_is_skipped_and_remade_when_a_member_changes(store, tmp_path, capsys):
    root, argv = store
    out = tmp_path / "out"
    shutil.copytree(root / "out", out)
    argv = [*argv[: argv.index("--out") + 1], str(out), "--quiet", "--no-report"]
    capsys.readouterr()
    assert train.main(argv) == 0
    assert f"skip   {out / MEAN} (finished)" in capsys.readouterr().out
    seed1 = out / "runs/log/mlp-sim/mse/seed1/model.keras"  # seed 1 made again (here: seed 0's)
    shutil.copy(out / "runs/log/mlp-sim/mse/seed0/model.keras", seed1)
    assert train.main(argv) == 0
    printed = capsys.readouterr().out
    assert "the mean of seeds 0-1" in printed
    assert f"done   {out / MEAN}  the mean of seeds 0-1 (" in printed  # not its members' epochs
    assert (member_dir(out / MEAN, 1) / "model.keras").read_bytes() == seed1.read_bytes()


def test_runs_without_weights_keep_their_mean_or_say_why_there_is_none(store, tmp_path, capsys):
    """Committed runs keep no model.keras (.gitignore): a finished mean is kept as it is, and a
    mean not yet made is named in one line, not a traceback."""
    root, argv = store
    out = tmp_path / "out"
    shutil.copytree(root / "out", out)
    for f in out.glob("runs/log/**/model.keras"):
        f.unlink()  # as a fresh clone has them
    argv = [*argv[: argv.index("--out") + 1], str(out), "--quiet", "--no-report"]
    capsys.readouterr()
    assert train.main(argv) == 0
    assert f"skip   {out / MEAN} (finished)" in capsys.readouterr().out
    arx_log(n=300, seed=8).to_csv(tmp_path / "new.csv", index=False)
    assert predict.main(["--run", str(out / MEAN), "--data", str(tmp_path / "new.csv"), "--out",
                         str(tmp_path / "p")]) == 2  # fmt: skip
    assert "holds no model.keras for seeds 0-1" in capsys.readouterr().err
    shutil.rmtree(out / MEAN)
    assert train.main(argv) == 0
    assert f"skip   {out / MEAN}: no weights (model.keras) in the run folder of seeds 0-1" in (
        capsys.readouterr().out)  # fmt: skip
    assert not (out / MEAN).exists()


def test_a_seed_trained_again_alone_removes_the_mean_made_from_it(store, tmp_path, capsys):
    root, argv = store
    out = tmp_path / "out"
    shutil.copytree(root / "out", out)
    argv = [*argv[: argv.index("--out") + 1], str(out), "--quiet", "--no-report"]
    shutil.rmtree(out / "runs/log/mlp-sim/mse/seed1")
    one = [*argv[: argv.index("--seeds") + 1], "1", *argv[argv.index("--seeds") + 2 :]]
    capsys.readouterr()
    assert train.main(one) == 0  # too few seeds to average: the old mean would be kept
    assert f"remove {out / MEAN}" in capsys.readouterr().out
    assert not (out / MEAN).exists()
    assert train.main(argv) == 0  # the whole command makes it again
    assert "the mean of seeds 0-1" in capsys.readouterr().out
    assert (member_dir(out / MEAN, 1) / "model.keras").read_bytes() == (
        out / "runs/log/mlp-sim/mse/seed1/model.keras").read_bytes()  # fmt: skip


def test_predict_py_and_the_api_run_the_mean(store, tmp_path):
    """predict.py on the mean's folder: its free run is the mean of the seeds' free runs on the
    new log; `Identifier.from_run` gives the same, and the command that makes it."""
    root, _ = store
    new = arx_log(n=300, seed=8)
    new.to_csv(tmp_path / "new.csv", index=False)
    assert predict.main(["--run", str(root / "out" / MEAN), "--data", str(tmp_path / "new.csv"),
                         "--out", str(tmp_path / "p")]) == 0  # fmt: skip
    about = json.loads((tmp_path / "p/metrics.json").read_text())
    assert about["members"] == [0, 1]
    sims = [Identifier.from_run(root / "out/runs/log/mlp-sim/mse" / f"seed{k}").simulate(new)
            for k in (0, 1)]  # fmt: skip
    mean = Identifier.from_run(root / "out" / MEAN)
    expected = (sims[0]["y1"] + sims[1]["y1"]) / 2
    np.testing.assert_allclose(mean.simulate(new)["y1"], expected, rtol=1e-6, atol=1e-9)
    written = pd.read_csv(tmp_path / "p/predictions_free_run.csv")["y1_sim"].dropna()
    np.testing.assert_allclose(written, expected.dropna(), rtol=1e-6, atol=1e-9)
    assert "--seeds 0-1" in mean.command and "mean of seeds 0-1" in mean._label()


def test_report_names_the_mean_where_it_scores_lowest_on_validation(store, tmp_path):
    """REPORT.md's rows include the mean's; made the lowest validation score (by hand, in a
    copy), it is the network to use, named as a mean, with the spread of the seeds it averages."""
    root, _ = store
    out = tmp_path / "out"
    shutil.copytree(root / "out", out)
    text = (out / "reports/log/REPORT.md").read_text()
    assert "| MLP [sim], mean of 2 seeds | 1 |" in text
    path = out / MEAN / "metrics.json"
    m = json.loads(path.read_text())
    m["splits"]["val"]["rmse_norm"] = [1e-4]
    m["splits"]["val"]["free_run"]["rrse"] = [1e-4]
    m["splits"]["val"]["rmse"] = [1e-6]
    path.write_text(json.dumps(m))
    for _ in report.write(out, ["log"]):
        pass
    text = (out / "reports/log/REPORT.md").read_text()
    assert "the best network is **MLP [sim], mean of 2 seeds**" in text
    assert f"`{MEAN.as_posix()}/`" in text and "the mean of the simulations of seeds 0-1" in text
    # beside the spread over the seeds' row, the mean names the seeds it averages
    assert "2 seeds with a finite free run" in text
    assert "; the mean of the simulations of seeds 0-1 has" in text
    # (that a mean is not paired MSE against MSE+LJB, test_golden checks on the example log)


def test_a_seed_whose_validation_free_run_diverged_is_averaged_in_no_mean(store, tmp_path, capsys):
    """It would make the mean diverge: train.py leaves it out in one line, and with one seed left
    there is nothing to average."""
    free = {"finite": False, "rmse": [None], "rrse": [None], "steps": 90}
    assert not averaged({"splits": {"val": {"free_run": free}}})
    assert averaged({"splits": {"val": {"free_run": {**free, "finite": True}}}})
    assert averaged({"splits": {"test": {}}})  # stored without a validation free run
    root, argv = store
    out = tmp_path / "out"
    shutil.copytree(root / "out", out)
    shutil.rmtree(out / MEAN)
    path = out / "runs/log/mlp-sim/mse/seed1/metrics.json"
    metrics = json.loads(path.read_text())
    metrics["splits"]["val"]["free_run"] = free
    path.write_text(json.dumps(metrics))
    argv = [*argv[: argv.index("--out") + 1], str(out), "--quiet", "--no-report"]
    capsys.readouterr()
    assert train.main(argv) == 0
    printed = capsys.readouterr().out
    assert "leave  seed 1 of mlp-sim out of the mean: its validation free run diverged" in printed
    assert not (out / MEAN).exists() and "the mean of seeds" not in printed


def test_api_seeds_keep_the_mean_where_it_scores_below_the_seeds_mean(monkeypatch, tmp_path):
    """`Identifier(seeds=2)` on the simulation model: a row "mean"; kept where its validation
    score is below the seeds' mean (forced here: 1.5 against seeds of 1 and 3, so above the best
    seed's, as REPORT.md compares it with the seeds' row), it simulates the mean of the seeds'
    free runs, saves and loads; `ensemble=False` has no such row."""
    df = arx_log(n=900, seed=5)
    data, test = df.iloc[:700], df.iloc[700:]
    row = means.seed_row

    def mean_lowest(seed, metrics, test):
        return {**row(seed, metrics, test), "val_score": {0: 1.0, 1: 3.0, "mean": 1.5}[seed]}

    monkeypatch.setattr(means, "seed_row", mean_lowest)
    fit_ensemble, alive = means.fit_ensemble, []

    def counted(members, task, argv=()):  # the seeds' data, held once while the mean is made
        gc.collect()
        alive.append(sum(type(o) is Task for o in gc.get_objects()))
        return fit_ensemble(members, task, argv)

    monkeypatch.setattr(means, "fit_ensemble", counted)
    m = Identifier(seeds=2, profile="smoke").fit(data, "u1", "y1", test=test)
    assert alive == [1]
    monkeypatch.setattr(means, "fit_ensemble", fit_ensemble)
    table = m.seeds_.set_index("seed")
    assert list(table.index) == [0, 1, "mean"] and table.loc["mean", "kept"]
    assert m.metrics_["members"] == [0, 1] and "--seeds 0-1" in m.command
    assert m.metrics_["machine"] == machine.machine()  # where its members trained
    members = m._model.members
    sims = [predict.simulated(p, m.config_, m._system, test.reset_index(drop=True))["y1_sim"]
            for p in members]  # fmt: skip
    np.testing.assert_allclose(m.simulate(test)["y1"].dropna(), ((sims[0] + sims[1]) / 2),
                               rtol=1e-6, atol=1e-9)  # fmt: skip
    back = Identifier.load(m.save(tmp_path / "m.whiten"))
    np.testing.assert_allclose(back.simulate(test)["y1"], m.simulate(test)["y1"])
    assert back.seeds == [0, 1] and back.seed_spread().loc["y1", "seeds"] == 2
    monkeypatch.setattr(means, "seed_row", row)
    one = Identifier(seeds=2, profile="smoke", ensemble=False).fit(data, "u1", "y1", test=test)
    assert list(one.seeds_["seed"]) == [0, 1] and "members" not in one.metrics_
    monkeypatch.setattr(api, "averaged", lambda metrics: metrics["seed"] == 0)  # seed 1 diverged
    left = Identifier(seeds=2, profile="smoke").fit(data, "u1", "y1", test=test)
    assert list(left.seeds_["seed"]) == [0, 1] and "members" not in left.metrics_


def test_api_seeds_in_any_order_keep_the_mean_train_py_made_with_out(tmp_path):
    """`Identifier(seeds=[1, 0]).fit(out=...)`: the mean is train.py's folder of seeds 0-1 (its
    seeds in order, whatever order `seeds=` gave), read back as the row "mean" of `seeds_`."""
    df = arx_log(n=900, seed=5)
    data, test = df.iloc[:700], df.iloc[700:]
    m = Identifier(seeds=[1, 0], profile="smoke").fit(data, "u1", "y1", test=test,
                                                      out=tmp_path)  # fmt: skip
    table = m.seeds_.set_index("seed")
    assert list(table.index) == [1, 0, "mean"]
    made = json.loads((tmp_path / MEAN / "metrics.json").read_text())
    assert made["members"] == [0, 1]
    val = Identifier.from_run(tmp_path / MEAN).metrics_["splits"]["val"]
    assert table.loc["mean", "val_free_run_rrse"] == val["free_run"]["rrse"]
