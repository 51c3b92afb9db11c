"""One run's settings, typed per concern: what a run is, as opposed to a plan of runs.

    run = RunSpec(data=Data("pendulum"), window=Window(lb=10, lf=10),
                  loss=LJB(weight=1e-3), model=WindowNet("lstm", recurrent_dropout=0.25),
                  budget=Budget(lr=0.01, batch_size=512, epochs=15, es_patience=5,
                                lr_patience=3), profile="quick", seed=0)

`plan.expand` makes every run of a command (`command.Config`, the plan: lists of models, losses
and seeds, a profile, workers, an output folder), with the defaults and the size rule applied
once; the Python API makes its one run the same way. A run holds only what acts on it: a
setting that would be ignored cannot be written (`TypeError` at construction): an MSE loss
has no weight (`MSE` has no field), a simulation model no dropout, a dense network no recurrent
dropout, a linear one no dropout, a family other than the mlp no width.

A run's identity (`run_folders.RunKey.of(run)`) and its config.json (`to_json`, read back by
`from_json` and, for older runs, by `migration.migrate`) are made from it.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from pathlib import Path
from typing import ClassVar

from whiten.data_gen import SYSTEMS, csv_log
from whiten.data_gen.windows import WindowSpec
from whiten.recipe import (
    CSV,
    IMAGE_SYSTEMS,
    MLP_WIDTH,
    SIM_HORIZON,
    SIM_NX,
    Profile,
    profile_for,
    score_lags,
)


def _refuse(ok: bool, what: str):
    if not ok:
        raise TypeError(what)


@dataclass(frozen=True)
class Data:
    """Where a run's data come from: a built-in system, a CSV log (`log`), or CIFAR-10."""

    system: str
    log: csv_log.LogSpec | None = None  # --system csv
    data_dir: str | None = None  # a built-in system's dataset folder
    process_noise: float = 0.0  # the pendulum's unrecorded disturbance torque
    stream: str = "auto"  # cut training batches from the series (auto: a long training part)
    noise: float = 0.0  # cifar10: the inputs' Gaussian noise
    cifar_dir: str | None = None
    allow_unverified_pickle: bool = False

    def __post_init__(self):
        _refuse((self.log is not None) == (self.system == CSV), "Data: a log is --system csv's")
        _refuse(not self.process_noise or self.system == "pendulum",
                "Data: process_noise is the pendulum's")  # fmt: skip
        _refuse(self.image or not (self.noise or self.cifar_dir or self.allow_unverified_pickle),
                "Data: noise, cifar_dir and allow_unverified_pickle are cifar10's")  # fmt: skip

    @property
    def image(self) -> bool:
        return self.system in IMAGE_SYSTEMS

    @property
    def name(self) -> str:
        """The name of its runs, tables and figures (a CSV log's `--name`)."""
        return self.log.name if self.log is not None else self.system

    @property
    def inputs(self) -> tuple:
        return self.log.inputs if self.log is not None else tuple(SYSTEMS[self.system].inputs)

    @property
    def path(self) -> Path | None:
        if self.log is not None:
            return Path(self.log.data)
        if self.system == "dc_generator":
            return Path(self.data_dir) if self.data_dir else None
        pn = f"-pn{self.process_noise:g}" if self.process_noise else ""
        return Path(self.data_dir or Path("data") / f"{self.system}{pn}")


@dataclass(frozen=True)
class Window:
    """A time-series window: lb past samples, the next lf; `future_inputs`: the input over the
    look-forward is known; `delta`: every output as its change from the last observation."""

    lb: int = 10
    lf: int = 10
    future_inputs: bool = True
    delta: bool = False

    @property
    def spec(self) -> WindowSpec:
        return WindowSpec(self.lb, self.lf, self.future_inputs)

    @property
    def score_lags(self) -> int:
        return score_lags(self.lf)

    def relative(self, system) -> tuple:
        """The outputs windows express relative to the last observation."""
        return tuple(system.outputs) if self.delta else tuple(system.relative)


@dataclass(frozen=True)
class MSE:
    """The mean squared error alone."""

    name: ClassVar[str] = "mse"


@dataclass(frozen=True)
class LJB:
    """MSE + lambda LJB (`scaled`: MSE (1 + lambda LJB)), the Ljung-Box statistic over lags
    1..`lags` (an image's: the 2-D statistic of lag K = `lags`)."""

    weight: float
    lags: int = 5
    estimator: str = "pooled"
    scaled: bool = False

    @property
    def name(self) -> str:
        return "mse+ljb-scaled" if self.scaled else "mse+ljb"


@dataclass(frozen=True)
class WindowNet:
    """A network of one family in the window formulation (the paper's)."""

    family: str
    dropout: float = 0.0
    recurrent_dropout: float = 0.0
    l2: float = 0.0
    width: int = MLP_WIDTH
    hidden_layers: int | None = None  # None: the paper's 5 (the smoke profile's 2)
    formulation: ClassVar[str] = "window"

    def __post_init__(self):
        kind = type(self).__name__
        _refuse(not self.dropout or self.family != "linear", f"{kind}: linear has no dropout")
        _refuse(not self.recurrent_dropout or self.family in ("rnn", "lstm"),
                f"{kind}: recurrent_dropout is rnn's and lstm's")  # fmt: skip
        _refuse(self.width == MLP_WIDTH or self.family == "mlp", f"{kind}: width is the mlp's")


@dataclass(frozen=True)
class OneStepNet(WindowNet):
    """A one-step network run recursively over lf; `rollout`: refined on its own recursive
    predictions; `arx_linear`: the mlp's linear map fixed to the least-squares ARX fit."""

    rollout: bool = False
    arx_linear: bool = False
    formulation: ClassVar[str] = "onestep"

    def __post_init__(self):
        super().__post_init__()
        _refuse(not self.arx_linear or self.family == "mlp", "OneStepNet: arx_linear is the mlp's")


@dataclass(frozen=True)
class SimulationNet:
    """The neural state-space model (residual MLPs of `width` units), trained on its simulation
    error over `horizon` steps."""

    nx: int = SIM_NX
    horizon: int = SIM_HORIZON
    width: int = MLP_WIDTH
    family: ClassVar[str] = "mlp"
    formulation: ClassVar[str] = "simulation"


@dataclass(frozen=True)
class Autoencoder:
    """CIFAR-10's convolutional autoencoder."""

    family: ClassVar[str] = "autoencoder"
    formulation: ClassVar[str] = "window"


@dataclass(frozen=True)
class Reference:
    """A reference row: a classical peer (arx, narx: least squares, not trained) or an oracle."""

    name: str
    formulation: ClassVar[str] = "window"

    @property
    def family(self) -> str:
        return self.name


@dataclass(frozen=True)
class Budget:
    """How a network trains: Adam's initial rate, batch, epochs, the patiences of early
    stopping and of plateau halving, XLA, and what keeps its weights and stops it: `select`
    "loss" (the lowest validation loss) or "free_run" (the simulation model's: the lowest
    validation free-run error, `Task.free_run_error`, checked after each epoch); `check_every`:
    epochs of that many gradient steps (the epochs and patiences count them), else one pass.

    The plateau halving (`selection.plateau`): the rate is halved after `lr_patience` epochs in
    which the logged `lr_monitor` has not improved on its best by `lr_threshold`, absolute
    (`value < best - lr_threshold`, Keras' `min_delta`) or, `lr_relative`, a fraction of the
    best (`value < best (1 - lr_threshold)`), and never below `lr_floor` times the rate. The
    defaults are Keras' own (the validation loss, 1e-4 absolute, no floor)."""

    lr: float
    batch_size: int
    epochs: int
    es_patience: int
    lr_patience: int
    jit_compile: bool = False
    select: str = "loss"
    check_every: int | None = None
    lr_monitor: str = "val_loss"
    lr_threshold: float = 1e-4
    lr_relative: bool = False
    lr_floor: float = 0.0

    def __post_init__(self):
        _refuse(0.0 <= self.lr_threshold < (1.0 if self.lr_relative else float("inf")),
                "Budget: lr_threshold is at least 0 (below 1 where relative)")  # fmt: skip
        _refuse(0.0 <= self.lr_floor <= 1.0, "Budget: lr_floor is a fraction of the rate")

    @property
    def monitor(self) -> str:
        """The logged quantity that keeps the weights and stops the run."""
        return "val_free_run" if self.select == "free_run" else "val_loss"


NETS = {c.__name__: c for c in (WindowNet, OneStepNet, SimulationNet, Autoencoder, Reference)}


@dataclass(frozen=True)
class RunSpec:
    """One run: its data, window, loss, model (per formulation), budget, profile and seed;
    a reference row's (`Reference`) has no budget."""

    data: Data
    loss: MSE | LJB
    model: WindowNet | OneStepNet | SimulationNet | Autoencoder | Reference
    budget: Budget | None  # None: a reference (not trained)
    profile: str
    seed: int = 0
    window: Window | None = Window()  # None for an image

    def __post_init__(self):
        _refuse((self.window is None) == self.data.image, "RunSpec: a window is a time series'")
        _refuse(isinstance(self.model, Autoencoder) == self.data.image,
                "RunSpec: an image trains the autoencoder, a time series a network")  # fmt: skip
        _refuse((self.budget is None) == isinstance(self.model, Reference),
                "RunSpec: a network has a budget, a reference none")  # fmt: skip

    @property
    def formulation(self) -> str:
        return self.model.formulation

    @property
    def family(self) -> str:
        return self.model.family

    @property
    def settings(self) -> Profile:
        return profile_for(self.data.system, self.profile)

    @property
    def free_run_steps(self) -> int:
        """Samples of the free-run simulation: a CSV log's whole test file (its longest
        episode; the smoke profile's few samples in tests), else the profile's."""
        if self.data.system == CSV and self.profile != "smoke":
            return 10**12
        return self.settings.free_run_steps

    def to_json(self) -> dict:
        """The run as config.json stores it (`from_json` reads it back)."""
        d = dataclasses.asdict(self)
        d["loss"] = {"name": self.loss.name, **d["loss"]}
        d["model"] = {"kind": type(self.model).__name__, **d["model"]}
        if self.data.log is not None:
            d["data"]["log"] = _log_json(self.data.log)
        return d

    @classmethod
    def from_json(cls, d: dict) -> RunSpec:
        data = dict(d["data"])
        if data.get("log") is not None:
            log = dict(data["log"])
            data["log"] = csv_log.LogSpec(**{**log, "inputs": tuple(log["inputs"]),
                                             "outputs": tuple(log["outputs"]),
                                             "split": tuple(log["split"])})  # fmt: skip
        loss = dict(d["loss"])
        name = loss.pop("name")
        loss = MSE() if name == "mse" else LJB(**loss)
        model = dict(d["model"])
        model = NETS[model.pop("kind")](**model)
        window = Window(**d["window"]) if d.get("window") is not None else None
        budget = Budget(**d["budget"]) if d.get("budget") is not None else None
        return cls(data=Data(**data), loss=loss, model=model, budget=budget,
                   profile=d["profile"], seed=d["seed"], window=window)  # fmt: skip


def _log_json(log: csv_log.LogSpec) -> dict:
    d = dataclasses.asdict(log)
    return {k: list(v) if isinstance(v, tuple) else v for k, v in d.items()}
