"""Train and evaluate the paper's models with MSE and MSE + LJB, then write the system's tables.

    python train.py --system pendulum --loss mse+ljb            # 4 families x {MSE, MSE+LJB}
    python train.py --system dc_motor --model lstm --dropout 0.1 --recurrent-dropout 0.25
    python train.py --help

Each run writes `<out>/runs/<system>/<model>/<loss>/seed<k>/` with config.json, history.csv,
metrics.json, model.keras and normalization.json. A run is built in `seed<k>.partial/` and renamed
when complete; a finished run is skipped when run again, an interrupted one resumes from its last
epoch (`checkpoint.RunCheckpoint`: weights, optimizer, early-stopping state and history, written
atomically), and a run whose loss became NaN is kept, marked failed.

This is the one place that joins systems, models and losses (through `SYSTEMS`, `MODELS`,
`get_loss`).
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import sys
import time
from dataclasses import asdict, dataclass, field
from pathlib import Path

os.environ.setdefault("TF_CPP_MIN_LOG_LEVEL", "3")

import numpy as np  # noqa: E402

from data_gen import SIMULATED, SYSTEMS, DataError, generate_dataset, load_splits  # noqa: E402
from data_gen.io import write_json  # noqa: E402
from data_gen.windows import Normalizer, WindowSpec, arrays, make_windows  # noqa: E402

LOSS_NAMES = ("mse", "mse+ljb", "mse+ljb-scaled")
MODEL_NAMES = ("dense", "rnn", "cnn", "lstm", "linear", "autoencoder")
PAPER_MODELS = ("dense", "rnn", "cnn", "lstm")
# Image systems: the paper's CIFAR-10 autoencoder experiment (Table 6), with the 2-D LJB term.
IMAGE_SYSTEMS = ("cifar10",)
ALL_SYSTEMS = (*SYSTEMS, *IMAGE_SYSTEMS)

# The paper's learning rates: 0.01 for the simulated pendulums, 0.001 for the DC motor.
LEARNING_RATE = {
    "pendulum": 0.01,
    "double_pendulum": 0.01,
    "dc_motor": 0.001,
    "dc_generator": 0.001,
    "cifar10": 0.001,
}
# Default LJB weight lambda per system. Q is scale-free while the MSE of normalized targets is
# small, so lambda decides everything; these values were chosen on the validation split only, by
# `python sweep_weight.py` (results/tables/<system>_ljb_weight.md): the largest weight on the grid
# whose validation RMSE stays within 10% of the MSE model's (see README, "Choosing the LJB weight").
DEFAULT_LJB_WEIGHT = {
    "pendulum": 1e-3,
    "double_pendulum": 1e-3,
    "dc_motor": 1e-3,
    "dc_generator": 1e-3,
    # CIFAR-10: from training images only, lambda * Q2D ~ 2 x MSE for a blurred reconstruction
    # (MSE 0.0037, pooled Q2D 665 over 128 images); see README.
    "cifar10": 1e-5,
}


@dataclass(frozen=True)
class Profile:
    """How long to train. `paper` is the paper's recipe; the others are shorter for CPUs."""

    epochs: int
    es_patience: int  # EarlyStopping patience (epochs), best weights restored
    lr_patience: int  # ReduceLROnPlateau patience (epochs), factor 0.5
    seeds: str
    train_stride: int = 1  # use every k-th training window (1 = all)
    max_train_windows: int | None = None
    max_eval_windows: int | None = None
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
    # For images, max_train_windows / max_eval_windows count training / validation images.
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
BATCH_SIZE = {"cifar10": 128}  # the paper does not say; 512 elsewhere (the paper's)
NOISE_SEED = 1234  # the denoising inputs are the same for every run


def profile_of(cfg) -> Profile:
    return (IMAGE_PROFILES if cfg.system in IMAGE_SYSTEMS else PROFILES)[cfg.profile]


@dataclass(frozen=True)
class Config:
    system: str = "pendulum"
    models: tuple = PAPER_MODELS
    losses: tuple = ("mse", "mse+ljb")
    ljb_weight: float | None = None  # None: DEFAULT_LJB_WEIGHT[system]
    lags: int = 5
    estimator: str = "pooled"
    dropout: float = 0.0
    recurrent_dropout: float = 0.0
    l2: float = 0.0
    seeds: tuple = (0, 1)
    profile: str = "quick"
    data_dir: str | None = None
    out: str = "results"
    lb: int = 10
    lf: int = 10
    future_inputs: bool = True
    lr: float | None = None  # None: LEARNING_RATE[system]
    batch_size: int | None = None  # None: BATCH_SIZE.get(system, 512)
    epochs: int | None = None  # None: the profile's
    es_patience: int | None = None  # None: the profile's
    lr_patience: int | None = None  # None: the profile's
    jit_compile: bool = False
    noise: float = 0.0  # images: sigma of the Gaussian noise added to the inputs (denoising)
    spatial_lag: int = 2  # images: largest 2-D lag K of the LJB term
    cifar_dir: str | None = None
    allow_unverified_pickle: bool = False
    report: bool = True
    verbose: int = 1
    argv: tuple = field(default=(), compare=False)

    @property
    def weight(self) -> float:
        return DEFAULT_LJB_WEIGHT[self.system] if self.ljb_weight is None else self.ljb_weight

    @property
    def batch(self) -> int:
        return self.batch_size or BATCH_SIZE.get(self.system, 512)

    @property
    def image(self) -> bool:
        return self.system in IMAGE_SYSTEMS

    @property
    def learning_rate(self) -> float:
        return LEARNING_RATE[self.system] if self.lr is None else self.lr

    @property
    def spec(self) -> WindowSpec:
        return WindowSpec(self.lb, self.lf, self.future_inputs)

    @property
    def data_path(self) -> Path | None:
        if self.system == "dc_generator":
            return Path(self.data_dir) if self.data_dir else None
        return Path(self.data_dir or Path("data") / self.system)


class UsageError(Exception):
    """Bad input from the user: reported in one line, exit code 2."""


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


class _Parser(argparse.ArgumentParser):
    def error(self, message):  # one line, exit 2 (argparse prints the usage block otherwise)
        raise UsageError(message)


class HelpFormatter(argparse.ArgumentDefaultsHelpFormatter):
    """Show "(default: X)" only where X says something (not for None or a switch that is off)."""

    def _get_help_string(self, action):
        if action.default in (None, False) or "(default" in (action.help or ""):
            return action.help
        return super()._get_help_string(action)


def build_parser() -> argparse.ArgumentParser:
    p = _Parser(
        prog="train.py",
        description="Train the paper's models with MSE and MSE+LJB on one system, evaluate them "
        "on the interpolating and extrapolating test sets, and write the tables.",
        formatter_class=HelpFormatter,
    )
    p.add_argument(
        "--system",
        default="pendulum",
        choices=list(ALL_SYSTEMS),
        help="dataset; simulated ones are generated into --data-dir on first use",
    )
    p.add_argument(
        "--model",
        default="all",
        help=f"model family, a comma list, or 'all' (= {','.join(PAPER_MODELS)}); "
        f"one of {','.join(MODEL_NAMES)}",
    )
    p.add_argument(
        "--loss",
        default="mse,mse+ljb",
        help=f"loss or comma list of {','.join(LOSS_NAMES)}. mse+ljb is the paper's "
        "MSE + lambda*LJB; mse+ljb-scaled is MSE*(1 + lambda*LJB). An LJB loss given "
        "alone also trains its MSE baseline (see --no-baseline)",
    )
    p.add_argument(
        "--no-baseline",
        action="store_true",
        help="with an LJB loss, do not also train the MSE baseline",
    )
    p.add_argument(
        "--ljb-weight",
        type=float,
        default=None,
        help="lambda, the weight of the LJB term (default: per system, chosen on "
        f"validation data: {DEFAULT_LJB_WEIGHT})",
    )
    p.add_argument("--lags", type=int, default=5, help="Ljung-Box lags L (must be < --lf)")
    p.add_argument(
        "--estimator",
        default="pooled",
        choices=["pooled", "window"],
        help="autocorrelation estimator of the LJB term (pooled: the paper's eq. 5)",
    )
    p.add_argument(
        "--dropout",
        type=float,
        default=0.0,
        help="input dropout (recurrent models) or Dropout rate after each hidden layer; "
        "the paper's regularizer study uses 0.1",
    )
    p.add_argument(
        "--recurrent-dropout",
        type=float,
        default=0.0,
        help="recurrent dropout of RNN/LSTM layers; the paper uses 0.25",
    )
    p.add_argument("--l2", type=float, default=0.0, help="L2 weight decay; the paper uses 0.001")
    p.add_argument("--seeds", default=None, help="seeds, e.g. 0-9 or 0,3 (default: the profile's)")
    p.add_argument(
        "--profile",
        default="quick",
        choices=list(PROFILES),
        help="smoke: seconds, for tests; quick: minutes per run on a CPU; paper: the "
        "paper's recipe (1000 epochs, patience 30/10, 10 seeds)",
    )
    p.add_argument(
        "--data-dir",
        default=None,
        help="dataset folder (default data/<system>; for dc_generator the folder with "
        "x_cc.csv and y_cc.csv, default ../shared/data/dc_generator)",
    )
    p.add_argument("--out", default="results", help="results root: runs/, tables/, figures/")
    p.add_argument("--lb", type=int, default=10, help="lookback window (samples)")
    p.add_argument("--lf", type=int, default=10, help="look-forward window (samples)")
    p.add_argument(
        "--no-future-inputs",
        action="store_true",
        help="paper-literal inputs: past outputs and actuation only, not the actuation "
        "over the look-forward horizon",
    )
    p.add_argument(
        "--lr",
        type=float,
        default=None,
        help=f"initial Adam learning rate (default: the paper's, {LEARNING_RATE})",
    )
    p.add_argument(
        "--batch-size",
        type=int,
        default=None,
        help="mini-batch size (default: the paper's 512; 128 for cifar10)",
    )
    p.add_argument(
        "--epochs", type=int, default=None, help="maximum epochs (default: the profile's)"
    )
    p.add_argument(
        "--es-patience",
        type=int,
        default=None,
        help="EarlyStopping patience in epochs (default: the profile's; paper 30)",
    )
    p.add_argument(
        "--lr-patience",
        type=int,
        default=None,
        help="ReduceLROnPlateau patience in epochs (default: the profile's; paper 10)",
    )
    p.add_argument(
        "--jit-compile",
        action="store_true",
        help="XLA-compile the training step (slower on CPU here, see benchmarks/)",
    )
    p.add_argument(
        "--noise",
        type=float,
        default=0.0,
        help="cifar10: sigma of Gaussian noise on the inputs (denoising; the paper: 0.1)",
    )
    p.add_argument(
        "--spatial-lag",
        type=int,
        default=2,
        help="cifar10: largest 2-D lag K of the LJB term (2K(K+1) lags)",
    )
    p.add_argument(
        "--cifar-dir",
        default=None,
        help="cifar10: folder with cifar-10-batches-py/, cifar-10-python.tar.gz or an image "
        "folder train/<class>/, test/<class>/ (or its .tar.gz); default $WHITEN_CIFAR10_DIR, "
        "then $KERAS_HOME/datasets",
    )
    p.add_argument(
        "--allow-unverified-pickle",
        action="store_true",
        help="cifar10: unpickle batches that do not match the official checksums",
    )
    p.add_argument("--no-report", action="store_true", help="skip writing tables and plots")
    p.add_argument("--quiet", action="store_true", help="no per-epoch progress bars")
    return p


def _split_list(text, allowed, flag):
    items = tuple(dict.fromkeys(s.strip() for s in text.split(",") if s.strip()))
    bad = [s for s in items if s not in allowed]
    if bad or not items:
        raise UsageError(
            f"{flag}: unknown {bad[0] if bad else 'empty'!r}; choose from {', '.join(allowed)}"
        )
    return items


def system_models(system: str) -> tuple[tuple, tuple]:
    """(the models a system takes, what `all` means for it)."""
    if system in IMAGE_SYSTEMS:
        return ("autoencoder",), ("autoencoder",)
    return tuple(m for m in MODEL_NAMES if m != "autoencoder"), PAPER_MODELS


def parse_args(argv=None) -> Config:
    argv = list(sys.argv[1:] if argv is None else argv)
    a = build_parser().parse_args(argv)
    image = a.system in IMAGE_SYSTEMS
    allowed, default = system_models(a.system)
    models = default if a.model == "all" else _split_list(a.model, allowed, "--model")
    loss_list = _split_list(a.loss, LOSS_NAMES, "--loss")
    if not a.no_baseline and "mse" not in loss_list:
        loss_list = ("mse",) + loss_list
    if a.ljb_weight is not None and not (a.ljb_weight >= 0 and np.isfinite(a.ljb_weight)):
        raise UsageError(f"--ljb-weight must be a finite number >= 0, got {a.ljb_weight}")
    for name in ("lb", "lf", "batch_size", "spatial_lag"):
        if getattr(a, name) is not None and getattr(a, name) < 1:
            raise UsageError(f"--{name.replace('_', '-')} must be >= 1")
    for name in ("epochs", "es_patience", "lr_patience"):
        if getattr(a, name) is not None and getattr(a, name) < 1:
            raise UsageError(f"--{name.replace('_', '-')} must be >= 1")
    if not image and not 1 <= a.lags < a.lf:
        raise UsageError(f"--lags must be between 1 and --lf - 1 = {a.lf - 1}, got {a.lags}")
    for name in ("dropout", "recurrent_dropout"):
        if not 0 <= getattr(a, name) < 1:
            raise UsageError(f"--{name.replace('_', '-')} must be in [0, 1)")
    if not 0 <= a.noise < 1:
        raise UsageError("--noise must be in [0, 1)")
    if a.l2 < 0:
        raise UsageError("--l2 must be >= 0")
    if a.lr is not None and not a.lr > 0:
        raise UsageError("--lr must be > 0")
    profile = (IMAGE_PROFILES if image else PROFILES)[a.profile]
    return Config(
        system=a.system,
        models=models,
        losses=loss_list,
        ljb_weight=a.ljb_weight,
        lags=a.lags,
        estimator=a.estimator,
        dropout=a.dropout,
        recurrent_dropout=a.recurrent_dropout,
        l2=a.l2,
        seeds=parse_seeds(a.seeds or profile.seeds),
        profile=a.profile,
        data_dir=a.data_dir,
        out=a.out,
        lb=a.lb,
        lf=a.lf,
        future_inputs=not a.no_future_inputs,
        lr=a.lr,
        batch_size=a.batch_size,
        epochs=a.epochs,
        es_patience=a.es_patience,
        lr_patience=a.lr_patience,
        jit_compile=a.jit_compile,
        noise=a.noise,
        spatial_lag=a.spatial_lag,
        cifar_dir=a.cifar_dir,
        allow_unverified_pickle=a.allow_unverified_pickle,
        report=not a.no_report,
        verbose=0 if a.quiet else 1,
        argv=tuple(argv),
    )


# ---- naming -------------------------------------------------------------------------------------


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
    if not cfg.future_inputs and SYSTEMS[cfg.system].inputs:
        name += "-pastinputs"
    return name


def loss_variant(cfg: Config, loss: str) -> str:
    """Folder name of a loss with its weight, e.g. 'mse', 'mse+ljb-w0.001'."""
    if loss == "mse":
        return "mse"
    name = f"{loss}-w{cfg.weight:g}"
    if cfg.image:
        return name + (f"-K{cfg.spatial_lag}" if cfg.spatial_lag != 2 else "")
    if cfg.lags != 5:
        name += f"-L{cfg.lags}"
    if cfg.estimator != "pooled":
        name += f"-{cfg.estimator}"
    return name


def run_dir(cfg: Config, model: str, loss: str, seed: int) -> Path:
    return (
        Path(cfg.out)
        / "runs"
        / cfg.system
        / model_variant(cfg, model)
        / loss_variant(cfg, loss)
        / f"seed{seed}"
    )


# ---- data ---------------------------------------------------------------------------------------


def ensure_data(cfg: Config) -> dict:
    """Load the system's splits, generating a simulated dataset on first use (never overwriting)."""
    path = cfg.data_path
    if cfg.system in SIMULATED and not path.exists():
        print(
            f"generating {path}/ (first use; python -m data_gen --system {cfg.system})", flush=True
        )
        generate_dataset(cfg.system, path, seed=0, progress=cfg.verbose > 0)
    return load_splits(cfg.system, path)


@dataclass
class Task:
    """What one run needs from its data: Keras arrays, and how to evaluate a trained model."""

    x: np.ndarray
    y: np.ndarray
    xv: np.ndarray
    yv: np.ndarray
    outputs: list
    normalization: dict
    evaluate: object  # evaluate(model, folder) -> {split: metrics}; may write files into folder


def prepare(cfg: Config, frames: dict) -> Task:
    """Time series: windows per split, the normalizer (training data only), Keras arrays."""
    import evaluate

    spec_sys = SYSTEMS[cfg.system]
    profile = profile_of(cfg)
    windows = {}
    for split, df in frames.items():
        try:
            windows[split] = make_windows(
                df, spec_sys.inputs, spec_sys.outputs, spec_sys.dt, cfg.spec, spec_sys.relative
            )
        except ValueError as exc:
            raise DataError(f"{split}: {exc}") from None
    train = windows["train"]
    u_train = (
        frames["train"][list(spec_sys.inputs)].to_numpy(float)
        if spec_sys.inputs
        else np.zeros((1, 0))
    )
    norm = Normalizer.fit(train.y_next, u_train)
    x, y = arrays(train, norm, cfg.spec)
    x, y = x[:: profile.train_stride], y[:: profile.train_stride]
    if profile.max_train_windows:
        x, y = x[: profile.max_train_windows], y[: profile.max_train_windows]
    xv, yv = arrays(windows["val"], norm, cfg.spec)
    if profile.max_eval_windows:
        xv, yv = xv[: profile.max_eval_windows], yv[: profile.max_eval_windows]

    def evaluate_all(model, folder):
        return {
            split: evaluate.evaluate_split(
                model,
                w,
                frames[split],
                norm,
                cfg.spec,
                spec_sys.inputs,
                spec_sys.outputs,
                spec_sys.relative,
                cfg.lags,
                profile.free_run_steps,
                profile.max_eval_windows,
            )
            for split, w in windows.items()
            if split != "train"
        }

    return Task(x, y, xv, yv, list(spec_sys.outputs), norm.to_dict(), evaluate_all)


def image_task(cfg: Config) -> Task:
    """CIFAR-10: the paper's 80/20 split of the training images, the 10,000 test images, pixels in
    [0, 1]; with --noise, inputs get fixed Gaussian noise (clipped to [0, 1]), targets stay clean.
    """
    import evaluate
    from data_gen import cifar10

    profile = profile_of(cfg)
    data = cifar10.load(cfg.cifar_dir, cfg.allow_unverified_pickle)
    order = np.random.default_rng(0).permutation(len(data["x_train"]))
    cut = int(round(0.8 * len(order)))
    idx = {"train": order[:cut], "val": order[cut:]}
    if profile.max_train_windows:
        idx["train"] = idx["train"][: profile.max_train_windows]
    if profile.max_eval_windows:
        idx["val"] = idx["val"][: profile.max_eval_windows]
    clean = {k: data["x_train"][v].astype(np.float32) / 255.0 for k, v in idx.items()}
    test = data["x_test"].astype(np.float32) / 255.0
    clean["test"] = test[: profile.max_eval_windows] if cfg.profile == "smoke" else test

    def noisy(split, x):
        if not cfg.noise:
            return x
        rng = np.random.default_rng([NOISE_SEED, ("train", "val", "test").index(split)])
        return np.clip(x + cfg.noise * rng.standard_normal(x.shape), 0.0, 1.0).astype(np.float32)

    inputs = {k: noisy(k, v) for k, v in clean.items()}
    source = data["source"]

    def evaluate_all(model, folder):
        out = {}
        for split in ("val", "test"):
            metrics, pred = evaluate.evaluate_images(
                model, inputs[split], clean[split], cfg.spatial_lag
            )
            out[split] = {**metrics, "data_source": source}
            if split == "test":  # eight fixed test images for the Figure 4 grid
                np.savez_compressed(
                    folder / "samples.npz",
                    clean=clean[split][:8],
                    input=inputs[split][:8],
                    reconstruction=pred[:8],
                )
        return out

    norm = {
        "pixels": "x / 255",
        "noise_sigma": cfg.noise,
        "noise_seed": NOISE_SEED,
        "data_source": source,
    }
    return Task(
        inputs["train"], clean["train"], inputs["val"], clean["val"], ["rgb"], norm, evaluate_all
    )


def _set_seed(seed: int):
    import keras

    keras.utils.set_random_seed(seed)
    if keras.backend.backend() == "tensorflow":
        import tensorflow as tf

        tf.config.experimental.enable_op_determinism()
        tf.get_logger().setLevel("ERROR")  # no retracing chatter from evaluation


def _run_config(cfg: Config, model: str, loss: str, seed: int, n_train: int) -> dict:
    d = asdict(cfg)
    d.update(models=None, losses=None, seeds=None, argv=list(cfg.argv))
    d.update(
        model=model,
        loss=loss,
        seed=seed,
        ljb_weight=cfg.weight if loss != "mse" else 0.0,
        learning_rate=cfg.learning_rate,
        profile_settings=asdict(profile_of(cfg)),
        batch_size=cfg.batch,
        model_variant=model_variant(cfg, model),
        loss_variant=loss_variant(cfg, loss),
        n_train_windows=n_train,
        command="python train.py " + " ".join(cfg.argv),
    )
    return d


def train_one(cfg: Config, model_name: str, loss_name: str, seed: int, data) -> dict:
    """Train, evaluate and save one run; returns its metrics (skips a finished run).

    The run is locked (`seed<k>.lock`, an advisory flock beside the run folder) so that two
    processes never train, resume or publish the same run at once; the second one gets a
    one-line error (exit 2) instead of interleaving its checkpoints with the first one's.
    """
    import fcntl

    final = run_dir(cfg, model_name, loss_name, seed)
    final.parent.mkdir(parents=True, exist_ok=True)
    lock_path = final.with_name(final.name + ".lock")
    with open(lock_path, "w") as lock:
        try:
            fcntl.flock(lock, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            raise UsageError(
                f"{final} is being trained by another process; wait for it or stop it"
            ) from None
        try:
            return _train_one_locked(cfg, model_name, loss_name, seed, data, final)
        finally:
            lock_path.unlink(missing_ok=True)


def _train_one_locked(cfg: Config, model_name, loss_name, seed, data, final: Path) -> dict:
    import keras

    import losses as losses_mod
    from checkpoint import RunCheckpoint
    from models import MODELS, ModelConfig

    if (final / "metrics.json").is_file():
        metrics = json.loads((final / "metrics.json").read_text())
        if metrics.get("status") == "ok":
            print(f"skip   {final} (finished)", flush=True)
            return metrics
        shutil.rmtree(final)  # a failed run is retried
    task = data
    x, y = task.x, task.y
    partial = final.with_name(final.name + ".partial")
    partial.mkdir(parents=True, exist_ok=True)
    profile = profile_of(cfg)
    write_json(_run_config(cfg, model_name, loss_name, seed, len(x)), partial / "config.json")
    write_json(task.normalization, partial / "normalization.json")

    _set_seed(seed)
    mcfg = ModelConfig(dropout=cfg.dropout, recurrent_dropout=cfg.recurrent_dropout, l2=cfg.l2)
    model = MODELS[model_name](mcfg, x.shape[1:], y.shape[1:])
    lags = cfg.spatial_lag if cfg.image else cfg.lags
    loss = losses_mod.get_loss(loss_name, cfg.weight, lags, cfg.estimator, spatial=cfg.image)
    model.compile(
        keras.optimizers.Adam(cfg.learning_rate), loss, metrics=["mse"], jit_compile=cfg.jit_compile
    )
    plateau = keras.callbacks.ReduceLROnPlateau(
        "val_loss", factor=0.5, patience=cfg.lr_patience or profile.lr_patience
    )
    early = keras.callbacks.EarlyStopping(
        "val_loss", patience=cfg.es_patience or profile.es_patience, restore_best_weights=True
    )
    ckpt = RunCheckpoint(partial / "backup", partial / "history.csv", early, plateau)
    callbacks = [plateau, early, keras.callbacks.TerminateOnNaN(), ckpt]  # ckpt last: see its doc
    epochs = cfg.epochs or profile.epochs
    start = time.perf_counter()
    model.fit(
        x,
        y,
        validation_data=(task.xv, task.yv),
        batch_size=cfg.batch,
        epochs=epochs,
        callbacks=callbacks,
        verbose=cfg.verbose,
        shuffle=True,
    )
    seconds = time.perf_counter() - start
    losses_seen = ckpt.history("loss")  # every epoch, also those before a resume
    base = {
        "system": cfg.system,
        "model": model_name,
        "loss": loss_name,
        "seed": seed,
        "model_variant": model_variant(cfg, model_name),
        "loss_variant": loss_variant(cfg, loss_name),
        "ljb_weight": cfg.weight if loss_name != "mse" else 0.0,
        "profile": cfg.profile,
        "outputs": task.outputs,
        "train_seconds": round(seconds, 2),
        "epochs_run": int(len(losses_seen)),
        "resumed": ckpt.resumed_from > 0,
    }
    if not np.all(np.isfinite(losses_seen)):
        metrics = {
            **base,
            "status": "failed",
            "reason": f"loss became NaN/inf at epoch {len(losses_seen)}",
        }
        write_json(metrics, partial / "metrics.json")
        ckpt.discard()
        _publish(partial, final)
        print(f"FAILED {final}: {metrics['reason']}", flush=True)
        return metrics
    val_hist = ckpt.history("val_loss")
    metrics = {
        **base,
        "status": "ok",
        "best_epoch": int(np.nanargmin(val_hist)) + 1 if val_hist.size else None,
        "n_params": int(model.count_params()),
        "splits": {},
    }
    metrics["splits"] = task.evaluate(model, partial)
    model.save(partial / "model.keras")
    write_json(metrics, partial / "metrics.json")
    ckpt.discard()
    _publish(partial, final)
    _summary(final, metrics)
    return metrics


def _publish(partial: Path, final: Path):
    if final.exists():
        shutil.rmtree(final)
    partial.rename(final)


def _summary(final: Path, m: dict):
    parts = [f"done   {final}  {m['epochs_run']} ep {m['train_seconds']:.0f}s"]
    for split in ("test_interp", "test_extrap"):
        if split in m["splits"]:
            s = m["splits"][split]
            parts.append(
                f"{split} rmse={np.mean(s['rmse']):.4g} sumAC={np.mean(s['sum_autocorr']):.3f}"
            )
    if "test" in m["splits"]:
        s = m["splits"]["test"]
        parts.append(f"test mse={s['mse']:.4g} Q2D={s['ljb_q2d']:.3g} psnr={s['psnr']:.2f}")
    print("  ".join(parts), flush=True)


def _check_writable(out: Path):
    try:
        out.mkdir(parents=True, exist_ok=True)
        probe = out / f".write-test-{os.getpid()}"
        probe.write_text("")
        probe.unlink()
    except OSError as exc:
        raise UsageError(f"--out {out}: not writable ({exc.strerror or exc})") from None


def recipe(cfg: Config) -> dict:
    """What a run folder's name does not say but its numbers depend on: the profile (epochs,
    patience, training-window stride), learning rate, batch size and patience overrides.
    `--epochs` is left out on purpose: raising it resumes or extends a run."""
    return {
        "profile": cfg.profile,
        "profile_settings": _without_seeds(asdict(profile_of(cfg))),
        "learning_rate": cfg.learning_rate,
        "batch_size": cfg.batch,
        "es_patience": cfg.es_patience,
        "lr_patience": cfg.lr_patience,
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
        diff = [k for k in want if stored.get(k) != want[k]]
        if diff:
            was = ", ".join(f"{k} {_short(stored.get(k))} (now {_short(want[k])})" for k in diff)
            return (
                f"{folder} was made with another recipe: {was}; "
                "pass another --out or remove that folder"
            )
    return None


def _without_seeds(settings: dict) -> dict:
    """Profile settings less the default seed list (which seeds run is not part of a recipe)."""
    return {k: v for k, v in settings.items() if k != "seeds"}


def _short(v):
    if isinstance(v, dict):
        return "{" + ", ".join(f"{k}={x}" for k, x in sorted(v.items()) if x is not None) + "}"
    return str(v)


def run(cfg: Config) -> list:
    """Every (model, loss, seed) of the config, then the system's report."""
    _check_writable(Path(cfg.out))
    jobs = [(m, lo, s) for m in cfg.models for lo in cfg.losses for s in cfg.seeds]
    for job in jobs:  # before any data is loaded or folder made
        conflict = recipe_conflict(cfg, *job)
        if conflict:
            raise UsageError(conflict)
    data = image_task(cfg) if cfg.image else prepare(cfg, ensure_data(cfg))
    results = []
    for i, (model, loss, seed) in enumerate(jobs, 1):
        print(
            f"[{i}/{len(jobs)}] {cfg.system} {model} {loss_variant(cfg, loss)} seed {seed}",
            flush=True,
        )
        results.append(train_one(cfg, model, loss, seed, data))
    if cfg.report:
        import report
        import reproduction

        written = report.build(Path(cfg.out), systems=[cfg.system])
        written.append(reproduction.build(Path(cfg.out), f"python -m report --out {cfg.out}"))
        for path in written:
            print(f"wrote  {path}")
    return results


def main(argv=None) -> int:
    try:
        cfg = parse_args(argv)
        run(cfg)
    except (UsageError, DataError) as exc:
        print(f"train.py: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("train.py: interrupted; run the same command again to resume", file=sys.stderr)
        return 130
    return 0


if __name__ == "__main__":
    sys.exit(main())
