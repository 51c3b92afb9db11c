"""Many train.py runs at once: the cross product of systems, models, losses, weights, regularizers
and seeds, on a local process pool or on Ray, in the usual run layout, ending with the tables.

    python sweep.py --profile smoke --executor local
    python sweep.py --systems pendulum,dc_motor --models lstm --losses mse,mse+ljb \\
        --ljb-weights 1e-4,1e-3,1e-2 --seeds 0-2 --executor ray [--address ray://head:10001]
    python sweep.py --systems cifar10 --cifar-dir PATH/TO/CIFAR10 --noise 0,0.1
    python sweep.py --systems csv --train-args "--data log.csv --inputs u --outputs y" --seeds 0-4

`--models` applies per system: time-series systems take dense, rnn, cnn, lstm, linear, mlp; cifar10
takes the autoencoder (its only model, and what `all` means for it). `--noise` (the denoising
variant) applies to cifar10 runs only, `--regularizers` to time-series runs only.

The classical peers (least-squares ARX, SysIdentPy NARX) and the oracle rows are made once per
system, in the driver, after the runs. Finished runs are skipped, a failed run is retried once,
and killing the sweep loses only the runs in flight (they resume from their last epoch next time).
With `--executor ray` and no `--address` a local Ray instance is started, so the same command
works on a laptop and on a cluster; every node must see the repository and the driver's working
folder at the same paths (a shared filesystem): each run changes to that folder, so relative
`--out` and `--data-root` mean there what they mean to the user, and config.json records the
paths as the user gave them. Each run asks Ray for one CPU, and one GPU where the cluster has GPUs.
"""

from __future__ import annotations

import itertools
import json
import os
import sys
import time
from concurrent.futures import as_completed
from dataclasses import dataclass
from pathlib import Path

from whiten import command, pools, recipe, report, run_folders, tasks, train
from whiten.cli import UsageError, from_argv, opt, parse_seeds, split_list
from whiten.data_gen import DataError
from whiten.plan import expand, reference_base
from whiten.recipe import ALL_SYSTEMS, CSV, IMAGE_SYSTEMS, LOSS_NAMES, MODEL_NAMES, PROFILES

ROOT = Path(__file__).resolve().parents[1]  # the folder holding the whiten package
REGULARIZERS = {
    "none": [],
    "dropout": ["--dropout", "0.1", "--recurrent-dropout", "0.25"],  # the paper's LSTM study
    "l2": ["--l2", "1e-3"],
}


def _regularizer(reg: str, model: str) -> list:
    """`REGULARIZERS[reg]`'s options for one family: its recurrent dropout only where the
    family has recurrent layers (train.py refuses an option that acts on none of its runs)."""
    argv = REGULARIZERS[reg]
    if model in ("rnn", "lstm") or "--recurrent-dropout" not in argv:
        return argv
    i = argv.index("--recurrent-dropout")
    return argv[:i] + argv[i + 2 :]


@dataclass(frozen=True)
class SweepConfig:
    systems: str = opt(
        "pendulum",
        "comma list of " + ",".join(ALL_SYSTEMS) + " (csv: your log, named in --train-args)",
    )
    models: str = opt("all", "comma list, or all (dense,rnn,cnn,lstm; autoencoder for cifar10)")
    losses: str = opt("mse,mse+ljb", "comma list of " + ",".join(LOSS_NAMES))
    ljb_weights: str | None = opt(
        None, "comma list of lambda for the LJB losses (default: each system's)", type=str
    )
    regularizers: str = opt("none", "comma list of " + ",".join(REGULARIZERS))
    seeds: str | None = opt(None, "e.g. 0-9 or 0,3 (default: the profile's)", type=str)
    profile: str = opt("quick", "train.py profile", choices=tuple(PROFILES))
    out: str = opt("results", "results root (shared by all workers)")
    data_root: str = opt("data", "folder holding <system>/ datasets")
    cifar_dir: str | None = opt(
        None,
        "cifar10: the local CIFAR-10 copy (see train.py --help; default: train.py's)",
        type=str,
    )
    noise: str = opt("0", "cifar10: comma list of input-noise sigmas (0.1: denoising)")
    executor: str = opt("local", "where runs execute", choices=("local", "ray"))
    workers: int | None = opt(None, "local: processes (default: CPUs // 2, at least 1)", type=int)
    address: str | None = opt(None, "ray: address of an existing cluster", type=str)
    train_args: str = opt("", "extra train.py flags for every run, quoted")
    report: bool = opt(True, "skip the tables at the end", flag="--no-report")

    def __post_init__(self):
        if self.workers is not None and self.workers < 1:
            raise UsageError("--workers must be >= 1")


def parse_args(argv=None) -> SweepConfig:
    return from_argv(SweepConfig, argv, "sweep.py", __doc__.split("\n")[0])


def plan(a) -> list[list[str]]:
    """The argv of every run (one model, one loss, one seed each)."""
    systems = split_list(a.systems, ALL_SYSTEMS, "--systems")
    wanted = None if a.models == "all" else split_list(a.models, MODEL_NAMES, "--models")
    try:
        noises = [float(x) for x in a.noise.split(",")]
    except ValueError:
        raise UsageError(f"--noise: not a comma list of numbers: {a.noise!r}") from None
    loss_names = split_list(a.losses, LOSS_NAMES, "--losses")
    regs = split_list(a.regularizers, tuple(REGULARIZERS), "--regularizers")
    seeds = parse_seeds(a.seeds or PROFILES[a.profile].seeds)
    try:
        weights = [None] if not a.ljb_weights else [float(w) for w in a.ljb_weights.split(",")]
    except ValueError:
        raise UsageError(f"--ljb-weights: not a comma list of numbers: {a.ljb_weights!r}") from None
    runs = []
    for system in systems:
        valid, default = recipe.system_models(system)
        models = default if wanted is None else tuple(m for m in wanted if m in valid)
        if not models:
            raise UsageError(
                f"--models {a.models} has no model for {system} (it takes {', '.join(valid)})"
            )
        runs += _system_runs(a, system, models, loss_names, regs, seeds, weights, noises)
    for argv in runs:  # validate every run now: a typo or a clash fails before anything starts
        cfg = command.parse_args(argv)
        # the budget is compared when train.py sizes the run
        conflict = run_folders.recipe_conflict(cfg.out, _one(cfg), budget=False)
        if conflict:
            raise UsageError(conflict)
    return runs


def _system_runs(a, system, models, loss_names, regs, seeds, weights, noises):
    image = system in IMAGE_SYSTEMS
    runs = []
    for model, loss, reg, seed, noise in itertools.product(
        models, loss_names, ["none"] if image else regs, seeds, noises if image else [0.0]
    ):
        for w in weights if loss != "mse" else [None]:
            argv = [
                "--system",
                system,
                "--model",
                model,
                "--loss",
                loss,
                "--no-baseline",
                "--seeds",
                str(seed),
                "--profile",
                a.profile,
                "--out",
                a.out,
                "--quiet",
                "--no-report",
                "--no-references",
                *_regularizer(reg, model),
                *a.train_args.split(),
                "--workers",  # each run in its worker, never in a pool of its own
                "1",
            ]
            if image:
                argv += ["--noise", repr(noise)]
                if a.cifar_dir:
                    argv += ["--cifar-dir", a.cifar_dir]
            elif system not in ("dc_generator", CSV):  # data/<system>, data/pendulum-pn<SIGMA>
                name = command.parse_args(argv).data_path.name
                argv += ["--data-dir", str(Path(a.data_root) / name)]
            if w is not None:
                argv += ["--ljb-weight", repr(w)]
            runs.append(argv)
    return runs


def _one(cfg):
    """The one run of a sweep's command (`plan.expand`)."""
    (run,) = expand(cfg)
    return run


def run_path(argv) -> Path:
    cfg = command.parse_args(argv)
    return run_folders.run_dir(cfg.out, _one(cfg))


def status(argv) -> str:
    path = run_path(argv) / "metrics.json"
    if not path.is_file():
        return "missing"
    return json.loads(path.read_text()).get("status", "unknown")


def execute(argv, cwd: str | None = None) -> dict:
    """Run one training job in this process (a pool worker or a Ray task); retry once on failure.

    `cwd`: the driver's working folder, so that the paths of argv mean what the user typed (a Ray
    worker starts elsewhere)."""
    if cwd:
        os.chdir(cwd)
    start = time.perf_counter()
    attempt = 0
    while attempt < 2:
        attempt += 1
        try:
            rc = train.main(argv)
        except Exception as exc:  # a crash in one run must not take the sweep down
            rc, error = 1, f"{type(exc).__name__}: {exc}"
        else:
            error = None
        st = status(argv)
        if rc == 0 and st == "ok":
            break
    return {
        "argv": argv,
        "status": st if rc == 0 else "error",
        "error": error,
        "attempts": attempt,
        "seconds": round(time.perf_counter() - start, 1),
        "path": str(run_path(argv)),
    }


def run_local(todo, workers, progress):
    with pools.pool(workers) as pool:
        futures = [pool.submit(execute, argv) for argv in todo]
        for fut in as_completed(futures):
            yield progress(fut.result())


def run_ray(todo, address, progress):
    import ray

    env = {"env_vars": {"PYTHONPATH": str(ROOT), "TF_CPP_MIN_LOG_LEVEL": "3"}}
    if address:
        ray.init(address=address, runtime_env=env, log_to_driver=False)
    else:
        ray.init(
            num_cpus=os.cpu_count(), runtime_env=env, log_to_driver=False, include_dashboard=False
        )
    try:
        gpus = 1 if ray.cluster_resources().get("GPU", 0) >= 1 else 0
        task = ray.remote(num_cpus=1, num_gpus=gpus, max_retries=0)(execute)
        pending = [task.remote(argv, os.getcwd()) for argv in todo]
        while pending:
            done, pending = ray.wait(pending, num_returns=1)
            yield progress(ray.get(done[0]))
    finally:
        ray.shutdown()


def run_references(runs):
    """The peers and the oracle, once per system and window formulation, in this process."""
    first = {}
    for argv in runs:
        cfg = command.parse_args(argv)
        if not cfg.image:
            base = reference_base(cfg)
            where = run_folders.reference_dir(cfg.out, base, "arx").parent.parent
            first.setdefault(where, (base, train.Store(cfg.out, tuple(cfg.argv), cfg.quiet)))
    for base, store in first.values():
        train.run_references(base, tasks.make_task(base), store)


def sweep(a) -> dict:
    from tqdm import tqdm

    runs = plan(a)
    todo = [argv for argv in runs if status(argv) != "ok"]
    summary = {
        "planned": len(runs),
        "skipped": len(runs) - len(todo),
        "done": 0,
        "failed": 0,
        "failures": [],
    }
    print(
        f"sweep: {len(runs)} runs, {summary['skipped']} finished already, {len(todo)} to do "
        f"({a.executor})",
        flush=True,
    )
    # Datasets first, in this process: two workers must not generate the same one at once.
    first = {}
    for argv in todo:
        cfg = command.parse_args(argv)
        if cfg.system not in IMAGE_SYSTEMS:  # CIFAR-10 is read, not made
            first.setdefault(cfg.system_name, argv)
    for argv in first.values():
        tasks.ensure_data(_one(command.parse_args(argv)))
    bar = tqdm(total=len(todo), unit="run", desc="sweep")

    def progress(result):
        bar.update(1)
        if result["status"] == "ok":
            summary["done"] += 1
        else:
            summary["failed"] += 1
            summary["failures"].append(result)
            bar.write(f"failed: {result['path']} ({result['status']}: {result['error']})")
        return result

    if todo:
        if a.executor == "local":
            workers = a.workers or max(1, (os.cpu_count() or 1) // 2)
            results = list(run_local(todo, workers, progress))
        else:
            results = list(run_ray(todo, a.address, progress))
    else:
        results = []
    bar.close()
    summary["seconds"] = round(sum(r["seconds"] for r in results), 1)
    run_references(runs)
    print(
        f"sweep: done {summary['done']}, skipped {summary['skipped']}, failed {summary['failed']}",
        flush=True,
    )
    if a.report:
        systems = sorted({command.parse_args(argv).system_name for argv in runs})
        for path in report.write(Path(a.out), systems):
            print(f"wrote {path}")
    return summary


def main(argv=None) -> int:
    try:
        summary = sweep(parse_args(argv))
    except (UsageError, DataError) as exc:
        print(f"sweep.py: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("sweep.py: interrupted; run the same command again to continue", file=sys.stderr)
        return 130
    return 1 if summary["failed"] else 0


if __name__ == "__main__":
    sys.exit(main())
