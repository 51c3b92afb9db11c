"""The Python API: fit a model on DataFrames, predict k steps ahead, simulate, diagnose, save, load.

    from whiten import Identifier
    m = Identifier(formulation="simulation", loss="mse+ljb").fit(df, inputs=["u"], outputs=["y"])
    m.predict(df_test, steps=10)     # each sample predicted 10 steps earlier, aligned with df_test
    m.simulate(df_test)              # free run from the first lb samples, on the measured input
    m.residuals(df_test).plot()      # 1-step error ACF and error-input CCF, with 95% bands
    m.compare(df_test, other)        # measured vs free runs with each fit % (MATLAB's compare)
    m.score(df_test)                 # every metric of the tables (RMSE per step, RRSE, free run)
    m.save("m.whiten"); m = Identifier.load("m.whiten")
    m = Identifier(seeds=3).fit(df, ...)   # seeds 0-2, the one kept on validation; m.seeds_
    m = Identifier.from_run("mine/runs/mylog/narx/mse/seed0")  # a run folder train.py made
    Identifier(model="narx").fit(df, inputs=["u"], outputs=["y"])   # a classical peer

It is `train.py --system csv` as a function. `fit` checks the frames as a log's files are
checked, builds the plan the CLI builds from the same options (`command.Config`: the same
checks) and expands it into its one run as train.py does (`plan.expand`: the same defaults and
size rule; `config_` is that run, a `runspec.RunSpec`, and `command` the train.py line that
makes it alone) and fits it in memory with the core (`core.fit_network`, or
`core.fit_reference` for a peer), writing nothing; with `out=` (a results root that
`python -m report --out` reads) it is train.py's run store instead: the frames as the log's
files, trained by `train.train_one` or `train.reference`. `predict`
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
import io
import json
import numbers
import os
import sys
import tempfile
import zipfile
from pathlib import Path

os.environ.setdefault("TF_CPP_MIN_LOG_LEVEL", "3")

import pandas as pd  # noqa: E402

from whiten.cli import UsageError, check_writable  # noqa: E402
from whiten.command import Config, check_options_act  # noqa: E402
from whiten.data_gen import csv_log  # noqa: E402
from whiten.data_gen.io import InputError, atomic_write_text  # noqa: E402
from whiten.ensemble import averaged  # noqa: E402
from whiten.fitted_run import SAVED, FittedRun, _flags  # noqa: E402
from whiten.migration import FORMAT  # noqa: E402
from whiten.recipe import FORMULATIONS, PEERS  # noqa: E402
from whiten.residuals import Residuals  # noqa: E402

__all__ = ["Identifier", "InputError", "Residuals"]

TEST = "test_interp"  # the split `fit(test=...)` is scored as

# The Config fields an Identifier takes as keyword options (the rest are set by fit).
OPTIONS = (
    "lb", "lf", "lags", "ljb_weight", "estimator", "dropout", "recurrent_dropout", "l2",
    "future_inputs", "nx", "horizon", "width", "rollout", "arx_linear", "delta", "lr",
    "batch_size", "epochs", "es_patience", "lr_patience", "select", "check_every", "stream",
    "jit_compile",
)  # fmt: skip


class Identifier(FittedRun):
    """One model of a log: a network of any formulation, or a classical peer.

    Args:
        formulation: "simulation" (the neural state-space model, trained on its simulation
            error), "onestep" or "window" (the paper's); a peer has none (`train.py --model arx`).
        model: the family ("mlp" by default; the window formulation also takes "dense",
            "rnn", "cnn", "lstm", "linear"), or a peer: "arx", "narx".
        loss: "mse", "mse+ljb" or "mse+ljb-scaled" (the networks; peers are least squares).
        seed: the run's seed (the same seed gives the same numbers on CPU).
        seeds: train several seeds instead (`n`: seeds 0 to n-1, or a list) and keep the one
            with the lowest validation score (`peers.selection_score`, the score REPORT.md
            keeps a seed by); `seeds_` is then a table of every seed's validation score and
            validation and test free-run RRSE, and `seed_spread()` the test free run's median,
            min and max over them beside the kept seed's. `seed` becomes the kept seed (a kept
            mean's: its first member's).
            The simulation model's seeds are also averaged into one model (`ensemble`: the
            mean of their simulations, a row "mean" of `seeds_`), kept instead where its
            validation score is below the seeds' mean, as REPORT.md chooses between the two
            rows; `ensemble=False` keeps a seed.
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
        seeds: int | list | None = None,
        ensemble: bool = True,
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
        self.seeds, self.ensemble = _seed_list(seeds), ensemble
        if self.seeds is not None and (seed != 0 or self.peer):
            raise InputError("Identifier: seeds= trains a network's seeds in place of seed=; "
                             "give one of the two (a peer has no seed)")  # fmt: skip
        self.seeds_ = None  # with seeds: one row per seed (`means.seed_row`), the kept one marked
        self.config_ = None  # the fitted run (`runspec.RunSpec`): what acts on it, resolved
        self.metrics_ = None  # its metrics.json: the validation and test splits' metrics
        self._folder = self._keep = self._model = self._fitted = self._out = None
        self._task, self._keep_task = None, False  # while seeds= fits: the seeds' data

    def __repr__(self):
        opts = "".join(f", {k}={v!r}" for k, v in self.options.items())
        what = f"model={self.model!r}" if self.peer else (
            f"formulation={self.formulation!r}, model={self.model!r}, loss={self.loss!r}"
        )  # fmt: skip
        seeds = f", seeds={self.seeds!r}" if self.seeds is not None else ""
        return f"Identifier({what}, seed={self.seed}{seeds}{opts})"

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
        if self.seeds is not None:
            return self._fit_seeds(data, inputs, outputs, val=val, test=test, out=out, name=name)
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
            self._out = None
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
        self._out = out
        return self

    def _fit_seeds(self, data, inputs, outputs, **where):
        """`fit` once per seed of `seeds`; keeps the lowest validation score's run (the first
        of equals), or their mean (`means`), and the table of all of them in `seeds_`."""
        from whiten import means

        fits, rows, failed, task = [], [], None, None
        for seed in self.seeds:
            one = Identifier(self.formulation, self.model, self.loss, seed=seed,
                             profile=self.profile, verbose=self.verbose,
                             **self.options)  # fmt: skip
            one._keep_task = self.ensemble and task is None  # one copy of the data, for the mean
            try:
                fits.append(one.fit(data, inputs, outputs, **where))
                task = one._task if task is None else task
                rows.append(means.seed_row(seed, one.metrics_, TEST))
            except RuntimeError as exc:  # its loss became NaN: the worst, the others kept
                fits.append(None)
                rows.append({"seed": seed, "val_score": float("inf"), "val_free_run_rrse": None,
                             "test_free_run_rrse": None})  # fmt: skip
                failed = exc.with_traceback(None)  # its frames held that seed's data
        if all(m is None for m in fits):
            raise failed
        ok = [i for i, m in enumerate(fits) if m is not None]
        kept = min(ok, key=lambda i: rows[i]["val_score"])
        members = [fits[i] for i in ok if averaged(fits[i].metrics_)]  # as means.ensembles
        mean = self._mean_of(members, task) if self.ensemble and len(members) > 1 else None
        if mean is not None:  # REPORT.md's choice between the mean's row and the seeds' row
            fits.append(mean)
            rows.append(means.seed_row("mean", mean.metrics_, TEST))
            if means.keeps_mean(rows[-1], [rows[i] for i in ok]):
                kept = len(fits) - 1
        table = pd.DataFrame(rows).assign(kept=[i == kept for i in range(len(rows))])
        seeds = self.seeds
        self.__dict__.update(fits[kept].__dict__)
        self.seeds, self.seeds_, self._task = seeds, table, None
        return self

    def _mean_of(self, fits: list, task):
        """The mean of the fitted seeds' models (`means`), as an Identifier; None where the
        formulation is not averaged (`recipe.ensembled`: the simulation model). In memory, or
        with `out=` train.py's folder of the mean (`means.ensemble_folder`). `task`: the data
        the seeds share, which the first fitted seed kept (the others keep none)."""
        from whiten import means
        from whiten.recipe import ensembled

        first = fits[0]
        if not ensembled(first.config_):
            return None
        mean = Identifier(self.formulation, self.model, self.loss, seed=first.seed,
                          profile=self.profile, verbose=self.verbose, **self.options)  # fmt: skip
        with contextlib.redirect_stdout(sys.stdout if self.verbose else io.StringIO()):
            if first._out is None:
                members = [(m.config_, m._model, m.metrics_) for m in fits]
                mean._use(means.fit_ensemble(members, task), first.config_)
            else:
                jobs = [(m.config_, task) for m in fits]
                mean._load(means.ensemble_folder(jobs, first._out, not self.verbose),
                           first.config_)  # fmt: skip
        mean._out = first._out
        return mean

    def seed_spread(self) -> pd.DataFrame:
        """Per output, the test free-run RRSE's median, min and max over the seeds that kept a
        finite free run, beside the kept model's (a seed, or their mean) and its fit (%): how
        much the model owes to its seed. Needs `seeds=`."""
        self._check_fitted()
        if self.seeds_ is None:
            raise InputError("seed_spread(): fit with seeds= (several seeds) first")
        from whiten import means

        return means.spread(self.seeds_, self.metrics_["outputs"])

    def _fit(self, cfg: Config, frames: dict):
        """(core.Fitted, its run): the core on the frames in memory."""
        from whiten import core
        from whiten.tasks import make_task

        run, task = self._run(cfg, lambda first: make_task(first, frames))
        self._task = task if self._keep_task else None
        fitted = core.fit_run(run, task, argv=cfg.argv)  # a network, or a peer
        if fitted.metrics["status"] != "ok":
            raise RuntimeError(f"the run failed: {fitted.metrics.get('reason')}")
        return fitted, run

    def _run(self, cfg: Config, make):
        """(the one run of `cfg`, as train.py expands it, sized by its data; its task, `make`
        of the run's first, unsized form): a network's or a peer's (`--model arx`). Fixes
        TensorFlow's threads first, as train.py does (`pools.fix_threads`: a no-op where
        TensorFlow has run an op already), so that a fit gives train.py's numbers."""
        from whiten import plan, pools

        pools.fix_threads()
        (first,) = plan.expand(cfg)
        task = make(first)
        (run,) = plan.expand(cfg, lambda _: task.n_train)  # the size rule, as train.run applies it
        return run, task

    def _config(self, out, name, inputs, outputs, paths) -> Config:
        fields = dict(
            system="csv",
            data=str(paths["data"]),
            val=str(paths["val"]),
            test=str(paths["test"]),
            inputs=",".join(inputs),
            outputs=",".join(outputs),
            name=name,
            model=self.model,
            loss=self.loss,
            baseline=False,
            seeds=str(self.seed),
            profile=self.profile,
            **({"out": str(out)} if out is not None else {}),
            formulation=self.formulation,
            references=False,
            report=False,
            quiet=not self.verbose,
            **self.options,
        )
        try:
            cfg = Config(**fields, argv=tuple(_flags(fields)))
        except TypeError as exc:  # e.g. lb="10": a comparison of the checks fails
            raise InputError(f"Identifier: an option of the wrong type ({exc})") from None
        check_options_act(cfg)  # an option acting on none of its runs is refused, as in train.py
        if out is not None:
            check_writable(Path(out))
        return cfg

    def _train(self, cfg: Config) -> tuple[Path, object]:
        """(the run's folder, the run): train.py's run store around the core."""
        from whiten import train
        from whiten.run_folders import run_dir
        from whiten.tasks import make_task

        store = train.Store(cfg.out, tuple(cfg.argv), cfg.quiet)
        run, task = self._run(cfg, make_task)
        self._task = task if self._keep_task else None
        train._check_conflicts([run], store)
        metrics = train.keep(run, task, store)  # a network, or a peer
        if metrics.get("status") != "ok":
            raise RuntimeError(f"the run failed: {metrics.get('reason')}")
        return run_dir(store.out, run), run

    def _saved(self) -> dict:
        return {"identifier": {"formulation": self.formulation, "model": self.model,
                               "loss": self.loss, "seed": self.seed, "profile": self.profile,
                               **self.options},
                "format": FORMAT, **({} if self.seeds_ is None else
                                     {"seeds": self.seeds_.to_dict("records")})}  # fmt: skip

    @classmethod
    def from_run(cls, folder) -> Identifier:
        """A finished run folder that train.py made on a CSV log, ready to predict (nothing is
        retrained): a network's, or a peer's, such as the run a log's REPORT.md says to use.
        It is read as predict.py reads it (`predict.load_run`: its run, of any format,
        `migration.run_of`); its options are those that make that run (`options_`)."""
        from whiten import predict

        folder = Path(folder)
        run, stored = predict.load_run(folder)
        if run.data.log is None:
            raise InputError(
                f"{folder}: a run of the built-in system {run.data.system}; the API takes runs "
                "on a CSV log (predict.py --run takes both)"
            )
        m = cls("window" if run.budget is None else run.formulation, run.family, run.loss.name,
                seed=run.seed, profile=run.profile)  # fmt: skip
        m._load(folder, run)
        m.options = m.options_
        if folder.parent.parent.parent.parent.name == "runs":  # <out>/runs/<log>/<model>/<loss>/
            m._out = folder.parents[4]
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
                if not {SAVED, "config.json", "metrics.json"} <= set(z.namelist()):
                    raise KeyError(SAVED)  # not an archive `save` wrote
                z.extractall(keep.name)
            m = cls.from_run(keep.name)
            m._keep, m._out = keep, None
            seeds = json.loads((Path(keep.name) / SAVED).read_text()).get("seeds")
            if seeds:  # fitted with seeds=: the kept seed's run, and the table of them all
                m.seeds_ = pd.DataFrame(seeds)
                m.seeds = [s for s in m.seeds_["seed"] if s != "mean"]
        except (InputError, UsageError):  # the saved run, refused as predict.py refuses it
            keep.cleanup()
            raise
        except (zipfile.BadZipFile, OSError, json.JSONDecodeError, KeyError, TypeError,
                ValueError):  # fmt: skip
            keep.cleanup()
            raise InputError(f"{path}: not a file written by Identifier.save") from None
        return m


def _seed_list(seeds) -> list | None:
    """`seeds=` as a list of seeds (n: 0 to n-1), refused in one line unless 2 or more."""
    if seeds is None:
        return None
    whole = lambda s: isinstance(s, numbers.Integral) and not isinstance(s, bool)  # noqa: E731
    ok = whole(seeds) and seeds >= 2
    listed = isinstance(seeds, (list, tuple)) and all(whole(s) and s >= 0 for s in seeds)
    if not ok and not (listed and len(set(seeds)) == len(seeds) >= 2):
        raise InputError(f"Identifier: seeds={seeds!r}; a number of seeds (2 or more) or a list "
                         "of distinct seeds (>= 0)")
    return list(range(int(seeds))) if ok else [int(s) for s in seeds]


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
