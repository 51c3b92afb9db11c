"""The simulation model kept on its validation free run (`--select free-run`, the default):
which weights are kept, that the check is the evaluation's free run, its budget in checks, a
run killed during a check, a diverging check, the options that refuse."""

from __future__ import annotations

import dataclasses
import json

import numpy as np
import pytest

import train
from tests.test_simulation import second_order_log
from tests.test_train import SIZES, smoke_args
from whiten import command, core, evaluate, plan, selection, streaming, tasks
from whiten.data_gen import generate_dataset
from whiten.recipe import training_budget


@pytest.fixture(scope="module")
def pendulum_dir(tmp_path_factory):
    return generate_dataset("pendulum", tmp_path_factory.mktemp("data") / "pendulum", 0, SIZES)


class Killed(Exception):
    pass


def log_args(tmp_path, n=900, *extra):
    second_order_log(n, 0.1).to_csv(tmp_path / "log.csv", index=False)
    return ["--system", "csv", "--data", str(tmp_path / "log.csv"), "--inputs", "u",
            "--outputs", "y", "--formulation", "simulation", "--loss", "mse", "--seeds", "0",
            "--nx", "2", "--width", "8", "--horizon", "10", "--batch-size", "32", "--quiet",
            "--no-references", "--no-report", "--workers", "1", *extra]  # fmt: skip


def test_the_kept_weights_are_those_of_the_lowest_validation_free_run(pendulum_dir, tmp_path):
    """A scripted free-run error that disagrees with the T-step loss: its best check's weights
    are kept and named the best epoch; a diverged check (inf) is the worst, and is recorded."""
    args = smoke_args(pendulum_dir, tmp_path, "--formulation", "simulation", "--loss", "mse",
                      "--epochs", "4", "--es-patience", "100", "--lr-patience", "100")  # fmt: skip
    (run,) = plan.expand(command.parse_args(args))
    assert run.budget.monitor == "val_free_run"
    scores, seen = iter([0.5, float("inf"), 0.2, 0.7]), []

    def scripted(model):
        seen.append([w.copy() for w in model.get_weights()])
        return next(scores)

    task = dataclasses.replace(tasks.make_task(run), free_run_error=scripted)
    folder = tmp_path / "run"
    fitted = core.fit_network(run, task, folder)
    val_loss = fitted.checkpoints[0].history("val_loss")
    assert int(np.argmin(val_loss)) != 2  # the T-step loss would keep another epoch
    assert fitted.metrics["best_epoch"] == 3
    for kept, third in zip(fitted.model.get_weights(), seen[2], strict=True):
        np.testing.assert_array_equal(kept, third)
    assert [r["val_free_run"] for r in fitted.history] == [0.5, float("inf"), 0.2, 0.7]
    assert (folder / "history.csv").read_text().splitlines()[2].split(",")[4] == "inf"


def test_the_check_is_the_evaluations_free_run_of_the_kept_weights(tmp_path):
    """On a log (whose evaluation runs the whole validation part), the best check's error is the
    mean free-run RRSE that metrics.json gives the kept model on validation."""
    out = tmp_path / "o"
    args = log_args(tmp_path, 900, "--epochs", "5", "--check-every", "7", "--out", str(out))
    assert train.main(args) == 0
    (folder,) = (out / "runs/log").glob("mlp-sim*/mse/seed0")
    m = json.loads((folder / "metrics.json").read_text())
    rows = (folder / "history.csv").read_text().splitlines()
    col = rows[0].split(",").index("val_free_run")
    checks = [float(r.split(",")[col]) for r in rows[1:]]
    assert m["best_epoch"] == int(np.argmin(checks)) + 1 and len(checks) == 5
    assert np.mean(m["splits"]["val"]["free_run"]["rrse"]) == pytest.approx(min(checks), abs=1e-7)
    config = json.loads((folder / "config.json").read_text())
    assert config["run"]["budget"]["check_every"] == 7 and config["select"] == "free_run"


def test_the_free_run_error_is_the_rrse_and_a_diverging_run_the_worst():
    """`evaluate.free_run_error`: mean over outputs of sqrt(sum e^2 / sum (y - ybar)^2) of the
    evaluation's free run; inf where the run is not finite."""
    import pandas as pd

    from whiten.data_gen.windows import WindowSpec

    n, spec = 60, WindowSpec(4, 3, True)
    rng = np.random.default_rng(0)
    y = rng.normal(size=(n, 2))
    frame = pd.DataFrame({"t": np.arange(n, dtype=float), "u": rng.normal(size=n),
                          "a": y[:, 0], "b": y[:, 1]})  # fmt: skip
    scoring = evaluate.Scoring(spec, ("u",), ("a", "b"), free_run_steps=10**12)
    split = evaluate.Split(None, frame)

    class Fixed:
        look_back, norm = 4, None

        def __init__(self, sim):
            self.sim = sim

        def free_run(self, seg, spec_in):
            assert seg.steps == n - 4
            return self.sim

    truth = y[4:]
    off = truth + np.array([0.5, -1.0])
    want = np.mean(np.sqrt(np.sum((truth - off) ** 2, 0) / np.sum((truth - truth.mean(0)) ** 2, 0)))
    assert evaluate.free_run_error(Fixed(off), split, scoring) == pytest.approx(want, rel=1e-12)
    assert evaluate.free_run_error(Fixed(truth), split, scoring) == 0.0
    for bad in (np.inf, np.nan, 1e200):
        diverged = off.copy()
        diverged[7, 1] = bad
        assert evaluate.free_run_error(Fixed(diverged), split, scoring) == float("inf")
    flat = frame.assign(b=2.0)  # an output constant over the part: left out of the mean
    a_only = np.sqrt(0.5**2 * (n - 4) / np.sum((truth[:, 0] - truth[:, 0].mean()) ** 2))
    got = evaluate.free_run_error(Fixed(off), evaluate.Split(None, flat), scoring)
    assert got == pytest.approx(a_only, rel=1e-12)
    both = flat.assign(a=1.0)
    assert evaluate.free_run_error(Fixed(off), evaluate.Split(None, both), scoring) == float("inf")


@pytest.mark.parametrize(
    "n, batch, checks, every, plateau",
    [(741, 16, 107, 47, 5), (13050, 64, 99, 204, 5), (150000, 256, 47, 250, 3)],
)
def test_the_size_rule_counts_checks_of_at_most_250_steps(n, batch, checks, every, plateau):
    """The free-run checks come after every pass or every 250 steps where a pass is longer;
    the budget is the steps of the rule, counted in checks, all of them run (the early-stopping
    patience is the budget), the rate halved on a plateau of a twentieth of them (at least 3)."""
    checked = training_budget(n, simulation=True, checked=True)
    assert checked == {"batch_size": batch, "epochs": checks, "es_patience": checks,
                       "lr_patience": plateau, "check_every": every}  # fmt: skip
    epochs = training_budget(n, simulation=True)
    steps = epochs["epochs"] * -(-n // batch)
    assert checks * every >= steps > (checks - 1) * every


def test_epochs_of_some_steps_see_the_batches_of_whole_passes():
    """`WindowBatches(steps=k)`: epoch e's batch i is global step e k + i of the passes'
    sequence, so an epoch may end inside a pass, and a resumed epoch sees the same batches."""
    start, cut = np.arange(42), lambda rows: rows.copy()

    def batches(steps, epochs):
        data = streaming.WindowBatches(start, cut, 8, seed=3, steps=steps)
        out = []
        for e in epochs:
            data.set_epoch(e, 3)
            out += [data[i] for i in range(len(data))]
        return out

    passes = batches(None, range(4))  # 24 batches: 4 passes of 6, the last of each 2 windows
    assert [len(b) for b in passes[:6]] == [8, 8, 8, 8, 8, 2]
    assert all(sorted(np.concatenate(passes[i : i + 6])) == list(range(42)) for i in (0, 6, 12))
    assert not np.array_equal(passes[0], passes[6])  # each pass its own order
    for a, b in zip(batches(3, range(8)), passes, strict=True):  # 8 epochs of 3 steps
        np.testing.assert_array_equal(a, b)
    # epochs of 4 steps, in any order: epoch 4 is steps 16-19, across the third and fourth pass
    for a, b in zip(batches(4, [4, 2]), passes[16:20] + passes[8:12], strict=True):
        np.testing.assert_array_equal(a, b)
    for a, b in zip(batches(3, [2, 0]), passes[6:9] + passes[:3], strict=True):  # pass 0 again
        np.testing.assert_array_equal(a, b)


def test_a_tasks_epochs_of_some_steps_follow_the_epoch_keras_begins():
    """`Task.fit_data(steps=k)`: in-memory windows in epochs of k batches, whose order the
    callback it returns sets from the epoch Keras begins (a resumed run's first epoch too)."""
    x = np.arange(42, dtype=np.float32)[:, None]
    task = tasks.Task(x, 2 * x, x, x, ["y"], {}, None)
    fit = task.fit_data(seed=3, batch_size=8, steps=4)
    (order,) = fit["callbacks"]
    data, ref = fit["x"], streaming.WindowBatches(np.arange(42), lambda r: r, 8, 3)
    order.on_epoch_begin(4)
    xb, yb = data[1]  # step 17: the sixth batch of the third pass
    ref.set_epoch(2, 3)
    np.testing.assert_array_equal(xb[:, 0], ref[5])
    np.testing.assert_array_equal(yb, 2 * xb)
    assert fit["shuffle"] is False and len(data) == 4


def test_a_run_killed_during_a_check_resumes_to_the_numbers_of_one_never_killed(
    tmp_path, monkeypatch
):
    """Killed while the third check runs (its epoch not committed): the resumed run trains the
    epochs again from the second one's checkpoint and ends with the same history and metrics."""
    common = ("--epochs", "5", "--check-every", "6", "--es-patience", "100")
    assert train.main(log_args(tmp_path, 600, *common, "--out", str(tmp_path / "whole"))) == 0
    real = selection.FreeRunCheck.on_epoch_end

    def dies_in_the_third(self, epoch, logs=None):
        if epoch == 2:
            raise Killed
        real(self, epoch, logs)

    cut = log_args(tmp_path, 600, *common, "--out", str(tmp_path / "cut"))
    with monkeypatch.context() as m:
        m.setattr(selection.FreeRunCheck, "on_epoch_end", dies_in_the_third)
        with pytest.raises(Killed):
            train.main(cut)
    assert train.main(cut) == 0
    runs = [next((tmp_path / k / "runs/log").glob("mlp-sim*/mse/seed0")) for k in ("whole", "cut")]
    whole, resumed = (json.loads((r / "metrics.json").read_text()) for r in runs)
    assert resumed["resumed"] is True and resumed["splits"] == whole["splits"]
    history = [(r / "history.csv").read_text() for r in runs]
    assert history[1] == history[0]


@pytest.mark.parametrize(
    "extra, message",
    [
        (["--formulation", "window", "--select", "loss"],
         "--select acts on runs of --formulation simulation only"),
        (["--select", "loss", "--check-every", "50"],
         "--check-every acts on runs of --formulation simulation --select free-run only"),
        (["--check-every", "0"], "--check-every must be >= 1"),
        (["--select", "last"], "--select: invalid choice"),
    ],
)  # fmt: skip
def test_selection_options_that_cannot_act_are_one_line(tmp_path, capsys, extra, message):
    second_order_log(900, 0.1).to_csv(tmp_path / "log.csv", index=False)
    args = ["--system", "csv", "--data", str(tmp_path / "log.csv"), "--inputs", "u", "--outputs",
            "y", "--loss", "mse", "--formulation", "simulation", *extra, "--out",
            str(tmp_path / "o")]  # fmt: skip
    assert train.main(args) == 2
    err = capsys.readouterr().err
    assert message in err and err.count("\n") == 1
    assert not (tmp_path / "o").exists()


def test_the_t_step_selection_is_still_a_choice(pendulum_dir, tmp_path):
    """`--select loss` keeps the weights of the lowest T-step validation loss, with epochs of
    one pass and no free-run check, and its run is remade by its own command."""
    args = smoke_args(pendulum_dir, tmp_path, "--formulation", "simulation", "--loss", "mse",
                      "--select", "loss", "--epochs", "3", "--es-patience", "100")  # fmt: skip
    (smoke,) = plan.expand(command.parse_args(args))
    fitted = core.fit_network(smoke, tasks.make_task(smoke))
    val_loss = fitted.checkpoints[0].history("val_loss")
    assert fitted.metrics["best_epoch"] == int(np.argmin(val_loss)) + 1
    assert all("val_free_run" not in row for row in fitted.history)
    cfg = command.parse_args(log_args(tmp_path, 900, "--select", "loss"))
    (run,) = plan.expand(cfg, lambda _: 500)
    assert (run.budget.select, run.budget.monitor, run.budget.check_every) == (
        "loss", "val_loss", None)  # fmt: skip
    base = {"system": "csv", "data": cfg.data, "inputs": "u", "outputs": "y",
            "formulation": "simulation", "model": "mlp", "loss": "mse", "baseline": False,
            "seeds": "0"}  # fmt: skip
    given = plan.options_of(run, 500, base)
    assert given["select"] == "loss" and "check_every" not in given
    (free,) = plan.expand(command.parse_args(log_args(tmp_path, 900)), lambda _: 500)
    assert "select" not in plan.options_of(free, 500, base)


def test_a_validation_part_too_short_for_the_check_is_one_line_naming_the_minimum(
    tmp_path, capsys
):
    second_order_log(900, 0.1).to_csv(tmp_path / "log.csv", index=False)
    second_order_log(25, 0.1).to_csv(tmp_path / "val.csv", index=False)
    args = ["--system", "csv", "--data", str(tmp_path / "log.csv"), "--val",
            str(tmp_path / "val.csv"), "--inputs", "u", "--outputs", "y", "--formulation",
            "simulation", "--out", str(tmp_path / "o")]  # fmt: skip
    assert train.main(args) == 2
    err = capsys.readouterr().err
    assert "the val part" in err and "at least 41 samples in one stretch" in err
    assert err.count("\n") == 1 and not (tmp_path / "o").exists()


def test_a_given_check_interval_or_budget_keeps_the_rules_steps_and_plateau(tmp_path):
    """`--check-every` given: the rule's steps counted in its checks; `--epochs` given: that
    many checks, none of them stopped, the plateau a twentieth of them."""
    every = training_budget(741, simulation=True, checked=True, check_every=7)
    assert every["check_every"] == 7 and every["epochs"] == every["es_patience"] == 719
    assert every["lr_patience"] == 36
    cfg = command.parse_args(log_args(tmp_path, 900, "--epochs", "300", "--check-every", "20"))
    (run,) = plan.expand(cfg, lambda _: 741)
    b = run.budget
    assert (b.epochs, b.es_patience, b.lr_patience, b.check_every) == (300, 300, 15, 20)


def test_a_stored_simulation_run_without_the_rule_reads_back_as_kept_on_its_loss(tmp_path):
    """A run stored before `select` existed (format 3, its budget without it) is the T-step
    selection it was trained with, halved as Keras halves on the validation loss."""
    from whiten import migration
    from whiten.run_folders import PLATEAU

    (run,) = plan.expand(command.parse_args(log_args(tmp_path)), lambda _: 500)
    stored = {"format": 3, "run": run.to_json()}
    assert stored["run"]["budget"]["select"] == "free_run"
    for k in ("select", "check_every", *PLATEAU):
        del stored["run"]["budget"][k]
    old = migration.run_of(stored).budget
    assert (old.select, old.check_every, old.monitor) == ("loss", None, "val_loss")
    assert (old.lr_monitor, old.lr_threshold, old.lr_relative, old.lr_floor) == (
        "val_loss", 1e-4, False, 0.0)  # fmt: skip


def test_the_plateau_halving_is_the_one_the_runs_budget_states(tmp_path):
    """The simulation model kept on its free run halves on its training loss, 1% relative, never
    below 1/16 of the rate; one kept on its loss as Keras does (the validation loss, 1e-4
    absolute, no floor); the callback takes another budget's values as they are."""
    import keras

    from whiten.runspec import RunSpec

    (sim,) = plan.expand(command.parse_args(log_args(tmp_path)), lambda _: 500)
    b = sim.budget
    assert (b.lr_monitor, b.lr_threshold, b.lr_relative, b.lr_floor) == ("loss", 0.01, True, 1 / 16)
    assert RunSpec.from_json(json.loads(json.dumps(sim.to_json()))) == sim
    p = selection.plateau(b, 1e-3)
    assert isinstance(p, selection.RelativePlateau) and (p.monitor, p.threshold) == ("loss", 0.01)
    assert (p.patience, p.min_lr) == (b.lr_patience, pytest.approx(1e-3 / 16))
    args = log_args(tmp_path, 900, "--select", "loss")
    (by_loss,) = plan.expand(command.parse_args(args), lambda _: 500)
    p = selection.plateau(by_loss.budget, 1e-3)
    assert type(p) is keras.callbacks.ReduceLROnPlateau
    assert (p.monitor, p.min_delta, p.min_lr) == ("val_loss", 1e-4, 0.0)
    other = dataclasses.replace(by_loss.budget, lr_threshold=0.05, lr_floor=0.5)
    p = selection.plateau(other, 1e-3)
    assert (p.min_delta, p.min_lr) == (0.05, 5e-4)
    with pytest.raises(TypeError, match="lr_threshold"):
        dataclasses.replace(b, lr_threshold=1.0)


def test_a_version_3_run_reads_back_with_the_plateau_it_trained_with(tmp_path):
    """A simulation run stored in format 3 (its plateau halving left to the code, the rule
    today's plan still gives) is today's run, and the same recipe for its folder; a run folder
    stored with another plateau is another recipe, one line naming it."""
    from whiten import migration
    from whiten.data_gen.io import write_json
    from whiten.run_folders import PLATEAU, recipe, recipe_conflict, run_dir

    (run,) = plan.expand(command.parse_args(log_args(tmp_path)), lambda _: 500)
    v3 = {"format": 3, **recipe(run), "run": run.to_json()}
    del v3["plateau"]
    for k in PLATEAU:
        del v3["run"]["budget"][k]
    assert migration.run_of(v3) == run
    out = tmp_path / "o"
    write_json(v3, run_dir(out, run) / "config.json")
    assert recipe_conflict(out, run) is None
    on_val = dataclasses.replace(run, budget=dataclasses.replace(run.budget, lr_monitor="val_loss"))
    write_json({"format": migration.FORMAT, **recipe(run), "run": run.to_json()},
               run_dir(out, run) / "config.json")  # fmt: skip
    assert recipe_conflict(out, run) is None
    why = recipe_conflict(out, on_val)
    assert "another recipe: plateau {" in why and "(now {" in why and "lr_monitor=val_loss" in why
    assert "\n" not in why


def test_a_run_whose_every_check_diverged_keeps_its_first_weights(pendulum_dir, tmp_path):
    args = smoke_args(pendulum_dir, tmp_path, "--formulation", "simulation", "--loss", "mse",
                      "--epochs", "3", "--es-patience", "100", "--lr-patience", "100")  # fmt: skip
    (run,) = plan.expand(command.parse_args(args))
    seen = []

    def diverged(model):
        seen.append([w.copy() for w in model.get_weights()])
        return float("inf")

    task = dataclasses.replace(tasks.make_task(run), free_run_error=diverged)
    fitted = core.fit_network(run, task)
    assert fitted.metrics["status"] == "ok" and fitted.metrics["best_epoch"] == 1
    assert "every validation free-run check diverged" in fitted.metrics["selection_note"]
    for kept, first in zip(fitted.model.get_weights(), seen[0], strict=True):
        np.testing.assert_array_equal(kept, first)


@pytest.mark.parametrize("threshold, halved_at", [(0.01, 4), (0.0, 6)])
def test_the_plateau_is_relative_and_floored(threshold, halved_at):
    """RelativePlateau: a loss falling by 0.2% a check is a plateau at a 1% threshold (halved
    after `patience` = 3 checks, then every 3, never below the floor), not at 0%."""
    import keras

    model = keras.Sequential([keras.Input((1,)), keras.layers.Dense(1)])
    model.compile(keras.optimizers.Adam(1e-3), "mse")
    plateau = selection.RelativePlateau("loss", threshold, factor=0.5, patience=3,
                                        min_lr=1e-3 / 16)  # fmt: skip
    plateau.set_model(model)
    plateau.on_train_begin()
    losses = [1.0, 0.8, *(0.8 * 0.998 ** k for k in range(1, 40))]
    rates = []
    for epoch, loss in enumerate(losses):
        plateau.on_epoch_end(epoch, {"loss": loss})
        rates.append(float(keras.ops.convert_to_numpy(model.optimizer.learning_rate)))
    first = next((i for i, r in enumerate(rates) if r < 1e-3), None)
    if threshold == 0.0:
        assert first is None  # every check improves on the best, by any amount
    else:
        assert first == halved_at and rates[first] == pytest.approx(5e-4)
        assert min(rates) == pytest.approx(1e-3 / 16) and rates[-1] == pytest.approx(1e-3 / 16)
