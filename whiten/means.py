"""The mean of a model's seeds, a run of its own: scored in memory or kept in the run store,
nothing trained; and the choice between it and a seed.

    fitted = fit_ensemble([(run, predictor, metrics), ...], task)   # in memory: core.Fitted
    ensembles(jobs, store)   # runs/<log>/mlp-sim-meanK/<loss>/seed0-K/, members' files copied
    means_of(out, run)       # the folders of the means made from a seed's run
    seed_row(seed, metrics, test)   # a seed's validation score and free-run RRSE
    keeps_mean(mean_row, seed_rows)   # kept where it scores below the seeds' mean
    spread(seeds_table, outputs)      # the test free run over the seeds, beside the kept one

The predictor and which seeds join it are `ensemble`'s (`MeanPredictor`, `averaged`: a finite
validation free run). train.py makes the means after its runs (`ensembles`); `Identifier(seeds=)`
makes one in memory (`fit_ensemble`) or, with `out=`, as train.py does (`ensemble_folder`), and
keeps it as REPORT.md chooses between the mean's row and the seeds' row.
"""

from __future__ import annotations

import dataclasses
import filecmp
import json
import shutil
from pathlib import Path

import pandas as pd

from whiten import compare, ensemble, formulations, model_files, pools
from whiten.core import Fitted, ljb_weight, run_config
from whiten.data_gen.io import write_json
from whiten.machine import entries, trained_on
from whiten.recipe import ensembled
from whiten.run_folders import RunKey, ensemble_dir, run_dir, seeds_text
from whiten.run_store import Store, finished, locked, publish, summary
from whiten.tasks import Task


def fit_ensemble(members: list, task: Task, argv=()) -> Fitted:
    """The mean of several seeds' models (`ensemble.MeanPredictor`), scored on every split as
    one model. `members`: `(run, predictor, metrics)` of finished runs that differ only in their
    seed; nothing is trained. Its key is their key with `members` = K; its metrics name the
    seeds and sum their training time."""
    runs = [r for r, _, _ in members]
    seeds = tuple(r.seed for r in runs)
    first = runs[0]
    if len(set(seeds)) != len(seeds) or any(
        dataclasses.replace(r, seed=first.seed) != first for r in runs
    ):
        raise ValueError("fit_ensemble: the members must be runs that differ only in their seed")
    predictor = ensemble.MeanPredictor([p for _, p, _ in members], seeds)
    key = dataclasses.replace(RunKey.of(first), members=len(seeds))
    free_runs = {}
    metrics = {
        "key": key.to_json(),
        "system": first.data.name,
        "model": first.family,
        "loss": first.loss.name,
        "seed": first.seed,
        "members": list(seeds),  # the seeds whose models are averaged
        "model_variant": key.model_variant,
        "loss_variant": key.loss_variant,
        "ljb_weight": ljb_weight(first),
        "profile": first.profile,
        "outputs": task.outputs,
        "train_seconds": round(sum(m["train_seconds"] for _, _, m in members), 2),
        "epochs_run": int(max(m["epochs_run"] for _, _, m in members)),
        "resumed": False,
        "status": "ok",
        "best_epoch": None,
        "n_params": predictor.count_params(),
        "splits": task.evaluate(predictor, None, free_runs),
    }
    metrics.update(entries([x for _, _, m in members for x in trained_on(m)]))  # its members'
    config = {**run_config(first, task, argv), "members": list(seeds),
              "model_variant": key.model_variant}  # fmt: skip
    return Fitted(None, predictor, task.normalization, config, metrics, free_runs=free_runs)


def ensembles(jobs: list, store: Store) -> list:
    """The mean of each ensembled model's seeds (`recipe.ensembled`: a CSV log's simulation
    model), once two or more of its seeds have finished with a finite validation free run
    (`ensemble.averaged`; `fit_ensemble`, nothing trained):
    its own run folder (`run_folders.ensemble_dir`), with a copy of each member's files, kept
    while its members are those seeds' finished models and made again otherwise."""
    groups = {}
    for run, task in jobs:
        if ensembled(run):
            groups.setdefault(dataclasses.replace(run, seed=0), []).append((run, task))
    out = []
    for group in groups.values():
        done = [(run, task, m) for run, task in group
                if (m := finished(run_dir(store.out, run)))]  # fmt: skip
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
        with locked(final, "made"):
            metrics = _mean(done, final, store)
        out += [metrics] if metrics else []
    return out


def ensemble_folder(jobs: list, out, quiet: bool = True) -> Path:
    """`ensembles` of these seeds' finished runs `(run, task)` under the results root `out`
    (every one averaged): the folder of their mean."""
    ensembles(jobs, Store(str(out), (), quiet))
    return ensemble_dir(out, jobs[0][0], sorted(run.seed for run, _ in jobs))


def _mean(done: list, final: Path, store: Store) -> dict | None:
    """Make (or keep) the folder of the mean of these finished seeds `(run, task, metrics)`;
    its metrics, None where their weights are not at hand."""
    seeds = tuple(run.seed for run, _, _ in done)
    folders = [run_dir(store.out, r) for r, _, _ in done]
    missing = [r.seed for (r, _, _), f in zip(done, folders, strict=True)
               if not (f / model_files.NETWORK).exists()]  # fmt: skip
    if finished(final) and (missing or _same_members(final, folders)):
        print(f"skip   {final} (finished)", flush=True)  # weights not at hand: trusted as is
        return finished(final)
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
    fitted = fit_ensemble(members, task, store.argv)
    partial = final.with_name(final.name + ".partial")
    shutil.rmtree(partial, ignore_errors=True)
    partial.mkdir(parents=True)
    ensemble.copy_members(partial, dict(zip(seeds, folders, strict=True)))
    compare.write_free_runs(fitted.free_runs, partial)
    write_json(fitted.config, partial / "config.json")
    write_json(fitted.metrics, partial / "metrics.json")
    publish(partial, final)
    summary(final, fitted.metrics)
    return fitted.metrics


def means_of(out, run) -> list[Path]:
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


def seed_row(seed, metrics: dict, test: str) -> dict:
    """A seed's (or the mean's) validation score (`peers.selection_score`, what REPORT.md keeps
    a row by) and its validation and `test` split's free-run RRSE (per output; None where it
    diverged or has none)."""
    from whiten.peers import selection_score

    def rrse(split):
        free = metrics["splits"].get(split, {}).get("free_run", {})
        return free.get("rrse") if free.get("finite", True) and free.get("rrse") else None

    val = metrics["splits"]["val"]
    return {"seed": seed, "val_score": selection_score(val["rmse_norm"], rrse("val"))[0],
            "val_free_run_rrse": rrse("val"), "test_free_run_rrse": rrse(test)}  # fmt: skip


def keeps_mean(mean_row: dict, seed_rows: list) -> bool:
    """REPORT.md's choice between the mean's row and the seeds' row: the mean where its
    validation score is below the seeds' mean score."""
    return mean_row["val_score"] < sum(r["val_score"] for r in seed_rows) / len(seed_rows)


def spread(table: pd.DataFrame, outputs: list) -> pd.DataFrame:
    """Per output, the test free-run RRSE's median, min and max over the seeds of `table` (rows
    of `seed_row`, the kept one marked) that kept a finite free run, beside the kept model's
    (a seed, or their mean) and its fit (%)."""
    seeds = table[table["seed"] != "mean"]  # the seeds, not their mean
    per_seed = [r for r in seeds["test_free_run_rrse"] if r is not None]
    kept = table.loc[table["kept"], "test_free_run_rrse"].iloc[0]
    nan = [float("nan")] * len(outputs)
    none = dict.fromkeys(("median", "min", "max"), nan)
    over = compare.seed_spread(per_seed) if per_seed else none
    kept = kept if kept is not None else nan
    return pd.DataFrame({**over, "kept": kept, "kept_fit_percent": compare.fit_percent(kept),
                         "seeds": len(per_seed)}, index=outputs)  # fmt: skip
