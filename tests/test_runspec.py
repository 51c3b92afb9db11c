"""A run holds only what acts on it (a TypeError otherwise); a plan expands into its runs once,
with the defaults and the size rule applied there."""

import json

import pytest

from whiten import plan
from whiten.command import Config, parse_args
from whiten.recipe import DEFAULT_LJB_WEIGHT, LEARNING_RATE, PROFILES, SIM_LR, training_budget
from whiten.runspec import (
    LJB,
    MSE,
    Budget,
    Data,
    OneStepNet,
    Reference,
    RunSpec,
    SimulationNet,
    Window,
    WindowNet,
)

BUDGET = Budget(lr=0.01, batch_size=512, epochs=15, es_patience=5, lr_patience=3)


@pytest.mark.parametrize(
    "make",
    [
        lambda: WindowNet("dense", recurrent_dropout=0.25),  # recurrent layers only
        lambda: WindowNet("linear", dropout=0.1),  # a linear map has no hidden layer
        lambda: WindowNet("lstm", width=32),  # the mlp's
        lambda: OneStepNet("linear", arx_linear=True),  # the mlp's
        lambda: SimulationNet(dropout=0.1),  # no such setting
        lambda: SimulationNet(l2=1e-3),
        lambda: MSE(weight=1e-3),  # an MSE loss has no weight
        lambda: MSE(lags=3),
        lambda: Data("dc_motor", process_noise=0.1),  # the pendulum's
        lambda: Data("pendulum", noise=0.1),  # cifar10's
        lambda: Data("pendulum", cifar_dir="x"),
        lambda: Data("pendulum", allow_unverified_pickle=True),
        lambda: OneStepNet("linear", dropout=0.1),  # the window networks' checks, one-step too
        lambda: OneStepNet("dense", recurrent_dropout=0.25),
        lambda: OneStepNet("lstm", width=32),
        lambda: RunSpec(Data("pendulum"), MSE(), WindowNet("dense"), None, "quick"),  # no budget
        lambda: RunSpec(Data("pendulum"), MSE(), Reference("arx"), BUDGET, "quick"),  # trains none
        lambda: RunSpec(Data("cifar10"), MSE(), WindowNet("dense"), BUDGET, "quick", window=None),
    ],
)
def test_a_setting_that_does_not_act_cannot_be_written(make):
    with pytest.raises(TypeError):
        make()


def test_every_kind_of_run_round_trips_through_json():
    log = ["--system", "csv", "--data", "x.csv", "--inputs", "u", "--outputs", "y1,y2",
           "--split", "0.5,0.25,0.25", "--time", "s"]  # fmt: skip
    runs = [
        *plan.expand(parse_args(log)),  # a log's: its LogSpec (tuples) through JSON
        *plan.expand(parse_args(["--model", "lstm,dense", "--recurrent-dropout", "0.25"])),
        *plan.expand(
            parse_args(
                [
                    "--formulation",
                    "onestep,simulation",
                    "--model",
                    "mlp",
                    "--rollout",
                    "--arx-linear",
                    "--nx",
                    "4",
                ]
            )
        ),  # fmt: skip
        *plan.expand(parse_args(["--system", "cifar10", "--noise", "0.1", "--loss", "mse+ljb"])),
        plan.reference_base(parse_args(["--process-noise", "0.2", "--delta"])),
    ]
    for run in runs:
        assert RunSpec.from_json(json.loads(json.dumps(run.to_json()))) == run


def test_expand_applies_the_defaults_once_per_run():
    """The paper's learning rate and weight per system, the simulation model's own rate, the
    options that act on a family only (recurrent dropout on the LSTM, not on the Dense net),
    the one-step options on the one-step runs only, and the references on the plain windows."""
    argv = ["--system", "dc_motor", "--model", "dense,lstm", "--recurrent-dropout", "0.25",
            "--loss", "mse+ljb"]  # fmt: skip
    runs = plan.expand(parse_args(argv))
    assert [(r.family, r.loss.name, r.seed) for r in runs][:3] == [
        ("dense", "mse", 0), ("dense", "mse", 1), ("dense", "mse+ljb", 0)]  # fmt: skip
    assert {r.model.recurrent_dropout for r in runs if r.family == "dense"} == {0.0}
    assert {r.model.recurrent_dropout for r in runs if r.family == "lstm"} == {0.25}
    assert {r.budget.lr for r in runs} == {LEARNING_RATE["dc_motor"]}
    assert {r.loss.weight for r in runs if isinstance(r.loss, LJB)} == {
        DEFAULT_LJB_WEIGHT["dc_motor"]
    }
    argv = ["--formulation", "simulation,onestep", "--model", "mlp", "--rollout", "--delta",
            "--loss", "mse", "--seeds", "0"]  # fmt: skip
    both = plan.expand(parse_args(argv))
    sim, one = both
    assert isinstance(sim.model, SimulationNet) and sim.budget.lr == SIM_LR
    assert one.model.rollout and one.budget.lr == LEARNING_RATE["pendulum"]
    log = ["--system", "csv", "--data", "x.csv", "--inputs", "u", "--outputs", "y",
           "--formulation", "onestep", "--model", "mlp,linear", "--loss", "mse", "--seeds", "0"]
    mlp, linear = plan.expand(parse_args(log))  # a log's ARX start: on the mlp alone
    assert (mlp.model.arx_linear, linear.model.arx_linear) == (True, False)
    base = plan.reference_base(parse_args(["--formulation", "onestep", "--delta"]))
    assert base.window == Window(delta=False) and base.budget is None


def test_the_size_rule_is_applied_in_expand_from_each_formulations_data(tmp_path):
    """A log's runs are sized from the training examples of each formulation's data (one call
    per formulation), where the budget was not given; a given budget is kept."""
    log = ["--system", "csv", "--data", str(tmp_path / "log.csv"), "--inputs", "u",
           "--outputs", "y", "--loss", "mse", "--seeds", "0-1"]  # fmt: skip
    asked = []

    def n_train(run):
        asked.append(run.formulation)
        return {"simulation": 500, "onestep": 23500}[run.formulation]

    runs = plan.expand(parse_args(log), n_train)
    assert asked == ["simulation", "onestep"]
    for run in runs:
        sim = run.formulation == "simulation"  # kept on its free run: checked, its budget
        rule = training_budget(500 if sim else 23500, simulation=sim, checked=sim)
        assert (run.budget.batch_size, run.budget.epochs, run.budget.es_patience,
                run.budget.lr_patience) == tuple(rule.values())[:4]  # fmt: skip
        assert run.budget.check_every == rule.get("check_every")
    given = plan.expand(parse_args([*log, "--batch-size", "64", "--epochs", "3"]), n_train)
    assert {(r.budget.batch_size, r.budget.epochs) for r in given} == {(64, 3)}
    unsized = plan.expand(parse_args(log))  # no data: the profile's budget, the same folders
    assert {r.budget.batch_size for r in unsized} == {512}


def test_the_paper_and_smoke_profiles_are_not_sized(tmp_path):
    """The size rule sizes the quick profile only: a paper-profile or smoke run of the
    simulation model keeps its profile's epochs and patience (and the paper's batch)."""
    for profile in ("paper", "smoke"):
        cfg = parse_args(["--formulation", "simulation", "--profile", profile, "--loss", "mse",
                          "--seeds", "0"])  # fmt: skip
        (run,) = plan.expand(cfg, lambda _: 500)
        p = PROFILES[profile]
        assert (run.budget.epochs, run.budget.es_patience, run.budget.lr_patience) == (
            p.epochs, p.es_patience, p.lr_patience)  # fmt: skip
        assert run.budget.batch_size == 512
    (quick,) = plan.expand(parse_args(["--formulation", "simulation", "--loss", "mse",
                                       "--seeds", "0"]), lambda _: 500)  # fmt: skip
    assert quick.budget.batch_size == training_budget(500, simulation=True)["batch_size"]


def test_a_stored_config_without_its_patiences_is_the_profiles_recipe(tmp_path):
    """A config.json made before the patiences were stored resolved (None: the profile's) is the
    same recipe as a run of those patiences; another patience is another recipe."""
    import dataclasses

    from whiten.data_gen.io import write_json
    from whiten.run_folders import recipe, recipe_conflict, run_dir

    (run,) = plan.expand(parse_args(["--model", "dense", "--loss", "mse", "--seeds", "0"]))
    stored = {**recipe(run), "es_patience": None, "lr_patience": None}
    write_json(stored, run_dir(tmp_path, run) / "config.json")
    assert recipe_conflict(tmp_path, run) is None
    other = dataclasses.replace(run, budget=dataclasses.replace(run.budget, es_patience=9))
    assert "es_patience 5 (now 9)" in recipe_conflict(tmp_path, other)


def test_a_task_is_shared_by_the_runs_of_one_formulation_only():
    """Runs that differ in their family, loss or seed share a task; a one-step run's rollout and
    a simulation run's horizon change its training data, so they make another."""
    import dataclasses

    from whiten.tasks import task_key

    runs = plan.expand(parse_args(["--model", "dense,lstm", "--seeds", "0-1"]))
    assert len({task_key(r) for r in runs}) == 1
    (one,) = plan.expand(parse_args(["--formulation", "onestep", "--model", "mlp", "--loss", "mse",
                                     "--seeds", "0"]))  # fmt: skip
    rolled = dataclasses.replace(one, model=dataclasses.replace(one.model, rollout=True))
    assert task_key(one) != task_key(rolled)
    sim_argv = ["--formulation", "simulation", "--loss", "mse", "--seeds", "0"]
    (sim,) = plan.expand(parse_args(sim_argv))
    longer = dataclasses.replace(sim, model=dataclasses.replace(sim.model, horizon=20))
    wider = dataclasses.replace(sim, model=dataclasses.replace(sim.model, width=32))
    assert task_key(sim) != task_key(longer) and task_key(sim) == task_key(wider)


def test_a_logs_free_run_is_its_whole_test_file_except_in_smoke_runs():
    log = ["--system", "csv", "--data", "x.csv", "--inputs", "u", "--outputs", "y", "--loss",
           "mse", "--seeds", "0", "--formulation", "onestep", "--model", "mlp"]  # fmt: skip
    (quick,) = plan.expand(parse_args(log))
    (smoke,) = plan.expand(parse_args([*log, "--profile", "smoke"]))
    assert quick.free_run_steps == 10**12
    assert smoke.free_run_steps == PROFILES["smoke"].free_run_steps
    (builtin,) = plan.expand(parse_args(["--model", "dense", "--loss", "mse", "--seeds", "0"]))
    assert builtin.free_run_steps == PROFILES["quick"].free_run_steps


def test_the_options_of_a_run_make_it_and_only_what_differs_is_given():
    """`options_of`: a run's own settings that are not their defaults (the ARX start where a
    log's default is the other, a budget the size rule would not give), and the run back."""
    import dataclasses

    log = {"system": "csv", "data": "x.csv", "inputs": "u", "outputs": "y"}
    base = {**log, "formulation": "onestep", "model": "mlp", "loss": "mse", "baseline": False,
            "seeds": "0"}  # fmt: skip
    (run,) = plan.expand(Config(**base, width=16), lambda _: 800)
    assert plan.options_of(run, 800, base) == {"width": 16}
    plain = dataclasses.replace(run, model=dataclasses.replace(run.model, arx_linear=False))
    assert plan.options_of(plain, 800, base) == {"width": 16, "arx_linear": False}
    older = dataclasses.replace(run, budget=dataclasses.replace(run.budget, batch_size=64))
    assert plan.options_of(older, 800, base) == {"width": 16, "batch_size": 64}
    (linear,) = plan.expand(Config(**{**base, "model": "linear"}), lambda _: 800)
    assert linear.model.arx_linear is False and plan.options_of(linear, 800,
                                                                 {**base, "model": "linear"}) == {}
