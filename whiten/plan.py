"""A plan (a command: `command.Config`) expanded into its runs (`runspec.RunSpec`), once.

    runs = expand(cfg, n_train)      # every (formulation, model, loss, seed) of the command,
                                     # or the one peer of `--model arx` / `narx`
    base = reference_base(cfg)       # what the classical peers and the oracle are fitted on

`expand` is the one place where a command's defaults are applied to its runs: the formulations
(a CSV log's default: the simulation and one-step models of the mlp family), the learning
rate, the LJB weight, the profile's or the size rule's batch, epochs and patience
(`recipe.training_budget`, from `n_train(run)`: the training examples of a formulation's
data), and the options that act on a run only (a dense network gets no recurrent dropout, the
one-step mlp alone the ARX start). An option that acts on none of the runs was refused before
(`command.check_options_act`).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable

from whiten.command import Config
from whiten.recipe import (
    CSV,
    DEFAULT_LJB_WEIGHT,
    LOG_SIM_SEEDS,
    SIM_PLATEAU_FLOOR,
    SIM_PLATEAU_THRESHOLD,
    sim_plateau_patience,
    training_budget,
)
from whiten.runspec import (
    LJB,
    MSE,
    Autoencoder,
    Budget,
    Data,
    OneStepNet,
    Reference,
    RunSpec,
    SimulationNet,
    Window,
    WindowNet,
)


def expand(cfg: Config, n_train: Callable[[RunSpec], int] | None = None) -> list[RunSpec]:
    """Every run of the command, in training order (formulation, model, loss, seed). With
    `n_train`, the size rule sizes each formulation's runs from the training examples of its
    first run's data (a log's runs and the simulation model's, quick profile); without, the
    runs are those of the unsized budget (what names a run's folder is the same)."""
    if cfg.peer:  # a classical peer alone, on the references' data
        return [dataclasses.replace(reference_base(cfg), model=Reference(cfg.model))]
    runs = []
    for sub in formulation_plans(cfg):
        group = _runs(sub)
        if n_train is not None and group:
            sub = sized(sub, n_train(group[0]))
            group = _runs(sub)
        runs += group
    return runs


def reference_base(cfg: Config) -> RunSpec:
    """The data the references (peers, oracle) are fitted on: the plain windows of the command's
    first formulation (none of the networks' options, `--delta` included), a window run's."""
    sub = formulation_plans(cfg)[0]
    window = dataclasses.replace(window_of(sub), delta=False)
    return RunSpec(data=data_of(sub), window=window, loss=MSE(), model=Reference("arx"),
                   budget=None, profile=sub.profile)  # fmt: skip


def formulation_plans(cfg: Config) -> list[Config]:
    """One config per formulation of `--formulation` (`Config.formulations`); a CSV log's
    default formulations (simulation, one-step) each train the MLP family, and a CSV log's
    simulation model without --seeds trains `LOG_SIM_SEEDS` of its profile."""

    def seeds(f: str) -> str | None:  # the seeds decide much of a simulation model's free run
        more = cfg.system == CSV and f == "simulation" and cfg.seeds is None
        return LOG_SIM_SEEDS.get(cfg.profile, cfg.seeds) if more else cfg.seeds

    if len(cfg.formulations) == 1 and cfg.formulation != "auto":
        return [dataclasses.replace(cfg, seeds=seeds(cfg.formulation))]
    log_default = cfg.formulation == "auto" and cfg.formulations != ("window",)
    model = "mlp" if log_default else cfg.model

    return [  # --rollout and --arx-linear act on the one-step formulation only
        dataclasses.replace(cfg, formulation=f, model=model, seeds=seeds(f),
                            rollout=cfg.rollout and f == "onestep",
                            arx_linear=cfg.arx_linear and f == "onestep")  # fmt: skip
        for f in cfg.formulations
    ]


def _runs(sub: Config) -> list[RunSpec]:
    data, window, budget = data_of(sub), window_of(sub), budget_of(sub)
    return [
        RunSpec(data=data, window=window, loss=loss_of(sub, lo), model=model_of(sub, m),
                budget=budget, profile=sub.profile, seed=s)  # fmt: skip
        for m in sub.models for lo in sub.losses for s in sub.resolved.seeds
    ]  # fmt: skip


def data_of(cfg: Config) -> Data:
    if cfg.image:
        return Data(cfg.system, noise=cfg.noise, cifar_dir=cfg.cifar_dir,
                    allow_unverified_pickle=cfg.allow_unverified_pickle)  # fmt: skip
    return Data(cfg.system, log=cfg.log_spec, data_dir=cfg.data_dir,
                process_noise=cfg.process_noise, stream=cfg.stream)  # fmt: skip


def window_of(cfg: Config) -> Window | None:
    return None if cfg.image else Window(cfg.lb, cfg.lf, cfg.future_inputs, cfg.delta)


def loss_of(cfg: Config, name: str) -> MSE | LJB:
    if name == "mse":
        return MSE()
    lags = cfg.spatial_lag if cfg.image else cfg.lags
    return LJB(cfg.resolved.ljb_weight, lags, cfg.estimator, scaled=name == "mse+ljb-scaled")


def model_of(cfg: Config, family: str):
    """The model of one family in the config's formulation, with the options that act on it."""
    if cfg.image:
        return Autoencoder()
    if cfg.formulation == "simulation":
        return SimulationNet(cfg.nx, cfg.horizon, cfg.width)
    net = dict(family=family, dropout=0.0 if family == "linear" else cfg.dropout,
               recurrent_dropout=cfg.recurrent_dropout if family in ("rnn", "lstm") else 0.0,
               l2=cfg.l2, width=cfg.width if family == "mlp" else WindowNet.width,
               hidden_layers=cfg.profile_settings.hidden_layers)  # fmt: skip
    if cfg.formulation == "onestep":
        return OneStepNet(**net, rollout=cfg.rollout,
                          arx_linear=cfg.arx_linear and family == "mlp")  # fmt: skip
    return WindowNet(**net)


def budget_of(cfg: Config) -> Budget:
    """The run's budget; the simulation model's weights are kept on its validation free run
    unless `--select loss` (`Budget.select`)."""
    r = cfg.resolved
    if not free_run_selected(cfg):
        return Budget(r.lr, r.batch_size, r.epochs, r.es_patience, r.lr_patience, cfg.jit_compile)
    # halved where the training loss has stalled: the free-run check is too noisy to time it
    return Budget(r.lr, r.batch_size, r.epochs, r.es_patience, r.lr_patience, cfg.jit_compile,
                  "free_run", r.check_every, lr_monitor="loss", lr_relative=True,
                  lr_threshold=SIM_PLATEAU_THRESHOLD, lr_floor=SIM_PLATEAU_FLOOR)  # fmt: skip


def free_run_selected(cfg: Config) -> bool:
    """Whether a config's runs keep the weights of the lowest validation free run."""
    return cfg.formulation == "simulation" and cfg.select == "free-run"


# ---- a run's own options: what makes `expand` give it (the API's options, a run's command) ----

# The options of one run a command can give (`command.Config`'s names), by where the run holds them.
_WINDOW = ("lb", "lf", "future_inputs", "delta")
_MODEL = ("dropout", "recurrent_dropout", "l2", "width", "rollout", "arx_linear", "nx", "horizon")
BUDGET_OPTIONS = ("check_every", "lr", "batch_size", "epochs", "es_patience", "lr_patience")


def options_of(run: RunSpec, n_train: int | None, base: dict) -> dict:
    """The options (Config fields) that, added to `base` (the fields naming the data, the
    formulation, family, loss, seed and profile), make `expand` give exactly `run` from
    `n_train` training examples: the settings it holds that are not their defaults, and its
    budget where the defaults and the size rule give another (a run trained under an older
    rule). A run that no command makes (none does, unless the rules changed in a way these
    options cannot undo) is a ValueError."""
    defaults = {f.name: f.default for f in dataclasses.fields(Config)}
    held = {k: getattr(run.window, k) for k in _WINDOW} if run.window else {}
    held.update({k: getattr(run.model, k) for k in _MODEL if hasattr(run.model, k)})
    if isinstance(run.loss, LJB):
        lags = "spatial_lag" if run.data.image else "lags"
        held.update({lags: run.loss.lags, "estimator": run.loss.estimator})
    if not run.data.image:
        held.update(stream=run.data.stream, process_noise=run.data.process_noise)
    if run.budget is not None:
        held["jit_compile"] = run.budget.jit_compile
        if run.formulation == "simulation":
            held["select"] = run.budget.select.replace("_", "-")
    given = {k: v for k, v in held.items() if v != defaults[k] and k != "arx_linear"}
    if isinstance(run.loss, LJB) and run.loss.weight != DEFAULT_LJB_WEIGHT[run.data.system]:
        given["ljb_weight"] = run.loss.weight
    made = _made(base, given, n_train, run.model)
    if getattr(made.model, "arx_linear", None) != getattr(run.model, "arx_linear", None):
        given["arx_linear"] = run.model.arx_linear  # the log's default is the other
        made = _made(base, given, n_train, run.model)
    if run.budget is not None:
        for k in BUDGET_OPTIONS:  # in order: a given --epochs gives a checked run its patiences
            made = _made(base, given, n_train, run.model)
            if getattr(made.budget, k) != getattr(run.budget, k):
                given[k] = getattr(run.budget, k)
        made = _made(base, given, n_train, run.model)
    if made != run:
        raise ValueError(f"no command makes this run: {run}")
    return given


def _made(base: dict, given: dict, n_train: int | None, model) -> RunSpec:
    """The run that `base` and `given` make (a reference's: its data's, `reference_base`)."""
    cfg = Config(**base, **given)
    if isinstance(model, Reference):
        return dataclasses.replace(reference_base(cfg), model=model)
    (run,) = expand(cfg, None if n_train is None else (lambda _: n_train))
    return run


def sized(cfg: Config, n_examples: int) -> Config:
    """The config with the size rule's values (`training_budget`) where the options were not
    given: a CSV log's runs, and the simulation formulation's on any system (quick profile; the
    smoke and paper profiles, and the built-in systems' window and one-step runs, keep theirs)."""
    if cfg.profile != "quick" or cfg.image:
        return cfg
    if cfg.system != CSV and cfg.formulation != "simulation":
        return cfg
    checked = free_run_selected(cfg)
    budget = training_budget(n_examples, simulation=cfg.formulation == "simulation",
                             checked=checked, check_every=cfg.check_every)  # fmt: skip
    if checked and cfg.epochs is not None:  # the whole of the budget given, the rule's plateau
        budget.update(es_patience=cfg.epochs, lr_patience=sim_plateau_patience(cfg.epochs))
    rule = {k: v for k, v in budget.items() if getattr(cfg, k) is None}
    return dataclasses.replace(cfg, **rule)
