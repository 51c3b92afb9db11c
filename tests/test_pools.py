"""The process pool of train.py --workers and sweep.py (pools.py): the CPUs shared out, the
workers' thread setting, and an error in one job ending every worker at once."""

import os
import time
from concurrent.futures import as_completed

import pytest

import pools


def fail_soon():
    time.sleep(0.5)
    raise ValueError("this run failed")


def train_long():
    time.sleep(120)  # a run that would go on for minutes
    return "finished"


def worker_state():
    return os.getpid(), pools.THREADS, os.environ["TF_NUM_INTRAOP_THREADS"]


def test_workers_get_the_threads_they_are_given():
    with pools.pool(2, n_threads=1) as pool:
        states = [f.result() for f in [pool.submit(worker_state) for _ in range(2)]]
    assert all(threads == 1 and env == "1" for _, threads, env in states)
    assert os.getpid() not in {pid for pid, _, _ in states} and pools.THREADS is None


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
