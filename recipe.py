"""What a run is: names, profiles, learning rates, default weights, the CLI and run-folder names.

The one place that `train`, `sweep` and `report` agree on what a run is. It depends only on
`data_gen`, so every later stage can import it and none of them has to import another.

- `Config`: one frozen dataclass per entry point; each field states its CLI default and help once
  (`opt`), `build_parser` makes the argparse parser from the fields, `parse_args` reads argv and
  `Config.__post_init__` validates (the one place), so a Config built in code is checked too.
- `Config` properties resolve every default that depends on the system or the profile (learning
  rate, LJB weight, batch size, epochs, patience, seeds): nowhere else.
- `model_variant` / `loss_variant` / `run_dir` name run folders; `RunKey.parse` reads the names back
  (the report parses them once, when runs are loaded).
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import math
import re
import sys
from dataclasses import dataclass, field
from pathlib import Path

from data_gen import SYSTEMS, csv_log
from data_gen.io import DataError, InputError
from data_gen.windows import WindowSpec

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
SIM_NX = 8  # state dimension
SIM_HORIZON = 50  # T: simulated steps per training window (truncating keeps gradients stable)
SIM_WIDTH = 64  # hidden units of the encoder, state update and output map
SIM_LR = 0.001  # Adam's (and deepSI's) on every system: the pendulums' 0.01 makes it diverge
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
# which weight the validation-only rule `report.tables.choose_weight` would pick; the default is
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


PROFILES = {
    # Seconds, for tests: a few hundred windows, two epochs.
    "smoke": Profile(
        epochs=2,
        es_patience=2,
        lr_patience=1,
        seeds="0",
        max_train_windows=256,
        max_eval_windows=256,
        free_run_steps=40,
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


class UsageError(InputError):
    """A bad option or combination of options: reported in one line, exit code 2."""


def profile_for(system: str, name: str) -> Profile:
    return (IMAGE_PROFILES if system in IMAGE_SYSTEMS else PROFILES)[name]


def system_models(system: str) -> tuple[tuple, tuple]:
    """(the models a system takes, what `all` means for it)."""
    if system in IMAGE_SYSTEMS:
        return ("autoencoder",), ("autoencoder",)
    return tuple(m for m in MODEL_NAMES if m != "autoencoder"), PAPER_MODELS


def parse_seeds(text: str) -> tuple:
    """'0-9' -> (0..9), '0,3,5' -> (0, 3, 5), '2' -> (2,)."""
    seeds = []
    try:
        for part in text.split(","):
            part = part.strip()
            if "-" in part:
                a, b = part.split("-")
                seeds.extend(range(int(a), int(b) + 1))
            else:
                seeds.append(int(part))
    except ValueError:
        raise UsageError(f"--seeds: cannot read {text!r}; use e.g. 0-9 or 0,3,5") from None
    if not seeds or min(seeds) < 0:
        raise UsageError(f"--seeds: {text!r} gives no non-negative seed")
    return tuple(dict.fromkeys(seeds))


def split_list(text: str, allowed, flag: str) -> tuple:
    """'a, b,a' -> ('a', 'b'), each checked against `allowed`."""
    items = tuple(dict.fromkeys(s.strip() for s in text.split(",") if s.strip()))
    bad = [s for s in items if s not in allowed]
    if bad or not items:
        raise UsageError(
            f"{flag}: unknown {bad[0] if bad else 'empty'!r}; choose from {', '.join(allowed)}"
        )
    return items


# ---- the CLI, from dataclass fields ------------------------------------------------------------


def opt(default, help: str, *, flag: str | None = None, type=None, choices=None):
    """A dataclass field that is also a CLI option: its default and its help, stated once.

    A bool field is a switch: `--name` when the default is False, `flag` (e.g. `--no-report`)
    when the default is True. Other fields take a value of `type` (default: the default's type).
    """
    return field(
        default=default, metadata={"help": help, "flag": flag, "type": type, "choices": choices}
    )


class _Parser(argparse.ArgumentParser):
    def error(self, message):  # one line, exit 2 (argparse prints the usage block otherwise)
        raise UsageError(message)


def build_parser(cls, prog: str, description: str) -> argparse.ArgumentParser:
    """An argparse parser with one option per `opt` field of the dataclass `cls`."""
    p = _Parser(prog=prog, description=description)
    for f in dataclasses.fields(cls):
        meta = f.metadata
        if "help" not in meta:
            continue
        flag = meta["flag"] or "--" + f.name.replace("_", "-")
        if isinstance(f.default, bool):
            action = "store_false" if f.default else "store_true"
            p.add_argument(flag, dest=f.name, action=action, default=f.default, help=meta["help"])
            continue
        shown = "" if f.default is None else f" (default: {f.default})"
        p.add_argument(
            flag,
            dest=f.name,
            default=f.default,
            type=meta["type"] or type(f.default),
            choices=meta["choices"],
            help=meta["help"] + shown,
        )
    return p


def from_argv(cls, argv, prog: str, description: str):
    """Parse argv (default `sys.argv[1:]`) into `cls`; the dataclass validates itself."""
    argv = list(sys.argv[1:] if argv is None else argv)
    ns = build_parser(cls, prog, description).parse_args(argv)
    names = {f.name for f in dataclasses.fields(cls)}
    extra = {"argv": tuple(argv)} if "argv" in names else {}
    return cls(**vars(ns), **extra)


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
    split: str | None = opt(
        None,
        "csv: train,validation,test fractions of --data in time order, summing to 1 "
        f"(default: {','.join(f'{x:g}' for x in csv_log.DEFAULT_SPLIT)})",
        type=str,
    )
    model: str = opt(
        "all",
        f"model family, a comma list, or 'all' (= {','.join(PAPER_MODELS)}; autoencoder for "
        f"cifar10); one of {','.join(MODEL_NAMES)}",
    )
    loss: str = opt(
        "mse,mse+ljb",
        f"loss or comma list of {','.join(LOSS_NAMES)}. mse+ljb is the paper's MSE + "
        "lambda*LJB; mse+ljb-scaled is MSE*(1 + lambda*LJB). An LJB loss given alone also "
        "trains its MSE baseline (see --no-baseline)",
    )
    baseline: bool = opt(
        True, "with an LJB loss, do not also train the MSE baseline", flag="--no-baseline"
    )
    ljb_weight: float | None = opt(
        None,
        f"lambda, the weight of the LJB term (default: per system, {DEFAULT_LJB_WEIGHT})",
        type=float,
    )
    lags: int = opt(5, "Ljung-Box lags L (must be < --lf)")
    estimator: str = opt(
        "pooled",
        "autocorrelation estimator of the LJB term (pooled: the paper's eq. 5)",
        choices=("pooled", "window"),
    )
    dropout: float = opt(
        0.0,
        "input dropout (recurrent models) or Dropout rate after each hidden layer; the "
        "paper's regularizer study uses 0.1",
    )
    recurrent_dropout: float = opt(0.0, "recurrent dropout of RNN/LSTM layers; the paper uses 0.25")
    l2: float = opt(0.0, "L2 weight decay; the paper uses 0.001")
    seeds: str | None = opt(None, "seeds, e.g. 0-9 or 0,3 (default: the profile's)", type=str)
    profile: str = opt(
        "quick",
        "smoke: seconds, for tests; quick: minutes per run on a CPU; paper: the paper's "
        "recipe (1000 epochs, patience 30/10, 10 seeds)",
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
    lf: int = opt(10, "look-forward window (samples)")
    future_inputs: bool = opt(
        True,
        "paper-literal inputs: past outputs and actuation only, not the actuation over the "
        "look-forward horizon",
        flag="--no-future-inputs",
    )
    formulation: str = opt(
        "auto",
        "a formulation or a comma list. auto: simulation,onestep (each with --model mlp) for a "
        "CSV log given no --model, window otherwise (for a log, --formulation window trains "
        "the paper's four window families). "
        "window: the paper's direct lf-step forecast from a window; onestep: a one-step model "
        "run recursively over the horizon, trained on sequences of lf consecutive teacher-forced "
        "one-step predictions (LJB then acts on consecutive one-step residuals in time); "
        "simulation: a neural state-space model (encoder of the look-back, state update, "
        "output map; SUBNET's structure) trained on its simulation error over --horizon steps "
        "(LJB then acts on the simulated residuals along that horizon); --model mlp",
    )
    nx: int = opt(SIM_NX, "simulation: state dimension of the state-space model")
    horizon: int = opt(
        SIM_HORIZON,
        "simulation: T, the steps simulated per training window (the loss is the simulation "
        "error over them; evaluation uses --lf-step windows and the free run like every model)",
    )
    width: int = opt(SIM_WIDTH, "simulation: hidden units of its residual MLPs (encoder, f, h)")
    process_noise: float = opt(
        0.0,
        "pendulum: std (N m) of a random disturbance torque added at every step and not "
        "recorded (the oracle does not know it either); its data go to data/pendulum-pn<SIGMA>",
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
        f"mini-batch size (default: the paper's {DEFAULT_BATCH_SIZE}; {BATCH_SIZE})",
        type=int,
    )
    epochs: int | None = opt(None, "maximum epochs (default: the profile's)", type=int)
    es_patience: int | None = opt(
        None, "EarlyStopping patience in epochs (default: the profile's; paper 30)", type=int
    )
    lr_patience: int | None = opt(
        None, "ReduceLROnPlateau patience in epochs (default: the profile's; paper 10)", type=int
    )
    stream: str = opt(
        "auto",
        "time series: cut each training batch (windows, or one-step sequences) from the series "
        "instead of holding every one in memory (auto: for a training part of more than "
        f"{STREAM_ABOVE:,} samples); the two paths shuffle differently, each reproducibly",
        choices=("auto", "on", "off"),
    )
    jit_compile: bool = opt(
        False, "XLA-compile the training step (slower on CPU here, see benchmarks/)"
    )
    noise: float = opt(
        0.0, "cifar10: sigma of Gaussian noise on the inputs (denoising; the paper: 0.1)"
    )
    spatial_lag: int = opt(2, "cifar10: largest 2-D lag K of the LJB term (2K(K+1) lags)")
    cifar_dir: str | None = opt(
        None,
        "cifar10: folder with cifar-10-batches-py/, cifar-10-python.tar.gz or an image folder "
        "train/<class>/, test/<class>/ (or its .tar.gz); default $WHITEN_CIFAR10_DIR, then "
        "$KERAS_HOME/datasets, then keras.datasets.cifar10 (downloads, where the network allows)",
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
    sized_keys: tuple = field(default=(), compare=False)  # the options `sized` filled in

    def __post_init__(self):
        """Every check of the options, in one place (a bad value: UsageError, one line)."""
        _check(self.system in ALL_SYSTEMS, f"--system: unknown {self.system!r}")
        _check(self.profile in PROFILES, f"--profile: unknown {self.profile!r}")
        self.models, self.losses, self.seed_list  # noqa: B018 (parsing validates them)
        w = self.ljb_weight
        _check(
            w is None or (w >= 0 and w < float("inf")),
            f"--ljb-weight must be a finite number >= 0, got {w}",
        )
        for name in ("lb", "lf", "spatial_lag", "batch_size", "epochs", "es_patience",
                     "lr_patience", "nx", "horizon", "width"):  # fmt: skip
            v = getattr(self, name)
            _check(v is None or v >= 1, f"--{name.replace('_', '-')} must be >= 1")
        if not self.image:
            _check(
                1 <= self.lags < self.lf,
                f"--lags must be between 1 and --lf - 1 = {self.lf - 1}, got {self.lags}",
            )
        _check(self.process_noise >= 0, "--process-noise must be >= 0")
        self.formulations  # noqa: B018 (parsing validates them)
        _check(
            self.formulations == ("window",) or not self.image,
            f"--formulation {self.formulation}: time series",
        )
        if "simulation" in self.formulations:
            _check(self.future_inputs, "--formulation simulation needs the future inputs "
                   "(it is driven by them); leave out --no-future-inputs")  # fmt: skip
            _check(self.horizon > self.lags, f"--horizon must be > --lags = {self.lags}")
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
        both = set(spec.inputs) & set(spec.outputs)
        _check(not both, f"--inputs and --outputs share {', '.join(sorted(both))}")
        for kind, cols in (("--inputs", spec.inputs), ("--outputs", spec.outputs)):
            _check("t" not in cols, f"{kind}: 't' is the time column")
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
        )

    @property
    def inputs_of_system(self) -> tuple:
        return self.log_spec.inputs if self.system == CSV else SYSTEMS[self.system].inputs

    @property
    def models(self) -> tuple:
        allowed, default = system_models(self.system)
        if self.formulation == "simulation":
            allowed, default = SIM_MODELS, SIM_MODELS
        return default if self.model == "all" else split_list(self.model, allowed, "--model")

    @property
    def formulations(self) -> tuple:
        """The formulations to train (see --formulation; `train.formulation_plans` splits them)."""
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
    def seed_list(self) -> tuple:
        return parse_seeds(self.seeds or self.profile_settings.seeds)

    @property
    def weight(self) -> float:
        return DEFAULT_LJB_WEIGHT[self.system] if self.ljb_weight is None else self.ljb_weight

    @property
    def learning_rate(self) -> float:
        if self.lr is not None:
            return self.lr
        return SIM_LR if self.formulation == "simulation" else LEARNING_RATE[self.system]

    @property
    def batch(self) -> int:
        return self.batch_size or BATCH_SIZE.get(self.system, DEFAULT_BATCH_SIZE)

    @property
    def max_epochs(self) -> int:
        return self.epochs or self.profile_settings.epochs

    @property
    def early_stopping_patience(self) -> int:
        return self.es_patience or self.profile_settings.es_patience

    @property
    def plateau_patience(self) -> int:
        return self.lr_patience or self.profile_settings.lr_patience

    @property
    def free_run_steps(self) -> int:
        """Samples of the free-run simulation: a CSV log's whole test file (its longest episode;
        the smoke profile's few samples in tests), else the profile's."""
        steps = self.profile_settings.free_run_steps
        return 10**12 if self.system == CSV and self.profile != "smoke" else steps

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


DESCRIPTION = (
    "Train the paper's models with MSE and MSE+LJB on one system, evaluate them on the "
    "interpolating and extrapolating test sets, and write the tables."
)


def parse_args(argv=None) -> Config:
    return from_argv(Config, argv, "train.py", DESCRIPTION)


# ---- run-folder names ---------------------------------------------------------------------------

_NUM = r"[0-9.]+(?:e[-+]?[0-9]+)?"  # a float as `f"{x:g}"` writes it


def model_variant(cfg: Config, model: str) -> str:
    """Folder name of a model with its options, e.g. 'lstm', 'lstm-do0.1-rd0.25', 'lstm-l20.001'."""
    name = model
    if cfg.image:
        return name + (f"-noise{cfg.noise:g}" if cfg.noise else "")
    if cfg.dropout or cfg.recurrent_dropout:
        name += f"-do{cfg.dropout:g}" + (
            f"-rd{cfg.recurrent_dropout:g}" if cfg.recurrent_dropout else ""
        )
    if cfg.l2:
        name += f"-l2{cfg.l2:g}"
    if (cfg.lb, cfg.lf) != (10, 10):
        name += f"-lb{cfg.lb}-lf{cfg.lf}"
    if not cfg.future_inputs and cfg.inputs_of_system:
        name += "-pastinputs"
    if cfg.formulation == "onestep":
        name += "-onestep"
    if cfg.formulation == "simulation":
        name += "-sim" + "".join(
            f"-{tag}{v}" for tag, v, d in (("nx", cfg.nx, SIM_NX), ("T", cfg.horizon, SIM_HORIZON),
                                         ("wd", cfg.width, SIM_WIDTH)) if v != d
        )  # fmt: skip
    if cfg.process_noise:
        name += f"-pn{cfg.process_noise:g}"
    if cfg.delta:
        name += "-delta"
    return name


def loss_variant(cfg: Config, loss: str) -> str:
    """Folder name of a loss with its weight, e.g. 'mse', 'mse+ljb-w0.001' ('none': an oracle)."""
    if loss in ("mse", "none"):
        return loss
    name = f"{loss}-w{cfg.weight:g}"
    if cfg.image:
        return name + (f"-K{cfg.spatial_lag}" if cfg.spatial_lag != 2 else "")
    if cfg.lags != 5:
        name += f"-L{cfg.lags}"
    if cfg.estimator != "pooled":
        name += f"-{cfg.estimator}"
    return name


def reference_dir(cfg: Config, name: str) -> Path:
    """A peer's or an oracle's run folder: it depends on the window formulation, not on the
    networks' options."""
    plain = dataclasses.replace(
        cfg, dropout=0.0, recurrent_dropout=0.0, l2=0.0, delta=False, formulation="window"
    )
    return run_dir(plain, name, "none" if name in ORACLES else "mse", 0)


def run_dir(cfg: Config, model: str, loss: str, seed: int) -> Path:
    return (
        Path(cfg.out)
        / "runs"
        / cfg.system_name
        / model_variant(cfg, model)
        / loss_variant(cfg, loss)
        / f"seed{seed}"
    )


@dataclass(frozen=True)
class RunKey:
    """A run's folder names read back: `lstm-do0.1-rd0.25` / `mse+ljb-w0.001-L3`."""

    model_variant: str
    loss_variant: str
    model: str  # the family, e.g. "lstm"
    options: tuple  # model options, e.g. ("do0.1", "rd0.25"), ("noise0.1",), ("pastinputs",)
    loss: str  # one of LOSS_NAMES, or "none" (an oracle)
    weight: float  # lambda; 0 for MSE
    loss_options: tuple  # e.g. ("L3",), ("window",), ("K3",)

    @classmethod
    def parse(cls, model_variant: str, loss_variant: str) -> RunKey:
        model, *options = _tokens(model_variant)
        if not re.fullmatch(r"[a-z][a-z_]*", model):
            raise ValueError(f"not a model variant: {model_variant!r}")
        if loss_variant in ("mse", "none"):
            return cls(model_variant, loss_variant, model, tuple(options), loss_variant, 0.0, ())
        m = re.fullmatch(r"(.+?)-w(" + _NUM + r")((?:-[A-Za-z0-9]+)*)", loss_variant)
        if not m or m.group(1) not in LOSS_NAMES:
            raise ValueError(f"not a loss variant: {loss_variant!r}")
        loss_options = tuple(_tokens(m.group(3))[1:])
        return cls(
            model_variant,
            loss_variant,
            model,
            tuple(options),
            m.group(1),
            float(m.group(2)),
            loss_options,
        )

    @property
    def network(self) -> bool:
        """A trained network (not a peer, not an oracle)."""
        return self.model not in REFERENCES

    @property
    def plain(self) -> bool:
        """The paper's default setting: no model option."""
        return not self.options

    @property
    def formulation_only(self) -> bool:
        """Only options of the formulation (onestep, delta, look-back / look-forward), on the
        system's own data and inputs: such runs share the main tables with the plain ones."""
        return all(
            re.fullmatch(r"onestep|sim|nx[0-9]+|T[0-9]+|wd[0-9]+|delta|lb[0-9]+|lf[0-9]+", o)
            for o in self.options
        )

    @property
    def regularizer(self) -> str | None:
        """'none', 'dropout' or 'l2' (the paper's regularizer study), else None."""
        kinds = {re.match(r"do|rd|l2|[a-z]+", o).group() for o in self.options}
        if not kinds:
            return "none"
        if kinds <= {"do", "rd"}:
            return "dropout"
        return "l2" if kinds == {"l2"} else None


def _tokens(name: str) -> list:
    """'lstm-l21e-05-rd0.25' -> ['lstm', 'l21e-05', 'rd0.25']: a '-' before a digit belongs to an
    exponent, not to the next option (options never start with a digit)."""
    out = []
    for part in name.split("-"):
        if out and part[:1].isdigit():
            out[-1] += "-" + part
        else:
            out.append(part)
    return out


# ---- the recipe of a finished run -------------------------------------------------------------


# The size rule of a CSV log's training (quick profile, where --batch-size, --epochs and the
# patiences are not given): every log gets about SIZED_STEPS gradient steps, so that a
# 1,000-sample log is not left with the few dozen steps of the built-in systems' recipe
# (batch 512, 15 epochs) and a 150,000-sample log stays within an hour on 2 CPU cores.
SIZED_STEPS = 5000  # gradient steps per run (early stopping usually ends it sooner)
SIZED_BATCH = (16, 256)  # batch = n / 64 to the nearest power of two, within these bounds
SIZED_EPOCHS = (20, 500)


def training_budget(n_examples: int) -> dict:
    """Batch size, epochs and patience of a run with `n_examples` training examples (windows or
    sequences): batch n/64 rounded to a power of two in [16, 256] (at least ~64 batches an epoch
    on a small log, deepSI's 256 on a large one); epochs to reach `SIZED_STEPS` steps, in
    [20, 500]; early-stopping patience a fifth of them (at least 10), plateau patience half of
    that (at least 5): halving the learning rate every few noisy epochs stalls a state-space
    model long before it has converged."""
    batch = 2 ** round(math.log2(max(n_examples, 1) / 64)) if n_examples >= 64 else 1
    batch = min(max(batch, SIZED_BATCH[0]), SIZED_BATCH[1])
    per_epoch = -(-max(n_examples, 1) // batch)
    epochs = min(max(-(-SIZED_STEPS // per_epoch), SIZED_EPOCHS[0]), SIZED_EPOCHS[1])
    es = max(10, epochs // 5)
    return {
        "batch_size": batch,
        "epochs": epochs,
        "es_patience": es,
        "lr_patience": max(5, es // 2),
    }


def sized(cfg: Config, n_examples: int) -> Config:
    """The config with the size rule's values (`training_budget`) where the options were not
    given: a CSV log's runs, and the simulation formulation's on any system (quick profile; the
    smoke and paper profiles, and the built-in systems' window and one-step runs, keep theirs)."""
    if cfg.profile != "quick" or cfg.image:
        return cfg
    if cfg.system != CSV and cfg.formulation != "simulation":
        return cfg
    rule = {k: v for k, v in training_budget(n_examples).items() if getattr(cfg, k) is None}
    return dataclasses.replace(cfg, **rule, sized_keys=tuple(rule))


def recipe(cfg: Config) -> dict:
    """What a run folder's name does not say but its numbers depend on: the profile (epochs,
    patience, training-window stride), learning rate, batch size and patience overrides.
    `--epochs` is left out on purpose: raising it resumes or extends a run."""
    return {
        "profile": cfg.profile,
        "profile_settings": _without_seeds(dataclasses.asdict(cfg.profile_settings)),
        "learning_rate": cfg.learning_rate,
        "batch_size": cfg.batch,
        "es_patience": cfg.es_patience,
        "lr_patience": cfg.lr_patience,
        **({"log": _log_recipe(cfg.log_spec)} if cfg.system == CSV else {}),
        **({"stream": cfg.stream} if cfg.stream != "auto" else {}),
    }


def recipe_conflict(cfg: Config, model: str, loss: str, seed: int) -> str | None:
    """A one-line reason when a finished or interrupted run in this run's folder was made with
    another recipe (it would be skipped or resumed as if it were this one), else None."""
    final = run_dir(cfg, model, loss, seed)
    want = recipe(cfg)
    for folder in (final, final.with_name(final.name + ".partial")):
        path = folder / "config.json"
        if not path.is_file():
            continue
        try:
            stored = json.loads(path.read_text())
        except json.JSONDecodeError:
            return f"{path}: not valid JSON; remove {folder}"
        stored["profile_settings"] = _without_seeds(stored.get("profile_settings", {}))
        by_rule = [k for k in stored.get("sized_keys", ()) if getattr(cfg, k) is None]
        diff = [k for k in want if k not in by_rule and _part(stored.get(k), want[k]) != want[k]]
        if diff:
            was = ", ".join(f"{k} {_short(stored.get(k))} (now {_short(want[k])})" for k in diff)
            return (
                f"{folder} was made with another recipe: {was}; "
                "pass another --out or remove that folder"
            )
    return None


_LOG_OPTIONS = ("data", "val", "test", "test_extrap", "inputs", "outputs", "name", "split")


def _columns(text: str) -> tuple:
    return tuple(c.strip() for c in text.split(",") if c.strip())


def _log_recipe(spec: csv_log.LogSpec) -> dict:
    """What a CSV log's runs depend on: its files (paths as given, and their contents), columns,
    decimation and split."""
    return {
        "files": {role: [path, _digest(path)] for role, path in spec.files.items()},
        "inputs": list(spec.inputs),
        "outputs": list(spec.outputs),
        "decimate": spec.decimate,
        "split": list(spec.split),
    }


def _digest(path: str) -> str | None:
    import hashlib

    try:
        return hashlib.sha256(Path(path).read_bytes()).hexdigest()[:16]
    except OSError:
        return None


def same_log(cfg: Config, stored: dict) -> bool:
    """Whether a stored run config (a reference's too) was made from this config's log (always
    true for a built-in system)."""
    if cfg.system != CSV:
        return True
    want = _log_recipe(cfg.log_spec)
    return _part(stored.get("log"), want) == want


def _part(stored, want):
    """The part of a stored recipe entry that `want` names: a run's config.json may add what
    an entry resolved to (a log's sampling time and split sizes) beside it."""
    if isinstance(stored, dict) and isinstance(want, dict):
        return {k: stored.get(k) for k in want}
    return stored


def _without_seeds(settings: dict) -> dict:
    """Profile settings less the default seed list (which seeds run is not part of a recipe)."""
    return {k: v for k, v in settings.items() if k != "seeds"}


def _short(v):
    if isinstance(v, dict):
        return "{" + ", ".join(f"{k}={x}" for k, x in sorted(v.items()) if x is not None) + "}"
    return str(v)
