"""The Python API: fit a model on DataFrames, predict k steps ahead, simulate, diagnose, save, load.

    from whiten import Identifier
    m = Identifier(formulation="simulation", loss="mse+ljb").fit(df, inputs=["u"], outputs=["y"])
    m.predict(df_test, steps=10)     # each sample predicted 10 steps earlier, aligned with df_test
    m.simulate(df_test)              # free run from the first lb samples, on the measured input
    m.residuals(df_test).plot()      # 1-step error ACF and error-input CCF, with 95% bands
    m.score(df_test)                 # every metric of the tables (RMSE per step, RRSE, free run)
    m.save("m.whiten"); m = Identifier.load("m.whiten")
    m = Identifier.from_run("mine/runs/mylog/narx/mse/seed0")  # a run folder train.py made
    Identifier(model="narx").fit(df, inputs=["u"], outputs=["y"])   # a classical peer

It is `train.py --system csv` as a function. `fit` checks the frames as a log's files are
checked, builds the `recipe.Config` the CLI builds from the same options (the same checks,
defaults and size rule; `Identifier.command` is that command line) and fits in memory with the
core (`core.fit_network`, or `core.fit_reference` for a peer), writing nothing; with `out=`
(a results root that `python -m report --out` reads) it is train.py's run store instead: the
frames as the log's files, trained by `train.train_one` or `train.run_references`. `predict`
and `simulate` call the fitted predictor alone; `score` and `residuals` compute every metric
with `predict.score_log`, the code of `predict.py`. Data conventions are the CSV path's: a `t`
column (if any) is the time, and a step of more than 1.5 sampling times starts a new episode;
without it the rows are consecutive samples. The API has no `--time`: a time column of another
name is renamed first (`df.rename(columns={"sampling_time": "t"})`), in the frames given to
`fit` and to `predict` alike. A train.py run made with `--time`, loaded by
`Identifier.from_run`, reads the time column under the log's own name, as predict.py does.

Bad input raises `InputError` (a `ValueError`) with the one line the CLI would print; a run
whose loss became NaN raises `RuntimeError`.
"""

from __future__ import annotations

import contextlib
import dataclasses
import io
import json
import os
import sys
import tempfile
import zipfile
from pathlib import Path

os.environ.setdefault("TF_CPP_MIN_LOG_LEVEL", "3")

import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402

from whiten.cli import check_writable  # noqa: E402
from whiten.data_gen import csv_log  # noqa: E402
from whiten.data_gen.io import InputError, atomic_write_text  # noqa: E402
from whiten.migration import FILLED, FORMAT, migrate, predated  # noqa: E402
from whiten.recipe import FORMULATIONS, PEERS, Config, check_options_act, ignored_options  # noqa: E402
from whiten.residuals import Residuals  # noqa: E402

__all__ = ["Identifier", "InputError", "Residuals"]

# The Config fields an Identifier takes as keyword options (the rest are set by fit).
OPTIONS = (
    "lb", "lf", "lags", "ljb_weight", "estimator", "dropout", "recurrent_dropout", "l2",
    "future_inputs", "nx", "horizon", "width", "rollout", "arx_linear", "delta", "lr",
    "batch_size", "epochs", "es_patience", "lr_patience", "stream", "jit_compile",
)  # fmt: skip
NETWORK_ONLY = ("width", "rollout", "arx_linear")  # options a peer's config cannot even hold
RESOLVED = ("ljb_weight", "batch_size")  # config.json holds what these resolved to
SAVED = "identifier.json"  # what `save` adds to the run's files: how to rebuild the Identifier


class Identifier:
    """One model of a log: a network of any formulation, or a classical peer.

    Args:
        formulation: "simulation" (the neural state-space model, trained on its simulation
            error), "onestep" or "window" (the paper's); ignored by the peers.
        model: the family ("mlp" by default; the window formulation also takes "dense",
            "rnn", "cnn", "lstm", "linear"), or a peer: "arx", "narx".
        loss: "mse", "mse+ljb" or "mse+ljb-scaled" (the networks; peers are least squares).
        seed: the run's seed (the same seed gives the same numbers on CPU).
        profile: "quick" (the default, sized by the log), "smoke" (seconds: two epochs, and
            the window families with 2 hidden layers) or "paper".
        verbose: print Keras' per-epoch progress.
        **options: any of `OPTIONS`, as train.py's flags of the same name (`lb=10`,
            `horizon=50`, `ljb_weight=1e-3`, `future_inputs=False`, ...).
    """

    def __init__(
        self,
        formulation: str = "simulation",
        model: str | None = None,
        loss: str = "mse",
        *,
        seed: int = 0,
        profile: str = "quick",
        verbose: bool = False,
        **options,
    ):
        unknown = sorted(set(options) - set(OPTIONS))
        if unknown:
            raise InputError(
                f"Identifier: unknown option {unknown[0]!r}; options are {', '.join(OPTIONS)}"
            )
        if formulation not in FORMULATIONS:
            raise InputError(
                f"Identifier: formulation {formulation!r}; one of {', '.join(FORMULATIONS)}"
            )
        self.formulation, self.model, self.loss = formulation, model or "mlp", loss
        self.seed, self.profile, self.verbose, self.options = seed, profile, verbose, options
        self.config_ = None  # the recipe.Config of the fitted run
        self.metrics_ = None  # its metrics.json: the validation and test splits' metrics
        self._folder = self._keep = self._model = self._fitted = None

    def __repr__(self):
        opts = "".join(f", {k}={v!r}" for k, v in self.options.items())
        what = f"model={self.model!r}" if self.peer else (
            f"formulation={self.formulation!r}, model={self.model!r}, loss={self.loss!r}"
        )  # fmt: skip
        return f"Identifier({what}, seed={self.seed}{opts})"

    @property
    def peer(self) -> bool:
        return self.model in PEERS

    # ---- fitting: the core, in memory (or the run store, with out=) ----

    def fit(self, data, inputs, outputs, *, val=None, test=None, out=None, name="log"):
        """Train on `data` (a DataFrame), choosing the epoch on `val` (default: the last 20% of
        `data`, as the CLI does with `--test` and no `--val`); `test` (default: `val`) is scored
        into `metrics_`. In memory: nothing is written (`core.fit_network`, or
        `core.fit_reference` for a peer). `out`: a results folder to keep the run in, as
        train.py keeps it (the frames as the log's files under `out/logs/<name>/`, the run
        folder, which `python -m report --out` reads); there, pass `test=` too, or its tables'
        test rows are the validation part. `name`: the log's name. Returns self."""
        inputs, outputs = _names(inputs), _names(outputs)
        checked = {}
        for role, frame in (("data", data), ("val", val), ("test", test)):
            if frame is not None:  # one line naming the argument, before anything is trained
                checked[role] = _check_frame(frame, role, inputs, outputs)
        if val is None:
            cut = (1 - csv_log.VAL_FRACTION, csv_log.VAL_FRACTION)
            checked["data"], checked["val"] = csv_log._cut(checked["data"], cut)
        checked.setdefault("test", checked["val"])
        if out is None:
            labels = {role: f"fit({role}=...)" for role in checked}
            cfg = self._config(None, name, inputs, outputs, labels)
            with contextlib.redirect_stdout(sys.stdout if self.verbose else io.StringIO()):
                fitted, cfg = self._fit(cfg, checked)
            self._use(fitted, cfg)
            return self
        paths = {role: Path(out) / "logs" / name / f"{role}.csv" for role in checked}
        cfg = self._config(out, name, inputs, outputs, paths)
        texts = {role: _log_text(checked[role]) for role in paths}
        for role, path in paths.items():
            if path.is_file() and path.read_text() != texts[role]:
                raise InputError(
                    f"fit(name={name!r}): {out} already holds a log of that name made from other "
                    "data; pass another name= or out="
                )
        for role, path in paths.items():
            atomic_write_text(path, texts[role])
        try:
            with contextlib.redirect_stdout(sys.stdout if self.verbose else io.StringIO()):
                folder, cfg = self._train(cfg)
        except InputError as exc:  # name the argument, not the working file
            message = str(exc)
            for role, path in paths.items():
                message = message.replace(str(path), f"fit({role}=...)")
            raise type(exc)(message) from None
        self._load(folder, cfg)
        return self

    def _fit(self, cfg: Config, frames: dict):
        """(core.Fitted, the config it was fitted under): the core on the frames in memory."""
        from whiten import core
        from whiten.recipe import sized
        from whiten.tasks import make_task

        task = make_task(cfg, frames)
        if self.peer:
            return core.fit_reference(cfg, task, self.model), cfg
        cfg = sized(cfg, task.n_train)  # the size rule, as train.run applies it
        fitted = core.fit_network(cfg, self.model, self.loss, self.seed, task)
        if fitted.metrics["status"] != "ok":
            raise RuntimeError(f"the run failed: {fitted.metrics.get('reason')}")
        return fitted, cfg

    def _config(self, out, name, inputs, outputs, paths) -> Config:
        from whiten.run_folders import reference_config

        fields = dict(
            system="csv",
            data=str(paths["data"]),
            val=str(paths["val"]),
            test=str(paths["test"]),
            inputs=",".join(inputs),
            outputs=",".join(outputs),
            name=name,
            model="all" if self.peer else self.model,
            loss="mse" if self.peer else self.loss,
            baseline=False,
            seeds=str(self.seed),
            profile=self.profile,
            **({"out": str(out)} if out is not None else {}),
            formulation="window" if self.peer else self.formulation,
            references=self.peer,
            report=False,
            quiet=not self.verbose,
            **{
                k: v for k, v in self.options.items() if not (self.peer and k in NETWORK_ONLY)
            },  # fmt: skip
        )
        try:
            cfg = Config(**fields, argv=tuple(_flags(fields)))
        except TypeError as exc:  # e.g. lb="10": a comparison of the checks fails
            raise InputError(f"Identifier: an option of the wrong type ({exc})") from None
        if self.peer:  # fitted as train.py fits the peers: no network option acts on them
            cfg = reference_config(cfg)
        else:  # an option that acts on none of its runs is refused, as train.py does
            check_options_act(cfg)
        if out is not None:
            check_writable(Path(out))
        return cfg

    def _train(self, cfg: Config) -> tuple[Path, Config]:
        from whiten import train
        from whiten.recipe import sized
        from whiten.run_folders import reference_dir, run_dir
        from whiten.tasks import make_task

        task = make_task(cfg)
        if self.peer:
            train.run_references(cfg, task, names=(self.model,))
            return reference_dir(cfg, self.model), cfg
        cfg = sized(cfg, task.n_train)  # the size rule, as train.run applies it
        train._check_conflicts([cfg])
        metrics = train.train_one(cfg, self.model, self.loss, self.seed, task)
        if metrics.get("status") != "ok":
            raise RuntimeError(f"the run failed: {metrics.get('reason')}")
        return run_dir(cfg, self.model, self.loss, self.seed), cfg

    @property
    def command(self) -> str:
        """The train.py command line that makes the fitted run from the working folder's log
        files (keep them with `fit(out=...)`). A peer's command fits it beside the default
        networks of that log, as train.py fits every peer. A run made before an option existed
        (`migration.predated`) gets the flag that keeps it as trained (e.g. `--no-arx-linear`), and
        one trained under an older size rule gets the batch, epochs and patience it had. Where
        its command trained other runs too (a log's defaults), that budget is this run's
        alone: the command is then made of the run's own options (`_this_run`)."""
        self._check_fitted()
        cfg = self.config_
        then = _rule_then(cfg, self._stored.get("n_train_windows"))
        if self.peer:
            return "python train.py " + " ".join(cfg.argv)
        if then and _trains_others(cfg):  # that budget is this run's: its own options alone
            return "python train.py " + " ".join(_flags(_this_run(cfg, self.loss, self.seed)))
        kept = [*_unstored_flags(cfg), *_flags(then)]
        return "python train.py " + " ".join([*cfg.argv, *kept])

    def _load(self, folder: Path, cfg: Config, norm_json: dict | None = None):
        """The run of a run folder (train.py's, `fit(out=...)`'s or a saved one's)."""
        from whiten import model_files

        if norm_json is None:
            norm_json = json.loads((folder / "normalization.json").read_text())
        stored, metrics = (json.loads((folder / f"{n}.json").read_text())
                           for n in ("config", "metrics"))  # fmt: skip
        self._hold(cfg, stored, metrics, model_files.load(folder), norm_json)
        self._folder = folder

    def _use(self, fitted, cfg: Config):
        """The run the core fitted in memory (`core.Fitted`)."""
        self._hold(cfg, fitted.config, fitted.metrics, fitted.model, fitted.normalization)
        self._fitted = fitted

    def _hold(self, cfg: Config, stored: dict, metrics: dict, model, normalization: dict):
        """Keep a fitted run: its config, metrics and model, scored as its training scored it."""
        from whiten import formulations, predict

        self._stored, self.metrics_, self.config_ = stored, metrics, cfg
        self._system = csv_log.system(cfg.log_spec, stored["log"]["dt"], ("test",))
        self._model, self._norm = formulations.scored_model(cfg, self._system, model,
                                                            normalization)  # fmt: skip
        self._prewhiten = predict.prewhitening(metrics)
        self._folder = self._fitted = None

    @property
    def history_(self) -> list[dict]:
        """One row per training epoch (epoch, learning_rate, loss, val_loss, ...) of the first
        stage (a `rollout=True` run's second stage is summarized in `metrics_["rollout"]`, and
        saved as its own history_rollout.csv); [] for a peer."""
        self._check_fitted()
        if self._fitted is not None:
            return list(self._fitted.history)
        path = self._folder / "history.csv"
        return pd.read_csv(path).to_dict("records") if path.is_file() else []

    def _check_fitted(self):
        if self._model is None:
            raise InputError("not fitted: call fit(...) first, or Identifier.load(path)")

    # ---- using it: predict.py's path ----

    def _log(self, data, label):
        """`data` read as predict.py reads a new log: the same checks (a frame needs the windows
        of the residual tests, `evaluate.MIN_WINDOWS`: 41 samples in one stretch with lb = lf =
        10); returns (system, the log's frame)."""
        from whiten import predict

        self._check_fitted()
        return predict.read_new_log(self.config_, self._stored, _as_log(data, label), label)

    def _scored(self, data, label):
        """predict.py's scores of `data` (every metric, the k-step and free-run frames)."""
        from whiten import predict

        system, df = self._log(data, label)
        return predict.score_log(
            self._model, self._norm, self.config_, system, df, self._prewhiten
        ), data.index

    def predict(self, data, steps: int | None = None) -> pd.DataFrame:
        """Each sample of `data` as predicted `steps` samples earlier (1..lf, default lf) from
        the lb samples before that and the measured input; a DataFrame with `data`'s index and
        one column per output. Every window of lb + lf samples is predicted, so the first
        lb + steps - 1 and the last lf - steps samples (and those around an episode's
        break) are NaN."""
        lf = self.config_.lf if self.config_ else None
        steps = lf if steps is None else steps
        if lf is not None and not (isinstance(steps, int | np.integer) and 1 <= steps <= lf):
            raise InputError(f"predict: steps must be an integer in 1..lf = {lf}, got {steps!r}")
        from whiten import predict

        system, df = self._log(data, "predict(data)")
        kstep = predict.kstep_predictions(self._model, self._norm, self.config_, system, df)
        outputs = self._system.outputs
        frame = kstep[[f"{y}_pred_{steps}" for y in outputs]].set_axis(list(outputs), axis=1)
        return frame.set_axis(data.index)

    def simulate(self, data) -> pd.DataFrame:
        """The free run: the model started from the first lb samples of `data`'s longest
        episode and then driven by the measured input alone, on its own outputs; a DataFrame
        with `data`'s index and one column per output, NaN before and after the run."""
        from whiten import predict

        system, df = self._log(data, "simulate(data)")
        free = predict.simulated(self._model, self._norm, self.config_, system, df)
        index = data.index
        if free is None:
            raise InputError(
                f"simulate(data): its longest episode is shorter than lb + lf = "
                f"{self.config_.lb + self.config_.lf} samples"
            )
        sim = pd.DataFrame(np.nan, index=index, columns=list(self._system.outputs))
        for name in self._system.outputs:
            sim.iloc[free.index, sim.columns.get_loc(name)] = free[f"{name}_sim"].to_numpy()
        return sim

    def score(self, data) -> dict:
        """Every metric of a split (`evaluate.evaluate_split`): RMSE per output and step,
        normalized RMSE, RRSE at 1 and lf steps, ΣAutoCorr, Ljung-Box, the 1-step error ACF and
        input CCF, and the free run's RMSE / RRSE over the longest episode."""
        (metrics, _, _), _ = self._scored(data, "score(data)")
        return metrics

    def residuals(self, data) -> Residuals:
        """The 1-step errors on `data` and their diagnostics (`Residuals.plot`)."""
        (metrics, kstep, _), index = self._scored(data, "residuals(data)")
        outputs = list(self._system.outputs)
        errors = pd.DataFrame(
            {y: kstep[y].to_numpy() - kstep[f"{y}_pred_1"].to_numpy() for y in outputs},
            index=index,
        )
        return Residuals(errors, metrics["onestep"], outputs, list(self._system.inputs))

    # ---- save / load ----

    def save(self, path) -> Path:
        """One file (a zip archive) with the run's model, normalization, config and metrics."""
        self._check_fitted()
        path = Path(path)
        if path.is_dir():
            raise InputError(f"save({path}): a folder; give the path of the file to write")
        check_writable(path.parent, "save")
        path.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", dir=path.parent)
        os.close(fd)
        try:
            with tempfile.TemporaryDirectory(prefix="whiten-") as files:
                folder = self._folder or _write_run(self._fitted, Path(files))
                with zipfile.ZipFile(tmp, "w", zipfile.ZIP_DEFLATED) as z:
                    for f in sorted(folder.iterdir()):
                        if f.is_file():
                            z.write(f, f.name)
                    z.writestr(SAVED, json.dumps(self._saved(), indent=1))
            os.replace(tmp, path)
        except BaseException:
            Path(tmp).unlink(missing_ok=True)
            raise
        return path

    def _saved(self) -> dict:
        fields = {f.name: getattr(self.config_, f.name) for f in dataclasses.fields(Config)}
        fields.pop("argv"), fields.pop("sized_keys")
        resolved = {"argv": list(self.config_.argv), "sized_keys": list(self.config_.sized_keys)}
        return {
            "identifier": {
                "formulation": self.formulation,
                "model": self.model,
                "loss": self.loss,
                "seed": self.seed,
                "profile": self.profile,
                **self.options,
            },
            "config": {**fields, **resolved, "format": FORMAT},  # `migration.migrate` reads it
        }

    @classmethod
    def from_run(cls, folder) -> Identifier:
        """A finished run folder that train.py made on a CSV log, ready to predict (nothing is
        retrained): a network's, or a peer's, such as the run a log's REPORT.md says to use.
        It is read as predict.py reads it (`predict.load_run`)."""
        from whiten import predict

        folder = Path(folder)
        cfg, stored, norm_json = predict.load_run(folder)
        if cfg.system != "csv":
            raise InputError(
                f"{folder}: a run of the built-in system {cfg.system}; the API takes runs on a "
                "CSV log (predict.py --run takes both)"
            )
        options = _given_options(cfg, stored["loss"])
        if stored["model"] in PEERS:  # as `fit` does: no network option acts on a peer
            options = {k: v for k, v in options.items() if k not in NETWORK_ONLY}
        else:  # trained under an older size rule: that budget, as options
            options.update(_rule_then(cfg, stored.get("n_train_windows")))
        m = cls(cfg.formulation, stored["model"], stored["loss"], seed=stored["seed"],
                profile=cfg.profile, **options)  # fmt: skip
        m._load(folder, cfg, norm_json)
        return m

    @classmethod
    def load(cls, path) -> Identifier:
        """An Identifier saved by `save`, ready to predict (nothing is retrained)."""
        path = Path(path)
        if not path.is_file():
            raise InputError(f"{path}: file not found")
        keep = tempfile.TemporaryDirectory(prefix="whiten-")
        try:
            with zipfile.ZipFile(path) as z:
                z.extractall(keep.name)
            saved = json.loads((Path(keep.name) / SAVED).read_text())
            args = dict(saved["identifier"])
            config = migrate(saved["config"])
            config.pop("format")
            config["argv"] = tuple(config["argv"])
            config["sized_keys"] = tuple(config["sized_keys"])
            cfg = Config(**config)
            for k, v in predated(saved["config"]).items():  # saved before the option: as trained
                if _decided_default(cfg, k) != v:
                    args[k] = v
            run = json.loads((Path(keep.name) / "config.json").read_text())
            args.update(_rule_then(cfg, run.get("n_train_windows")))  # an older size rule's
            m = cls(args.pop("formulation"), args.pop("model"), args.pop("loss"), **args)
            m._keep = keep
            m._load(Path(keep.name), cfg)
        except InputError:  # the saved options, refused as the CLI refuses them
            keep.cleanup()
            raise
        except (zipfile.BadZipFile, OSError, json.JSONDecodeError, KeyError, TypeError,
                ValueError):  # fmt: skip
            keep.cleanup()
            raise InputError(f"{path}: not a file written by Identifier.save") from None
        return m


def _write_run(fitted, folder: Path) -> Path:
    """The files of a run folder, from a run fitted in memory: what `save` archives."""
    from whiten import model_files
    from whiten.checkpoint import history_text
    from whiten.data_gen.io import write_json

    for name, d in (("config", fitted.config), ("metrics", fitted.metrics),
                    ("normalization", fitted.normalization)):  # fmt: skip
        write_json(d, folder / f"{name}.json")
    model_files.save(fitted.model, folder)
    for ckpt, name in zip(fitted.checkpoints, ("history.csv", "history_rollout.csv"), strict=False):
        if ckpt.rows:  # the first stage's, and a --rollout run's second stage's
            atomic_write_text(folder / name, history_text(ckpt.rows))
    return folder


def _names(cols) -> list:
    return [cols] if isinstance(cols, str) else [str(c) for c in cols]


def _check_frame(frame, role, inputs, outputs) -> pd.DataFrame:
    """The frame's t, inputs and outputs as floats, checked as a log file is."""
    if not isinstance(frame, pd.DataFrame):
        raise InputError(f"fit({role}=...): a pandas DataFrame, got {type(frame).__name__}")
    return csv_log.read_log(frame, inputs, outputs, label=f"fit({role}=...)")


def _log_text(frame: pd.DataFrame) -> str:
    """A checked frame as the log file the CLI reads, every float exact (17 digits)."""
    return frame.to_csv(index=False, float_format="%.17g")


def _as_log(frame, label: str) -> pd.DataFrame:
    if not isinstance(frame, pd.DataFrame):
        raise InputError(f"{label}: a pandas DataFrame, got {type(frame).__name__}")
    return frame.reset_index(drop=True)


def _flags(fields: dict):
    """The train.py flags that make `fields` (the Config), defaults left out; each flag as
    `cli.build_parser` names it (a switch's own, e.g. --no-report)."""
    for f in dataclasses.fields(Config):
        v = fields.get(f.name, f.default)
        if "help" not in f.metadata or v == f.default:
            continue
        flag = f.metadata["flag"] or "--" + f.name.replace("_", "-")
        if f.metadata["type"] is bool:  # --x / --no-x (default None: decided by the others)
            yield flag if v else "--no-" + flag[2:]
            continue
        yield from (flag,) if isinstance(f.default, bool) else (flag, str(v))


def _decided_default(cfg: Config, name: str):
    """What option `name` (one whose default None the other options decide) resolves to for
    `cfg` when not given."""
    return getattr(dataclasses.replace(cfg, **{name: None}), name)


def _unstored_flags(cfg: Config):
    """The flags that make today's train.py train `cfg`'s run as it was trained, for the options
    its command predates (`migration.FILLED`) whose default now differs for that run."""
    from whiten import train
    from whiten.recipe import parse_args

    try:
        plans = train.formulation_plans(parse_args(list(cfg.argv), check=False))
    except InputError:  # a command that no longer parses: nothing to add
        return
    now = next((p for p in plans if p.formulation == cfg.formulation), None)
    for k in {k for filled in FILLED.values() for k in filled}:
        if now is not None and getattr(now, k) != getattr(cfg, k):
            yield from _flags({k: getattr(cfg, k)})


def _trains_others(cfg: Config) -> bool:
    """Whether the command that trained `cfg`'s run trained other runs too (a log's defaults:
    two formulations, two losses, two seeds)."""
    from whiten import train
    from whiten.recipe import parse_args

    try:
        plans = train.formulation_plans(parse_args(list(cfg.argv), check=False))
    except InputError:  # a command that no longer parses: it is not given back
        return True
    return sum(len(train.plan_runs(p)) for p in plans) > 1


def _this_run(cfg: Config, loss: str, seed: int) -> dict:
    """The Config fields of `cfg`'s run of `loss` and `seed` alone (`cfg` is its formulation's
    and model's: `train.formulation_plans`), with the options that act on none of it (an MSE
    run's `ljb_weight`, a simulation run's `dropout`) at their defaults: as flags (`_flags`),
    the train.py command that trains that run and no other."""
    run = dataclasses.replace(cfg, loss=loss, baseline=False, seeds=str(seed))
    ignored = {k for k, _ in ignored_options(run)}
    fields = {f.name: f.default for f in dataclasses.fields(Config) if f.name in ignored}
    return {**dataclasses.asdict(run), **fields}


def _rule_then(cfg: Config, n_train: int | None) -> dict:
    """The size rule's values (`recipe.sized`) that `cfg`'s run was trained with, all of them,
    where today's rule gives its `n_train` training windows another budget (the rule changed
    since the run was made: e.g. the simulation model's batch 64 of 2026-12-22); else {}. As
    options, they make today's train.py train the run as it was."""
    from whiten.recipe import sized

    if not cfg.sized_keys or n_train is None:
        return {}
    blank = dataclasses.replace(cfg, **dict.fromkeys(cfg.sized_keys), sized_keys=())
    now = sized(blank, n_train)
    if all(getattr(now, k) == getattr(cfg, k) for k in cfg.sized_keys):
        return {}
    return {k: getattr(cfg, k) for k in cfg.sized_keys}


def _given_options(cfg: Config, loss: str) -> dict:
    """The `OPTIONS` a run was trained with (the values other than their defaults), so that a
    run loaded by `from_run` is the Identifier that fits it. Left out: the size rule's values,
    and the options config.json stores resolved (`RESOLVED`) unless its command gave them (read
    back by train.py's own parser, abbreviations and all), and those of its command that act
    on none of this run of `loss` (an MSE baseline's `ljb_weight`, a one-step run's `nx`)."""
    from whiten.recipe import parse_args

    try:
        command = parse_args(list(cfg.argv), check=False)
    except InputError:  # a command that no longer parses: nothing to add
        command = None
    fields = {f.name: f for f in dataclasses.fields(Config)}
    given = {}
    for k in OPTIONS:
        v = getattr(cfg, k) if k not in RESOLVED else getattr(command, k, None)
        default = fields[k].default
        if fields[k].metadata["type"] is bool:  # a default the other options decide
            default = _decided_default(cfg, k)
        if v is not None and v != default and k not in cfg.sized_keys:
            given[k] = v
    run = dataclasses.replace(cfg, loss=loss, baseline=False)  # `cfg` is of its model only
    ignored = {k for k, _ in ignored_options(run)}  # its command's, acting on other runs
    return {k: v for k, v in given.items() if k not in ignored}
