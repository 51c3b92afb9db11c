"""A run holds only what acts on it (a TypeError otherwise); a plan expands into its runs once,
with the defaults and the size rule applied there."""

import json

import pytest

from whiten import plan
from whiten.command import parse_args
from whiten.recipe import DEFAULT_LJB_WEIGHT, LEARNING_RATE, SIM_LR, training_budget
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
        lambda: RunSpec(Data("pendulum"), MSE(), WindowNet("dense"), None, "quick"),  # no budget
        lambda: RunSpec(Data("pendulum"), MSE(), Reference("arx"), BUDGET, "quick"),  # trains none
        lambda: RunSpec(Data("cifar10"), MSE(), WindowNet("dense"), BUDGET, "quick", window=None),
    ],
)
def test_a_setting_that_does_not_act_cannot_be_written(make):
    with pytest.raises(TypeError):
        make()


def test_every_kind_of_run_round_trips_through_json():
    runs = [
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
        rule = training_budget(500 if run.formulation == "simulation" else 23500,
                               simulation=run.formulation == "simulation")  # fmt: skip
        assert (run.budget.batch_size, run.budget.epochs, run.budget.es_patience,
                run.budget.lr_patience) == tuple(rule.values())  # fmt: skip
    given = plan.expand(parse_args([*log, "--batch-size", "64", "--epochs", "3"]), n_train)
    assert {(r.budget.batch_size, r.budget.epochs) for r in given} == {(64, 3)}
    unsized = plan.expand(parse_args(log))  # no data: the profile's budget, the same folders
    assert {r.budget.batch_size for r in unsized} == {512}
