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
CPU), each in a process of its own (`pools.py`). On a CSV log the simulation model's finished
seeds are then averaged into one model (`means.ensembles`:
`runs/<log>/mlp-sim-meanK/<loss>/seed0-K/`, a copy of each member's files, nothing trained;
removed when one of its seeds is trained again).

It builds a run's model from `models.MODELS` and its loss from `losses.get_loss`, on the data
`tasks` makes from a system (`data_gen.SYSTEMS`). What a run's options mean is `recipe`, its
folder and key `run_folders`, how a folder is made once `run_store`; `whiten.Identifier` calls
`train_one` and `run_references` too.
"""

from __future__ import annotations

import os
import shutil
import sys
from pathlib import Path

os.environ.setdefault("TF_CPP_MIN_LOG_LEVEL", "3")

from whiten import compare, core, means, model_files, plan, pools, report  # noqa: E402
from whiten.cli import UsageError, check_writable  # noqa: E402
from whiten.command import Config, parse_args  # noqa: E402
from whiten.data_gen import DataError  # noqa: E402
from whiten.data_gen.io import write_json  # noqa: E402
from whiten.recipe import CSV  # noqa: E402
from whiten.run_folders import (  # noqa: E402
    RunKey,
    recipe_conflict,
    reference_run,
    run_dir,
    same_log,
    same_reference_settings,
)
from whiten.run_store import Store, finished, locked, publish, stored, summary  # noqa: E402
from whiten.runspec import Reference, RunSpec  # noqa: E402
from whiten.tasks import Task, make_task, task_key  # noqa: E402


def run(cfg: Config) -> list:
    """Every run of the command (`plan.expand`), then the tables and REPRODUCTION.md.

    Bad input (an option, a log, an unwritable --out, a clash with a finished run) is found
    before anything is written."""
    check_writable(Path(cfg.out))
    store = Store(cfg.out, tuple(cfg.argv), cfg.quiet)
    if cfg.system != CSV:  # before any data is made (the size rule's budget: once it is)
        _check_conflicts(plan.expand(cfg), store, budget=False)
    tasks = {}

    def task_of(run: RunSpec) -> Task:  # a log is only read here; a simulated one may be made
        key = task_key(run)
        if key not in tasks:
            tasks[key] = make_task(run, progress=not cfg.quiet)
        return tasks[key]

    runs = plan.expand(cfg, lambda run: task_of(run).n_train)
    _check_conflicts(runs, store)
    jobs = [(run, task_of(run)) for run in runs if run.budget is not None]  # the networks
    refs = [(run, task_of(run)) for run in runs if run.budget is None]  # --model arx: that peer
    if cfg.references and not cfg.image and not cfg.peer:
        base = plan.reference_base(cfg)
        refs = [(reference_run(base, name), task_of(base))
                for name in core.reference_names(task_of(base))]  # fmt: skip
    results = train_all(jobs, cfg.resolved.workers, store, refs)
    results += means.ensembles(jobs, store)
    if cfg.report:
        for path in report.write(Path(cfg.out), [cfg.system_name]):
            print(f"wrote  {path}")
    return results


def label_of(run: RunSpec) -> str:
    key = RunKey.of(run)
    return f"{key.system} {key.model_variant} {key.loss_variant} seed {run.seed}"


def train_all(jobs: list, workers: int, store: Store, refs=()) -> list:
    """`train_one` of every job `(run, task)`, in order, then the reference runs `refs`
    (`(run, task)`, `run_references`): in this process (`workers` 1), or the unfinished ones
    in a pool of up to `workers` processes (`pools.py`), each run on `pools.RUN_THREADS` CPU
    threads either way (the same numbers for any --workers), each of which
    makes the task again from its run and prints one labelled line per epoch.
    In a pool the references go first, beside the networks: the peers' lag search is the
    longest single job of a simulated system (minutes) and would otherwise run alone on one CPU
    after every network. A network's error (or Ctrl-C) ends every worker at once; a
    reference's error is raised once every network has finished, so that a peer
    that cannot be fitted costs no network its training."""
    labels = [f"[{i}/{len(jobs)}] {label_of(run)}" for i, (run, _) in enumerate(jobs, 1)]
    todo = [i for i, (run, _) in enumerate(jobs) if not finished(run_dir(store.out, run))]
    ref_todo = [i for i, (run, _) in enumerate(refs) if not _reference_kept(store, run)]
    results, ref_results = [None] * len(jobs), [None] * len(refs)
    if workers <= 1 and todo + ref_todo:
        pools.fix_threads()  # the threads a pool's worker has: the same numbers either way
    if workers > 1 and todo + ref_todo:
        from concurrent.futures import as_completed
        from concurrent.futures.process import BrokenProcessPool

        try:
            n = min(workers, len(todo) + len(ref_todo))
            with pools.pool(n, pools.threads(workers)) as pool:
                futures = {pool.submit(_reference_in_worker, refs[i][0], store):
                           (ref_results, i) for i in ref_todo}  # fmt: skip
                futures.update({pool.submit(_train_in_worker, jobs[i][0], store, labels[i]):
                                (results, i) for i in todo})  # fmt: skip
                failed = None  # a reference's error, raised once the networks are done
                for fut in as_completed(futures):
                    out, i = futures[fut]
                    try:
                        out[i] = fut.result()
                    except Exception as exc:
                        if out is results:
                            raise
                        print(f"[ref]  {refs[i][0].family} failed ({exc!r}); the networks go "
                              "on, the error follows them", flush=True)  # fmt: skip
                        failed = exc if failed is None else failed
                if failed is not None:
                    raise failed
        except BrokenProcessPool:
            raise WorkerDied(
                "a training process ended abruptly (out of memory?); the runs it left resume "
                "when the same command is run again"
            ) from None
    for i, (run, task) in enumerate(jobs):
        if results[i] is None:
            print(labels[i], flush=True)
            results[i] = train_one(run, task, store)
    for i, (run, task) in enumerate(refs):
        if ref_results[i] is None:
            ref_results[i] = reference(run, task, store)
    return results + ref_results


class WorkerDied(RuntimeError):
    """A pool worker was killed (e.g. by the kernel's out-of-memory killer): one line, exit 1."""


_WORKER_TASK = {}  # a pool worker's last task: its next run of the same formulation shares it


def _worker_task(run: RunSpec) -> Task:
    key = task_key(run)
    if key not in _WORKER_TASK:
        _WORKER_TASK.clear()
        _WORKER_TASK[key] = make_task(run)
    return _WORKER_TASK[key]


def _reference_in_worker(run: RunSpec, store: Store) -> dict:
    return reference(run, _worker_task(run), store)


def _train_in_worker(run: RunSpec, store: Store, label: str) -> dict:
    print(label, flush=True)
    task = _worker_task(run)
    return train_one(run, task, store, label=label.split("] ", 1)[-1])


def _check_conflicts(runs, store: Store, budget: bool = True):
    for run in runs:
        conflict = recipe_conflict(store.out, run, budget)
        if conflict:
            raise UsageError(conflict)


def keep(run: RunSpec, task: Task, store: Store, label: str | None = None) -> dict:
    """Make (or keep) one run's folder, of either kind: a network's (`train_one`) or a
    reference's (`reference`)."""
    if isinstance(run.model, Reference):
        return reference(run, task, store)
    return train_one(run, task, store, label)


def train_one(run: RunSpec, task: Task, store: Store, label: str | None = None) -> dict:
    """Train, evaluate and save one run; returns its metrics (skips a finished run). With a
    `label` (a run of a pool), progress is one line per epoch that begins with it.

    The run is locked (`seed<k>.lock`, an advisory flock beside the run folder) so that two
    processes never train, resume or publish the same run at once; the second one gets a
    one-line error (exit 2) instead of interleaving its checkpoints with the first one's.
    """
    final = run_dir(store.out, run)
    with locked(final, "trained"):
        return _train_one_locked(run, task, store, final, label)


def _train_one_locked(run: RunSpec, task: Task, store: Store, final: Path, label) -> dict:
    done = finished(final)
    if done:
        print(f"skip   {final} (finished)", flush=True)
        return done
    if final.exists():
        shutil.rmtree(final)  # a failed run is retried
    partial = final.with_name(final.name + ".partial")
    partial.mkdir(parents=True, exist_ok=True)
    write_json(core.run_config(run, task, store.argv), partial / "config.json")
    write_json(task.normalization, partial / "normalization.json")
    fitted = core.fit_network(run, task, partial, label, store.quiet, store.argv)
    metrics = fitted.metrics
    if metrics["status"] != "ok":
        print(f"FAILED {final}: {metrics['reason']}", flush=True)
    else:
        model_files.save(fitted.model, partial)
        compare.write_free_runs(fitted.free_runs, partial)
    write_json(metrics, partial / "metrics.json")
    ckpt, *stage = fitted.checkpoints
    if stage:  # the second stage's files first: a kill in between resumes a consistent state
        stage[0].discard()
        (partial / core.FIRST_STAGE).unlink(missing_ok=True)
    ckpt.discard()
    publish(partial, final)
    for mean in means.means_of(store.out, run):  # made from the seed this run replaces
        shutil.rmtree(mean)
        print(f"remove {mean} (seed {run.seed} trained again: `ensembles` makes it anew)")
    if metrics["status"] == "ok":
        summary(final, metrics)
    return metrics


def run_references(base: RunSpec, task: Task, store: Store, names=None) -> list:
    """The reference rows of a task (`core.fit_reference`: the classical peers and, for a
    simulated system, the oracle) on `plan.reference_base`'s data, each in its run folder.
    Both are deterministic and take seconds to minutes: a finished one made with the same
    profile settings is kept, any other is made again. `names`: only these references
    (default: every one the system has)."""
    return [reference(reference_run(base, name), task, store) for name in core.reference_names(task)
            if names is None or name in names]  # fmt: skip


def reference(run: RunSpec, task: Task, store: Store) -> dict:
    """Make (or keep) one reference run's folder."""

    final = run_dir(store.out, run)
    if _reference_kept(store, run):
        print(f"skip   {final} (finished)", flush=True)
        return finished(final)
    print(f"[ref]  {run.data.name} {run.family}", flush=True)
    partial = final.with_name(final.name + ".partial")
    shutil.rmtree(partial, ignore_errors=True)
    partial.mkdir(parents=True)
    fitted = core.fit_reference(run, task, store.argv)
    if fitted.model is not None:  # a peer: the fitted model itself (an oracle has none)
        model_files.save(fitted.model, partial)
    compare.write_free_runs(fitted.free_runs, partial)
    write_json(fitted.config, partial / "config.json")
    write_json(task.normalization, partial / "normalization.json")
    write_json(fitted.metrics, partial / "metrics.json")
    publish(partial, final)
    summary(final, fitted.metrics)
    return fitted.metrics


def _reference_kept(store: Store, run: RunSpec) -> bool:
    """A finished reference run made with the same profile settings, on the same log."""
    final = run_dir(store.out, run)
    config = stored(final)
    return bool(finished(final) and same_reference_settings(run, config) and same_log(run, config))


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
