"""What the names mean: systems, models, losses, formulations, profiles, learning rates,
default weights and batch sizes, and the size rule of a log (`training_budget`).

The one place that `train`, `sweep` and `report` agree on what a run's names and defaults
mean. It depends only on `data_gen`, so every later stage can import it: the command's options
are `options` (by concern) and `command.Config` (the plan of a command, its checks);
`plan.expand` applies these defaults to make its runs (`runspec.RunSpec`); run folders and
run keys are `run_folders`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from whiten.data_gen import SYSTEMS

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
SIM_NX = 8  # state dimension; the encoder reads --lb (10) samples. deepSI's 10 states were worse
# on both development logs' validation parts, its 20 samples better on one (0.80x) and worse on
# the other (1.42x) (benchmarks/RESULTS.md, "The simulation model's budget in window passes,
# its look-back and its state size")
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


# A log's simulation runs (`--system csv` without --seeds): 3 seeds in the quick profile, the
# other runs the profile's 2. Per seed a small log's free run spans 2-3x
# and its validation part ranks the seeds only roughly: the report states the spread over them
# beside the seed kept on validation (REPORT.md, the API's `seed_spread`).
LOG_SIM_SEEDS = {"quick": "0-2"}


# ... and is also answered by the mean of its seeds' simulations (`ensemble.MeanPredictor`),
# a model of its own in the tables and REPORT.md, chosen on validation as any other: on the
# development logs' validation parts it was below the median seed on every log
# (benchmarks/RESULTS.md, "One seed, the kept seed, or the seeds' mean simulation").
ENSEMBLED_FORMULATIONS = ("simulation",)


def ensembled(run) -> bool:
    """A run whose seeds are also averaged into one model (`means.ensembles`): a CSV log's
    simulation model."""
    return run.data.system == CSV and run.formulation in ENSEMBLED_FORMULATIONS


def profile_for(system: str, name: str) -> Profile:
    return (IMAGE_PROFILES if system in IMAGE_SYSTEMS else PROFILES)[name]


def system_models(system: str) -> tuple[tuple, tuple]:
    """(the models a system takes, what `all` means for it)."""
    if system in IMAGE_SYSTEMS:
        return ("autoencoder",), ("autoencoder",)
    return tuple(m for m in MODEL_NAMES if m != "autoencoder"), PAPER_MODELS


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
# simulation model's budget"), so a smaller batch than 256 is left as it is. In window passes
# (steps x batch) a small log's simulation model gets 5,000 x 16 = 80,000 (deepSI: 10,000 x 256);
# 4-16 times as many, by more steps or a larger batch, did not lower the validation free run of
# the buck converter or the DC-generator record (RESULTS.md, "The simulation model's budget in
# window passes, its look-back and its state size"), so the small log's rule stays.
SIM_BATCH, SIM_STEPS_X = 64, 2
# The simulation model's weights are kept on its validation free run (`--select free-run`),
# checked after every pass over the training windows or every SIM_CHECK_STEPS gradient steps
# where a pass is longer (deepSI checks every 250 iterations), over its whole budget
# (`training_budget`'s `checked`), its rate halved where its training loss has not fallen by 1%
# for a twentieth of the checks (`selection.plateau`; RESULTS.md, "The simulation model's
# schedule": on the pendulum at T = 50 a constant rate does not settle, a tenth decays too late).
SIM_CHECK_STEPS = 250
SIM_PLATEAU = 1 / 20  # of the checks: the plateau patience of a run kept on its free run
SIM_PLATEAU_THRESHOLD = 0.01  # a check improves on the best training loss when 1% below it
SIM_PLATEAU_FLOOR = 1 / 16  # the rate is halved at most four times


def sim_plateau_patience(checks: int) -> int:
    """The plateau patience of a simulation run of `checks` free-run checks: a twentieth of
    them, at least 3."""
    return max(3, round(checks * SIM_PLATEAU))


SELECTS = ("free-run", "loss")  # --select: what keeps the simulation model's weights
SIZED_EPOCHS = (20, 500)


def score_lags(lf: int) -> int:
    """The lags 1..L of the residuals' ΣAutoCorr and Ljung-Box Q for a look-forward of `lf`:
    SCORE_LAGS, fewer where the horizon is shorter (a run's `Window.score_lags`, its key's)."""
    return min(SCORE_LAGS, lf - 1)


def training_budget(n_examples: int, simulation: bool = False, checked: bool = False,
                    check_every: int | None = None) -> dict:  # fmt: skip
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
    epoch floor would cost it more steps than that time); the patience as above, at batch 64.

    `checked`: the simulation model kept on its validation free run (`--select free-run`),
    checked every `check_every` gradient steps (given, else min(one pass, `SIM_CHECK_STEPS`)):
    the same steps as above, counted in those checks, all of them run (the early-stopping
    patience is the budget, as deepSI trains), the best check's weights kept; the rate halved
    where the training loss has not fallen by `SIM_PLATEAU_THRESHOLD` (relative) for
    `sim_plateau_patience(checks)` checks (a twentieth), down to `SIM_PLATEAU_FLOOR` times the
    rate (`plan.budget_of` puts them in the run's budget, `selection.plateau` acts). Chosen on
    validation against a constant rate (deepSI's) and a tenth: level on the buck converter, 1.1x
    worse on the DC-generator record, 2.2x better on the pendulum at T = 50, where a constant
    rate does not settle (benchmarks/RESULTS.md, "The simulation model's schedule")."""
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
    budget = {"epochs": epochs_for(SIZED_STEPS * growth), "es_patience": es,
              "lr_patience": max(5, es // 2)}  # fmt: skip
    if not checked:
        return {"batch_size": batch, **budget}
    check = check_every or min(per_epoch, SIM_CHECK_STEPS)
    checks = math.ceil(budget["epochs"] * per_epoch / check)
    return {"batch_size": batch, "epochs": checks, "es_patience": checks,
            "lr_patience": sim_plateau_patience(checks), "check_every": check}  # fmt: skip
