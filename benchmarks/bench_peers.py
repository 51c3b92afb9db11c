"""The classical peers at full strength: the project's peer code against SysIdentPy's own figure.

    python benchmarks/bench_peers.py --f16 PATH/TO/f16.csv     # F-16 GVT (sysidentpy-data, MIT)

1. SysIdentPy's documented F-16 example (linear FROLS, ylag 20, xlag 1-9 on both inputs, BIC;
   the first half identifies, the second half is simulated): free-run RRSE 0.291. The same
   structure fitted by `peers.fit_narx` and simulated by `evaluate.evaluate_split`'s free run.
2. The F-16 record through the CSV path (`--split 0.4,0.1,0.5`: the test part is the same
   second half), the lags searched by `peers.search_lags` on the validation part only: each
   peer's chosen lag, its selection time, and its test free-run RRSE.
3. The shipped DC-generator record (`--system dc_generator`): the peers refitted by the current
   code next to the committed ones (`results/runs/dc_generator/{arx,narx}`), RRSE 1-step /
   10-step / free run on the test half.

Every fit runs in a temporary folder; nothing under results/ is written.
"""

from __future__ import annotations

import argparse
import json
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

import numpy as np  # noqa: E402

from whiten import evaluate, peers, plan, tasks, train  # noqa: E402
from whiten.command import parse_args  # noqa: E402

SYSIDENTPY_F16_RRSE = 0.291  # quoted: SysIdentPy's documentation, F-16 example


def layout_of(task):
    system = task.series["system"]
    return peers.Layout(
        task.series["run"].window.lb, task.series["run"].window.lf, len(system.outputs),
        len(system.inputs),
        tuple(o in system.relative for o in system.outputs),
    )  # fmt: skip


def example_structure(f16: str, out: Path) -> float:
    """SysIdentPy's example split and structure through the project's peer code."""
    cfg = parse_args(["--system", "csv", "--data", f16, "--inputs", "x1,x2", "--outputs", "y",
                      "--split", "0.49,0.01,0.5", "--name", "f16", "--out", str(out)])  # fmt: skip
    run = plan.reference_base(cfg)  # the peers' data: the plain windows
    task = tasks.make_task(run)
    frames, system, norm = task.series["frames"], task.series["system"], task.series["norm"]
    import pandas as pd

    first = pd.concat([frames["train"], frames["val"]])  # the whole first half identifies
    episodes = peers.training_series({"train": first}, "train", system, norm)
    peer = peers.fit_narx(episodes, layout_of(task), lag=20, degree=1, input_lag=9)
    test = evaluate.Split(task.series["windows"]["test_interp"], frames["test_interp"])
    scoring = evaluate.Scoring(run.window.spec, system.inputs, system.outputs, (),
                               run.window.score_lags, run.free_run_steps)  # fmt: skip
    m = evaluate.evaluate_split(task.scored(peer), test, scoring)
    return float(m["free_run"]["rrse"][0]), len(peer.theta[0])


def search(argv: list, out: Path) -> dict:
    cfg = parse_args([*argv, "--out", str(out)])
    base = plan.reference_base(cfg)
    rows = {}
    for m in train.run_references(base, tasks.make_task(base), train.Store(cfg.out)):
        if m["model"] not in peers_names():
            continue
        folder = next((out / "runs").glob(f"*/{m['model']}/mse/seed0"))
        about = json.loads((folder / "config.json").read_text())
        rows[m["model"]] = {
            "chosen": about["chosen"],
            "seconds": about["selection_seconds"],
            "tried": len(about["selection"]),
            "test": m["splits"]["test_interp"],
        }
    return rows


def peers_names():
    from whiten.recipe import PEERS

    return PEERS


def rrse(split: dict) -> str:
    fr = split["free_run"].get("rrse") or [float("nan")]
    return (f"{np.mean(split['rrse_1step']):.4f} / {np.mean(split['rrse_lf']):.4f} / "
            f"{np.mean(fr):.4f}")  # fmt: skip


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument(
        "--f16", help="the F-16 record f16.csv (columns x1,x2,y); skipped if absent"
    )
    args = parser.parse_args(argv)
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        if args.f16:
            start = time.perf_counter()
            value, terms = example_structure(args.f16, tmp / "example")
            print(f"F-16, SysIdentPy's example (ylag 20, xlag 1-9, linear FROLS, first half): "
                  f"free-run RRSE {value:.4f} with {terms} terms "
                  f"({value / SYSIDENTPY_F16_RRSE:.3f}x the documented {SYSIDENTPY_F16_RRSE}; "
                  f"{time.perf_counter() - start:.0f} s)")  # fmt: skip
            rows = search(["--system", "csv", "--data", args.f16, "--inputs", "x1,x2",
                           "--outputs", "y", "--split", "0.4,0.1,0.5", "--name", "f16"],
                          tmp / "csv")  # fmt: skip
            print("\nF-16 through the CSV path (--split 0.4,0.1,0.5), lags searched on validation:")
            print(
                "| peer | chosen | candidates | selection s "
                "| test RRSE 1-step / 10-step / free run |"
            )
            print("|---|---|---|---|---|")
            for name, r in rows.items():
                print(f"| {name} | {r['chosen']} | {r['tried']} | {r['seconds']:.0f} | "
                      f"{rrse(r['test'])} |")  # fmt: skip
        rows = search(["--system", "dc_generator"], tmp / "dcg")
        print("\nDC generator (shipped record, built-in split), test half:")
        print("| peer | committed: chosen, RRSE 1-step / 10-step / free run | now: chosen, RRSE |")
        print("|---|---|---|")
        for name, r in rows.items():
            folder = ROOT / "results/runs/dc_generator" / name / "mse/seed0"
            old = json.loads((folder / "metrics.json").read_text())["splits"]["test_interp"]
            chosen = json.loads((folder / "config.json").read_text())["chosen"]
            print(f"| {name} | {chosen}: {rrse(old)} | {r['chosen']}: {rrse(r['test'])} |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
