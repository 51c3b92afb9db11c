"""Run folders: a run's key, its folder names, and the recipe a finished folder was made with.

- `RunKey`: a run's identity as data (system, model, formulation, options, loss, weight, lags,
  estimator, seed), written by `train` into the run's metrics.json and read by the report from
  there; `model_variant` / `loss_variant` / `run_dir` name the folders from it, and nothing
  parses a folder name back.
- `recipe` / `recipe_conflict` / `same_log`: what a run's numbers depend on beyond its folder
  name, and the one-line refusal when a finished run was made otherwise.
"""

from __future__ import annotations

import dataclasses
import json
from dataclasses import dataclass, field
from pathlib import Path

from whiten.data_gen import csv_log
from whiten.recipe import MLP_WIDTH, ORACLES, REFERENCES, SIM_HORIZON, SIM_NX, score_lags
from whiten.runspec import LJB, Reference, RunSpec


def run_dir(out, run: RunSpec) -> Path:
    """A run's folder under the results root `out` (a reference's too: its `Reference` model)."""
    key = RunKey.of(run)
    folder = Path(out) / "runs" / key.system / key.model_variant / key.loss_variant
    return folder / f"seed{run.seed}"


def ensemble_dir(out, run: RunSpec, seeds) -> Path:
    """The folder of the mean of `seeds`' models of `run` (`ensemble`): its key's, with
    `seed<seeds>` named as --seeds writes them (`seed0-2`, `seed0,3,5`)."""
    key = dataclasses.replace(RunKey.of(run), members=len(seeds))
    folder = Path(out) / "runs" / key.system / key.model_variant / key.loss_variant
    return folder / f"seed{seeds_text(seeds)}"


def seeds_label(seed: int, members=None) -> str:
    """'seed 0', or 'mean of seeds 0-2' where the model is the mean of those seeds' models."""
    return f"mean of seeds {seeds_text(members)}" if members else f"seed {seed}"


def seeds_text(seeds) -> str:
    """(0, 1, 2) -> '0-2', (0, 3, 5) -> '0,3,5': as --seeds reads them."""
    seeds = list(seeds)
    if len(seeds) > 1 and seeds == list(range(seeds[0], seeds[-1] + 1)):
        return f"{seeds[0]}-{seeds[-1]}"
    return ",".join(map(str, seeds))


def reference_run(base: RunSpec, name: str) -> RunSpec:
    """The run of the reference `name` (a peer or an oracle) on `plan.reference_base`'s data."""
    return dataclasses.replace(base, model=Reference(name), seed=0)


def reference_dir(out, base: RunSpec, name: str) -> Path:
    """A peer's or an oracle's run folder: it depends on the window formulation, not on the
    networks' options."""
    return run_dir(out, reference_run(base, name))


@dataclass(frozen=True)
class RunKey:
    """A run's identity as data: written by `train` into its metrics.json (`key`), read by the
    report from there; the run's folder names are made from it (`model_variant`,
    `loss_variant`) and never parsed back.

    A field that does not act in the run holds its default (an MSE run's `lags`, a window
    run's `nx`, a simulation or linear run's `dropout`, a dense run's `recurrent_dropout`), so
    that two runs are the same row exactly when they share their folder names;
    `seed` is stored but not compared (the seeds of one row)."""

    system: str  # a built-in system, or a CSV log's --name
    model: str  # the family ("lstm", "mlp"), a peer ("arx", "narx") or an oracle
    formulation: str = "window"
    loss: str = "mse"  # one of LOSS_NAMES, or "none" (an oracle)
    weight: float = 0.0  # lambda; 0 for MSE
    lags: int = 5  # of the LJB term
    estimator: str = "pooled"
    seed: int = field(default=0, compare=False)
    dropout: float = 0.0
    recurrent_dropout: float = 0.0
    l2: float = 0.0
    lb: int = 10
    lf: int = 10
    future_inputs: bool = True  # False: the paper-literal inputs (a system with inputs only)
    nx: int = SIM_NX  # the simulation formulation's
    horizon: int = SIM_HORIZON
    width: int = MLP_WIDTH  # the mlp family's (every formulation)
    rollout: bool = False  # the one-step formulation's output-error training
    arx_linear: bool = False  # the one-step MLP's linear map fixed to the least-squares ARX fit
    process_noise: float = 0.0
    delta: bool = False
    image: bool = False
    noise: float = 0.0  # an image run's input noise
    spatial_lag: int = 2  # an image run's 2-D LJB lag
    members: int = 0  # > 0: the mean of that many seeds' models (`ensemble`), not one network

    @classmethod
    def of(cls, run: RunSpec) -> RunKey:
        """The key of one run: its model's and loss's options, the defaults where they have none."""
        loss, m, name = run.loss, run.model, run.family
        ljb = isinstance(loss, LJB)
        oracle = isinstance(m, Reference) and name in ORACLES
        common = dict(system=run.data.name, model=name, seed=run.seed,
                      loss="none" if oracle else loss.name,
                      weight=_named(loss.weight) if ljb else 0.0,
                      estimator=loss.estimator if ljb else "pooled")  # fmt: skip
        if run.data.image:
            return cls(**common, image=True, noise=_named(run.data.noise),
                       spatial_lag=loss.lags if ljb else 2)  # fmt: skip
        w = run.window
        return cls(
            **common,
            formulation=run.formulation,
            lags=loss.lags if ljb else 5,
            dropout=_named(getattr(m, "dropout", 0.0)),
            recurrent_dropout=_named(getattr(m, "recurrent_dropout", 0.0)),
            l2=_named(getattr(m, "l2", 0.0)),
            lb=w.lb,
            lf=w.lf,
            future_inputs=w.future_inputs or not run.data.inputs,
            nx=getattr(m, "nx", SIM_NX),
            horizon=getattr(m, "horizon", SIM_HORIZON),
            width=getattr(m, "width", MLP_WIDTH),
            rollout=getattr(m, "rollout", False),
            arx_linear=getattr(m, "arx_linear", False),
            process_noise=_named(run.data.process_noise),
            delta=w.delta,
        )

    def to_json(self) -> dict:
        return dataclasses.asdict(self)

    @classmethod
    def from_json(cls, d: dict) -> RunKey:
        return cls(**d)

    @property
    def options(self) -> tuple:
        """The model options as the folder name writes them: ('do0.1', 'rd0.25'), ('sim',)."""
        if self.image:
            return (f"noise{self.noise:g}",) if self.noise else ()
        out = []
        if self.dropout or self.recurrent_dropout:
            out.append(f"do{self.dropout:g}")
            if self.recurrent_dropout:
                out.append(f"rd{self.recurrent_dropout:g}")
        if self.l2:
            out.append(f"l2{self.l2:g}")
        if (self.lb, self.lf) != (10, 10):
            out += [f"lb{self.lb}", f"lf{self.lf}"]
        if not self.future_inputs:
            out.append("pastinputs")
        if self.formulation == "onestep":
            out.append("onestep")
            if self.arx_linear:
                out.append("arxlin")
            if self.rollout:
                out.append("rollout")
        if self.formulation == "simulation":
            out.append("sim")
            sim = (("nx", self.nx, SIM_NX), ("T", self.horizon, SIM_HORIZON))
            out += [f"{tag}{v}" for tag, v, default in sim if v != default]
        if self.width != MLP_WIDTH:
            out.append(f"wd{self.width}")
        if self.process_noise:
            out.append(f"pn{self.process_noise:g}")
        if self.delta:
            out.append("delta")
        if self.members:
            out.append(f"mean{self.members}")
        return tuple(out)

    @property
    def loss_options(self) -> tuple:
        """The loss options as the folder name writes them: ('L3',), ('window',), ('K3',)."""
        if self.loss in ("mse", "none"):
            return ()
        if self.image:
            return tuple(
                [f"K{self.spatial_lag}"] * (self.spatial_lag != 2)
                + [self.estimator] * (self.estimator != "pooled")
            )
        return tuple(
            [f"L{self.lags}"] * (self.lags != 5) + [self.estimator] * (self.estimator != "pooled")
        )

    @property
    def model_variant(self) -> str:
        return "-".join((self.model, *self.options))

    @property
    def loss_variant(self) -> str:
        if self.loss in ("mse", "none"):
            return self.loss
        return "-".join((f"{self.loss}-w{self.weight:g}", *self.loss_options))

    @property
    def score_lags(self) -> int:
        """The lags its residuals' ΣAutoCorr and Ljung-Box Q are taken over (`Window.score_lags`:
        1-5, fewer for a look-forward of 5 or less)."""
        return score_lags(self.lf)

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
        """Only options of the formulation (onestep, simulation, delta, look-back /
        look-forward), on the system's own data and inputs: such runs share the main tables
        with the plain ones."""
        others = self.dropout or self.recurrent_dropout or self.l2 or self.process_noise
        return not (others or self.noise) and self.future_inputs

    @property
    def regularizer(self) -> str | None:
        """'none', 'dropout' or 'l2' (the paper's regularizer study), else None."""
        bare = dataclasses.replace(self, dropout=0.0, recurrent_dropout=0.0, l2=0.0)
        if bare.options:
            return None
        if self.l2:
            return None if self.dropout or self.recurrent_dropout else "l2"
        return "dropout" if self.dropout or self.recurrent_dropout else "none"

    def with_loss(self, loss: str, weight: float = 0.0) -> RunKey:
        """The same model trained with another loss (the LJB options kept)."""
        return dataclasses.replace(self, loss=loss, weight=weight if loss != "mse" else 0.0)


def _named(x: float) -> float:
    """A float as its folder name writes it (`:g`): two runs in one folder get one key."""
    return float(f"{x:g}")


# ---- the recipe of a finished run -------------------------------------------------------------


BUDGET = ("learning_rate", "batch_size", "es_patience", "lr_patience", "check_every")


def recipe(run: RunSpec) -> dict:
    """What a run folder's name does not say but its numbers depend on: the profile (epochs,
    patience, training-window stride), learning rate, batch size and patiences, the plateau
    halving, the log, the batches' making, what keeps the weights. `epochs` is left out on
    purpose: raising it resumes or extends a run."""
    b = run.budget
    return {
        "profile": run.profile,
        "profile_settings": _without_seeds(dataclasses.asdict(run.settings)),
        "learning_rate": b.lr,
        "batch_size": b.batch_size,
        "es_patience": b.es_patience,
        "lr_patience": b.lr_patience,
        **({"log": log_recipe(run.data.log)} if run.data.log is not None else {}),
        **({"stream": run.data.stream} if run.data.stream != "auto" else {}),
        "plateau": {k: getattr(b, k) for k in PLATEAU},  # how its rate is halved
        # kept on the validation free run (the simulation model's default), checked so often
        **({"select": b.select, "check_every": b.check_every} if b.select != "loss" else {}),
    }


PLATEAU = ("lr_monitor", "lr_threshold", "lr_relative", "lr_floor")  # `Budget`'s halving


def recipe_conflict(out, run: RunSpec, budget: bool = True) -> str | None:
    """A one-line reason when a finished or interrupted run in this run's folder was made with
    another recipe (it would be skipped or resumed as if it were this one), else None.
    `budget=False`: before the size rule has sized the run, its budget is not compared. A
    reference trains nothing: one made otherwise is made again (`train.reference`)."""
    if run.budget is None:
        return None
    final = run_dir(out, run)
    want = recipe(run)
    if not budget:
        want = {k: v for k, v in want.items() if k not in BUDGET}
    for folder in (final, final.with_name(final.name + ".partial")):
        path = folder / "config.json"
        if not path.is_file():
            continue
        try:
            stored = _resolved(json.loads(path.read_text()))
        except json.JSONDecodeError:
            return f"{path}: not valid JSON; remove {folder}"
        # a recipe stored before its `plateau` entry (formats 1-3) is not compared on it: the
        # halving of those runs (`migration.PLATEAU_V3`) is today's rule, as a test checks
        # (test_selection: a version-3 run reads back with the plateau it trained with)
        diff = [k for k in want if not _same(k, stored.get(k), want[k])
                and (k != "plateau" or k in stored)]  # fmt: skip
        if diff:
            was = ", ".join(f"{k} {_short(stored.get(k))} (now {_short(want[k])})" for k in diff)
            return (
                f"{folder} was made with another recipe: {was}; "
                "pass another --out or remove that folder"
            )
    return None


def _resolved(stored: dict) -> dict:
    """A stored config's recipe entries as resolved: the profile's patience where the run was
    given none (a config.json made before they were stored resolved holds None)."""
    settings = stored.get("profile_settings") or {}
    out = {**stored, "profile_settings": _without_seeds(settings)}
    for k in ("es_patience", "lr_patience"):
        out[k] = stored.get(k) or settings.get(k)
    return out


def log_recipe(spec: csv_log.LogSpec) -> dict:
    """What a CSV log's runs depend on: its files (paths as given, and their contents), columns,
    decimation and split."""
    return {
        "files": {role: [path, _digest(path)] for role, path in spec.files.items()},
        "inputs": list(spec.inputs),
        "outputs": list(spec.outputs),
        "decimate": spec.decimate,
        "split": list(spec.split),
        "time": spec.time,  # None: t (a run made before --time stored none: the same)
    }


def _digest(path: str) -> str | None:
    import hashlib

    try:
        return hashlib.sha256(Path(path).read_bytes()).hexdigest()[:16]
    except OSError:
        return None


def same_log(run: RunSpec, stored: dict) -> bool:
    """Whether a stored run config (a reference's too) was made from this run's log (always
    true for a built-in system)."""
    log = run.data.log
    return log is None or _same("log", stored.get("log"), log_recipe(log))


def _same(key: str, stored, want) -> bool:
    """Whether a stored recipe entry is `want`; a log's files are the same by their contents
    (the digest), however their paths were spelled (`a/../logs/x.csv` is `logs/x.csv`)."""
    stored = _part(stored, want)
    if key == "log" and isinstance(stored, dict):
        stored, want = _by_contents(stored), _by_contents(want)
    return stored == want


def _by_contents(log: dict) -> dict:
    """A log recipe with each file named by its digest (by its path where it had none)."""
    files = {role: (digest or path) for role, (path, digest) in (log.get("files") or {}).items()}
    return {**log, "files": files}


def same_reference_settings(run: RunSpec, stored: dict) -> bool:
    """Whether a stored reference run (oracle or peer) was made with this run's profile
    settings, less the networks' size (`hidden_layers`, no setting of a reference's); a key that
    a run stored before its setting existed lacks is compared as None (`_part`)."""
    want = dataclasses.asdict(run.settings)
    want.pop("hidden_layers")
    return _part(stored.get("profile_settings"), want) == want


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
