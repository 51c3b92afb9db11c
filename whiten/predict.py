"""Use a trained run on a new log: the same metrics, residual figures and a CSV of predictions.

    python predict.py --run results/runs/mylog/lstm/mse/seed0 --data new_log.csv
    python predict.py --run results/runs/dc_generator/mlp-onestep/mse/seed0 --data log.csv \\
        --out evaluations/dcg
    python predict.py --run results/runs/mylog/narx/mse/seed0 --data new_log.csv   # a peer

The run is a network's (its `model.keras`), the mean of several seeds' simulation models (a
`runs/<log>/mlp-sim-meanK/<loss>/seed0-K/` folder: `members.json` and each member's files under
`members/`, `whiten.ensemble`) or a classical peer's, ARX or NARX (its `peer.json`: the fitted
terms and coefficients; REPORT.md names the run to use, whichever of these it is).
Nothing is retrained: the model and the run's `normalization.json` (training statistics) are
applied to the new file, which must have the run's input and output columns (others are ignored)
and its sampling time after the run's `--decimate`; otherwise the command stops with one line
(exit code 2) and writes nothing. The whole file is one test split. Written, into `--out`
(default `<run>/on_<file stem>/`, built in a temporary folder and renamed when complete):

- `metrics.json`: the metrics of `evaluate.evaluate_split` (RMSE per step, ΣAutoCorr, Ljung-Box,
  RRSE, free run over the file's longest episode), as a run's metrics.json holds per split;
- `predictions_kstep.csv`: per sample t (a log's time column, by the log's name for it), the
  measured outputs and `<y>_pred_<j>`, the prediction of that sample made j steps earlier
  (j = 1..lf), empty where no window ends j steps before;
- `predictions_free_run.csv`: t, the measured outputs and `<y>_sim`, the model simulated on its
  own outputs from the first window of the longest episode;
- `residual_acf.png`, `input_ccf.png`, `compare.png` (the measured output and the free run, with
  the zoom, the error and the fit: `whiten.compare`).
"""

from __future__ import annotations

import dataclasses
import json
import os
import shutil
import sys
import tempfile
from dataclasses import dataclass, field
from pathlib import Path

os.environ.setdefault("TF_CPP_MIN_LOG_LEVEL", "3")

import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402

from whiten import compare, diagnostics, ensemble, evaluate, formulations  # noqa: E402
from whiten.cli import UsageError, check_writable, from_argv, opt  # noqa: E402
from whiten.data_gen import SYSTEMS, DataError, csv_log  # noqa: E402
from whiten.data_gen.io import write_csv, write_json  # noqa: E402
from whiten.data_gen.windows import make_windows  # noqa: E402
from whiten.migration import run_of  # noqa: E402
from whiten.recipe import CSV, ORACLES  # noqa: E402
from whiten.run_folders import seeds_label, seeds_text  # noqa: E402
from whiten.runspec import RunSpec  # noqa: E402


@dataclass(frozen=True)
class PredictConfig:
    run: str | None = opt(
        None,
        "required: a finished run folder: a network's (holds model.keras), the mean of several "
        "seeds' (holds members.json and members/) or a peer's, ARX or NARX (holds peer.json)",
        type=str,
    )
    data: str | None = opt(
        None, "required: the new log (CSV with the run's input and output columns)", type=str
    )
    out: str | None = opt(None, "output folder (default: <run>/on_<file stem>)", type=str)
    argv: tuple = field(default=(), compare=False)

    def __post_init__(self):
        if not self.run or not self.data:
            raise UsageError("--run and --data are required")


def _json(path: Path) -> dict:
    """A run file's JSON object, or a one-line UsageError."""
    try:
        out = json.loads(path.read_text())
    except (json.JSONDecodeError, UnicodeDecodeError) as exc:
        raise UsageError(
            f"{path}: not a run's JSON ({exc}); --run must name a run folder"
        ) from None
    if not isinstance(out, dict):
        raise UsageError(f"{path}: not a run's JSON object; --run must name a run folder")
    return out


def load_run(folder: Path):
    """(RunSpec, config.json) of a finished network or peer run (its normalization.json read
    as a JSON object: `formulations.load` reads it with the model); the stored config carries
    the run's `model`, `loss` and `seed` (a peer's from its metrics.json)."""
    for name in ("config.json", "metrics.json", "normalization.json"):
        if not (folder / name).is_file():
            raise UsageError(f"{folder}: no {name}; --run must name a finished run folder")
    stored, metrics = (_json(folder / name) for name in ("config.json", "metrics.json"))
    lacking = [k for k in ("system", "model") if k not in stored]
    lacking += [k for k in ("seed", "loss") if k not in {**metrics, **stored}]  # a peer's: metrics
    if lacking or (stored["system"] == CSV and "log" not in stored):
        raise UsageError(
            f"{folder}: config.json names no {(lacking or ['log'])[0]}; --run must name a run "
            "folder"
        )
    if metrics.get("status") != "ok":
        raise UsageError(f"{folder}: the run failed ({metrics.get('reason')}); nothing to use")
    if stored.get("reference"):
        if stored.get("model") in ORACLES:
            raise UsageError(
                f"{folder}: an oracle run (the system's own simulator started from the "
                "dataset's states), not a model to apply to a new log"
            )
        if not (folder / "peer.json").is_file():
            raise UsageError(
                f"{folder}: a peer run made before its fitted model was stored (no peer.json); "
                "fit it again with its train.py command (config.json) into another --out"
            )
        _json(folder / "normalization.json")
        stored = {**stored, **{k: metrics[k] for k in ("loss", "seed")}}
        return peer_run(folder, stored), stored
    if ensemble.is_ensemble(folder):
        lacking = [k for k in ensemble.seeds_of(folder)
                   if not (ensemble.member_dir(folder, k) / "model.keras").is_file()]  # fmt: skip
        if lacking:  # committed runs keep no weights (.gitignore)
            raise UsageError(
                f"{folder}: the mean of seeds {seeds_text(ensemble.seeds_of(folder))} holds no "
                f"model.keras for seed{'s' * (len(lacking) > 1)} {seeds_text(lacking)}; train "
                "them again with its train.py command (config.json) into another --out"
            )
    elif not (folder / "model.keras").is_file():
        raise UsageError(f"{folder}: no model.keras; --run must name a finished run folder")
    run = run_of(stored)
    if run.data.image:
        raise UsageError(f"{folder}: an image run; predict.py takes time-series runs")
    _json(folder / "normalization.json")
    return run, stored


def peer_run(folder: Path, stored: dict) -> RunSpec:
    """The run of a peer's folder (`migration.run_of`: an older one's, from its train.py command),
    checked against what its config.json says it was fitted on."""
    try:
        run = run_of(stored)
    except UsageError as exc:
        raise UsageError(f"{folder}: its train.py command no longer parses ({exc})") from None
    w, log = run.window, run.data.log
    made = [run.data.name, w.lb, w.lf, w.future_inputs]
    was = [stored["system"], stored["lb"], stored["lf"], stored["future_inputs"]]
    if log is not None:  # the log's columns and reading, not its files (which may be gone)
        stored_log = stored.get("log", {})
        made += [list(log.inputs), list(log.outputs), log.decimate, log.time]
        was += [stored_log.get(k) for k in ("inputs", "outputs", "decimate", "time")]
    if made != was:
        raise UsageError(f"{folder}: its train.py command does not make this run")
    return run


def read_new_log(run: RunSpec, stored: dict, path, label: str | None = None):
    """The new file (or a DataFrame, named `label`) as the run's system sees it:
    (System, DataFrame), or a DataError."""
    log = run.data.log
    if log is not None:
        inputs, outputs, decimate, dt = log.inputs, log.outputs, log.decimate, stored["log"]["dt"]
    else:
        system = SYSTEMS[run.data.system]
        inputs, outputs, decimate, dt = system.inputs, system.outputs, 1, system.dt
    time = log.time if log is not None else None
    df = csv_log.read_log(path, inputs, outputs, decimate, log is not None, label, time)
    path = label or path
    got = csv_log.sampling_time(df)
    if len(df) > 1 and not np.isclose(got, dt, rtol=csv_log.SAME_DT):
        raise DataError(
            f"{path}: sampled every {got:g} after decimation by {decimate}; the run was trained "
            f"on samples every {dt:g}"
        )
    if log is not None:
        df = csv_log.regular(df, dt)
    csv_log.check_windows(str(path), {"": df}, dt, run.window.lb, run.window.lf,
                          evaluate.MIN_WINDOWS)  # fmt: skip
    if log is None:  # a built-in system's file: episodes where t restarts, exact grid
        return dataclasses.replace(SYSTEMS[run.data.system], splits=("test",)), df
    return csv_log.system(log, dt, ("test",)), df


def training_prewhitening(folder: Path):
    """The input prewhitening filters the run of a folder was scored with (`prewhitening`)."""
    return prewhitening(json.loads((folder / "metrics.json").read_text()))


def prewhitening(metrics: dict):
    """The input prewhitening filters a run was scored with (fitted on its training input,
    stored in its metrics), or None for a run made before they were stored."""
    splits = metrics.get("splits", {})
    return next((s["onestep"]["prewhiten"] for s in splits.values()
                 if "prewhiten" in s.get("onestep", {})), None)  # fmt: skip


def predict(a: PredictConfig) -> Path:
    folder = Path(a.run)
    run, stored = load_run(folder)
    system, df = read_new_log(run, stored, a.data)
    out = Path(a.out) if a.out else folder / f"on_{Path(a.data).stem}"
    if out.exists():
        raise UsageError(f"{out} exists; remove it or pass another --out")
    check_writable(out)
    model = formulations.load(folder, run, system)
    metrics, kstep, free = score_log(model, run, system, df, training_prewhitening(folder))
    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(prefix=f".{out.name}.", dir=out.parent))
    try:
        about = {
            "run": a.run,
            "data": a.data,
            "samples": len(df),
            "model": stored["model"],
            "loss": stored["loss"],
            "seed": stored["seed"],
            **({"members": stored["members"]} if "members" in stored else {}),
            "outputs": list(system.outputs),
            "command": "python predict.py " + " ".join(a.argv),
        }
        write_json({**about, "splits": {"test": metrics}}, tmp / "metrics.json")
        named = run.data.log.time if run.data.log is not None else None
        time = {"t": named} if named else {}  # the log's name for its time column
        write_csv(kstep.rename(columns=time), tmp / "predictions_kstep.csv")
        if free is not None:
            write_csv(free.rename(columns=time), tmp / "predictions_free_run.csv")
            which = seeds_label(stored["seed"], stored.get("members"))
            label = f"{stored['model']} {stored['loss']} {which}"
            compare.figure(free, {label: free}, system.outputs, tmp / "compare.png",
                           f"{Path(a.data).name}: measured and free-run simulation", time.get("t"))
        figures(metrics, system, tmp, a.data)
        tmp.rename(out)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    return out


def score_log(model, run: RunSpec, system, df, prewhiten=None):
    """`(metrics, k-step frame, free-run frame or None)` of a predictor on one log (`df` as
    `read_new_log` returns it): the metrics of `evaluate.evaluate_split` over every window and
    the whole longest episode, `kstep_frame`'s predictions and `free_run_frame`'s free run."""
    w = _windows(run, system, df)
    kept = {}
    scoring = _scoring(run, system, prewhiten=prewhiten)
    metrics = evaluate.evaluate_split(model, evaluate.Split(w, df), scoring, keep=kept)
    kstep = kstep_frame(df, w, _physical(kept["pred_norm"], model.norm, w), system.outputs)
    free = evaluate.free_run_frame(df, system.outputs, run.window.lb, kept["segment"], kept["sim"])
    return metrics, kstep, free


def kstep_predictions(model, run: RunSpec, system, df) -> pd.DataFrame:
    """`kstep_frame` of a predictor on one log, computing no metric."""
    w = _windows(run, system, df)
    pred_norm, _ = evaluate.window_predictions(model, evaluate.Split(w, df), _scoring(run, system))
    return kstep_frame(df, w, _physical(pred_norm, model.norm, w), system.outputs)


def simulated(model, run: RunSpec, system, df) -> pd.DataFrame | None:
    """`free_run_frame` of a predictor on one log, computing no metric."""
    split = evaluate.Split(None, df)  # a free run needs the record alone
    segment, sim = evaluate.free_run(model, split, _scoring(run, system))
    return evaluate.free_run_frame(df, system.outputs, run.window.lb, segment, sim)


def _scoring(run: RunSpec, system, **overrides) -> evaluate.Scoring:
    """A new log is scored over every window and its whole longest episode."""
    return evaluate.Scoring.of(run, system, free_run_steps=10**12, max_windows=None, **overrides)


def _windows(run: RunSpec, system, df):
    w = run.window
    return make_windows(df, system.inputs, system.outputs, system.dt, w.spec, w.relative(system))


def _physical(pred_norm, norm, w) -> np.ndarray:
    """Normalized window predictions in the outputs' units (a relative output's offset back)."""
    return pred_norm * norm.y_std + norm.y_mean + w.offset[:, None, :]


def kstep_frame(df, w, pred, outputs) -> pd.DataFrame:
    """Per sample: the measured outputs and the predictions of it made j = 1..lf steps before."""
    n, lf = len(df), pred.shape[1]
    frame = df[["t", *outputs]].copy()
    for c, name in enumerate(outputs):
        for j in range(1, lf + 1):
            col = np.full(n, np.nan)
            col[w.start + j] = pred[:, j - 1, c]
            frame[f"{name}_pred_{j}"] = col
    return frame


def figures(metrics, system, folder: Path, data: str):
    one = metrics["onestep"]
    acf, ccf = {}, {}
    for c, name in enumerate(system.outputs):
        rho = np.array(one["acf"][c])
        band = np.full(rho.size, one["band"][c])
        band[0] = 0
        acf[f"{name} · Ljung-Box p = {one['lb_pvalue'][c]:.2g}"] = (rho, band)
        per_input = (diagnostics.ccf_per_output(one) or [[]] * len(system.outputs))[c]
        for i, r in enumerate(per_input):
            ccf[f"e({name}) vs {system.inputs[i]}"] = (np.array(r), np.full(len(r), one["band"][c]))
    stem = Path(data).name
    diagnostics.plot_acf(acf, folder / "residual_acf.png", title=f"{stem}: 1-step error ACF")
    if ccf:
        diagnostics.plot_acf(
            ccf, folder / "input_ccf.png", title=f"{stem}: errors vs past inputs", lag0=True,
            ylabel="CCF",
        )  # fmt: skip


def main(argv=None) -> int:
    try:
        a = from_argv(PredictConfig, argv, "predict.py", __doc__.split("\n")[0])
        out = predict(a)
    except (UsageError, DataError) as exc:
        print(f"predict.py: error: {exc}", file=sys.stderr)
        return 2
    for name in sorted(p.name for p in out.iterdir()):
        print(f"wrote {out / name}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
