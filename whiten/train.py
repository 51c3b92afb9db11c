"""Train and evaluate the paper's models with MSE and MSE + LJB, then write the system's tables.

    python train.py --system pendulum --loss mse+ljb            # 4 families x {MSE, MSE+LJB}
    python train.py --system dc_motor --model lstm --dropout 0.1 --recurrent-dropout 0.25
    python train.py --system csv --data log.csv --inputs u --outputs y   # your own log
    python train.py --help

Each run writes `<out>/runs/<system>/<model>/<loss>/seed<k>/` with config.json, history.csv,
metrics.json, model.keras and normalization.json. A run is built in `seed<k>.partial/` and renamed
when complete; a finished run is skipped when run again, an interrupted one resumes from its last
epoch (`checkpoint.RunCheckpoint`: weights, optimizer, early-stopping state and history, written
atomically), and a run whose loss became NaN is kept, marked failed. The runs train
`--workers` at a time (default for the quick and paper profiles of a time series: one per
CPU), each in a process of its own (`pools.py`).

It builds a run's model from `models.MODELS` and its loss from `losses.get_loss`, on the data
`tasks` makes from a system (`data_gen.SYSTEMS`). What a run's options mean is `recipe`, its
folder and key `run_folders`; `whiten.Identifier` calls `train_one` and `run_references` too.
"""

from __future__ import annotations

import dataclasses
import fcntl
import functools
import json
import os
import shutil
import sys
import time
import warnings
from dataclasses import asdict
from pathlib import Path

os.environ.setdefault("TF_CPP_MIN_LOG_LEVEL", "3")

import numpy as np  # noqa: E402

from whiten import pools, report  # noqa: E402
from whiten.cli import UsageError, check_writable  # noqa: E402
from whiten.data_gen import DataError  # noqa: E402
from whiten.data_gen.io import write_json  # noqa: E402
from whiten.recipe import CSV, ORACLES, PEERS, ROLLOUT_LR_FACTOR, Config, parse_args, sized  # noqa: E402
from whiten.run_folders import (  # noqa: E402
    RunKey,
    loss_variant,
    model_variant,
    plain_windows,
    recipe,
    recipe_conflict,
    reference_config,
    reference_dir,
    run_dir,
    same_log,
    same_reference_settings,
)
from whiten.tasks import Task, make_task  # noqa: E402


def run(cfg: Config) -> list:
    """Every (model, loss, seed) of the config, then the tables and REPRODUCTION.md.

    Bad input (an option, a log, an unwritable --out, a clash with a finished run) is found
    before anything is written."""
    check_writable(Path(cfg.out))
    plans = formulation_plans(cfg)
    if cfg.system != CSV:  # before any data is made: these runs are not sized by their data
        _check_conflicts(plans)
    tasks = []
    for i, sub in enumerate(plans):  # a log is only read here; a simulated one may be generated
        task = make_task(sub)
        plans[i] = sized(sub, task.n_train)  # a log's batch, epochs and patience (the size rule)
        tasks.append(task)
    _check_conflicts(plans)
    jobs = [(sub, task, *run) for sub, task in zip(plans, tasks, strict=True)
            for run in plan_runs(sub)]  # fmt: skip
    refs = []
    if cfg.references and not cfg.image:
        plain = plain_windows(plans[0])
        same = next((t for s, t in zip(plans, tasks, strict=True) if s == plain), None)
        task = same or make_task(plain)
        refs = [(plain, task, name) for name in reference_names(task)]
    results = train_all(jobs, cfg.resolved.workers, refs)
    if cfg.report:
        for path in report.write(Path(cfg.out), [cfg.system_name]):
            print(f"wrote  {path}")
    return results


def train_all(jobs: list, workers: int, refs=()) -> list:
    """`train_one` of every job `(cfg, task, model, loss, seed)`, in order, then the reference
    runs `refs` (`(cfg, task, name)`, `run_references`): in this process (`workers` 1), or the
    unfinished ones in a pool of up to `workers` processes (`pools.py`, `pools.threads(workers)`
    CPU threads each, however many runs are left, so that a resumed run trains as it began),
    each of which makes the task again from its config and prints one labelled line per epoch.
    In a pool the references go first, beside the networks: the peers' lag search is the
    longest single job of a simulated system (minutes) and would otherwise run alone on one CPU
    after every network. A network's error (or Ctrl-C) ends every worker at once; a
    reference's error is raised once every network has finished, so that a peer
    that cannot be fitted costs no network its training."""
    labels = [
        f"[{i}/{len(jobs)}] {sub.system_name} {model_variant(sub, m)} {loss_variant(sub, lo)} "
        f"seed {s}"
        for i, (sub, _, m, lo, s) in enumerate(jobs, 1)
    ]
    todo = [i for i, (sub, _, m, lo, s) in enumerate(jobs) if not _finished(run_dir(sub, m, lo, s))]
    ref_todo = [i for i, (sub, _, name) in enumerate(refs) if not _reference_kept(sub, name)]
    results, ref_results = [None] * len(jobs), [None] * len(refs)
    if workers > 1 and todo + ref_todo:
        from concurrent.futures import as_completed
        from concurrent.futures.process import BrokenProcessPool

        try:
            n = min(workers, len(todo) + len(ref_todo))
            with pools.pool(n, pools.threads(workers)) as pool:
                futures = {pool.submit(_reference_in_worker, refs[i][0], refs[i][2]):
                           (ref_results, i) for i in ref_todo}  # fmt: skip
                futures.update({pool.submit(_train_in_worker, jobs[i][0], *jobs[i][2:],
                                            labels[i]): (results, i) for i in todo})  # fmt: skip
                failed = None  # a reference's error, raised once the networks are done
                for fut in as_completed(futures):
                    out, i = futures[fut]
                    try:
                        out[i] = fut.result()
                    except Exception as exc:
                        if out is results:
                            raise
                        print(f"[ref]  {refs[i][2]} failed ({exc!r}); the networks go on, "
                              "the error follows them", flush=True)  # fmt: skip
                        failed = exc if failed is None else failed
                if failed is not None:
                    raise failed
        except BrokenProcessPool:
            raise WorkerDied(
                "a training process ended abruptly (out of memory?); the runs it left resume "
                "when the same command is run again"
            ) from None
    for i, (sub, task, model, loss, seed) in enumerate(jobs):
        if results[i] is None:
            print(labels[i], flush=True)
            results[i] = train_one(sub, model, loss, seed, task)
    for i, (sub, task, name) in enumerate(refs):
        if ref_results[i] is None:
            ref_results[i] = run_references(sub, task, names=(name,))[0]
    return results + ref_results


class WorkerDied(RuntimeError):
    """A pool worker was killed (e.g. by the kernel's out-of-memory killer): one line, exit 1."""


@functools.lru_cache(maxsize=1)  # a pool worker's next run of the same formulation shares it
def _worker_task(cfg: Config) -> Task:
    return make_task(cfg)


def _reference_in_worker(cfg: Config, name: str) -> dict:
    return run_references(cfg, _worker_task(cfg), names=(name,))[0]


def _train_in_worker(cfg: Config, model: str, loss: str, seed: int, label: str) -> dict:
    print(label, flush=True)
    task = _worker_task(cfg)
    return train_one(cfg, model, loss, seed, task, label=label.split("] ", 1)[-1])


def formulation_plans(cfg: Config) -> list:
    """One config per formulation of `--formulation` (`Config.formulations`); a CSV log's
    default formulations (simulation, one-step) each train the MLP family."""
    if len(cfg.formulations) == 1 and cfg.formulation != "auto":
        return [cfg]
    log_default = cfg.formulation == "auto" and cfg.formulations != ("window",)
    model = "mlp" if log_default else cfg.model
    return [  # --rollout and --arx-linear act on the one-step formulation only
        dataclasses.replace(
            cfg,
            formulation=f,
            model=model,
            rollout=cfg.rollout and f == "onestep",
            arx_linear=cfg.arx_linear and f == "onestep",
        )  # fmt: skip
        for f in cfg.formulations
    ]


def plan_runs(sub: Config) -> list:
    """Each (model, loss, seed) that one formulation's config (`formulation_plans`) trains."""
    return [(m, lo, s) for m in sub.models for lo in sub.losses for s in sub.resolved.seeds]


def _check_conflicts(plans):
    for sub in plans:
        for m, lo, s in plan_runs(sub):
            conflict = recipe_conflict(sub, m, lo, s)
            if conflict:
                raise UsageError(conflict)


def train_one(
    cfg: Config, model_name: str, loss_name: str, seed: int, task: Task, label: str | None = None
) -> dict:
    """Train, evaluate and save one run; returns its metrics (skips a finished run). With a
    `label` (a run of a pool), progress is one line per epoch that begins with it.

    The run is locked (`seed<k>.lock`, an advisory flock beside the run folder) so that two
    processes never train, resume or publish the same run at once; the second one gets a
    one-line error (exit 2) instead of interleaving its checkpoints with the first one's.
    """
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
            return _train_one_locked(cfg, model_name, loss_name, seed, task, final, label)
        finally:
            lock_path.unlink(missing_ok=True)


def _train_one_locked(cfg: Config, model_name, loss_name, seed, task, final, label) -> dict:
    done = _finished(final)
    if done:
        print(f"skip   {final} (finished)", flush=True)
        return done
    if final.exists():
        shutil.rmtree(final)  # a failed run is retried
    partial = final.with_name(final.name + ".partial")
    partial.mkdir(parents=True, exist_ok=True)
    config = _run_config(cfg, model_name, loss_name, seed, task.n_train, task)
    write_json(config, partial / "config.json")
    write_json(task.normalization, partial / "normalization.json")

    model, ckpt, refined, seconds = fit(cfg, model_name, loss_name, seed, task, partial, label)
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
    if not np.all(np.isfinite(losses_seen)):
        metrics.update(status="failed", reason=f"loss became NaN/inf at epoch {len(losses_seen)}")
        print(f"FAILED {final}: {metrics['reason']}", flush=True)
    else:
        val_hist = ckpt.history("val_loss")
        metrics.update(
            status="ok",
            best_epoch=int(np.nanargmin(val_hist)) + 1 if val_hist.size else None,
            n_params=int(model.count_params()),
            splits=task.evaluate(task.scored(model), partial),
        )
        model.save(partial / "model.keras")
    write_json(metrics, partial / "metrics.json")
    if stage:  # the second stage's files first: a kill in between resumes a consistent state
        stage.discard()
        (partial / FIRST_STAGE).unlink(missing_ok=True)
    ckpt.discard()
    _publish(partial, final)
    if metrics["status"] == "ok":
        _summary(final, metrics)
    return metrics


def run_references(cfg: Config, task: Task, names=None) -> list:
    """The rows every network is measured against, on the same windows and by the same metric
    code: the classical peers (`recipe.PEERS`, orders chosen on the validation windows only) and,
    for simulated systems, the oracle (`recipe.ORACLES`). Both are deterministic and take seconds
    to minutes: a finished one made with the same profile settings is kept, any other is made
    again. `names`: only these references (default: every one the system has)."""
    from whiten import oracle, peers

    system = task.series["system"]
    layout = peers.Layout(
        cfg.lb,
        cfg.lf,
        len(system.outputs),
        len(system.inputs),
        tuple(o in system.relative for o in system.outputs),
    )
    episodes, results = [], []
    score = peer_scorer(cfg, task)

    def fit_peer(name):
        if not episodes:
            episodes.extend(
                peers.training_series(task.series["frames"], "train", system, task.series["norm"])
            )
        start = time.perf_counter()
        peer, tried = peers.fit_best(name, episodes, layout, score)
        about = {
            "chosen": peer.settings,
            "selection": tried,
            "selected_on": "validation: geometric mean of the normalized k-step RMSE (windows) "
            "and the free-run RRSE (record), output mean; lags searched until it stops improving",
            "selection_seconds": round(time.perf_counter() - start, 2),
            "terms": peers.describe(peer, system.outputs, system.inputs),
        }

        def evaluate(folder):
            write_json(peers.to_json(peer), folder / "peer.json")  # the fitted model itself
            return task.evaluate(peer, folder)

        return about, peer.count_params(), evaluate

    def run_oracle(name):
        kind = oracle.ORACLES[name]
        how = (
            "true states re-simulated from the dataset's seed (hidden states included)"
            if kind == "true"
            else system.oracle.estimate_how
        )
        return {"oracle": kind, "state": how}, 0, lambda folder: oracle.evaluate_all(kind, task)

    makers = {**{name: fit_peer for name in PEERS}, **{name: run_oracle for name in ORACLES}}
    for name in reference_names(task):
        if names is None or name in names:
            results.append(_reference(cfg, task, name, makers[name]))
    return results


def reference_names(task: Task) -> list[str]:
    """The references of a task's system: the peers and, for a simulated system, the oracles."""
    return [*PEERS, *(ORACLES if task.series["system"].oracle is not None else ())]


def peer_scorer(cfg: Config, task: Task):
    """`score(peer)`: a candidate peer's validation error (`peers.selection_score`), computed by
    the metric code of every table on the validation windows and record."""
    from whiten import evaluate, peers

    system, frames, norm = (task.series[k] for k in ("system", "frames", "norm"))

    def score(peer):
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)  # a diverging candidate scores inf
            m = evaluate.evaluate_split(
                peer, task.series["windows"]["val"], frames["val"], norm, cfg.spec,
                system.inputs, system.outputs, cfg.relative(system), cfg.score_lags,
                cfg.free_run_steps, cfg.profile_settings.max_eval_windows,
            )  # fmt: skip
        return peers.selection_score(m["rmse_norm"], m["free_run"].get("rrse"))

    return score


def _reference(cfg: Config, task: Task, name: str, make) -> dict:
    """Make (or keep) one reference run: `make(name) -> (about, n_params, evaluate(folder))`."""
    final = reference_dir(cfg, name)
    settings = asdict(cfg.profile_settings)
    if _reference_kept(cfg, name):
        print(f"skip   {final} (finished)", flush=True)
        return _finished(final)
    print(f"[ref]  {cfg.system_name} {name}", flush=True)
    partial = final.with_name(final.name + ".partial")
    shutil.rmtree(partial, ignore_errors=True)
    partial.mkdir(parents=True)
    start = time.perf_counter()
    about, n_params, evaluate = make(name)
    splits = evaluate(partial)
    argv = [a for a in cfg.argv if a != "--no-references"]
    config = {
        "system": cfg.system_name,
        "model": name,
        "reference": True,
        **_log_config(cfg, task),
        **about,
        "lb": cfg.lb,
        "lf": cfg.lf,
        "future_inputs": cfg.future_inputs,
        "profile": cfg.profile,
        "profile_settings": settings,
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
    write_json(config, partial / "config.json")
    write_json(task.normalization, partial / "normalization.json")
    write_json(metrics, partial / "metrics.json")
    _publish(partial, final)
    _summary(final, metrics)
    return metrics


def _reference_kept(cfg: Config, name: str) -> bool:
    """A finished reference run made with the same profile settings, on the same log."""
    final = reference_dir(cfg, name)
    stored = _stored(final)
    return bool(_finished(final) and same_reference_settings(cfg, stored) and same_log(cfg, stored))


def _finished(folder: Path) -> dict | None:
    path = folder / "metrics.json"
    if path.is_file():
        metrics = json.loads(path.read_text())
        if metrics.get("status") == "ok":
            return metrics
    return None


def _stored(folder: Path) -> dict:
    try:
        return json.loads((folder / "config.json").read_text())
    except (OSError, json.JSONDecodeError):
        return {}


def fit(cfg: Config, model_name, loss_name, seed, task: Task, folder: Path, label=None):
    """Build, compile and fit one model with the paper's recipe; returns (model, ckpt, refined,
    seconds): `refined` is the `--rollout` stage's summary (`refine`), or None.

    Adam at the system's learning rate, ReduceLROnPlateau (x0.5) and EarlyStopping (best weights
    restored) on the validation loss, TerminateOnNaN, and the crash-safe checkpoint (last).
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
    first = folder / FIRST_STAGE
    if task.refine is not None and first.is_file() and (folder / "backup/state.json").is_file():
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


def fit_stage(cfg: Config, loss_name, lr, model, seed, task: Task, folder: Path, stage: str,
              label=None):  # fmt: skip
    """Compile and fit `model` (one stage of a run: "" or "rollout"); returns its checkpoint,
    kept in `backup[_STAGE]/`, with one line per epoch in `history[_STAGE].csv`."""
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
    ckpt = RunCheckpoint(folder / f"backup{suffix}", folder / f"history{suffix}.csv", early,
                         plateau)  # fmt: skip
    state = ckpt.directory / STATE
    if state.is_file():  # a killed run's: it goes on after its last finished epoch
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

    first = folder / FIRST_STAGE
    if not first.is_file():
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
        model.set_weights(load_npz(first))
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


def _run_config(cfg: Config, model: str, loss: str, seed: int, n_train: int, task: Task) -> dict:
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
        n_train_windows=n_train,
        cpu_threads=pools.THREADS,  # where a pool set them (None: TensorFlow's default)
        command="python train.py " + " ".join(cfg.argv),
        **_log_config(cfg, task),
    )
    return d


def _log_config(cfg: Config, task: Task) -> dict:
    """A CSV log's recipe (files and digests, columns, decimation, split) and what it resolved
    to (the sampling time, the samples of each split): what `predict.py` checks a new log
    against."""
    if cfg.system != CSV:
        return {}
    system, frames = task.series["system"], task.series["frames"]
    log = recipe(cfg)["log"]
    log.update(dt=system.dt, samples={split: len(df) for split, df in frames.items()})
    return {"log": log}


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


def main(argv=None) -> int:
    try:
        run(parse_args(argv))
    except (UsageError, DataError) as exc:
        print(f"train.py: error: {exc}", file=sys.stderr)
        return 2
    except WorkerDied as exc:
        print(f"train.py: {exc}", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        print("train.py: interrupted; run the same command again to resume", file=sys.stderr)
        return 130
    return 0


if __name__ == "__main__":
    sys.exit(main())
