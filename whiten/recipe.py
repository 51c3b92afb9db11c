"""What a run is: names, profiles, learning rates, default weights, the options and their defaults.

The one place that `train`, `sweep` and `report` agree on what a run's options mean. It depends
only on `data_gen` and `cli`, so every later stage can import it.

- `Config`: one frozen dataclass of train.py's options; each field states its CLI default and
  help once (`cli.opt`), `parse_args` reads argv and `Config.__post_init__` validates (the one
  place), so a Config built in code is checked too.
- `Config.resolved` fills in every default that depends on the system, the formulation or the
  profile (learning rate, LJB weight, batch size, epochs, patience, seeds), under the option's
  own name: nowhere else. `sized` applies the size rule of a log (`training_budget`).
- Run folders and run keys are `run_folders`; the command-line machinery is `cli`.
"""

from __future__ import annotations

import dataclasses
import math
import os
import re
from dataclasses import dataclass, field
from pathlib import Path

from whiten.cli import UsageError, from_argv, opt, parse_seeds, split_list
from whiten.data_gen import SYSTEMS, csv_log
from whiten.data_gen.io import DataError
from whiten.data_gen.windows import WindowSpec

LOSS_NAMES = ("mse", "mse+ljb", "mse+ljb-scaled")
MODEL_NAMES = ("dense", "rnn", "cnn", "lstm", "linear", "mlp", "autoencoder")
PAPER_MODELS = ("dense", "rnn", "cnn", "lstm")  # the paper's tables, in table order
# Classical peers, fitted beside the networks on every time-series system (peers.py), and the
# oracle rows of the simulated systems (oracle.py). References are not trained: their folders
# carry the loss "mse" (the peers' least-squares fit) or "none" (the oracle).
PEERS = ("arx", "narx")
# The simulation formulation (simulation.py, SUBNET's structure), defaults stated once. deepSI's
# SUBNET defaults are T = 50 and residual MLPs of width 64; nx "about the system order": 8 covers
# the built-in systems (the double pendulum has 4 states, the DC motor with backlash 5).
SCORE_LAGS = 5  # the tables' ΣAutoCorr and Ljung-Box Q: lags 1-5 (the paper's L), `score_lags`
SIM_NX = 8  # state dimension
SIM_HORIZON = 50  # T: simulated steps per training window (truncating keeps gradients stable)
MLP_WIDTH = 64  # the mlp family's hidden units: its tanh layers, and the simulation model's
# encoder, state update and output map
SIM_LR = 0.001  # Adam's (and deepSI's) on every system: the pendulums' 0.01 makes it diverge
# --rollout's second stage refines weights that are already good: a tenth of the run's rate
# (the DC generator record's 0.003 -> 3e-4).
ROLLOUT_LR_FACTOR = 0.1
FORMULATIONS = ("window", "onestep", "simulation")
SIM_MODELS = ("mlp",)  # the state-space model is made of residual MLPs: its family is "mlp"
ORACLES = ("oracle_true", "oracle_est")
REFERENCES = (*ORACLES, *PEERS)
MODEL_ORDER = (
    "oracle_true",
    "oracle_est",
    "arx",
    "narx",
    "linear",
    "mlp",
    "dense",
    "rnn",
    "cnn",
    "lstm",
)
LABELS = {
    "oracle_true": "Oracle (true state)",
    "oracle_est": "Oracle (estimated state)",
    "arx": "ARX",
    "narx": "NARX (SysIdentPy)",
    "dense": "Dense",
    "rnn": "RNN",
    "cnn": "1D-CNN",
    "lstm": "LSTM",
    "linear": "Linear",
    "mlp": "MLP",
}
# Image systems: the paper's CIFAR-10 autoencoder experiment (Table 6), with the 2-D LJB term.
IMAGE_SYSTEMS = ("cifar10",)
# Your own system: `--system csv --data LOG.csv --inputs ... --outputs ...` (data_gen/csv_log.py);
# its runs, tables and report are named after the log (`--name`, default the file's stem).
CSV = "csv"
ALL_SYSTEMS = (*SYSTEMS, CSV, *IMAGE_SYSTEMS)

# The paper's learning rates: 0.01 for the simulated pendulums, 0.001 for the DC motor.
LEARNING_RATE = {
    "pendulum": 0.01,
    "double_pendulum": 0.01,
    "dc_motor": 0.001,
    "dc_generator": 0.001,
    "csv": 0.001,  # Adam's default, as for the measured DC motor
    "cifar10": 0.001,
}
# Default LJB weight lambda per system. Q is scale-free while the MSE of normalized targets is
# small, so lambda decides everything. 1e-3 was fixed before any test number was seen, from the
# scale of the MSE models' validation statistics (lambda * Q comparable to the normalized MSE).
# The LSTM weight sweeps (results/tables/<system>_ljb_weight.md) show what other weights do and
# which weight the validation-only rule `report.sweep.choose_weight` would pick; the default is
# not changed by them.
DEFAULT_LJB_WEIGHT = {
    "pendulum": 1e-3,
    "double_pendulum": 1e-3,
    "dc_motor": 1e-3,
    "dc_generator": 1e-3,
    "csv": 1e-3,
    # CIFAR-10: from training images only, lambda * Q2D ~ 2 x MSE for a blurred reconstruction
    # (MSE 0.0037, pooled Q2D 665 over 128 images); see README.
    "cifar10": 1e-5,
}
# Training parts longer than this (samples) train from batches cut on the fly (`--stream auto`);
# every built-in system's is shorter (25,000), so their runs hold their windows in memory.
STREAM_ABOVE = 50_000
BATCH_SIZE = {"cifar10": 128}  # the paper does not say for images
DEFAULT_BATCH_SIZE = 512  # the paper's, elsewhere
NOISE_SEED = 1234  # CIFAR-10 denoising: the noisy inputs are the same for every run


@dataclass(frozen=True)
class Profile:
    """How long to train. `paper` is the paper's recipe; the others are shorter for CPUs."""

    epochs: int
    es_patience: int  # EarlyStopping patience (epochs), best weights restored
    lr_patience: int  # ReduceLROnPlateau patience (epochs), factor 0.5
    seeds: str
    train_stride: int = 1  # use every k-th training window (1 = all)
    max_train_windows: int | None = None  # images: training images
    max_eval_windows: int | None = None  # images: validation images
    free_run_steps: int = 500
    hidden_layers: int | None = None  # the window families' hidden layers (None: the paper's 5)


PROFILES = {
    # Seconds, for tests: a few hundred windows, two epochs, two hidden layers (building the
    # graphs of five LSTM or Dense+BatchNorm layers took most of a test's run).
    "smoke": Profile(
        epochs=2,
        es_patience=2,
        lr_patience=1,
        seeds="0",
        max_train_windows=256,
        max_eval_windows=256,
        free_run_steps=40,
        hidden_layers=2,
    ),
    # About 15-25 minutes per system on 2 CPU cores for 4 models x 2 losses x 2 seeds: every other
    # training window, at most 15 epochs.
    "quick": Profile(epochs=15, es_patience=5, lr_patience=3, seeds="0-1", train_stride=2),
    # The paper: up to 1000 epochs, plateau halving after 10, early stopping after 30, 10 seeds.
    "paper": Profile(epochs=1000, es_patience=30, lr_patience=10, seeds="0-9"),
}
IMAGE_PROFILES = {
    "smoke": Profile(
        epochs=2, es_patience=2, lr_patience=1, seeds="0", max_train_windows=64, max_eval_windows=32
    ),
    # Minutes on 2 CPU cores: 8,000 of the 40,000 training images, 2,000 validation images, the
    # whole test set, at most 8 epochs.
    "quick": Profile(
        epochs=8,
        es_patience=3,
        lr_patience=2,
        seeds="0",
        max_train_windows=8000,
        max_eval_windows=2000,
    ),
    # The paper: 40,000 / 10,000 split of the training set, up to 100 epochs, patience 15.
    "paper": Profile(epochs=100, es_patience=15, lr_patience=10, seeds="0"),
}


def profile_for(system: str, name: str) -> Profile:
    return (IMAGE_PROFILES if system in IMAGE_SYSTEMS else PROFILES)[name]


def system_models(system: str) -> tuple[tuple, tuple]:
    """(the models a system takes, what `all` means for it)."""
    if system in IMAGE_SYSTEMS:
        return ("autoencoder",), ("autoencoder",)
    return tuple(m for m in MODEL_NAMES if m != "autoencoder"), PAPER_MODELS


def _check(ok: bool, message: str):
    if not ok:
        raise UsageError(message)


@dataclass(frozen=True)
class Config:
    """One `train.py` invocation: every (model, loss, seed) of one system."""

    system: str = opt(
        "pendulum",
        "dataset; simulated ones are generated into --data-dir on first use; csv: your own log "
        "(--data, --inputs, --outputs)",
        choices=ALL_SYSTEMS,
    )
    data: str | None = opt(
        None,
        "csv: the log (training file); alone, it is split in time order by --split",
        type=str,
    )
    val: str | None = opt(
        None, "csv: validation file (default: taken from --data, see --split)", type=str
    )
    test: str | None = opt(
        None,
        "csv: test file (default: taken from --data); with --test and no --val, validation is "
        "the last 20%% of the training file",
        type=str,
    )
    test_extrap: str | None = opt(
        None, "csv: an extrapolating test file (another regime), reported as test_extrap", type=str
    )
    inputs: str | None = opt(
        None, "csv: comma list of the input (actuation) columns, e.g. u or u1,u2", type=str
    )
    outputs: str | None = opt(
        None, "csv: comma list of the measured output columns, e.g. y or y1,y2", type=str
    )
    name: str | None = opt(
        None,
        "csv: the system's name in runs/, tables/ and figures/ (default: the --data file's stem)",
        type=str,
    )
    decimate: int = opt(1, "csv: keep every K-th sample of every file")
    time: str | None = opt(
        None,
        "csv: the time column of every file (default: t, where a file has one); a step over "
        "1.5 sampling times starts a new episode",
        type=str,
    )
    split: str | None = opt(
        None,
        "csv: train,validation,test fractions of --data in time order, summing to 1 "
        f"(default: {','.join(f'{x:g}' for x in csv_log.DEFAULT_SPLIT)})",
        type=str,
    )
    model: str = opt(
        "all",
        f"model family or comma list: {','.join(MODEL_NAMES)}, or 'all' (the paper's "
        f"{','.join(PAPER_MODELS)}); a CSV log's default: mlp, in --formulation auto",
    )
    loss: str = opt(
        "mse,mse+ljb",
        "mse, mse+ljb (the paper's MSE + lambda LJB), mse+ljb-scaled (MSE (1 + lambda LJB)) or a "
        "comma list; an LJB loss alone also trains its MSE baseline (--no-baseline)",
    )
    baseline: bool = opt(
        True, "with an LJB loss, do not also train the MSE baseline", flag="--no-baseline"
    )
    ljb_weight: float | None = opt(
        None,
        f"lambda, the weight of the LJB term (default per system: {DEFAULT_LJB_WEIGHT})",
        type=float,
    )
    lags: int = opt(
        5,
        "Ljung-Box lags L of the LJB loss term (< --lf); the tables score every run over lags 1-5 "
        "whatever its L",
    )
    estimator: str = opt(
        "pooled",
        "autocorrelation estimator of the LJB term (pooled: the paper's eq. 5)",
        choices=("pooled", "window"),
    )
    dropout: float = opt(
        0.0,
        "dropout after each hidden layer (recurrent models: on their inputs); not in linear, the "
        "simulation model or cifar10's autoencoder",
    )
    recurrent_dropout: float = opt(0.0, "recurrent dropout of RNN/LSTM layers; the paper uses 0.25")
    l2: float = opt(
        0.0,
        "L2 weight decay (not of the simulation model or cifar10's autoencoder); the paper "
        "uses 0.001",
    )
    seeds: str | None = opt(None, "seeds, e.g. 0-9 or 0,3 (default: the profile's)", type=str)
    profile: str = opt(
        "quick",
        "smoke (seconds, for tests), quick (minutes per run on a CPU) or paper (the paper's "
        "recipe: 1000 epochs, 10 seeds)",
        choices=tuple(PROFILES),
    )
    data_dir: str | None = opt(
        None,
        "dataset folder (default data/<system>; for dc_generator a folder with the full "
        "x_cc.csv and y_cc.csv logs, default: the decimated record shipped in data_gen/)",
        type=str,
    )
    out: str = opt("results", "results root: runs/, tables/, figures/")
    lb: int = opt(10, "lookback window (samples)")
    lf: int = opt(10, "look-forward window (samples, >= 2)")
    future_inputs: bool = opt(
        True,
        "paper-literal inputs: past outputs and actuation only, not the actuation over the "
        "look-forward horizon",
        flag="--no-future-inputs",
    )
    formulation: str = opt(
        "auto",
        "window (the paper's lf-step forecast), onestep (a one-step model iterated over lf), "
        "simulation (a neural state-space model), a comma list, or auto (a CSV log: "
        "simulation,onestep; else window); docs/training.md",
    )
    nx: int = opt(SIM_NX, "simulation: state dimension of the state-space model")
    horizon: int = opt(
        SIM_HORIZON,
        "simulation: T, the steps simulated per training window (its loss is the simulation "
        "error over them)",
    )
    width: int = opt(
        MLP_WIDTH,
        "--model mlp: units of its tanh layers (and of the simulation model's residual MLPs); "
        "folder suffix -wd<N> where not the default",
    )
    process_noise: float = opt(
        0.0,
        "pendulum: std (N m) of an unrecorded random disturbance torque at every step; its "
        "data go to data/pendulum-pn<SIGMA>",
    )
    rollout: bool = opt(
        False,
        "onestep: after teacher-forced training, refine on its own recursive predictions over lf "
        "steps, kept where validation improves; folder suffix -rollout",
    )
    arx_linear: bool | None = opt(
        None,
        "onestep --model mlp: fix its linear map to the least-squares ARX fit and train its tanh "
        "layers on what that leaves (default: on for a CSV log); folder suffix -arxlin",
        type=bool,
    )
    delta: bool = opt(
        False,
        "predict every output as its change from the last observation (outputs that drift, "
        "such as the DC motor's angle, always are)",
    )
    lr: float | None = opt(
        None,
        f"initial Adam learning rate (default: the paper's, {LEARNING_RATE}; {SIM_LR} for the "
        "simulation formulation)",
        type=float,
    )
    batch_size: int | None = opt(
        None,
        f"mini-batch size (default: the paper's {DEFAULT_BATCH_SIZE}; {BATCH_SIZE}; the quick "
        "profile sizes a log's runs and the simulation model's by recipe.training_budget)",
        type=int,
    )
    epochs: int | None = opt(
        None, "maximum epochs (default: the profile's, or the size rule's: see --batch-size)",
        type=int,
    )  # fmt: skip
    es_patience: int | None = opt(
        None, "EarlyStopping patience in epochs (default: the profile's or the size rule's; "
        "paper 30)", type=int,
    )  # fmt: skip
    lr_patience: int | None = opt(
        None, "ReduceLROnPlateau patience in epochs (default: the profile's or the size rule's; "
        "paper 10)", type=int,
    )  # fmt: skip
    stream: str = opt(
        "auto",
        f"time series: cut training batches from the series instead of holding every window "
        f"(auto: for a training part of more than {STREAM_ABOVE:,} samples)",
        choices=("auto", "on", "off"),
    )
    jit_compile: bool = opt(
        False, "XLA-compile the training step (slower on CPU here, see benchmarks/)"
    )
    workers: int | None = opt(
        None,
        "runs trained at once, each in a process of its own with the CPUs shared out (default: "
        "the CPUs; 1 for the smoke profile and cifar10)",
        type=int,
    )
    noise: float = opt(
        0.0, "cifar10: sigma of Gaussian noise on the inputs (denoising; the paper: 0.1)"
    )
    spatial_lag: int = opt(
        2,
        "cifar10: largest 2-D lag K of the LJB loss term (2K(K+1) lags); every run's 2-D "
        "Ljung-Box statistic in the tables uses K = 2",
    )
    cifar_dir: str | None = opt(
        None,
        "cifar10: a folder with cifar-10-batches-py/, its .tar.gz or an image folder (default: "
        "$WHITEN_CIFAR10_DIR, then Keras' cache, then a download)",
        type=str,
    )
    allow_unverified_pickle: bool = opt(
        False, "cifar10: unpickle batches that do not match the official checksums"
    )
    references: bool = opt(
        True,
        "time series: do not fit the classical peers (least-squares ARX, SysIdentPy NARX) nor "
        "run the oracle (simulated systems) beside the networks",
        flag="--no-references",
    )
    report: bool = opt(True, "skip writing tables and plots", flag="--no-report")
    quiet: bool = opt(False, "no per-epoch progress output")
    argv: tuple = field(default=(), compare=False)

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
        w = self.ljb_weight
        _check(
            w is None or (w >= 0 and w < float("inf")),
            f"--ljb-weight must be a finite number >= 0, got {w}",
        )
        for name in ("lb", "lf", "spatial_lag", "batch_size", "epochs", "es_patience",
                     "lr_patience", "nx", "horizon", "width", "workers"):  # fmt: skip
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
        self.formulations  # noqa: B018 (parsing validates them)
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
        _check(
            not self.process_noise or self.system == "pendulum",
            "--process-noise is a pendulum option",
        )
        for name in ("dropout", "recurrent_dropout", "noise"):
            _check(0 <= getattr(self, name) < 1, f"--{name.replace('_', '-')} must be in [0, 1)")
        _check(self.l2 >= 0, "--l2 must be >= 0")
        _check(self.lr is None or self.lr > 0, "--lr must be > 0")
        self._check_log()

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
    def inputs_of_system(self) -> tuple:
        return self.log_spec.inputs if self.system == CSV else SYSTEMS[self.system].inputs

    @property
    def models(self) -> tuple:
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
        """The formulations to train (see --formulation; `plan.formulation_plans` splits them)."""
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
            seeds=parse_seeds(self.seeds or p.seeds),
            workers=self.workers or (1 if self.image or self.profile == "smoke"
                                     else os.cpu_count() or 1),
        )  # fmt: skip

    @property
    def free_run_steps(self) -> int:
        """Samples of the free-run simulation: a CSV log's whole test file (its longest episode;
        the smoke profile's few samples in tests), else the profile's."""
        steps = self.profile_settings.free_run_steps
        return 10**12 if self.system == CSV and self.profile != "smoke" else steps

    @property
    def score_lags(self) -> int:
        """The lags of every run's ΣAutoCorr and Ljung-Box Q along the look-forward axis
        (`evaluate.window_metrics`): SCORE_LAGS, whatever its loss's --lags (fewer where the
        horizon is shorter), so that the rows of one table, MSE and LJB of any L, compare."""
        return score_lags(self.lf)

    @property
    def spec(self) -> WindowSpec:
        return WindowSpec(self.lb, self.lf, self.future_inputs)

    def relative(self, system) -> tuple:
        """The outputs windows express relative to the last observation."""
        return tuple(system.outputs) if self.delta else tuple(system.relative)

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
    layers = not cfg.image and forms != ("simulation",)  # the window and one-step networks
    acts = (  # (field, given, acts on one of the runs, the runs it acts on)
        ("lags", cfg.lags != 5, ljb and not cfg.image, "an LJB loss on a time series"),
        ("nx", cfg.nx != SIM_NX, "simulation" in forms, "--formulation simulation"),
        ("horizon", cfg.horizon != SIM_HORIZON, "simulation" in forms,
         "--formulation simulation"),
        ("ljb_weight", cfg.ljb_weight is not None, ljb, "an LJB loss (mse+ljb, mse+ljb-scaled)"),
        ("estimator", cfg.estimator != "pooled", ljb, "an LJB loss (mse+ljb, mse+ljb-scaled)"),
        ("recurrent_dropout", cfg.recurrent_dropout > 0, not cfg.image and models & {"rnn", "lstm"},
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


# ---- the size rule of a log ---------------------------------------------------------------------


# The size rule of a CSV log's training (quick profile, where --batch-size, --epochs and the
# patiences are not given): every log gets at least SIZED_STEPS gradient steps, so that a
# 1,000-sample log is not left with the few dozen steps of the built-in systems' recipe
# (batch 512, 15 epochs), and a log with more training examples than SIZED_GROWS_FROM gets
# proportionally more, up to twice as many: deepSI's 10,000 iterations, which a 32,768-sample
# log needs to reach deepSI's free-run error (benchmarks/RESULTS.md), while a 10,000-sample log
# keeps its 5,000 steps (10-minute target) and a 150,000-sample log stays within an hour on 2
# CPU cores. The patiences stay those of SIZED_STEPS: a run that stops early trains the same.
# The simulation model gets twice those steps again where the batch is 256 (SIM_BATCH).
SIZED_STEPS = 5000  # gradient steps per run (early stopping usually ends it sooner)
SIZED_GROWS_FROM = 6000  # training examples (a 10,000-sample log's), above which the steps grow
SIZED_GROWTH = 2  # at most SIZED_GROWTH x SIZED_STEPS, from SIZED_GROWTH x SIZED_GROWS_FROM on
SIZED_BATCH = (16, 256)  # batch = n / 64 to the nearest power of two, within these bounds
# Where the rule's batch is 256, the simulation model trains at batch SIM_BATCH with SIM_STEPS_X
# times the steps, in about the same time: its step costs about the square root of the batch
# (164 steps/s at batch 16, 36 at 256: benchmarks/RESULTS.md, "The simulation model's training
# step"), so sqrt(256 / 64) = 2. Measured on the pendulum and two development logs of
# 19,600-25,000 training windows: validation error 1.4x lower, free run 1.1-2.3x; at a batch of
# 128 (a 10,000-sample log), batch 64 with sqrt(2) times the steps was worse (RESULTS.md, "The
# simulation model's budget"), so a smaller batch than 256 is left as it is.
SIM_BATCH, SIM_STEPS_X = 64, 2
SIZED_EPOCHS = (20, 500)


def score_lags(lf: int) -> int:
    """The lags 1..L of the residuals' ΣAutoCorr and Ljung-Box Q for a look-forward of `lf`:
    SCORE_LAGS, fewer where the horizon is shorter (a run's `Config.score_lags`, its key's)."""
    return min(SCORE_LAGS, lf - 1)


def training_budget(n_examples: int, simulation: bool = False) -> dict:
    """Batch size, epochs and patience of a run with `n_examples` training examples (windows or
    sequences): batch n/64 rounded to a power of two in [16, 256] (at least ~64 batches an epoch
    on a small log, deepSI's 256 on a large one); epochs to reach
    `SIZED_STEPS * min(max(n / SIZED_GROWS_FROM, 1), SIZED_GROWTH)` steps, in [20, 500];
    early-stopping patience a fifth of the epochs of `SIZED_STEPS` steps (at least 10), plateau
    patience half of that (at least 5): halving the learning rate every few noisy epochs stalls
    a state-space model long before it has converged.

    `simulation`: the simulation model's run. Where the batch above is 256 (from about 11,600
    windows), batch `SIM_BATCH` = 64 and `SIM_STEPS_X` = 2 times the steps, in about the same
    training time (see `SIM_BATCH`), if those fill at least 20 epochs,
    `2 * steps / ceil(n / 64) >= 20` (up to 64,000 windows; a longer log keeps batch 256, as the
    epoch floor would cost it more steps than that time); the patience as above, at batch 64."""
    batch = 2 ** round(math.log2(max(n_examples, 1) / 64)) if n_examples >= 64 else 1
    batch = min(max(batch, SIZED_BATCH[0]), SIZED_BATCH[1])
    growth = min(max(n_examples / SIZED_GROWS_FROM, 1.0), SIZED_GROWTH)
    if simulation and batch == SIZED_BATCH[1]:
        sim_epochs = SIZED_STEPS * growth * SIM_STEPS_X / -(-n_examples // SIM_BATCH)
        if sim_epochs >= SIZED_EPOCHS[0]:  # else the epoch floor would cost more steps
            batch, growth = SIM_BATCH, growth * SIM_STEPS_X
    per_epoch = -(-max(n_examples, 1) // batch)

    def epochs_for(steps: float) -> int:
        return min(max(math.ceil(steps / per_epoch), SIZED_EPOCHS[0]), SIZED_EPOCHS[1])

    es = max(10, epochs_for(SIZED_STEPS) // 5)
    return {
        "batch_size": batch,
        "epochs": epochs_for(SIZED_STEPS * growth),
        "es_patience": es,
        "lr_patience": max(5, es // 2),
    }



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


def sized(cfg: Config, n_examples: int) -> Config:
    """The config with the size rule's values (`training_budget`) where the options were not
    given: a CSV log's runs, and the simulation formulation's on any system (quick profile; the
    smoke and paper profiles, and the built-in systems' window and one-step runs, keep theirs)."""
    if cfg.profile != "quick" or cfg.image:
        return cfg
    if cfg.system != CSV and cfg.formulation != "simulation":
        return cfg
    budget = training_budget(n_examples, simulation=cfg.formulation == "simulation")
    rule = {k: v for k, v in budget.items() if getattr(cfg, k) is None}
    return dataclasses.replace(cfg, **rule)


_LOG_OPTIONS = (
    "data", "val", "test", "test_extrap", "inputs", "outputs", "name", "split", "time",
)  # fmt: skip


def _columns(text: str) -> tuple:
    return tuple(c.strip() for c in text.split(",") if c.strip())
