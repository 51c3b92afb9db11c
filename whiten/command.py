"""A train.py command: `Config`, the plan of its runs (lists of models, losses and seeds, a
profile, workers, an output folder), made of the option groups of `options`.

`parse_args` reads argv; `Config.__post_init__` validates (the one place), so a Config built in
code is checked too; `check_options_act` refuses an option that acts on none of the command's
runs; `plan.expand` makes the runs (`runspec.RunSpec`), with the defaults applied once.
"""

from __future__ import annotations

import os
import re
from dataclasses import dataclass
from pathlib import Path

from whiten.cli import UsageError, from_argv, parse_seeds, split_list
from whiten.data_gen import csv_log
from whiten.data_gen.io import DataError
from whiten.options import DataOptions, LossOptions, ModelOptions, RunOptions, TrainingOptions
from whiten.recipe import (
    ALL_SYSTEMS,
    BATCH_SIZE,
    CSV,
    DEFAULT_BATCH_SIZE,
    DEFAULT_LJB_WEIGHT,
    FORMULATIONS,
    IMAGE_SYSTEMS,
    LEARNING_RATE,
    LOSS_NAMES,
    MLP_WIDTH,
    MODEL_NAMES,
    PEERS,
    PROFILES,
    SELECTS,
    SIM_HORIZON,
    SIM_LR,
    SIM_MODELS,
    SIM_NX,
    Profile,
    profile_for,
    system_models,
)


def _check(ok: bool, message: str):
    if not ok:
        raise UsageError(message)




@dataclass(frozen=True)
class Config(RunOptions, TrainingOptions, LossOptions, ModelOptions, DataOptions):
    """One `train.py` command, the plan of its runs: every option, by concern (the bases
    above, in the order of `--help`); `plan.expand` makes its runs."""

    def __post_init__(self):
        """Every check of the options, in one place (a bad value: UsageError, one line)."""
        _check(self.system in ALL_SYSTEMS, f"--system: unknown {self.system!r}")
        _check(self.profile in PROFILES, f"--profile: unknown {self.profile!r}")
        if self.formulation != "auto":  # one spelling ("simulation" for " simulation,"), as
            # the defaults and checks below and plan.formulation_plans compare the string
            object.__setattr__(self, "formulation", ",".join(self.formulations))
        self.models, self.losses, self.resolved  # noqa: B018 (parsing validates them)
        if self.arx_linear is None:  # the one option whose default the log decides
            object.__setattr__(self, "arx_linear", arx_linear_default(self))
        self._check_values()
        self._check_formulations()
        self._check_ranges()
        self._check_log()

    def _check_values(self):
        _check(self.select in SELECTS, f"--select must be one of {', '.join(SELECTS)}, "
               f"got {self.select!r}")  # fmt: skip
        w = self.ljb_weight
        _check(
            w is None or (w >= 0 and w < float("inf")),
            f"--ljb-weight must be a finite number >= 0, got {w}",
        )
        for name in ("lb", "lf", "spatial_lag", "batch_size", "epochs", "es_patience",
                     "lr_patience", "nx", "horizon", "width", "workers",
                     "check_every"):  # fmt: skip
            v = getattr(self, name)
            _check(v is None or v >= 1, f"--{name.replace('_', '-')} must be >= 1")
        _check(
            self.image or self.lf >= 2, "--lf must be >= 2 (the residuals' scores start at lag 1)"
        )
        ljb = any(lo != "mse" for lo in self.losses)
        if ljb and not self.image:  # the LJB term's lags (the scores' are `score_lags`)
            _check(
                1 <= self.lags < self.lf,
                f"--lags must be between 1 and --lf - 1 = {self.lf - 1}, got {self.lags}",
            )
        _check(self.process_noise >= 0, "--process-noise must be >= 0")

    def _check_formulations(self):
        """The options of one formulation or family, on a command that trains it."""
        self.formulations  # noqa: B018 (parsing validates them)
        ljb = any(lo != "mse" for lo in self.losses)
        _check(
            self.formulations == ("window",) or not self.image,
            f"--formulation {self.formulation} is for time series; --system {self.system} "
            "trains its autoencoder (--formulation window) only",
        )
        log_default = self.formulation == "auto" and self.formulations != ("window",)
        _check(  # a CSV log's default formulations train mlp (plan.formulation_plans)
            self.width == MLP_WIDTH or "mlp" in self.models or log_default,
            f"--width acts on --model mlp only (got --model {self.model})",
        )
        if self.rollout:
            _check("onestep" in self.formulations, "--rollout acts on --formulation onestep")
            _check(self.lb >= 2, "--rollout needs --lb >= 2 (a relative output's increments)")
            _check(self.future_inputs, "--rollout recurses with the known future inputs, as "
                   "the evaluation does; leave out --no-future-inputs")  # fmt: skip
        if self.arx_linear:
            _check("onestep" in self.formulations, "--arx-linear acts on --formulation onestep")
            _check("mlp" in self.models or log_default,  # in a model list, on the mlp only
                   f"--arx-linear acts on --model mlp only (got --model {self.model})")  # fmt: skip
        if "simulation" in self.formulations:
            _check(self.future_inputs, "--formulation simulation needs the future inputs "
                   "(it is driven by them); leave out --no-future-inputs")  # fmt: skip
            _check(
                self.horizon >= 2,
                "--horizon must be >= 2 (the state update is trained from the second simulated "
                "step on: with 1 it keeps its initial weights)",
            )
            _check(not ljb or self.horizon > self.lags, f"--horizon must be > --lags = {self.lags}")

    def _check_ranges(self):
        _check(
            not self.process_noise or self.system == "pendulum",
            "--process-noise is a pendulum option",
        )
        for name in ("dropout", "recurrent_dropout", "noise"):
            _check(0 <= getattr(self, name) < 1, f"--{name.replace('_', '-')} must be in [0, 1)")
        _check(self.l2 >= 0, "--l2 must be >= 0")
        _check(self.lr is None or self.lr > 0, "--lr must be > 0")

    def _check_log(self):
        given = [n for n in _LOG_OPTIONS if getattr(self, n) is not None] + (
            ["decimate"] if self.decimate != 1 else []
        )
        if self.system != CSV:
            _check(
                not given,
                f"--{given[0].replace('_', '-') if given else ''} is an option of --system csv",
            )
            return
        for name in ("data", "inputs", "outputs"):
            _check(getattr(self, name), f"--system csv needs --{name}")
        _check(self.data_dir is None, "--data-dir: a CSV log is read from --data")
        _check(self.decimate >= 1, "--decimate must be >= 1")
        _check(
            not (self.split and self.val and self.test),
            "--split: with --val and --test every part has its own file; leave --split out",
        )
        spec = self.log_spec
        given = "--name" if self.name else "the --data file's stem (the default --name)"
        _check(
            re.fullmatch(r"[A-Za-z0-9][A-Za-z0-9_.-]*", spec.name) is not None,
            f"{given} {spec.name!r}: use letters, digits, '_', '-' and '.' (it names folders); "
            "pass --name",
        )
        _check(
            spec.name not in ALL_SYSTEMS,
            f"{given} {spec.name}: a built-in system has that name; pass another --name",
        )
        for name in ("inputs", "outputs"):  # a value of commas and spaces names no column
            _check(getattr(spec, name), f"--{name} {getattr(self, name)!r} names no column")
        both = set(spec.inputs) & set(spec.outputs)
        _check(not both, f"--inputs and --outputs share {', '.join(sorted(both))}")
        for kind, cols in (("--inputs", spec.inputs), ("--outputs", spec.outputs)):
            _check("t" not in cols, f"{kind}: 't' is the time column")
            _check(spec.time not in cols, f"{kind}: {spec.time!r} is the --time column")
            _check(len(set(cols)) == len(cols), f"{kind}: a column is named twice")

    # ---- resolved values: every default that depends on the system or the profile ----

    @property
    def image(self) -> bool:
        return self.system in IMAGE_SYSTEMS

    @property
    def system_name(self) -> str:
        """The name of the system's runs, tables and figures (a CSV log's `--name`)."""
        return self.log_spec.name if self.system == CSV else self.system

    @property
    def log_spec(self) -> csv_log.LogSpec | None:
        """A CSV log's files and columns (None for a built-in system)."""
        if self.system != CSV:
            return None
        try:
            split = csv_log.parse_split(self.split) if self.split else csv_log.DEFAULT_SPLIT
        except DataError as exc:
            raise UsageError(str(exc)) from None
        return csv_log.LogSpec(
            name=self.name or Path(self.data).stem,
            data=self.data,
            inputs=_columns(self.inputs),
            outputs=_columns(self.outputs),
            val=self.val,
            test=self.test,
            test_extrap=self.test_extrap,
            decimate=self.decimate,
            split=split,
            time=self.time if self.time != "t" else None,  # --time t: the default
        )

    @property
    def peer(self) -> bool:
        """Whether the command fits one classical peer alone (`--model arx` or `narx`)."""
        return self.model in PEERS and not self.image

    @property
    def models(self) -> tuple:
        if self.peer:
            return (self.model,)
        allowed, default = system_models(self.system)
        if self.formulation == "simulation" and not self.image:  # cifar10's: refused below
            allowed, default = SIM_MODELS, SIM_MODELS
            other = set(self.model.replace(" ", "").split(",")) & set(MODEL_NAMES) - set(allowed)
            _check(
                not other,
                f"--formulation simulation trains --model mlp only (got --model {self.model})",
            )
        return default if self.model == "all" else split_list(self.model, allowed, "--model")

    @property
    def formulations(self) -> tuple:
        """The formulations to train (see --formulation; `plan.formulation_plans` splits them);
        a peer's data is the window formulation's, whatever the formulation."""
        if self.peer:
            return ("window",)
        if self.formulation == "auto":
            if self.system != CSV or self.model != "all":
                return ("window",)
            return ("simulation", "onestep") if self.future_inputs else ("onestep",)
        return split_list(self.formulation, FORMULATIONS, "--formulation")

    @property
    def losses(self) -> tuple:
        names = split_list(self.loss, LOSS_NAMES, "--loss")
        return names if not self.baseline or "mse" in names else ("mse", *names)

    @property
    def profile_settings(self) -> Profile:
        return profile_for(self.system, self.profile)

    @property
    def resolved(self) -> Resolved:
        """The options whose default depends on the system, the formulation or the profile,
        with that default filled in: `cfg.resolved.lr` is the learning rate the run uses,
        `cfg.lr` what was given (None: the default)."""
        p = self.profile_settings
        lr = SIM_LR if self.formulation == "simulation" else LEARNING_RATE[self.system]
        return Resolved(
            lr=lr if self.lr is None else self.lr,
            ljb_weight=DEFAULT_LJB_WEIGHT[self.system] if self.ljb_weight is None
            else self.ljb_weight,
            batch_size=self.batch_size or BATCH_SIZE.get(self.system, DEFAULT_BATCH_SIZE),
            epochs=self.epochs or p.epochs,
            es_patience=self.es_patience or p.es_patience,
            lr_patience=self.lr_patience or p.lr_patience,
            check_every=self.check_every,  # None: one pass (the size rule gives a log's)
            seeds=parse_seeds(self.seeds or p.seeds),
            workers=self.workers or (1 if self.image or self.profile == "smoke"
                                     else os.cpu_count() or 1),
        )  # fmt: skip

    @property
    def data_path(self) -> Path | None:
        if self.system == CSV:
            return Path(self.data)
        if self.system == "dc_generator":
            return Path(self.data_dir) if self.data_dir else None
        pn = f"-pn{self.process_noise:g}" if self.process_noise else ""
        return Path(self.data_dir or Path("data") / f"{self.system}{pn}")


@dataclass(frozen=True)
class Resolved:
    """`Config.resolved`: the values a run uses for the options of the same names."""

    lr: float
    ljb_weight: float
    batch_size: int
    epochs: int
    es_patience: int
    lr_patience: int
    check_every: int | None
    seeds: tuple
    workers: int


DESCRIPTION = (
    "Train the paper's models with MSE and MSE+LJB on one system, evaluate them on the "
    "interpolating and extrapolating test sets, and write the tables."
)


def parse_args(argv=None, check: bool = True) -> Config:
    """train.py's options; `check=False` to read a stored command again (a run's `argv`),
    whose options `check_options_act` checked when it trained, under the rules of that time."""
    cfg = from_argv(Config, argv, "train.py", DESCRIPTION)
    return check_options_act(cfg) if check else cfg


def check_options_act(cfg: Config) -> Config:
    """A user's config (train.py's options, an Identifier's): an option given a value that
    acts on none of its runs (`ignored_options`) is a UsageError, not silently dropped."""
    ignored = ignored_options(cfg)
    if ignored:
        raise UsageError(ignored[0][1])  # the first, in one line
    return cfg


def ignored_options(cfg: Config) -> list:
    """`(field, one-line reason)` of each option given a value that acts on none of the
    config's runs: `--nx` without the simulation formulation, `--ljb-weight` without an LJB
    loss, ... Checked at the entry points only (`check_options_act`), not in `Config`: the
    configs made from a command (`plan.formulation_plans`, the references' plain windows)
    hold its options for runs they do not act on, and their run keys leave them out
    (`plan.expand` gives each run the options that act on it)."""
    forms = cfg.formulations
    log_default = cfg.formulation == "auto" and forms != ("window",)
    models = set(("mlp",) if log_default else cfg.models)
    ljb = any(lo != "mse" for lo in cfg.losses)
    layers = not cfg.image and forms != ("simulation",) and not cfg.peer  # window and one-step
    net = not cfg.peer  # a peer alone (--model arx): none of the networks' options acts on it
    ljb = ljb and net
    acts = (  # (field, given, acts on one of the runs, the runs it acts on)
        ("loss", cfg.loss != LOSS_DEFAULT and cfg.losses != ("mse",), net, "the networks"),
        ("delta", cfg.delta, net, "the networks"),
        *((k, getattr(cfg, k) is not None, net, "the networks")
          for k in ("lr", "batch_size", "epochs", "es_patience", "lr_patience")),
        ("lags", cfg.lags != 5, ljb and not cfg.image, "an LJB loss on a time series"),
        ("nx", cfg.nx != SIM_NX, "simulation" in forms, "--formulation simulation"),
        ("horizon", cfg.horizon != SIM_HORIZON, "simulation" in forms,
         "--formulation simulation"),
        ("select", cfg.select != SELECT_DEFAULT, "simulation" in forms and net,
         "--formulation simulation"),
        ("check_every", cfg.check_every is not None,
         "simulation" in forms and net and cfg.select == "free-run",
         "--formulation simulation --select free-run"),
        ("ljb_weight", cfg.ljb_weight is not None, ljb, "an LJB loss (mse+ljb, mse+ljb-scaled)"),
        ("estimator", cfg.estimator != "pooled", ljb, "an LJB loss (mse+ljb, mse+ljb-scaled)"),
        ("recurrent_dropout", cfg.recurrent_dropout > 0, net and models & {"rnn", "lstm"},
         "--model rnn or lstm"),
        ("dropout", cfg.dropout > 0, layers and models - {"linear"},
         "the time-series window and one-step networks other than linear"),
        ("l2", cfg.l2 > 0, layers, "the time-series window and one-step networks"),
        ("noise", cfg.noise > 0, cfg.image, "--system cifar10"),
        ("spatial_lag", cfg.spatial_lag != 2, cfg.image and ljb, "an LJB loss on cifar10"),
    )  # fmt: skip
    return [
        (
            name,
            f"--{name.replace('_', '-')} acts on runs of {where} only, and this command has none",
        )  # fmt: skip
        for name, given, acts_here, where in acts
        if given and not acts_here
    ]


def arx_linear_default(cfg: Config) -> bool:
    """Whether the one-step MLP starts from the least-squares ARX fit (`--arx-linear`) when the
    command does not say: on a CSV log, yes, wherever the one-step formulation trains the MLP
    (the log's defaults, `--formulation onestep` with `--model mlp` or a list holding it, where
    it acts on the mlp alone, as `--width` does); on a built-in system, no.

    Why: on a user's log the linear fit is what a reviewer compares with first, and from it the
    tanh layers only add what the ARX misses. Measured on the development logs and the
    stand-ins before it became the default (benchmarks/RESULTS.md, "`--arx-linear` as the
    one-step default"). The built-in systems keep the paper's recipe, which their committed
    tables were trained with (their `-arxlin` runs name the option)."""
    if cfg.system != CSV or "onestep" not in cfg.formulations:
        return False
    return cfg.formulation == "auto" or "mlp" in cfg.models  # auto with onestep: the defaults


LOSS_DEFAULT = Config.__dataclass_fields__["loss"].default
SELECT_DEFAULT = Config.__dataclass_fields__["select"].default

_LOG_OPTIONS = (
    "data", "val", "test", "test_extrap", "inputs", "outputs", "name", "split", "time",
)  # fmt: skip


def _columns(text: str) -> tuple:
    return tuple(c.strip() for c in text.split(",") if c.strip())
