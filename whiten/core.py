"""The core: one model fitted in memory, from a task (`tasks.make_task`) and a run's config.

    fitted = fit_network(cfg, "mlp", "mse", seed, task)   # a network: trained, then scored
    fitted = fit_reference(cfg, task, "narx")             # a classical peer, or an oracle row
    fitted.predictor.predict(x); fitted.metrics["splits"]; fitted.history

Nothing is written: the run store (`train.train_one`, `train.run_references`: run folders,
checkpoints and resume, config.json, metrics.json, model files) passes a `folder` for the
checkpoints and writes what `Fitted` holds; the Python API (`whiten.Identifier`) keeps it in
memory. Both give the same numbers: the checkpoint only records.
"""

from __future__ import annotations

import json
import sys
import time
import warnings
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np

from whiten import pools
from whiten.migration import FORMAT
from whiten.recipe import CSV, ORACLES, PEERS, ROLLOUT_LR_FACTOR, Config
from whiten.run_folders import RunKey, loss_variant, model_variant, recipe, reference_config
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
    """

    model: object
    predictor: object
    normalization: dict
    config: dict
    metrics: dict
    checkpoints: tuple = ()

    @property
    def history(self) -> list[dict]:
        """One row per epoch of the first stage (epoch, learning_rate, loss, val_loss, ...)."""
        return self.checkpoints[0].rows if self.checkpoints else []


def fit_network(cfg: Config, model_name: str, loss_name: str, seed: int, task: Task,
                folder: Path | None = None, label: str | None = None) -> Fitted:  # fmt: skip
    """Train one network (`fit`), then score it on every split of the task: its metrics.json
    (status "failed" where its loss became NaN/inf, with no splits)."""
    model, ckpt, refined, seconds = fit(cfg, model_name, loss_name, seed, task, folder, label)
    stage = refined.pop("_ckpt") if refined else None
    losses_seen = ckpt.history("loss")  # every epoch, also those before a resume
    key = RunKey.of(cfg, model_name, loss_name, seed)
    metrics = {
        "key": key.to_json(),  # the run's identity, which the report reads
        "system": cfg.system_name,
        "model": model_name,
        "loss": loss_name,
        "seed": seed,
        "model_variant": key.model_variant,
        "loss_variant": key.loss_variant,
        "ljb_weight": cfg.resolved.ljb_weight if loss_name != "mse" else 0.0,
        "profile": cfg.profile,
        "outputs": task.outputs,
        # this process's, and the finished epochs' of the processes before a resume
        "train_seconds": round(
            seconds + ckpt.seconds_before + (stage.seconds_before if stage else 0.0), 2
        ),
        "epochs_run": int(len(losses_seen)),
        "resumed": ckpt.resumed_from > 0 or bool(stage and stage.resumed_from > 0),
    }
    if refined:
        metrics["rollout"] = refined  # the second stage (--rollout): kept or not, and why
    predictor = None
    if not np.all(np.isfinite(losses_seen)):
        metrics.update(status="failed", reason=f"loss became NaN/inf at epoch {len(losses_seen)}")
    else:
        val_hist = ckpt.history("val_loss")
        predictor = task.scored(model)
        metrics.update(
            status="ok",
            best_epoch=int(np.nanargmin(val_hist)) + 1 if val_hist.size else None,
            n_params=int(model.count_params()),
            splits=task.evaluate(predictor, folder),
        )
    config = run_config(cfg, model_name, loss_name, seed, task)
    stages = (ckpt, stage) if stage else (ckpt,)
    return Fitted(model, predictor, task.normalization, config, metrics, stages)


def fit_reference(cfg: Config, task: Task, name: str) -> Fitted:
    """One reference row, every network is measured against on the same windows by the same
    metric code: a classical peer (`recipe.PEERS`, its lag chosen on the validation windows
    only) or, for a simulated system, an oracle (`recipe.ORACLES`)."""
    start = time.perf_counter()
    if name in PEERS:
        about, peer = _fit_peer(cfg, task, name)
        n_params, splits = peer.count_params(), task.evaluate(peer, None)
    else:
        from whiten import oracle

        kind, system = oracle.ORACLES[name], task.series["system"]
        how = (
            "true states re-simulated from the dataset's seed (hidden states included)"
            if kind == "true"
            else system.oracle.estimate_how
        )
        about, peer, n_params = {"oracle": kind, "state": how}, None, 0
        splits = oracle.evaluate_all(kind, task)
    argv = [a for a in cfg.argv if a != "--no-references"]
    config = {
        "format": FORMAT,  # what `migration.migrate` reads
        "system": cfg.system_name,
        "model": name,
        "reference": True,
        **log_config(cfg, task),
        **about,
        "lb": cfg.lb,
        "lf": cfg.lf,
        "future_inputs": cfg.future_inputs,
        "profile": cfg.profile,
        "profile_settings": asdict(cfg.profile_settings),
        "data_dir": cfg.data_dir,
        "out": cfg.out,
        "command": "python train.py " + " ".join(argv),
        "argv": argv,  # the command's words exactly: predict.py rebuilds a peer's recipe from them
    }
    key = RunKey.of(reference_config(cfg), name, "none" if name in ORACLES else "mse")
    metrics = {
        "key": key.to_json(),
        "system": cfg.system_name,
        "model": name,
        "loss": key.loss,
        "seed": 0,
        "model_variant": key.model_variant,
        "loss_variant": key.loss_variant,
        "ljb_weight": 0.0,
        "profile": cfg.profile,
        "outputs": task.outputs,
        "train_seconds": round(time.perf_counter() - start, 2),
        "epochs_run": 0,
        "resumed": False,
        "status": "ok",
        "best_epoch": None,
        "n_params": n_params,
        "splits": splits,
    }
    return Fitted(peer, peer, task.normalization, config, metrics)


def _fit_peer(cfg: Config, task: Task, name: str):
    """`(what config.json says of the fit, the fitted peer)`: its lag searched on validation."""
    from whiten import peers

    system = task.series["system"]
    layout = peers.Layout(cfg.lb, cfg.lf, len(system.outputs), len(system.inputs),
                          tuple(o in system.relative for o in system.outputs))  # fmt: skip
    episodes = peers.training_series(task.series["frames"], "train", system, task.series["norm"])
    start = time.perf_counter()
    peer, tried = peers.fit_best(name, episodes, layout, peer_scorer(cfg, task))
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


def peer_scorer(cfg: Config, task: Task):
    """`score(peer)`: a candidate peer's validation error (`peers.selection_score`), computed by
    the metric code of every table on the validation windows and record."""
    from whiten import evaluate, peers

    system, frames, norm = (task.series[k] for k in ("system", "frames", "norm"))
    val = evaluate.Split(task.series["windows"]["val"], frames["val"], norm)
    scoring = evaluate.Scoring.of(cfg, system)

    def score(peer):
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)  # a diverging candidate scores inf
            m = evaluate.evaluate_split(peer, val, scoring)
        return peers.selection_score(m["rmse_norm"], m["free_run"].get("rrse"))

    return score


def fit(cfg: Config, model_name, loss_name, seed, task: Task, folder: Path | None = None,
        label=None):  # fmt: skip
    """Build, compile and fit one model with the paper's recipe; returns (model, ckpt, refined,
    seconds): `refined` is the `--rollout` stage's summary (`refine`), or None.

    Adam at the system's learning rate, ReduceLROnPlateau (x0.5) and EarlyStopping (best weights
    restored) on the validation loss, TerminateOnNaN, and the crash-safe checkpoint (last) in
    `folder`, a run folder; with no folder, in memory: the same numbers, nothing written.
    """
    from whiten.checkpoint import RunCheckpoint
    from whiten.models import MODELS, ModelConfig

    _set_seed(seed)
    layers = cfg.profile_settings.hidden_layers
    mcfg = ModelConfig(dropout=cfg.dropout, recurrent_dropout=cfg.recurrent_dropout, l2=cfg.l2,
                       width=cfg.width,
                       **({"hidden_layers": layers} if layers else {}))  # fmt: skip
    model = task.model(MODELS[model_name], mcfg)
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
        ckpt = fit_stage(cfg, loss_name, cfg.resolved.lr, model, seed, task, folder, "", label)
    refined = None
    if task.refine is not None and np.all(np.isfinite(ckpt.history("loss"))):
        model, refined = refine(cfg, loss_name, model, seed, task, folder, label)
    return model, ckpt, refined, time.perf_counter() - start


FIRST_STAGE = "first_stage.npz"  # the teacher-forced weights, while --rollout refines them
STATE_FILE = "backup/state.json"  # the first stage's checkpoint (checkpoint.STATE)


def fit_stage(cfg: Config, loss_name, lr, model, seed, task: Task, folder: Path | None,
              stage: str, label=None):  # fmt: skip
    """Compile and fit `model` (one stage of a run: "" or "rollout"); returns its checkpoint,
    kept in `backup[_STAGE]/`, with one line per epoch in `history[_STAGE].csv` (in memory
    where `folder` is None)."""
    import keras

    from whiten.checkpoint import STATE, RunCheckpoint

    model.compile(keras.optimizers.Adam(lr), _loss(cfg, loss_name), metrics=["mse"],
                  jit_compile=cfg.jit_compile)  # fmt: skip
    plateau = keras.callbacks.ReduceLROnPlateau(
        "val_loss", factor=0.5, patience=cfg.resolved.lr_patience
    )
    early = keras.callbacks.EarlyStopping(
        "val_loss", patience=cfg.resolved.es_patience, restore_best_weights=True
    )
    suffix = f"_{stage}" if stage else ""
    ckpt = RunCheckpoint(folder and folder / f"backup{suffix}",
                         folder and folder / f"history{suffix}.csv", early, plateau)  # fmt: skip
    state = folder and ckpt.directory / STATE
    if state and state.is_file():  # a killed run's: it goes on after its last finished epoch
        done, what = json.loads(state.read_text())["epoch"], f"{folder} {stage}".strip()
        print(f"resume {what} after epoch {done} of {cfg.resolved.epochs}", flush=True)
    data = task.fit_data(seed, cfg.resolved.batch_size)
    callbacks = [*data.pop("callbacks"), plateau, early, keras.callbacks.TerminateOnNaN(), ckpt]
    if label is not None and not cfg.quiet:
        callbacks.append(_epoch_lines(f"{label} {stage}".strip(), cfg.resolved.epochs))
    model.fit(  # ckpt last: see its doc
        **data,
        validation_data=(task.xv, task.yv),
        epochs=cfg.resolved.epochs,
        callbacks=callbacks,
        verbose=0 if label is not None else _verbosity(cfg),
    )
    return ckpt


def refine(cfg: Config, loss_name, model, seed, task: Task, folder: Path, label=None):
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
    model.compile(loss=_loss(cfg, loss_name))  # the teacher-forced weights' simulation error
    # in the batches fit validates in (streamed data: Keras' default), as the pooled LJB term
    # depends on the batch
    batch = cfg.resolved.batch_size if task.stream is None else None
    before = float(model.evaluate(task.xv, task.yv, batch_size=batch, verbose=0))
    lr = cfg.resolved.lr * ROLLOUT_LR_FACTOR
    ckpt = fit_stage(cfg, loss_name, lr, model, seed, task, folder, "rollout", label)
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


def _loss(cfg: Config, loss_name):
    """The run's loss (`losses.get_loss`: the one place a CLI string becomes a loss)."""
    from whiten import losses

    lags = cfg.spatial_lag if cfg.image else cfg.lags
    return losses.get_loss(
        loss_name, cfg.resolved.ljb_weight, lags, cfg.estimator, spatial=cfg.image
    )


def _epoch_lines(label: str, epochs: int):
    """A callback printing one line per epoch that names its run (the runs of a pool share
    the output): `LABEL: epoch 12/80, loss 0.0123, val_loss 0.0145 (0.9 s)`."""
    import keras

    clock = [time.perf_counter()]

    def line(epoch, logs):
        now = time.perf_counter()
        seconds, clock[0] = now - clock[0], now
        shown = "".join(f", {k} {logs[k]:.4g}" for k in ("loss", "val_loss") if k in (logs or {}))
        print(f"{label}: epoch {epoch + 1}/{epochs}{shown} ({seconds:.1f} s)", flush=True)

    return keras.callbacks.LambdaCallback(on_epoch_end=line)


def _verbosity(cfg: Config) -> int:
    """Keras verbose: a live bar on a terminal, one line per epoch in a log file, none if quiet."""
    if cfg.quiet:
        return 0
    return 1 if sys.stdout.isatty() else 2


def _set_seed(seed: int):
    import keras

    keras.utils.set_random_seed(seed)
    if keras.backend.backend() == "tensorflow":
        import tensorflow as tf

        tf.config.experimental.enable_op_determinism()
        tf.get_logger().setLevel("ERROR")  # no retracing chatter from evaluation


def run_config(cfg: Config, model: str, loss: str, seed: int, task: Task) -> dict:
    """config.json: the options as given (paths as the user wrote them) and what they resolve to."""
    d = asdict(cfg)
    d.update(
        argv=list(cfg.argv),
        model=model,
        loss=loss,
        seed=seed,
        seeds=None,
        ljb_weight=cfg.resolved.ljb_weight if loss != "mse" else 0.0,
        learning_rate=cfg.resolved.lr,
        profile_settings=asdict(cfg.profile_settings),
        batch_size=cfg.resolved.batch_size,
        model_variant=model_variant(cfg, model),
        loss_variant=loss_variant(cfg, loss),
        n_train_windows=task.n_train,
        cpu_threads=pools.THREADS,  # where a pool set them (None: TensorFlow's default)
        command="python train.py " + " ".join(cfg.argv),
        **log_config(cfg, task),
        format=FORMAT,  # what `migration.migrate` reads
    )
    return d


def log_config(cfg: Config, task: Task) -> dict:
    """A CSV log's recipe (files and digests, columns, decimation, split) and what it resolved
    to (the sampling time, the samples of each split): what `predict.py` checks a new log
    against."""
    if cfg.system != CSV:
        return {}
    system, frames = task.series["system"], task.series["frames"]
    log = recipe(cfg)["log"]
    log.update(dt=system.dt, samples={split: len(df) for split, df in frames.items()})
    return {"log": log}
