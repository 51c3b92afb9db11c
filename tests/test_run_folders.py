"""Run keys are data: made from the config, stored in metrics.json, read back by the report; the
folder names are made from them and never parsed."""

import dataclasses
import json
import shutil
import sys
from pathlib import Path

import pytest

from tests.test_report import fake_run
from whiten import plan
from whiten.command import parse_args
from whiten.report.runs import load_runs
from whiten.run_folders import RunKey, reference_dir, run_dir

ROOT = Path(__file__).resolve().parents[1]


@pytest.mark.parametrize(
    "argv, model, loss, folders",
    [
        ([], "lstm", "mse", ("lstm", "mse")),
        (["--dropout", "0.1", "--recurrent-dropout", "0.25"], "lstm", "mse+ljb",
         ("lstm-do0.1-rd0.25", "mse+ljb-w0.001")),
        (["--l2", "1e-05", "--lags", "3"], "dense", "mse+ljb",
         ("dense-l21e-05", "mse+ljb-w0.001-L3")),
        (["--lags", "3"], "dense", "mse", ("dense", "mse")),  # --lags acts in the LJB term only
        (["--estimator", "window", "--ljb-weight", "0.01"], "rnn", "mse+ljb-scaled",
         ("rnn", "mse+ljb-scaled-w0.01-window")),
        (["--lb", "2"], "lstm", "mse", ("lstm-lb2-lf10", "mse")),
        (["--no-future-inputs"], "lstm", "mse", ("lstm-pastinputs", "mse")),
        (["--process-noise", "0.3"], "lstm", "mse", ("lstm-pn0.3", "mse")),
        (["--formulation", "onestep", "--delta"], "mlp", "mse", ("mlp-onestep-delta", "mse")),
        (["--formulation", "simulation", "--nx", "4", "--horizon", "20"], "mlp", "mse",
         ("mlp-sim-nx4-T20", "mse")),
        (["--model", "mlp", "--formulation", "onestep", "--width", "128", "--delta"], "mlp",
         "mse", ("mlp-onestep-wd128-delta", "mse")),
        (["--model", "mlp", "--formulation", "onestep", "--rollout", "--width", "128"], "mlp",
         "mse", ("mlp-onestep-rollout-wd128", "mse")),
        (["--formulation", "simulation", "--horizon", "20", "--width", "32"], "mlp", "mse",
         ("mlp-sim-T20-wd32", "mse")),
        (["--model", "mlp,lstm", "--width", "32"], "lstm", "mse", ("lstm", "mse")),  # mlp's
        (["--system", "cifar10", "--noise", "0.1", "--spatial-lag", "3"], "autoencoder", "mse+ljb",
         ("autoencoder-noise0.1", "mse+ljb-w1e-05-K3")),
        (["--system", "double_pendulum", "--no-future-inputs"], "lstm", "mse", ("lstm", "mse")),
        (["--system", "cifar10", "--estimator", "window"], "autoencoder", "mse+ljb",
         ("autoencoder", "mse+ljb-w1e-05-window")),
        (["--ljb-weight", "0.0010000001"], "lstm", "mse+ljb", ("lstm", "mse+ljb-w0.001")),
    ],
)  # fmt: skip
def test_the_folders_are_named_from_the_key(argv, model, loss, folders):
    one = ["--loss", loss, "--no-baseline", "--seeds", "3"]
    one += [] if "--model" in argv else ["--model", model]
    cfg = parse_args([*argv, *one], check=False)  # an option of none of its runs: not held
    (run,) = [r for r in plan.expand(cfg) if r.family == model]
    key = RunKey.of(run)
    assert (key.model_variant, key.loss_variant) == folders
    assert run_dir(cfg.out, run).parts[-5:] == ("runs", cfg.system_name, *folders, "seed3")
    assert RunKey.from_json(json.loads(json.dumps(key.to_json()))) == key
    assert RunKey.of(dataclasses.replace(run, seed=4)) == key  # the seed is stored, not compared


def test_the_runs_an_option_does_not_act_on_keep_their_folders():
    """A command of two formulations hands `--nx`, `--horizon` and `--dropout` to both
    sub-configs; each run's key holds only what acts on it."""

    cfg = parse_args(["--formulation", "window,simulation", "--model", "mlp", "--nx", "4",
                      "--horizon", "20", "--dropout", "0.1", "--l2", "1e-05", "--loss", "mse",
                      "--seeds", "0"])  # fmt: skip
    window, sim = plan.expand(cfg)
    assert not hasattr(window.model, "nx") and not hasattr(sim.model, "dropout")  # none held
    assert RunKey.of(window).model_variant == "mlp-do0.1-l21e-05"
    assert RunKey.of(sim).model_variant == "mlp-sim-nx4-T20"  # no dropout in the simulation model
    rd = parse_args(["--model", "dense,lstm", "--recurrent-dropout", "0.25", "--loss", "mse",
                     "--seeds", "0"])  # fmt: skip
    assert [RunKey.of(r).model_variant for r in plan.expand(rd)] == ["dense", "lstm-do0-rd0.25"]


def test_a_key_names_one_folder():
    """Two commands writing one folder give their runs one key."""
    one = ["--model", "lstm", "--loss", "mse+ljb", "--no-baseline", "--seeds", "0"]
    (a,) = plan.expand(parse_args([*one, "--ljb-weight", "0.0010000001"]))
    (b,) = plan.expand(parse_args(one))
    assert a != b and RunKey.of(a) == RunKey.of(b)


def test_a_reference_is_keyed_without_the_networks_options():
    cfg = parse_args(["--dropout", "0.1", "--formulation", "onestep", "--process-noise", "0.3",
                      "--delta"])  # fmt: skip
    base = plan.reference_base(cfg)
    assert reference_dir(cfg.out, base, "arx").parts[-4:] == ("pendulum", "arx-pn0.3", "mse",
                                                              "seed0")  # fmt: skip
    assert reference_dir(cfg.out, base, "oracle_est").parts[-3:-1] == ("oracle_est-pn0.3", "none")


def test_the_report_reads_the_key_not_the_folder_name(tmp_path):
    fake_run(tmp_path, "pendulum", "lstm", "mse", 0, 0.1, 2.0)
    (tmp_path / "runs/pendulum/lstm").rename(tmp_path / "runs/pendulum/renamed")
    [m] = load_runs(tmp_path, "pendulum")
    assert m["key"].model == "lstm" and m["key"].model_variant == "lstm"


def test_a_run_without_its_key_is_refused_in_one_line(tmp_path):
    fake_run(tmp_path, "pendulum", "lstm", "mse", 0, 0.1, 2.0)
    path = tmp_path / "runs/pendulum/lstm/mse/seed0/metrics.json"
    m = json.loads(path.read_text())
    del m["key"]
    path.write_text(json.dumps(m))
    with pytest.raises(ValueError, match="no run key.*backfill_run_keys.py") as info:
        load_runs(tmp_path)
    assert "\n" not in str(info.value)


COMMITTED = [
    "results/runs/pendulum/lstm-pn0.3/mse+ljb-w0.001/seed0",
    "results/runs/pendulum/oracle_est-pastinputs/none/seed0",
    "results/runs/dc_motor/lstm-do0.1-rd0.25/mse/seed0",
    "results/runs/dc_generator/mlp-sim/mse+ljb-w0.001/seed1",
    "results/runs/dc_generator/narx-lb2-lf10/mse/seed0",
    "results/runs/double_pendulum/mlp-onestep-wd128-delta/mse/seed1",  # a one-step MLP's width
    "results/runs/cifar10/autoencoder-noise0.1/mse+ljb-w1e-05/seed0",
]


def test_the_backfill_rebuilds_the_committed_keys(tmp_path):
    sys.path.insert(0, str(ROOT / "scripts"))
    import backfill_run_keys

    present = [rel for rel in COMMITTED if (ROOT / rel).is_dir()]
    assert len(present) >= 4, "committed runs moved: update COMMITTED"
    for rel in present:
        dest = tmp_path / rel
        dest.mkdir(parents=True)
        shutil.copy(ROOT / rel / "config.json", dest)
        m = json.loads((ROOT / rel / "metrics.json").read_text())
        del m["key"]
        (dest / "metrics.json").write_text(json.dumps(m))
    assert backfill_run_keys.main(["--out", str(tmp_path / "results"), "--check"]) == 1
    assert backfill_run_keys.main(["--out", str(tmp_path / "results")]) == 0
    for rel in present:  # the same metrics, the same key (a field added since: its default)
        written = json.loads((tmp_path / rel / "metrics.json").read_text())
        committed = json.loads((ROOT / rel / "metrics.json").read_text())
        key = RunKey.from_json(written.pop("key"))
        assert key == RunKey.from_json(committed.pop("key")) and written == committed, rel
        assert list(written) == list(committed), rel  # in the same order
    assert backfill_run_keys.main(["--out", str(tmp_path / "results"), "--check"]) == 0


def test_the_backfill_keys_a_run_made_before_arx_linear_as_trained_without_it(tmp_path):
    """A log's one-step MLP run whose config.json predates `--arx-linear` (no such field) was
    trained without it: its backfilled key says so, though the option is a log's default now."""
    sys.path.insert(0, str(ROOT / "scripts"))
    import backfill_run_keys

    src = ROOT / "results/example_log/runs/dc_generator_log/mlp-onestep-arxlin/mse/seed0"
    dest = tmp_path / "results/runs/dc_generator_log/mlp-onestep/mse/seed0"
    dest.mkdir(parents=True)
    stored = json.loads((src / "config.json").read_text())
    assert stored.pop("arx_linear") is True
    (dest / "config.json").write_text(json.dumps(stored))
    m = json.loads((src / "metrics.json").read_text())
    del m["key"]
    (dest / "metrics.json").write_text(json.dumps(m))
    key = backfill_run_keys.key_of(dest)
    assert key.arx_linear is False and key.model_variant == "mlp-onestep"


def test_the_migration_reads_every_committed_run_and_todays_format():
    """Every committed run's config.json is of format 1 (none stores `format`) or, retrained
    since, 3: each migrates to a run (`migration.run_of`) whose key is the one its
    metrics.json holds, with its stored values kept; a format-1 config that predates
    --arx-linear gets it off, and keeps the weights of its lowest validation loss; a format-3
    run reads back as it was, its budget stating the plateau halving it trained with (that of
    today's plan); today's runs store their run, which reads back as it was; a newer format is
    refused."""
    from whiten import migration
    from whiten.data_gen.io import DataError
    from whiten.run_folders import PLATEAU

    sim, window = (plan.expand(parse_args(["--formulation", f, "--loss", "mse", "--seeds", "0"]))[0]
                   for f in ("simulation", "window"))  # fmt: skip
    halving = {b.select: {k: getattr(b, k) for k in PLATEAU} for b in (sim.budget, window.budget)}
    configs = sorted((ROOT / "results").rglob("runs/*/*/*/seed*/config.json"))
    assert len(configs) > 300
    for path in configs:
        stored = json.loads(path.read_text())
        version = stored.get("format", 1)
        new = migration.migrate(stored)
        assert new["format"] == migration.FORMAT
        assert {k: new[k] for k in stored if k not in ("format", "run")} == {
            k: v for k, v in stored.items() if k not in ("format", "run")}  # fmt: skip
        key = json.loads((path.parent / "metrics.json").read_text())["key"]
        run = migration.run_of(stored)
        # a mean of seeds (`ensemble`): its first member's run, its key that of K members
        members = len(stored.get("members", ()))
        assert dataclasses.replace(RunKey.of(run), members=members) == RunKey.from_json(key), path
        assert run.seed == key["seed"], path
        if version == 3:  # retrained since: a simulation run kept on its validation free run
            budget = stored["run"]["budget"]
            if budget is not None:
                assert not set(PLATEAU) & set(budget)  # left to the code then
                budget = {**budget, **halving[budget["select"]]}
            assert run.to_json() == {**stored["run"], "budget": budget}, path
            assert run.formulation != "simulation" or run.budget.select == "free_run", path
            continue
        assert version == 1 and (run.budget is None or run.budget.select == "loss")
        if run.budget is not None:  # the budget it stored, resolved (None: the profile's)
            settings = stored["profile_settings"]
            assert (run.budget.lr, run.budget.batch_size) == (stored["learning_rate"],
                                                             stored["batch_size"])  # fmt: skip
            assert [getattr(run.budget, k) for k in ("epochs", "es_patience", "lr_patience")] == [
                stored.get(k) or settings[k] for k in ("epochs", "es_patience", "lr_patience")]
    (run,) = plan.expand(parse_args(["--formulation", "onestep", "--model", "mlp", "--arx-linear",
                                     "--loss", "mse", "--seeds", "2"]))  # fmt: skip
    today = {"format": migration.FORMAT, "run": run.to_json()}
    assert migration.migrate(today) == today and migration.run_of(today) == run
    with pytest.raises(DataError, match="format 5"):
        migration.migrate({"format": 5})

