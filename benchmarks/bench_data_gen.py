"""Time the generation of the three full simulated datasets (target: under 60 s in all, 2 cores).

python benchmarks/bench_data_gen.py
"""

import os
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from whiten.data_gen import SIMULATED, generate_dataset  # noqa: E402
from whiten.data_gen.system import DEFAULT_SIZES  # noqa: E402


def main():
    print(
        f"samples per system: {sum(DEFAULT_SIZES.values())} ({DEFAULT_SIZES}); "
        f"cpus: {os.cpu_count()}"
    )
    total = 0.0
    with tempfile.TemporaryDirectory() as tmp:
        for system in SIMULATED:
            start = time.perf_counter()
            generate_dataset(system, Path(tmp) / system, seed=0)
            seconds = time.perf_counter() - start
            total += seconds
            print(f"{system:16s} {seconds:6.1f} s")
    print(f"{'total':16s} {total:6.1f} s  (target < 60 s; ratio to target {total / 60:.2f})")


if __name__ == "__main__":
    main()
