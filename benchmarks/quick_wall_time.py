"""Wall time of the runs under results/runs, per system and profile, from the run files.

    python benchmarks/quick_wall_time.py [--out results]

A run's wall time is the time from its config.json (written when it starts) to its metrics.json
(written when it ends), training and evaluation included; the total is what one worker would
need to make the runs one after the other. File times survive only in the folder the runs were
made in (a fresh clone gives every file the checkout time): there, only the fit minutes
(`train_seconds` in metrics.json) mean something.
"""

import argparse
import json
import sys
from collections import defaultdict
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from whiten.report.runs import default_ljb_variant  # noqa: E402
from whiten.run_folders import RunKey  # noqa: E402


def main():
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--out", default="results")
    a = p.parse_args()
    total = defaultdict(float)
    count = defaultdict(int)
    train = defaultdict(float)
    for metrics in Path(a.out).glob("runs/*/*/*/seed*/metrics.json"):
        m = json.loads(metrics.read_text())
        cfg = metrics.parent / "config.json"
        key_ = RunKey.from_json(m["key"])
        plain = key_.plain or m["model_variant"] == "autoencoder-noise0.1"
        kind = "ref" if not key_.network else "main" if plain else "other"
        if kind == "main" and m["loss_variant"] not in ("mse", default_ljb_variant(m["system"])):
            kind = "other"
        key = (m["system"], m["profile"], kind)
        wall = metrics.stat().st_mtime - cfg.stat().st_mtime
        total[key] += wall if wall >= 0 else float("nan")  # nan: file times were rewritten
        train[key] += m.get("train_seconds", 0.0)
        count[key] += 1
    print(
        "main: the default models and losses (the paper's tables); other: sweeps, regularizers, "
        "formulations; ref: the oracle and the peers (their 'fit' is all their work)"
    )
    print(f"{'system':16s} {'profile':7s} {'runs':5s} {'n':>4s} {'wall min':>9s} {'fit min':>8s}")
    for key in sorted(total):
        print(
            f"{key[0]:16s} {key[1]:7s} {key[2]:5s} {count[key]:4d} {total[key] / 60:9.1f} "
            f"{train[key] / 60:8.1f}"
        )


if __name__ == "__main__":
    main()
