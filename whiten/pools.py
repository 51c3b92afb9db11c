"""Training runs in a pool of processes: `train.py --workers` and `sweep.py --executor local`.

    with pools.pool(workers) as pool:   # spawned processes, `RUN_THREADS` CPU threads each
        futures = [pool.submit(fn, ...) for ...]
        for fut in as_completed(futures): ...   # an error or Ctrl-C here ends every worker

Each worker sets TensorFlow's thread pools before it imports anything else (one inter-op
thread, `RUN_THREADS` intra-op threads, as a run trained in the driver has (`fix_threads`),
so that its numbers do not depend on the pool's size; GPU memory
grown as needed, so that several workers share a GPU), ignores Ctrl-C (the driver's to
handle), and ends within a second of the process that started it, so that a driver killed by
SIGKILL leaves no worker training on (and holding a run's lock). When the block raises (a run's
error, Ctrl-C, a worker that died), every worker is terminated at once rather than left to
finish its run: each run's checkpoint is written atomically per epoch, so the same command
resumes it. TensorFlow's threads gain little on a small network's step, so runs side by side
finish sooner than one after the other (`benchmarks/bench_workers.py` measures it).
"""

from __future__ import annotations

import contextlib
import os
import signal
import threading
import time
from concurrent.futures import ProcessPoolExecutor
from multiprocessing import get_context

THREADS: int | None = None  # this process's intra-op threads, where they were set (else None)
# Every run's TensorFlow threads, in a pool or not: a thread count changes how a convolution or a
# matrix product sums, so a run's numbers would change with --workers. One thread per run, and as
# many runs side by side as there are CPUs (`train.py --workers`' default).
RUN_THREADS = 1
# The BLAS libraries (numpy's and scipy's OpenBLAS: the peers' least squares and lag search) read
# their thread count once, when they load, and a spawned worker loads them before its initializer
# runs (it imports the driver's main module first): so the pool starts its workers from an
# environment that holds the same count as TensorFlow's, not one BLAS thread per CPU in each.
BLAS_THREADS = ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS")


def cpus() -> int:
    return os.cpu_count() or 1


def threads(workers: int) -> int:
    """Intra-op threads of each of `workers` processes: `RUN_THREADS` whatever their number,
    so that a run trains alike in a pool of any size and in the driver (`fix_threads`)."""
    return RUN_THREADS


def fix_threads() -> bool:
    """This process's TensorFlow threads as a pool worker's (`RUN_THREADS` intra-op, one
    inter-op), for runs trained in the driver (`train.py --workers 1`). Only before TensorFlow
    has run an op: False where it has (a notebook, the tests), which keep their own."""
    global THREADS
    import tensorflow as tf

    try:
        tf.config.threading.set_intra_op_parallelism_threads(RUN_THREADS)
        tf.config.threading.set_inter_op_parallelism_threads(1)
    except RuntimeError:  # "cannot be modified after initialization"
        return False
    THREADS = RUN_THREADS
    return True


@contextlib.contextmanager
def pool(workers: int, n_threads: int | None = None):
    """A pool of `workers` spawned processes (TensorFlow does not survive fork), each set up by
    `_init_worker` with `n_threads` intra-op threads (default `threads(workers)`) and as many
    BLAS threads (`BLAS_THREADS`); on leaving the block by an exception, every worker is
    terminated first."""
    n_threads = threads(workers) if n_threads is None else n_threads
    with _environment(dict.fromkeys(BLAS_THREADS, str(n_threads))):  # workers start on submit
        executor = ProcessPoolExecutor(
            workers,
            mp_context=get_context("spawn"),
            initializer=_init_worker,
            initargs=(n_threads, os.getpid()),
        )
        try:
            yield executor
        except BaseException:
            terminate(executor)
            raise
        executor.shutdown(wait=True)


@contextlib.contextmanager
def _environment(values: dict):
    """`os.environ` with `values` set inside the block, as it was after it."""
    before = {k: os.environ.get(k) for k in values}
    os.environ.update(values)
    try:
        yield
    finally:
        for k, v in before.items():
            if v is None:
                os.environ.pop(k, None)
            else:
                os.environ[k] = v


def terminate(executor: ProcessPoolExecutor):
    """End every worker of the pool now, and with them the runs they were training."""
    processes = list((getattr(executor, "_processes", None) or {}).values())
    executor.shutdown(wait=False, cancel_futures=True)
    for process in processes:
        if process.is_alive():
            process.terminate()
    for process in processes:
        process.join(timeout=10)


def _exit_with_parent(parent: int):
    """A pool worker outlives a driver killed by SIGTERM/SIGKILL and would go on training (and
    race a restarted command); this thread ends the worker within a second of the driver."""
    while os.getppid() == parent:
        time.sleep(1.0)
    os._exit(1)


def _init_worker(n_threads: int, parent: int):
    global THREADS
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # Ctrl-C reaches the whole group: the driver's
    threading.Thread(target=_exit_with_parent, args=(parent,), daemon=True).start()
    os.environ["TF_NUM_INTRAOP_THREADS"] = str(n_threads)
    os.environ["TF_NUM_INTEROP_THREADS"] = "1"
    os.environ.setdefault("TF_CPP_MIN_LOG_LEVEL", "3")
    import tensorflow as tf

    tf.config.threading.set_intra_op_parallelism_threads(n_threads)
    tf.config.threading.set_inter_op_parallelism_threads(1)
    for gpu in tf.config.list_physical_devices("GPU"):
        tf.config.experimental.set_memory_growth(gpu, True)
    THREADS = n_threads
