"""A fitted run, as the Python API holds it: its model scored as training scored it, its
metrics and history; `predict` and `simulate` call the predictor alone, `score` and `residuals`
evaluate (predict.py's code), `save` writes one archive; `command` and `options_` are what makes
the run alone (`plan.options_of`). `api.Identifier` is a fitted run that can also fit.
"""

from __future__ import annotations

import dataclasses
import json
import os
import tempfile
import zipfile
from pathlib import Path

import numpy as np
import pandas as pd

from whiten.cli import check_writable
from whiten.command import Config
from whiten.data_gen import csv_log
from whiten.data_gen.io import InputError, atomic_write_text
from whiten.residuals import Residuals

SAVED = "identifier.json"  # what `save` adds to the run's files: how to rebuild the Identifier


class FittedRun:
    """A run that was fitted (in memory, or read from a run folder or a saved file)."""

    config_ = metrics_ = None  # the run (`runspec.RunSpec`) and its metrics.json
    _folder = _keep = _model = _fitted = _out = None

    @property
    def command(self) -> str:
        """The train.py command line that makes the fitted run, and no other, from its log files
        (the paths `fit(out=...)` kept them at; in memory, the frames' names): its data, its
        formulation, family, loss, seed and profile, and the options `options_` holds (a peer's:
        `--model arx` or `narx`, that peer alone)."""
        self._check_fitted()
        run = self.config_
        fields = {**_data_fields(run), **self._base(run), **self._members(), **self.options_}
        if self._out is not None:
            fields["out"] = str(self._out)
        return "python train.py " + " ".join(_flags(fields))

    @property
    def options_(self) -> dict:
        """The options (`OPTIONS`) that make the fitted run: its settings that are not their
        defaults, and its budget where it is not what the defaults and the size rule give it
        (a run trained under an older rule)."""
        from whiten import plan

        self._check_fitted()
        run = self.config_
        base = {**_data_fields(run), **self._base(run)}
        return plan.options_of(run, self._stored.get("n_train_windows"), base)

    def _members(self) -> dict:
        """The mean of several seeds' models (`ensemble`): the seeds train.py trains for it."""
        from whiten.run_folders import seeds_text

        members = (self.metrics_ or {}).get("members")
        return {"seeds": seeds_text(members)} if members else {}

    @staticmethod
    def _base(run) -> dict:
        """The Config fields that name the run's formulation, family, loss, seed and profile."""
        if run.budget is None:  # a peer alone (--model arx)
            return {"model": run.family, "profile": run.profile, "report": False}
        return {"formulation": run.formulation, "model": run.family, "loss": run.loss.name,
                "baseline": False, "seeds": str(run.seed), "profile": run.profile,
                "references": False, "report": False}  # fmt: skip

    def _load(self, folder: Path, run):
        """The run of a run folder (train.py's, `fit(out=...)`'s or a saved one's)."""
        from whiten import formulations

        stored, metrics = (json.loads((folder / f"{n}.json").read_text())
                           for n in ("config", "metrics"))  # fmt: skip
        system = self._hold(run, stored, metrics)
        self._model = formulations.load(folder, run, system)
        self._folder = folder

    def _use(self, fitted, run):
        """The run the core fitted in memory (`core.Fitted`): its predictor as it was scored."""
        self._hold(run, fitted.config, fitted.metrics)
        self._model, self._fitted = fitted.predictor, fitted

    def _hold(self, run, stored: dict, metrics: dict):
        """Keep a fitted run's settings and metrics; returns the system of its log."""
        from whiten import predict

        self._stored, self.metrics_, self.config_ = stored, metrics, run
        self._system = csv_log.system(run.data.log, stored["log"]["dt"], ("test",))
        self._prewhiten = predict.prewhitening(metrics)
        self._folder = self._fitted = None
        return self._system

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
        return predict.score_log(self._model, self.config_, system, df, self._prewhiten), data.index

    def predict(self, data, steps: int | None = None) -> pd.DataFrame:
        """Each sample of `data` as predicted `steps` samples earlier (1..lf, default lf) from
        the lb samples before that and the measured input; a DataFrame with `data`'s index and
        one column per output. Every window of lb + lf samples is predicted, so the first
        lb + steps - 1 and the last lf - steps samples (and those around an episode's
        break) are NaN."""
        lf = self.config_.window.lf if self.config_ else None
        steps = lf if steps is None else steps
        if lf is not None and not (isinstance(steps, int | np.integer) and 1 <= steps <= lf):
            raise InputError(f"predict: steps must be an integer in 1..lf = {lf}, got {steps!r}")
        from whiten import predict

        system, df = self._log(data, "predict(data)")
        kstep = predict.kstep_predictions(self._model, self.config_, system, df)
        outputs = self._system.outputs
        frame = kstep[[f"{y}_pred_{steps}" for y in outputs]].set_axis(list(outputs), axis=1)
        return frame.set_axis(data.index)

    def simulate(self, data) -> pd.DataFrame:
        """The free run: the model started from the first lb samples of `data`'s longest
        episode and then driven by the measured input alone, on its own outputs; a DataFrame
        with `data`'s index and one column per output, NaN before and after the run."""
        return self._simulated(data, "simulate(data)")

    def _simulated(self, data, label: str) -> pd.DataFrame:
        from whiten import predict

        system, df = self._log(data, label)
        free = predict.simulated(self._model, self.config_, system, df)
        index = data.index
        if free is None:
            raise InputError(
                f"{label}: its longest episode is shorter than lb + lf = "
                f"{self.config_.window.lb + self.config_.window.lf} samples"
            )
        sim = pd.DataFrame(np.nan, index=index, columns=list(self._system.outputs))
        for name in self._system.outputs:
            sim.iloc[free.index, sim.columns.get_loc(name)] = free[f"{name}_sim"].to_numpy()
        return sim

    def compare(self, data, *others: FittedRun, path=None):
        """MATLAB's `compare`: the measured output of `data` against this model's free run and
        each of `others`' (fitted runs of the same outputs, e.g. a peer), over the samples they
        all simulate, each model's fit `100 (1 - ||y - ŷ|| / ||y - ȳ||)` % in the legend, a
        zoom and the error below (`whiten.compare.figure`). Returns the matplotlib Figure;
        `path`: also written there as a PNG."""
        from whiten import compare

        sims = {}
        for m in (self, *others):
            if list(m._system.outputs) != list(self._system.outputs):
                raise InputError("compare: every model must have the same outputs")
            label = m._label()
            name = label if label not in sims else f"{label} ({len(sims) + 1})"
            sims[name] = m._simulated(data, "compare(data)")
        rows = np.flatnonzero(np.all([s.notna().all(axis=1) for s in sims.values()], axis=0))
        outputs = list(self._system.outputs)
        measured = _as_log(data, "compare(data)").iloc[rows]
        if "t" not in measured:
            measured = measured.assign(t=rows.astype(float))
        sims = {k: s.iloc[rows].set_axis(measured.index).add_suffix("_sim")
                for k, s in sims.items()}  # fmt: skip
        return compare.figure(measured, sims, outputs, path, "measured and free-run simulation")

    def _label(self) -> str:
        """The model's name in a legend: its folder's name (`RunKey`), loss and seed."""
        from whiten.run_folders import RunKey, seeds_label

        self._check_fitted()
        key, run = RunKey.of(self.config_), self.config_
        if run.budget is None:
            return key.model_variant
        members = (self.metrics_ or {}).get("members")
        return f"{key.model_variant} {key.loss_variant} {seeds_label(run.seed, members)}"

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
                    for f in _run_files(folder):
                        z.write(f, f.relative_to(folder).as_posix())
                    z.writestr(SAVED, json.dumps(self._saved(), indent=1))
            os.replace(tmp, path)
        except BaseException:
            Path(tmp).unlink(missing_ok=True)
            raise
        return path


def _write_run(fitted, folder: Path) -> Path:
    """The files of a run folder, from a run fitted in memory: what `save` archives."""
    from whiten import compare
    from whiten.checkpoint import history_text
    from whiten.data_gen.io import write_json

    for name, d in (("config", fitted.config), ("metrics", fitted.metrics)):
        write_json(d, folder / f"{name}.json")
    fitted.predictor.save(folder)  # its model file and normalization.json
    compare.write_free_runs(fitted.free_runs, folder)
    for ckpt, name in zip(fitted.checkpoints, ("history.csv", "history_rollout.csv"), strict=False):
        if ckpt.rows:  # the first stage's, and a --rollout run's second stage's
            atomic_write_text(folder / name, history_text(ckpt.rows))
    return folder


def _run_files(folder: Path) -> list:
    """A run folder's own files: those beside its config.json, and an ensemble's members'
    (`ensemble.MEMBERS`); not what predict.py wrote into it."""
    from whiten.ensemble import MEMBERS

    members = sorted((folder / MEMBERS).rglob("*")) if (folder / MEMBERS).is_dir() else []
    return [f for f in [*sorted(folder.iterdir()), *members] if f.is_file()]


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


def _data_fields(run) -> dict:
    """The Config fields of a run's CSV log (its files as given, columns and reading)."""
    log = run.data.log
    fields = dict(system="csv", data=log.data, val=log.val, test=log.test,
                  test_extrap=log.test_extrap, inputs=",".join(log.inputs),
                  outputs=",".join(log.outputs), name=log.name, decimate=log.decimate,
                  time=log.time)  # fmt: skip
    if tuple(log.split) != tuple(csv_log.DEFAULT_SPLIT) and not (log.val and log.test):
        fields["split"] = ",".join(f"{x:g}" for x in log.split)
    return fields
