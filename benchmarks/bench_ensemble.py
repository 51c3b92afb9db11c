"""One seed, the seed kept on validation, or the mean of every seed's simulation?

    python benchmarks/bench_ensemble.py RESULTS/runs/LOG/mlp-sim/mse [more model folders]

Each argument is a model folder of a CSV log's run store (`<out>/runs/<log>/<model>/<loss>`,
its `seed*` run folders trained by train.py). For the validation part and the test part of the
log (as train.py split them), every seed is simulated freely over the part
(`Identifier.simulate`: from its first lb samples, on the measured input), and three answers
are scored by the free-run RRSE (mean over the outputs):

- one seed: the median over the seeds (what a user with one random seed expects);
- the kept seed: the one with the lowest validation score (`peers.selection_score`, the score
  REPORT.md keeps a seed by); on validation this is optimistic, since validation chose it;
- the ensemble: the mean of every seed's simulated outputs, scored as one model.

Nothing is trained: the seeds' runs are loaded (`Identifier.from_run`). Validation decides; the
test part is shown beside it.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

import numpy as np  # noqa: E402


def rrse(sim: np.ndarray, y: np.ndarray) -> float:
    """Mean over the outputs of sqrt(sum (y - sim)^2 / sum (y - mean y)^2), over the rows that
    are simulated (non-NaN): `evaluate.free_run_scores`, as the runs are scored."""
    from whiten.evaluate import free_run_scores

    rows = ~np.isnan(sim).any(axis=1)
    return float(np.mean(free_run_scores(sim[rows], y[rows])["rrse"]))


def answers(sims: list, y: np.ndarray, val_scores: list) -> dict:
    """The three answers' RRSE on one part: `sims` per seed `(N, C)` (NaN outside the run)."""
    each = [rrse(s, y) for s in sims]
    return {"median seed": float(np.median(each)), "kept seed": each[int(np.argmin(val_scores))],
            "ensemble": rrse(np.mean(sims, axis=0), y), "per seed": each}  # fmt: skip


def finished(folder) -> list:
    """The finished seed runs of a model folder, in seed order: `seed<k>` folders whose
    metrics.json says "ok" (not a killed run's `.partial` or `.lock`, nor a failed run)."""
    out = []
    for f in Path(folder).glob("seed*"):
        metrics = f / "metrics.json"
        if f.name[4:].isdigit() and metrics.is_file():
            if json.loads(metrics.read_text()).get("status") == "ok":
                out.append(f)
    return sorted(out, key=lambda f: int(f.name[4:]))


def parts(m) -> dict:
    """{"val", "test"}: the log's parts as train.py split them, frames with `t`."""
    from whiten.tasks import make_task

    frames = make_task(m.config_).series["frames"]
    return {"val": frames["val"], "test": frames["test_interp"]}


def main(argv=None) -> int:
    from whiten import Identifier
    from whiten.peers import selection_score

    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("folders", nargs="+", help="model folders <out>/runs/<log>/<model>/<loss>")
    a = p.parse_args(argv)
    print("| model folder | seeds | part | one seed (median) | kept seed | ensemble | per seed |")
    print("|---|---|---|---|---|---|---|")
    for folder in a.folders:
        ms = [Identifier.from_run(f) for f in finished(folder)]
        scores = []
        for m in ms:
            v = m.metrics_["splits"]["val"]
            free = v.get("free_run", {})
            rrse = free.get("rrse") if free.get("finite", True) else None
            scores.append(selection_score(v["rmse_norm"], rrse)[0])
        outputs = ms[0].metrics_["outputs"]
        for part, df in parts(ms[0]).items():
            sims = [m.simulate(df)[outputs].to_numpy(dtype=float) for m in ms]
            r = answers(sims, df[outputs].to_numpy(dtype=float), scores)
            each = " ".join(f"{x:.4g}" for x in r["per seed"])
            print(f"| {folder} | {len(ms)} | {part} | {r['median seed']:.4g} | "
                  f"{r['kept seed']:.4g} | {r['ensemble']:.4g} | {each} |", flush=True)  # fmt: skip
    return 0


if __name__ == "__main__":
    sys.exit(main())
