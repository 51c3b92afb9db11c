"""The process pool of train.py --workers and sweep.py (pools.py): the CPUs shared out, the
workers' thread setting, and an error in one job ending every worker at once."""

import os
import time
from concurrent.futures import as_completed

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
    with pools.pool(2, n_threads=1) as pool:
        states = [f.result() for f in [pool.submit(worker_state) for _ in range(2)]]
    assert all(threads == 1 and env == "1" for _, threads, env, _ in states)
    assert os.getpid() not in {s[0] for s in states} and pools.THREADS is None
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


def test_the_cpus_are_shared_out(monkeypatch):
    monkeypatch.setattr(pools.os, "cpu_count", lambda: 8)
    assert [pools.threads(w) for w in (1, 2, 3, 8, 16)] == [8, 4, 2, 1, 1]
