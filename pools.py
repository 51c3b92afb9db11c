"""Training runs in a pool of processes: `train.py --workers` and `sweep.py --executor local`.

    with pools.pool(workers) as pool:   # spawned processes, `threads(workers)` CPU threads each
        futures = [pool.submit(fn, ...) for ...]

Each worker sets TensorFlow's thread pools before it imports anything else (one inter-op
thread, `threads(workers)` intra-op threads: the CPUs shared out, at least one), and ends within
a second of the process that started it, so that a driver killed by SIGKILL leaves no worker
training on (and holding a run's lock). A small network's training step keeps about 1.2 of two
cores busy, so two runs of one thread each train about 1.6x as many epochs per second as one
run of two (`benchmarks/bench_steps_per_execution.py` measures the steps).
"""

from __future__ import annotations

import os
import threading
import time
from concurrent.futures import ProcessPoolExecutor
from multiprocessing import get_context


def cpus() -> int:
    return os.cpu_count() or 1


def threads(workers: int) -> int:
    """Intra-op threads of each of `workers` processes: the CPUs shared out, at least one."""
    return max(1, cpus() // max(workers, 1))


def pool(workers: int) -> ProcessPoolExecutor:
    """A pool of `workers` spawned processes (TensorFlow does not survive fork), set up by
    `_init_worker`."""
    return ProcessPoolExecutor(
        workers,
        mp_context=get_context("spawn"),
        initializer=_init_worker,
        initargs=(threads(workers), os.getpid()),
    )


def _exit_with_parent(parent: int):
    """A pool worker outlives a driver killed by SIGTERM/SIGKILL and would go on training (and
    race a restarted command); this thread ends the worker within a second of the driver."""
    while os.getppid() == parent:
        time.sleep(1.0)
    os._exit(1)


def _init_worker(n_threads: int, parent: int):
    threading.Thread(target=_exit_with_parent, args=(parent,), daemon=True).start()
    os.environ["TF_NUM_INTRAOP_THREADS"] = str(n_threads)
    os.environ["TF_NUM_INTEROP_THREADS"] = "1"
    os.environ.setdefault("TF_CPP_MIN_LOG_LEVEL", "3")
    import tensorflow as tf

    tf.config.threading.set_intra_op_parallelism_threads(n_threads)
    tf.config.threading.set_inter_op_parallelism_threads(1)
