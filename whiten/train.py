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
seeds are then averaged into one model (`ensembles`: `runs/<log>/mlp-sim-meanK/<loss>/seed0-K/`,
a copy of each member's files, nothing trained; removed when one of its seeds is trained again).

It builds a run's model from `models.MODELS` and its loss from `losses.get_loss`, on the data
`tasks` makes from a system (`data_gen.SYSTEMS`). What a run's options mean is `recipe`, its
folder and key `run_folders`; `whiten.Identifier` calls `train_one` and `run_references` too.
"""

from __future__ import annotations

import contextlib
import dataclasses
import fcntl
import filecmp
import json
import os
import shutil
import sys
from dataclasses import dataclass
from pathlib import Path

os.environ.setdefault("TF_CPP_MIN_LOG_LEVEL", "3")

import numpy as np  # noqa: E402

from whiten import compare, core, ensemble, formulations, model_files, plan, pools, report  # noqa: E402
from whiten.cli import UsageError, check_writable  # noqa: E402
from whiten.command import Config, parse_args  # noqa: E402
from whiten.data_gen import DataError  # noqa: E402
from whiten.data_gen.io import write_json  # noqa: E402
from whiten.recipe import CSV, ensembled  # noqa: E402
from whiten.run_folders import (  # noqa: E402
    RunKey,
    ensemble_dir,
    recipe_conflict,
    reference_run,
    run_dir,
    same_log,
    same_reference_settings,
    seeds_text,
)
from whiten.runspec import Reference, RunSpec  # noqa: E402
from whiten.tasks import Task, make_task, task_key  # noqa: E402


@dataclass(frozen=True)
class Store:
    """Where and how runs are kept: the results root, the command that made them (its words,
    into each run's config.json) and whether to print one line per epoch."""

    out: str
    argv: tuple = ()
    quiet: bool = False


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
    results += ensembles(jobs, store)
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
    todo = [i for i, (run, _) in enumerate(jobs) if not _finished(run_dir(store.out, run))]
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
    with _locked(final, "trained"):
        return _train_one_locked(run, task, store, final, label)


@contextlib.contextmanager
def _locked(final: Path, doing: str):
    """An advisory flock on `seed<k>.lock` beside a run folder while it is made; a second
    process gets a one-line error (exit 2)."""
    final.parent.mkdir(parents=True, exist_ok=True)
    lock_path = final.with_name(final.name + ".lock")
    with open(lock_path, "w") as lock:
        try:
            fcntl.flock(lock, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            raise UsageError(
                f"{final} is being {doing} by another process; wait for it or stop it"
            ) from None
        try:
            yield
        finally:
            lock_path.unlink(missing_ok=True)


def _train_one_locked(run: RunSpec, task: Task, store: Store, final: Path, label) -> dict:
    done = _finished(final)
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
    _publish(partial, final)
    for mean in _means_of(store.out, run):  # made from the seed this run replaces
        shutil.rmtree(mean)
        print(f"remove {mean} (seed {run.seed} trained again: `ensembles` makes it anew)")
    if metrics["status"] == "ok":
        _summary(final, metrics)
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
        return _finished(final)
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
    _publish(partial, final)
    _summary(final, fitted.metrics)
    return fitted.metrics


def ensembles(jobs: list, store: Store) -> list:
    """The mean of each ensembled model's seeds (`recipe.ensembled`: a CSV log's simulation
    model), once two or more of its seeds have finished with a finite validation free run
    (`ensemble.averaged`; `core.fit_ensemble`, nothing trained):
    its own run folder (`run_folders.ensemble_dir`), with a copy of each member's files, kept
    while its members are those seeds' finished models and made again otherwise."""
    groups = {}
    for run, task in jobs:
        if ensembled(run):
            groups.setdefault(dataclasses.replace(run, seed=0), []).append((run, task))
    out = []
    for group in groups.values():
        done = [(run, task, m) for run, task in group
                if (m := _finished(run_dir(store.out, run)))]  # fmt: skip
        diverged = [run.seed for run, _, m in done if not ensemble.averaged(m)]
        if diverged:
            print(f"leave  seed{'s' * (len(diverged) > 1)} {seeds_text(diverged)} of "
                  f"{RunKey.of(group[0][0]).model_variant} out of the mean: "
                  "its validation free run diverged", flush=True)  # fmt: skip
            done = [d for d in done if d[0].seed not in diverged]
        if len(done) < 2:
            continue
        done.sort(key=lambda d: d[0].seed)  # one folder whatever order --seeds gave them
        final = ensemble_dir(store.out, done[0][0], [run.seed for run, _, _ in done])
        with _locked(final, "made"):
            metrics = _mean(done, final, store)
        out += [metrics] if metrics else []
    return out


def _mean(done: list, final: Path, store: Store) -> dict | None:
    """Make (or keep) the folder of the mean of these finished seeds `(run, task, metrics)`;
    its metrics, None where their weights are not at hand."""
    seeds = tuple(run.seed for run, _, _ in done)
    folders = [run_dir(store.out, r) for r, _, _ in done]
    missing = [r.seed for (r, _, _), f in zip(done, folders, strict=True)
               if not (f / model_files.NETWORK).exists()]  # fmt: skip
    if _finished(final) and (missing or _same_members(final, folders)):
        print(f"skip   {final} (finished)", flush=True)  # weights not at hand: trusted as is
        return _finished(final)
    if missing:  # committed runs keep no weights (.gitignore): nothing to average
        print(f"skip   {final}: no weights ({model_files.NETWORK}) in the run folder of "
              f"seed{'s' * (len(missing) > 1)} {seeds_text(missing)}; train them again into "
              "another --out to make their mean", flush=True)  # fmt: skip
        return None
    pools.fix_threads()  # as the members were scored (a no-op where TensorFlow has run)
    task = done[0][1]
    members = [(run, formulations.load(f, run, task.series["system"]), m)
               for (run, _, m), f in zip(done, folders, strict=True)]  # fmt: skip
    key = RunKey.of(done[0][0])
    print(f"[ens]  {key.system} {key.model_variant} {key.loss_variant}: the mean of seeds "
          f"{seeds_text(seeds)}", flush=True)  # fmt: skip
    fitted = core.fit_ensemble(members, task, store.argv)
    partial = final.with_name(final.name + ".partial")
    shutil.rmtree(partial, ignore_errors=True)
    partial.mkdir(parents=True)
    ensemble.copy_members(partial, dict(zip(seeds, folders, strict=True)))
    compare.write_free_runs(fitted.free_runs, partial)
    write_json(fitted.config, partial / "config.json")
    write_json(fitted.metrics, partial / "metrics.json")
    _publish(partial, final)
    _summary(final, fitted.metrics)
    return fitted.metrics


def _means_of(out, run: RunSpec) -> list[Path]:
    """The folders of the means (`ensemble_dir`) whose members include `run`'s seed."""
    key = RunKey.of(run)
    folder = Path(out) / "runs" / key.system
    return [f for f in sorted(folder.glob(f"{key.model_variant}-mean*/{key.loss_variant}/seed*"))
            if ensemble.is_ensemble(f) and run.seed in ensemble.seeds_of(f)]  # fmt: skip


def _same_members(final: Path, folders: list) -> bool:
    """The ensemble folder's members are the files of these run folders."""
    seeds = [json.loads((f / "metrics.json").read_text())["seed"] for f in folders]
    if not ensemble.is_ensemble(final) or list(ensemble.seeds_of(final)) != seeds:
        return False
    pairs = [(f / model_files.NETWORK, ensemble.member_dir(final, s) / model_files.NETWORK)
             for f, s in zip(folders, seeds, strict=True)]  # fmt: skip
    return all(b.exists() and filecmp.cmp(a, b, shallow=False) for a, b in pairs)


def _reference_kept(store: Store, run: RunSpec) -> bool:
    """A finished reference run made with the same profile settings, on the same log."""
    final = run_dir(store.out, run)
    stored = _stored(final)
    return bool(_finished(final) and same_reference_settings(run, stored) and same_log(run, stored))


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


def _publish(partial: Path, final: Path):
    if final.exists():
        shutil.rmtree(final)
    partial.rename(final)


def _summary(final: Path, m: dict):
    if m.get("members"):  # an ensemble: nothing trained, its members' time summed
        parts = [f"done   {final}  the mean of seeds {seeds_text(m['members'])} "
                 f"({m['train_seconds']:.0f}s of training in all)"]  # fmt: skip
    else:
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
