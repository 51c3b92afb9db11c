"""Wall time of the same smoke sweep on the local executor and on Ray, side by side.

    python benchmarks/bench_sweep.py [--models dense,rnn] [--seeds 0-1]

Both sweeps write to fresh temporary folders (nothing is skipped) from one generated dataset.
"""

import argparse
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from whiten import sweep  # noqa: E402
from whiten.data_gen import generate_dataset  # noqa: E402


def main():
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--models", default="dense,rnn")
    p.add_argument("--seeds", default="0-1")
    a = p.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        sizes = {"train": 2000, "val": 1000, "test_interp": 1000, "test_extrap": 1000}
        generate_dataset("pendulum", tmp / "data" / "pendulum", 0, sizes)
        times = {}
        for executor in ("local", "ray"):
            argv = [
                "--systems",
                "pendulum",
                "--models",
                a.models,
                "--seeds",
                a.seeds,
                "--profile",
                "smoke",
                "--data-root",
                str(tmp / "data"),
                "--out",
                str(tmp / executor),
                "--executor",
                executor,
                "--no-report",
            ]
            start = time.perf_counter()
            rc = sweep.main(argv)
            times[executor] = time.perf_counter() - start
            print(f"{executor}: {times[executor]:.1f} s (exit {rc})", flush=True)
    print(f"ray / local wall time: {times['ray'] / times['local']:.2f}")


if __name__ == "__main__":
    main()
