"""Long CSV logs: training samples/s and peak memory at 10k, 50k and 150k samples, both paths.

    python benchmarks/bench_long_log.py [--sizes 10000,50000,150000] [--model lstm] [--epochs 2]
    python benchmarks/bench_long_log.py --formulation onestep --model mlp

For each size, an ARX-like log (one input, one output, t) is written to a temporary folder and one
`train.py --system csv` run (quick profile, one model, MSE, one seed, no peers, no report) is
made in a fresh process, once with the training windows held in memory (`--stream off`) and once
cut batch by batch (`--stream on`). Printed per run: training windows per second (from the run's
`train_seconds`), log samples per second of the whole command (reading, training, evaluating the
validation and test windows and the free run over the whole test file), and the process's peak
resident memory; then each path's peak memory and the log length relative to the smallest size,
measured side by side in this one invocation.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import pandas as pd

ROOT = Path(__file__).resolve().parents[1]
CHILD = """
import resource, sys
sys.path.insert(0, {root!r})
from whiten import train
rc = train.main({argv!r})
print("PEAK_KB", resource.getrusage(resource.RUSAGE_SELF).ru_maxrss, "RC", rc)
"""


def make_log(n: int, path: Path):
    rng = np.random.default_rng(0)
    hold = rng.integers(1, 20, size=n)
    u = np.repeat(rng.uniform(-1, 1, size=n), hold)[:n]
    y = np.zeros(n)
    e = 0.02 * rng.standard_normal(n)
    for k in range(2, n):
        y[k] = 1.5 * y[k - 1] - 0.6 * y[k - 2] + 0.2 * u[k - 1] + 0.05 * np.tanh(y[k - 1]) + e[k]
    pd.DataFrame({"t": 0.01 * np.arange(n), "u": u, "y": y}).to_csv(path, index=False)


def measure(log: Path, out: Path, model: str, epochs: int, stream: str, formulation: str) -> dict:
    argv = ["--system", "csv", "--data", str(log), "--inputs", "u", "--outputs", "y",
            "--model", model, "--loss", "mse", "--seeds", "0", "--epochs", str(epochs),
            "--profile", "quick", "--stream", stream, "--out", str(out), "--no-references",
            "--no-report", "--quiet", "--name", f"log_{stream}",
            "--formulation", formulation]  # fmt: skip
    start = time.perf_counter()
    res = subprocess.run(
        [sys.executable, "-c", CHILD.format(root=str(ROOT), argv=argv)],
        capture_output=True,
        text=True,
        cwd=ROOT,
    )
    wall = time.perf_counter() - start
    line = [x for x in res.stdout.splitlines() if x.startswith("PEAK_KB")]
    if res.returncode or not line or not line[0].endswith("RC 0"):
        raise SystemExit(f"run failed:\n{res.stdout[-2000:]}\n{res.stderr[-2000:]}")
    (run,) = (out / "runs" / f"log_{stream}").glob("*/mse/seed0")  # the one run, as keyed
    metrics = json.loads((run / "metrics.json").read_text())
    config = json.loads((run / "config.json").read_text())
    windows = config["n_train_windows"] * metrics["epochs_run"]
    return {
        "train_windows_per_s": windows / metrics["train_seconds"],
        "log_samples_per_s": sum(config["log"]["samples"].values()) / wall,
        "wall_s": wall,
        "peak_mib": int(line[0].split()[1]) / 1024,
    }


def main():
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--sizes", default="10000,50000,150000")
    p.add_argument("--model", default="lstm")
    p.add_argument("--epochs", type=int, default=2)
    p.add_argument("--formulation", default="window", choices=("window", "onestep"))
    a = p.parse_args()
    sizes = [int(s) for s in a.sizes.split(",")]
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        for n in sizes:
            log = Path(tmp) / f"log{n}.csv"
            make_log(n, log)
            for stream in ("off", "on"):
                r = measure(log, Path(tmp) / f"out{n}", a.model, a.epochs, stream, a.formulation)
                rows.append({"samples": n, "stream": stream, **r})
                print(
                    f"{n:>7} samples  stream {stream:>3}: {r['train_windows_per_s']:8.0f} training "
                    f"windows/s  {r['log_samples_per_s']:7.0f} log samples/s (whole command, "
                    f"{r['wall_s']:.0f} s)  peak {r['peak_mib']:.0f} MiB",
                    flush=True,
                )
    print(
        f"\n{a.model} ({a.formulation}), quick profile, {a.epochs} epochs; relative to "
        f"{sizes[0]:,} samples:"
    )
    print("| samples | log x | peak memory x (in memory) | peak memory x (streamed) |")
    print("|---|---|---|---|")
    base = {r["stream"]: r["peak_mib"] for r in rows if r["samples"] == sizes[0]}
    for n in sizes:
        mem = {r["stream"]: r["peak_mib"] for r in rows if r["samples"] == n}
        print(
            f"| {n:,} | {n / sizes[0]:.1f} | {mem['off'] / base['off']:.2f} | "
            f"{mem['on'] / base['on']:.2f} |"
        )


if __name__ == "__main__":
    main()
