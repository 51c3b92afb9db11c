"""train.py's options, by concern: one frozen dataclass of fields per concern (the data, the
window and models, the losses, the training, the run's output), each field stating its CLI
default and help once (`cli.opt`). `command.Config` is all of them, with the checks; what the
names and defaults mean is `recipe`.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from whiten.cli import opt
from whiten.data_gen import csv_log
from whiten.recipe import (
    ALL_SYSTEMS,
    BATCH_SIZE,
    DEFAULT_BATCH_SIZE,
    DEFAULT_LJB_WEIGHT,
    LEARNING_RATE,
    MLP_WIDTH,
    MODEL_NAMES,
    PAPER_MODELS,
    PROFILES,
    SELECTS,
    SIM_HORIZON,
    SIM_LR,
    SIM_NX,
    STREAM_ABOVE,
)


@dataclass(frozen=True)
class DataOptions:
    """Where the data come from: a built-in system, a CSV log (its files, columns, reading) or
    CIFAR-10."""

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
    data_dir: str | None = opt(
        None,
        "dataset folder (default data/<system>; for dc_generator a folder with the full "
        "x_cc.csv and y_cc.csv logs, default: the decimated record shipped in data_gen/)",
        type=str,
    )
    process_noise: float = opt(
        0.0,
        "pendulum: std (N m) of an unrecorded random disturbance torque at every step; its "
        "data go to data/pendulum-pn<SIGMA>",
    )
    stream: str = opt(
        "auto",
        f"time series: cut training batches from the series instead of holding every window "
        f"(auto: for a training part of more than {STREAM_ABOVE:,} samples)",
        choices=("auto", "on", "off"),
    )
    noise: float = opt(
        0.0, "cifar10: sigma of Gaussian noise on the inputs (denoising; the paper: 0.1)"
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


@dataclass(frozen=True)
class ModelOptions:
    """The window and the models: formulations, families and their options."""

    model: str = opt(
        "all",
        f"model family or comma list: {','.join(MODEL_NAMES)}, or 'all' (the paper's "
        f"{','.join(PAPER_MODELS)}); a CSV log's default: mlp, in --formulation auto; or "
        "arx / narx: that classical peer alone, on the windows' data",
    )
    formulation: str = opt(
        "auto",
        "window (the paper's lf-step forecast), onestep (a one-step model iterated over lf), "
        "simulation (a neural state-space model), a comma list, or auto (a CSV log: "
        "simulation,onestep; else window); docs/training.md",
    )
    lb: int = opt(
        10,
        "lookback window (samples): the past outputs and inputs a window model reads; the "
        "simulation model's encoder reads them to estimate its initial state (deepSI's na = nb)",
    )
    lf: int = opt(10, "look-forward window (samples, >= 2)")
    future_inputs: bool = opt(
        True,
        "paper-literal inputs: past outputs and actuation only, not the actuation over the "
        "look-forward horizon",
        flag="--no-future-inputs",
    )
    delta: bool = opt(
        False,
        "predict every output as its change from the last observation (outputs that drift, "
        "such as the DC motor's angle, always are)",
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
    width: int = opt(
        MLP_WIDTH,
        "--model mlp: units of its tanh layers (and of the simulation model's residual MLPs); "
        "folder suffix -wd<N> where not the default",
    )
    nx: int = opt(SIM_NX, "simulation: state dimension of the state-space model")
    horizon: int = opt(
        SIM_HORIZON,
        "simulation: T, the steps simulated per training window (its loss is the simulation "
        "error over them)",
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


@dataclass(frozen=True)
class LossOptions:
    """The losses: MSE and the LJB term's weight, lags and estimator."""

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
    spatial_lag: int = opt(
        2,
        "cifar10: largest 2-D lag K of the LJB loss term (2K(K+1) lags); every run's 2-D "
        "Ljung-Box statistic in the tables uses K = 2",
    )


@dataclass(frozen=True)
class TrainingOptions:
    """How long and how the networks train: profile, seeds, learning rate, batch, epochs,
    patience."""

    profile: str = opt(
        "quick",
        "smoke (seconds, for tests), quick (minutes per run on a CPU) or paper (the paper's "
        "recipe: 1000 epochs, 10 seeds)",
        choices=tuple(PROFILES),
    )
    seeds: str | None = opt(
        None,
        "seeds, e.g. 0-9 or 0,3 (default: the profile's; a CSV log's simulation model: 0-2 in "
        "the quick profile, and the mean of its seeds' simulations as one more model, "
        "<model>-meanK/)",
        type=str,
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
        None, "maximum epochs (default: the profile's, or the size rule's: see --batch-size); "
        "an epoch of the simulation model is --check-every steps", type=int,
    )  # fmt: skip
    es_patience: int | None = opt(
        None, "EarlyStopping patience in epochs (default: the profile's or the size rule's; "
        "paper 30)", type=int,
    )  # fmt: skip
    lr_patience: int | None = opt(
        None, "ReduceLROnPlateau patience in epochs (default: the profile's or the size rule's; "
        "paper 10); the simulation model kept on its free run halves its rate on its training "
        "loss, a 1%% fall counting, down to 1/16", type=int,
    )  # fmt: skip
    select: str = opt(
        "free-run",
        "simulation: what keeps its weights and stops it: free-run (the lowest free-run error "
        "over the whole validation part, checked every --check-every gradient steps) or loss "
        "(the lowest validation loss over T steps, each window encoded from the true past)",
        choices=SELECTS,
    )
    check_every: int | None = opt(
        None,
        "simulation --select free-run: gradient steps between validation free runs; an epoch is "
        "that many steps, and --epochs, --es-patience and --lr-patience count them (default: "
        "the size rule's, one pass over the windows up to 250 steps; smoke and paper: one pass)",
        type=int,
    )
    jit_compile: bool = opt(
        False, "XLA-compile the training step (slower on CPU here, see benchmarks/)"
    )


@dataclass(frozen=True)
class RunOptions:
    """Where the runs go and what else the command does."""

    out: str = opt("results", "results root: runs/, tables/, figures/")
    workers: int | None = opt(
        None,
        "runs trained at once, each in a process of its own on one CPU thread, as with 1 (default: "
        "the CPUs; 1 for the smoke profile and cifar10)",
        type=int,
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
