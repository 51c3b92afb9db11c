"""The process pool of train.py --workers and sweep.py (pools.py): one thread per run in a pool of
any size, the same numbers with any --workers, and an error in one job ending every worker."""

import os
import time
from concurrent.futures import as_completed
from pathlib import Path

import pytest

from whiten import pools


def fail_soon():
    time.sleep(0.5)
    raise ValueError("this run failed")


def train_long():
    time.sleep(120)  # a run that would go on for minutes
    return "finished"


def blas_threads():
    """The thread count numpy's OpenBLAS holds, asked of the loaded library itself (None where
    no OpenBLAS is mapped into this process: not Linux, or another BLAS)."""
    import ctypes

    import numpy as np

    np.ones((2, 2)) @ np.ones((2, 2))
    try:
        maps = open("/proc/self/maps").read().splitlines()
    except OSError:
        return None
    names = ("scipy_openblas_get_num_threads64_", "openblas_get_num_threads64_",
             "openblas_get_num_threads")  # fmt: skip
    for path in sorted({m.split()[-1] for m in maps if "openblas" in m.lower()}):
        lib = ctypes.CDLL(path)
        for name in names:
            if hasattr(lib, name):
                return getattr(lib, name)()
    return None


def worker_state():
    return os.getpid(), pools.THREADS, os.environ["TF_NUM_INTRAOP_THREADS"], blas_threads()


def test_workers_get_the_threads_they_are_given():
    """TensorFlow's and the BLAS library's (the peers' least squares), the latter as the loaded
    library holds it (on 2 CPUs OpenBLAS would take 2 in each worker)."""
    before = {k: os.environ.get(k) for k in pools.BLAS_THREADS}
    driver = pools.THREADS  # None, or 1 where an earlier test in this process fixed them
    with pools.pool(2, n_threads=1) as pool:
        states = [f.result() for f in [pool.submit(worker_state) for _ in range(2)]]
    assert all(threads == 1 and env == "1" for _, threads, env, _ in states)
    assert os.getpid() not in {s[0] for s in states} and pools.THREADS == driver
    blas = [s[3] for s in states]
    if None not in blas:  # (no OpenBLAS in this numpy: nothing to ask)
        assert blas == [1, 1]
    assert {k: os.environ.get(k) for k in pools.BLAS_THREADS} == before  # the driver's, again


def test_an_error_in_one_job_ends_every_worker_at_once():
    start = time.perf_counter()
    with pytest.raises(ValueError, match="this run failed"):
        with pools.pool(2, n_threads=1) as pool:
            futures = [pool.submit(train_long), pool.submit(fail_soon)]
            processes = list(pool._processes.values())
            for fut in as_completed(futures):
                fut.result()
    assert time.perf_counter() - start < 60  # not the two minutes of the long job
    deadline = time.perf_counter() + 20  # the pool's own thread may be reaping them just now
    while any(p.is_alive() for p in processes) and time.perf_counter() < deadline:
        time.sleep(0.2)
    assert processes and not any(p.is_alive() for p in processes)
    assert time.perf_counter() - start < 60


def test_every_run_has_the_same_threads_in_a_pool_of_any_size(monkeypatch):
    """A run's thread count does not follow --workers (its numbers would): RUN_THREADS each."""
    monkeypatch.setattr(pools.os, "cpu_count", lambda: 8)
    assert [pools.threads(w) for w in (1, 2, 3, 8, 16)] == [pools.RUN_THREADS] * 5 == [1] * 5


@pytest.mark.slow
def test_a_runs_numbers_do_not_depend_on_the_workers(tmp_path):
    """The same smoke runs (a convolution and the state-space model: where a thread count
    changes the sums) with --workers 1 (in the driver) and 2 (a pool) give the same metrics."""
    import json
    import subprocess
    import sys

    root = Path(__file__).resolve().parents[1]
    splits = {}
    for workers in (1, 2):
        out = tmp_path / f"w{workers}"
        for argv in (["--model", "cnn"], ["--formulation", "simulation"]):
            subprocess.run([sys.executable, "train.py", "--system", "pendulum", *argv, "--loss",
                            "mse", "--seeds", "0", "--profile", "smoke", "--no-references",
                            "--no-report", "--quiet", "--workers", str(workers), "--out",
                            str(out), "--data-dir", str(tmp_path / "data")],
                           cwd=root, check=True, capture_output=True)  # fmt: skip
        splits[workers] = {str(p.relative_to(out)): json.loads(p.read_text())["splits"]
                           for p in sorted(out.rglob("metrics.json"))}  # fmt: skip
    assert len(splits[1]) == 2 and splits[1] == splits[2]
