"""The CSV path's defaults end to end: wall time and peak memory against the log's length.

    python benchmarks/bench_csv_defaults.py [--sizes 1000,10000] [--seeds 0-1]
    python benchmarks/bench_csv_defaults.py --sizes 10000,150000     # the 150k target (~1 h)

For each size, the ARX-like log of `bench_long_log.py` (one input, one output, t) is written to a
temporary folder and `train.py --system csv --data LOG --inputs u --outputs y` runs in a fresh
process with nothing else given (the defaults: simulation and one-step MLP, MSE and MSE+LJB, the
quick profile's seeds, the size rule's batch and epochs, the ARX and NARX peers), `--no-report`
aside. Printed per size: the whole command's wall time, the sum of the networks'
`train_seconds` and of the peers' selection time, gradient steps per network run, and the peak
resident memory: the command's own process plus, where its runs train in a pool (`--workers`,
by default one per CPU), the largest worker's times the workers (an upper bound); then time
and memory relative to the smallest size, measured side by side in this one invocation.
Targets (issue: networks that win): 10,000 samples within 10 minutes, 150,000 within 60,
memory growing at most linearly.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "benchmarks"))

from bench_long_log import make_log  # noqa: E402

# The command in a fresh process; its peak memory: its own and its largest pool worker's.
CHILD = """
import resource, sys
sys.path.insert(0, {root!r})
from whiten import train
rc = train.main({argv!r})
print("PEAK_KB", resource.getrusage(resource.RUSAGE_SELF).ru_maxrss,
      resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss, "RC", rc)
"""


def measure(log: Path, out: Path, seeds: str) -> dict:
    argv = ["--system", "csv", "--data", str(log), "--inputs", "u", "--outputs", "y",
            "--out", str(out), "--no-report", "--quiet"]  # fmt: skip
    argv += ["--seeds", seeds] if seeds else []
    start = time.perf_counter()
    res = subprocess.run(
        [sys.executable, "-c", CHILD.format(root=str(ROOT), argv=argv)],
        capture_output=True, text=True, cwd=ROOT,
    )  # fmt: skip
    wall = time.perf_counter() - start
    line = [x for x in res.stdout.splitlines() if x.startswith("PEAK_KB")]
    if res.returncode or not line or not line[0].endswith("RC 0"):
        raise SystemExit(f"run failed:\n{res.stdout[-2000:]}\n{res.stderr[-2000:]}")
    nets, peers, steps = 0.0, 0.0, []
    for path in out.glob("runs/*/*/*/seed*/metrics.json"):
        m = json.loads(path.read_text())
        config = json.loads((path.parent / "config.json").read_text())
        if config.get("reference"):
            peers += config.get("selection_seconds", 0.0)
            continue
        nets += m["train_seconds"]
        per_epoch = -(-config["n_train_windows"] // config["batch_size"])
        steps.append(per_epoch * m["epochs_run"])
    driver, worker = (int(v) / 1024 for v in line[0].split()[1:3])
    workers = min(os.cpu_count() or 1, len(steps)) if worker else 0  # train.py's default
    return {"wall_s": wall, "nets_s": nets, "peers_s": peers, "runs": len(steps),
            "steps": (min(steps), max(steps)), "driver_mib": driver, "worker_mib": worker,
            "workers": workers, "peak_mib": driver + workers * worker}  # fmt: skip


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--sizes", default="1000,10000", help="comma list of log lengths")
    p.add_argument("--seeds", default="", help="train.py --seeds (default: the profile's)")
    a = p.parse_args(argv)
    sizes = [int(s) for s in a.sizes.split(",")]
    rows = {}
    with tempfile.TemporaryDirectory() as tmp:
        for n in sizes:
            log = Path(tmp) / f"log{n}.csv"
            make_log(n, log)
            r = rows[n] = measure(log, Path(tmp) / f"out{n}", a.seeds)
            print(
                f"{n:>7} samples: {r['wall_s']:.0f} s whole command ({r['runs']} network runs, "
                f"{r['nets_s']:.0f} s training, {r['steps'][0]}-{r['steps'][1]} gradient steps "
                f"each; peers' selection {r['peers_s']:.0f} s), peak {r['peak_mib']:.0f} MiB "
                f"(driver {r['driver_mib']:.0f} + {r['workers']} x worker {r['worker_mib']:.0f})",
                flush=True,
            )
    base = rows[sizes[0]]
    print(f"\nRelative to {sizes[0]:,} samples:")
    print("| samples | log x | wall time | wall time x | peak memory MiB | peak memory x |")
    print("|---|---|---|---|---|---|")
    for n in sizes:
        r = rows[n]
        print(
            f"| {n:,} | {n / sizes[0]:.1f} | {r['wall_s'] / 60:.1f} min | "
            f"{r['wall_s'] / base['wall_s']:.2f} | {r['peak_mib']:.0f} | "
            f"{r['peak_mib'] / base['peak_mib']:.2f} |"
        )
    return 0


if __name__ == "__main__":
    sys.exit(main())
