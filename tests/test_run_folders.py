"""Run keys are data: made from the config, stored in metrics.json, read back by the report; the
folder names are made from them and never parsed."""

import json
import shutil
import sys
from pathlib import Path

import pytest

from tests.test_report import fake_run
from whiten.cli import UsageError
from whiten.recipe import parse_args
from whiten.report.runs import load_runs
from whiten.run_folders import RunKey, loss_variant, model_variant, reference_dir, run_dir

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
    cfg = parse_args(argv)
    key = RunKey.of(cfg, model, loss, seed=3)
    assert (key.model_variant, key.loss_variant) == folders
    assert (model_variant(cfg, model), loss_variant(cfg, loss)) == folders
    assert run_dir(cfg, model, loss, 3).parts[-5:] == (
        "runs", cfg.system_name, *folders, "seed3"
    )  # fmt: skip
    assert RunKey.from_json(json.loads(json.dumps(key.to_json()))) == key
    assert RunKey.of(cfg, model, loss, seed=4) == key  # the seed is stored, not compared


def test_the_runs_an_option_does_not_act_on_keep_their_folders():
    """A command of two formulations hands `--nx`, `--horizon` and `--dropout` to both
    sub-configs; each run's key holds only what acts on it."""
    from whiten import train

    cfg = parse_args(["--formulation", "window,simulation", "--model", "mlp", "--nx", "4",
                      "--horizon", "20", "--dropout", "0.1", "--l2", "1e-05"])  # fmt: skip
    window, sim = train.formulation_plans(cfg)
    assert (window.nx, sim.dropout) == (4, 0.1)  # held by both, acting on one
    assert model_variant(window, "mlp") == "mlp-do0.1-l21e-05"
    assert model_variant(sim, "mlp") == "mlp-sim-nx4-T20"  # no dropout in the simulation model
    rd = parse_args(["--model", "dense,lstm", "--recurrent-dropout", "0.25"])
    assert (model_variant(rd, "dense"), model_variant(rd, "lstm")) == ("dense", "lstm-do0-rd0.25")


def test_a_key_names_one_folder():
    """Two configs writing one folder have one key; a config of two formulations has none."""
    a = RunKey.of(parse_args(["--ljb-weight", "0.0010000001"]), "lstm", "mse+ljb")
    assert a == RunKey.of(parse_args([]), "lstm", "mse+ljb")
    with pytest.raises(UsageError, match="a run has one formulation"):
        RunKey.of(parse_args(["--formulation", "window,onestep"]), "mlp", "mse")


def test_a_reference_is_keyed_without_the_networks_options():
    cfg = parse_args(["--dropout", "0.1", "--formulation", "onestep", "--process-noise", "0.3"])
    assert reference_dir(cfg, "arx").parts[-4:] == ("pendulum", "arx-pn0.3", "mse", "seed0")
    assert reference_dir(cfg, "oracle_est").parts[-3:-1] == ("oracle_est-pn0.3", "none")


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
    """Every committed run's config.json is of format 1 (none stores `format`): each migrates
    to today's format with its stored values kept, and a network's rebuilds its Config as
    predict.py rebuilds it; a format-1 config that predates --arx-linear gets it off; today's
    runs store their format and migrate unchanged; a newer format is refused."""
    from whiten import migration, predict
    from whiten.data_gen.io import DataError

    configs = sorted((ROOT / "results").rglob("runs/*/*/*/seed*/config.json"))
    assert len(configs) > 300
    for path in configs:
        stored = json.loads(path.read_text())
        assert "format" not in stored  # format 1
        new = migration.migrate(stored)
        assert new["format"] == migration.FORMAT and {k: new[k] for k in stored} == stored
        if not stored.get("reference") and stored["system"] != "cifar10":
            cfg = predict.network_config(stored)
            assert (cfg.system, cfg.lb, cfg.lf) == (stored["system"], stored["lb"], stored["lf"])
    old = {"model": "mlp", "formulation": "onestep"}
    assert migration.migrate(old)["arx_linear"] is False
    assert migration.predated(old) == {"arx_linear": False}
    today = migration.migrate({"arx_linear": True, "format": migration.FORMAT})
    assert today == {"arx_linear": True, "format": migration.FORMAT}
    assert migration.predated(today) == {}
    with pytest.raises(DataError, match="format 3"):
        migration.migrate({"format": 3})
