"""A run folder, made once: where runs are kept, the lock while one is made, the finished run
read back, and the rename that publishes it.

    store = Store("results", argv, quiet=False)
    with locked(final, "trained"):      # a second process gets one line (exit 2)
        partial = final.with_name(final.name + ".partial")
        ...                             # every file written into partial
        publish(partial, final)         # the folder is complete or absent
    finished(final)                     # its metrics.json where it finished ok, else None

`train` keeps a network's and a reference's runs with these, `means` the mean of a model's
seeds.
"""

from __future__ import annotations

import contextlib
import fcntl
import json
import shutil
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from whiten.cli import UsageError
from whiten.run_folders import seeds_text


@dataclass(frozen=True)
class Store:
    """Where and how runs are kept: the results root, the command that made them (its words,
    into each run's config.json) and whether to print one line per epoch."""

    out: str
    argv: tuple = ()
    quiet: bool = False


@contextlib.contextmanager
def locked(final: Path, doing: str):
    """An advisory flock on `seed<k>.lock` beside a run folder while it is made; a second
    process gets a one-line error (exit 2)."""
    final.parent.mkdir(parents=True, exist_ok=True)
    lock_path = final.with_name(final.name + ".lock")
    with open(lock_path, "w") as lock:
        try:
            fcntl.flock(lock, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            raise UsageError(
                f"{final} is being {doing} by another process; wait for it or stop it"
            ) from None
        try:
            yield
        finally:
            lock_path.unlink(missing_ok=True)


def finished(folder: Path) -> dict | None:
    """The folder's metrics.json where its run finished ok; None otherwise."""
    path = folder / "metrics.json"
    if path.is_file():
        metrics = json.loads(path.read_text())
        if metrics.get("status") == "ok":
            return metrics
    return None


def stored(folder: Path) -> dict:
    """The folder's config.json; {} where it is absent or unreadable."""
    try:
        return json.loads((folder / "config.json").read_text())
    except (OSError, json.JSONDecodeError):
        return {}


def publish(partial: Path, final: Path):
    """`partial` renamed to `final`, replacing any folder there."""
    if final.exists():
        shutil.rmtree(final)
    partial.rename(final)


def summary(final: Path, m: dict):
    """One line of a finished run: its folder, epochs and time, and its test figures."""
    if m.get("members"):  # an ensemble: nothing trained, its members' time summed
        parts = [f"done   {final}  the mean of seeds {seeds_text(m['members'])} "
                 f"({m['train_seconds']:.0f}s of training in all)"]  # fmt: skip
    else:
        parts = [f"done   {final}  {m['epochs_run']} ep {m['train_seconds']:.0f}s"]
    for split in ("test_interp", "test_extrap"):
        if split in m["splits"]:
            s = m["splits"][split]
            parts.append(
                f"{split} rmse={np.mean(s['rmse']):.4g} sumAC={np.mean(s['sum_autocorr']):.3f}"
            )
    if "test" in m["splits"]:
        s = m["splits"]["test"]
        parts.append(f"test mse={s['mse']:.4g} Q2D={s['ljb_q2d']:.3g} psnr={s['psnr']:.2f}")
    print("  ".join(parts), flush=True)
