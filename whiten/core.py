"""The core: one model fitted in memory, from a task (`tasks.make_task`) and a run's config.

    fitted = fit_network(run, task)     # a network (`runspec.RunSpec`): trained, then scored
    fitted = fit_reference(run, task)   # a classical peer, or an oracle row (`Reference`)
    fitted.predictor.predict(x); fitted.metrics["splits"]; fitted.history

Nothing is written: the run store (`train.train_one`, `train.run_references`: run folders,
checkpoints and resume, config.json, metrics.json, model files) passes a `folder` for the
checkpoints and writes what `Fitted` holds; the Python API (`whiten.Identifier`) keeps it in
memory. Both give the same numbers: the checkpoint only records.
"""

from __future__ import annotations

import json
import time
import warnings
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np

from whiten import machine, pools
from whiten.migration import FORMAT
from whiten.recipe import ORACLES, PEERS, ROLLOUT_LR_FACTOR
from whiten.run_folders import RunKey, log_recipe, recipe
from whiten.runspec import LJB, Reference, RunSpec
from whiten.tasks import Task


@dataclass
class Fitted:
    """One fitted model and what its run folder would hold.

    Attributes:
        model: the trained Keras model (as it trained), or a peer's fitted model; None for an
            oracle row.
        predictor: the model as `evaluate` scores it (normalized windows in, the one-step
            network run recursively, the state-space model's one-call free run).
        normalization: the training normalization (normalization.json).
        config: the run's options and what they resolved to (config.json).
        metrics: the run's identity and every split's metrics (metrics.json).
        checkpoints: the stages' `RunCheckpoint`s (their per-epoch history in `.rows`).
        free_runs: each test split's free run (`evaluate.free_run_frame`), what the run
            store keeps beside the metrics (`compare.write_free_runs`) for the compare
            figure; {} for an oracle or an image model.
    """

    model: object
    predictor: object
    normalization: dict
    config: dict
    metrics: dict
    checkpoints: tuple = ()
    free_runs: dict = field(default_factory=dict)

    @property
    def history(self) -> list[dict]:
        """One row per epoch of the first stage (epoch, learning_rate, loss, val_loss, ...)."""
        return self.checkpoints[0].rows if self.checkpoints else []


def fit_run(run: RunSpec, task: Task, folder: Path | None = None, label: str | None = None,
            quiet: bool = True, argv=()) -> Fitted:  # fmt: skip
    """Fit one run of either kind: a network (`fit_network`) or a reference row, which trains
    nothing (`fit_reference`: its run's model is a `runspec.Reference`)."""
    if isinstance(run.model, Reference):
        return fit_reference(run, task, argv)
    return fit_network(run, task, folder, label, quiet, argv)


def fit_network(run: RunSpec, task: Task, folder: Path | None = None, label: str | None = None,
                quiet: bool = True, argv=()) -> Fitted:  # fmt: skip
    """Train one network (`fit`), then score it on every split of the task: its metrics.json
    (status "failed" where its loss became NaN/inf, with no splits). `label`: one line per
    epoch that begins with it (a run of a pool), unless `quiet`; `argv`: the command that made
    the run, for its config.json."""
    model, ckpt, refined, seconds = fit(run, task, folder, label, quiet)
    stage = refined.pop("_ckpt") if refined else None
    losses_seen = ckpt.history("loss")  # every epoch, also those before a resume
    key = RunKey.of(run)
    metrics = {
        "key": key.to_json(),  # the run's identity, which the report reads
        "system": run.data.name,
        "model": run.family,
        "loss": run.loss.name,
        "seed": run.seed,
        "model_variant": key.model_variant,
        "loss_variant": key.loss_variant,
        "ljb_weight": ljb_weight(run),
        "profile": run.profile,
        "outputs": task.outputs,
        # this process's, and the finished epochs' of the processes before a resume
        "train_seconds": round(
            seconds + ckpt.seconds_before + (stage.seconds_before if stage else 0.0), 2
        ),
        "epochs_run": int(len(losses_seen)),
        "resumed": ckpt.resumed_from > 0 or bool(stage and stage.resumed_from > 0),
        **machine.recorded(c.machines_before for c in (ckpt, stage) if c),  # for --compare
    }
    if refined:
        metrics["rollout"] = refined  # the second stage (--rollout): kept or not, and why
    predictor, free_runs = None, {}
    if not np.all(np.isfinite(losses_seen)):
        metrics.update(status="failed", reason=f"loss became NaN/inf at epoch {len(losses_seen)}")
    else:
        val_hist = ckpt.history(run.budget.monitor)
        predictor = task.scored(model)
        metrics.update(
            status="ok",
            best_epoch=int(np.nanargmin(val_hist)) + 1 if val_hist.size else None,
            n_params=int(model.count_params()),
            splits=task.evaluate(predictor, folder, free_runs),
        )
        if run.budget.select == "free_run" and not np.isfinite(val_hist).any():
            metrics["selection_note"] = ("every validation free-run check diverged: the "
                                         "first check's weights are kept")  # fmt: skip
    config = run_config(run, task, argv)
    stages = (ckpt, stage) if stage else (ckpt,)
    return Fitted(model, predictor, task.normalization, config, metrics, stages, free_runs)


def fit_reference(run: RunSpec, task: Task, argv=()) -> Fitted:
    """One reference row, every network is measured against on the same windows by the same
    metric code: a classical peer (`recipe.PEERS`, its lag chosen on the validation windows
    only) or, for a simulated system, an oracle (`recipe.ORACLES`)."""
    start, name = time.perf_counter(), run.family
    if name in PEERS:
        about, peer = _fit_peer(run, task, name)
        predictor, free_runs = task.scored(peer), {}
        n_params, splits = predictor.count_params(), task.evaluate(predictor, None, free_runs)
    else:
        from whiten import oracle

        kind, system = oracle.ORACLES[name], task.series["system"]
        how = (
            "true states re-simulated from the dataset's seed (hidden states included)"
            if kind == "true"
            else system.oracle.estimate_how
        )
        about, peer, predictor, n_params = {"oracle": kind, "state": how}, None, None, 0
        free_runs = {}
        splits = oracle.evaluate_all(kind, task)
    argv = [a for a in argv if a != "--no-references"]
    config = {
        "format": FORMAT,  # what `migration.migrate` reads
        "run": run.to_json(),
        "system": run.data.name,
        "model": name,
        "reference": True,
        **log_config(run, task),
        **about,
        "lb": run.window.lb,
        "lf": run.window.lf,
        "future_inputs": run.window.future_inputs,
        "profile": run.profile,
        "profile_settings": asdict(run.settings),
        "data_dir": run.data.data_dir,
        "command": "python train.py " + " ".join(argv),
        "argv": argv,  # the command's words, as given
    }
    key = RunKey.of(run)
    metrics = {
        "key": key.to_json(),
        "system": run.data.name,
        "model": name,
        "loss": key.loss,
        "seed": 0,
        "model_variant": key.model_variant,
        "loss_variant": key.loss_variant,
        "ljb_weight": 0.0,
        "profile": run.profile,
        "outputs": task.outputs,
        "train_seconds": round(time.perf_counter() - start, 2),
        "epochs_run": 0,
        "resumed": False,
        "status": "ok",
        "best_epoch": None,
        "n_params": n_params,
        "splits": splits,
    }
    return Fitted(peer, predictor, task.normalization, config, metrics, free_runs=free_runs)


def _fit_peer(run: RunSpec, task: Task, name: str):
    """`(what config.json says of the fit, the fitted peer)`: its lag searched on validation."""
    from whiten import peers

    system = task.series["system"]
    layout = peers.Layout(run.window.lb, run.window.lf, len(system.outputs), len(system.inputs),
                          tuple(o in system.relative for o in system.outputs))  # fmt: skip
    episodes = peers.training_series(task.series["frames"], "train", system, task.series["norm"])
    start = time.perf_counter()
    peer, tried = peers.fit_best(name, episodes, layout, peer_scorer(run, task))
    about = {
        "chosen": peer.settings,
        "selection": tried,
        "selected_on": "validation: geometric mean of the normalized k-step RMSE (windows) "
        "and the free-run RRSE (record), output mean; lags searched until it stops improving",
        "selection_seconds": round(time.perf_counter() - start, 2),
        "terms": peers.describe(peer, system.outputs, system.inputs),
    }
    return about, peer


def reference_names(task: Task) -> list[str]:
    """The references of a task's system: the peers and, for a simulated system, the oracles."""
    return [*PEERS, *(ORACLES if task.series["system"].oracle is not None else ())]


def peer_scorer(run: RunSpec, task: Task):
    """`score(peer)`: a candidate peer's validation error (`peers.selection_score`), computed by
    the metric code of every table on the validation windows and record."""
    from whiten import evaluate, peers

    system, frames = task.series["system"], task.series["frames"]
    val = evaluate.Split(task.series["windows"]["val"], frames["val"])
    scoring = evaluate.Scoring.of(run, system)

    def score(peer):
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)  # a diverging candidate scores inf
            m = evaluate.evaluate_split(task.scored(peer), val, scoring)
        return peers.selection_score(m["rmse_norm"], m["free_run"].get("rrse"))

    return score


def fit(run: RunSpec, task: Task, folder: Path | None = None, label=None, quiet: bool = True):
    """Build, compile and fit one model with the paper's recipe; returns (model, ckpt, refined,
    seconds): `refined` is the `--rollout` stage's summary (`refine`), or None.

    Adam at the system's learning rate, ReduceLROnPlateau (x0.5) and EarlyStopping (best weights
    restored) on the validation loss or, for the simulation model, its validation free run
    (`run.budget.monitor`), TerminateOnNaN, and the crash-safe checkpoint (last) in
    `folder`, a run folder; with no folder, in memory: the same numbers, nothing written.
    """
    from whiten.checkpoint import RunCheckpoint
    from whiten.models import MODELS

    _set_seed(run.seed)
    model = task.model(MODELS[run.family], run.model)
    start = time.perf_counter()
    first = folder / FIRST_STAGE if folder else None
    if task.refine is not None and first and first.is_file() and (folder / STATE_FILE).is_file():
        # killed while refining: the first stage is done
        from whiten.checkpoint import load_npz

        ckpt = RunCheckpoint(folder / "backup", folder / "history.csv")
        ckpt.restore_history()
        print(f"resume {folder}: its first stage's {len(ckpt.rows)} epochs are done", flush=True)
        model.set_weights(load_npz(first))
    else:
        ckpt = fit_stage(run, run.budget.lr, model, task, folder, "", label, quiet)
    refined = None
    if task.refine is not None and np.all(np.isfinite(ckpt.history("loss"))):
        model, refined = refine(run, model, task, folder, label, quiet)
    return model, ckpt, refined, time.perf_counter() - start


FIRST_STAGE = "first_stage.npz"  # the teacher-forced weights, while --rollout refines them
STATE_FILE = "backup/state.json"  # the first stage's checkpoint (checkpoint.STATE)


def fit_stage(run: RunSpec, lr, model, task: Task, folder: Path | None, stage: str, label=None,
              quiet: bool = True):  # fmt: skip
    """Compile and fit `model` (one stage of a run: "" or "rollout"); returns its checkpoint,
    kept in `backup[_STAGE]/`, with one line per epoch in `history[_STAGE].csv` (in memory
    where `folder` is None)."""
    import keras

    from whiten import selection
    from whiten.checkpoint import STATE, RunCheckpoint, epoch_lines, verbosity

    budget = run.budget
    model.compile(keras.optimizers.Adam(lr), _loss(run), metrics=["mse"],
                  jit_compile=budget.jit_compile)  # fmt: skip
    monitor = budget.monitor
    plateau = selection.plateau(budget, lr)
    early = keras.callbacks.EarlyStopping(
        monitor, patience=budget.es_patience, restore_best_weights=True, mode="min"
    )
    suffix = f"_{stage}" if stage else ""
    ckpt = RunCheckpoint(folder and folder / f"backup{suffix}",
                         folder and folder / f"history{suffix}.csv", early, plateau)  # fmt: skip
    state = folder and ckpt.directory / STATE
    if state and state.is_file():  # a killed run's: it goes on after its last finished epoch
        done, what = json.loads(state.read_text())["epoch"], f"{folder} {stage}".strip()
        print(f"resume {what} after epoch {done} of {budget.epochs}", flush=True)
    data = task.fit_data(run.seed, budget.batch_size, budget.check_every)
    checks = [selection.FreeRunCheck(task.free_run_error)] if monitor == "val_free_run" else []
    callbacks = [*data.pop("callbacks"), *checks, plateau, early, keras.callbacks.TerminateOnNaN(),
                 ckpt]  # fmt: skip
    if label is not None and not quiet:
        callbacks.append(epoch_lines(f"{label} {stage}".strip(), budget.epochs))
    model.fit(  # ckpt last: see its doc
        **data,
        validation_data=(task.xv, task.yv),
        epochs=budget.epochs,
        callbacks=callbacks,
        verbose=0 if label is not None else verbosity(quiet),
    )
    return ckpt


def refine(run: RunSpec, model, task: Task, folder: Path, label=None, quiet: bool = True):
    """`--rollout`'s second stage: the teacher-forced network refined on its own recursive
    predictions (`task.refine(model)`, the same weights), at `ROLLOUT_LR_FACTOR` times the run's
    learning rate, with the same epochs and patience. Its best weights are kept only where their
    validation loss (the simulation error) is below the teacher-forced weights' on the same
    loss, else those come back (a diverging refinement included). Returns (the refined model,
    a summary for metrics.json)."""
    from whiten.checkpoint import load_npz, save_npz

    first = folder / FIRST_STAGE if folder else None
    teacher_forced = None if first else model.get_weights()  # in memory
    if first and not first.is_file():
        save_npz(first, model.get_weights())
    model = task.refine(model)
    model.compile(loss=_loss(run))  # the teacher-forced weights' simulation error
    # in the batches fit validates in (streamed data: Keras' default), as the pooled LJB term
    # depends on the batch
    batch = run.budget.batch_size if task.stream is None else None
    before = float(model.evaluate(task.xv, task.yv, batch_size=batch, verbose=0))
    lr = run.budget.lr * ROLLOUT_LR_FACTOR
    ckpt = fit_stage(run, lr, model, task, folder, "rollout", label, quiet)
    val = ckpt.history("val_loss")
    finite = np.isfinite(val)
    best_epoch = int(np.argmin(np.where(finite, val, np.inf))) if finite.any() else None
    best = float(val[best_epoch]) if best_epoch is not None else None
    kept = best is not None and (not np.isfinite(before) or best < before)
    if not kept:
        model.set_weights(load_npz(first) if first else teacher_forced)
    summary = {"epochs_run": int(val.size), "best_epoch": None if best is None else best_epoch + 1,
               "lr": lr, "val_loss_teacher_forced": before if np.isfinite(before) else None,
               "val_loss_refined": best, "kept": kept,
               "diverged": bool(not np.all(np.isfinite(ckpt.history("loss"))))}  # fmt: skip
    return model, {**summary, "_ckpt": ckpt}


def _loss(run: RunSpec):
    """The run's loss (`losses.get_loss`: the one place a loss's name becomes a loss)."""
    from whiten import losses

    loss = run.loss  # an MSE loss has no lags nor estimator: get_loss's defaults, unused
    lags, estimator = getattr(loss, "lags", 5), getattr(loss, "estimator", "pooled")
    return losses.get_loss(loss.name, ljb_weight(run), lags, estimator, spatial=run.data.image)


def ljb_weight(run: RunSpec) -> float:
    """The run's LJB weight (0 for an MSE loss)."""
    return run.loss.weight if isinstance(run.loss, LJB) else 0.0


def _set_seed(seed: int):
    import keras

    keras.utils.set_random_seed(seed)
    if keras.backend.backend() == "tensorflow":
        import tensorflow as tf

        tf.config.experimental.enable_op_determinism()
        tf.get_logger().setLevel("ERROR")  # no retracing chatter from evaluation


def run_config(run: RunSpec, task: Task, argv=()) -> dict:
    """config.json: the run (`RunSpec.to_json`, what `migration.migrate` reads), its recipe as
    resolved, the training examples and the command that made it (its words as given)."""
    key = RunKey.of(run)
    return {
        "format": FORMAT,
        "run": run.to_json(),
        "system": run.data.system,
        "model": run.family,
        "formulation": run.formulation,
        "loss": run.loss.name,
        "seed": run.seed,
        "ljb_weight": ljb_weight(run),
        **recipe(run),
        "epochs": run.budget.epochs,
        "model_variant": key.model_variant,
        "loss_variant": key.loss_variant,
        "n_train_windows": task.n_train,
        "cpu_threads": pools.THREADS,  # where a pool set them (None: TensorFlow's default)
        "argv": list(argv),
        "command": "python train.py " + " ".join(argv),
        **log_config(run, task),
    }


def log_config(run: RunSpec, task: Task) -> dict:
    """A CSV log's recipe (files and digests, columns, decimation, split) and what it resolved
    to (the sampling time, the samples of each split): what `predict.py` checks a new log
    against."""
    if run.data.log is None:
        return {}
    system, frames = task.series["system"], task.series["frames"]
    log = log_recipe(run.data.log)
    log.update(dt=system.dt, samples={split: len(df) for split, df in frames.items()})
    return {"log": log}
