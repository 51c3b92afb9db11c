"""Crash-safe, resumable training state for one run (a Keras callback).

`keras.callbacks.BackupAndRestore` overwrites one weights file in place, so a run killed while it
writes leaves a torn HDF5 file that the next start cannot open ("bad object header version number"),
and it keeps neither EarlyStopping's best weights nor the history of the epochs before the crash.

`RunCheckpoint` writes, after every epoch, into `<run>.partial/backup/`:

    epoch<NNNNN>.weights.h5  model and optimizer variables (learning rate, Adam's moments)
    best<NNNNN>.npz          EarlyStopping's best weights, when it keeps them
    state.json               the commit point: the epoch count, the two file names above, the
                             EarlyStopping and ReduceLROnPlateau counters, one history row per
                             epoch, the training seconds of those epochs (all processes),
                             the machines that trained them (`whiten.machine`)

Each data file is written under a new name and `state.json` is replaced last with `os.replace`, so
a kill at any instant leaves either the previous complete state or the new one. Files no state
names are deleted after the commit. `history.csv` in the run folder is a view of the rows in
`state.json`, rewritten atomically after each commit.

A resumed run continues the same optimisation (weights, optimizer moments, learning rate,
early-stopping patience). With `shuffle=False` it is bit-identical to an uninterrupted run (tested);
with shuffling the batch order after the resume differs, because the shuffling stream restarts.
"""

from __future__ import annotations

import io
import json
import math
import os
import shutil
import sys
import time
from pathlib import Path

import keras
import numpy as np

from whiten import machine
from whiten.data_gen.io import atomic_write_text, write_json

STATE = "state.json"


class RunCheckpoint(keras.callbacks.Callback):
    """Save and restore the whole training state of one run, atomically, once per epoch.

    Place it after EarlyStopping and ReduceLROnPlateau in the callback list: it restores their
    counters after they reset themselves in `on_train_begin` and saves them after they updated.

    Args:
        directory: folder for the checkpoint files (created on the first save); None: the
            history is kept in memory only (a run of the Python API), nothing is written.
        history_csv: where to write the per-epoch history (epoch, learning_rate, loss, metrics).
        early_stopping, plateau: the run's callbacks whose state is saved with the weights.
    """

    def __init__(self, directory, history_csv, early_stopping=None, plateau=None):
        super().__init__()
        self.directory = None if directory is None else Path(directory)
        self.history_csv = None if history_csv is None else Path(history_csv)
        self.early_stopping = early_stopping
        self.plateau = plateau
        self.rows: list[dict] = []
        self.resumed_from = 0  # epochs restored from disk (0: fresh start)
        self.seconds_before = 0.0  # training seconds of those epochs, in earlier processes
        self.machines_before: list = []  # the machines that trained them (None: not recorded)
        self._start = time.perf_counter()

    # ---- restore ---------------------------------------------------------------------------
    def on_train_begin(self, logs=None):
        self._start = time.perf_counter()
        if self.directory is None or not (self.directory / STATE).is_file():
            return
        state_path = self.directory / STATE
        state = json.loads(state_path.read_text())
        if not self.model.optimizer.built:
            self.model.optimizer.build(self.model.trainable_variables)
        self.model.load_weights(self.directory / state["weights"])
        es, lr = self.early_stopping, self.plateau
        if es is not None and state.get("early_stopping"):
            s = state["early_stopping"]
            es.wait, es.best_epoch, es.best = s["wait"], s["best_epoch"], _num(s["best"])
            if state.get("best_weights"):
                es.best_weights = load_npz(self.directory / state["best_weights"])
        if lr is not None and state.get("plateau") and _same_monitor(state["plateau"], lr):
            s = state["plateau"]
            lr.wait, lr.cooldown_counter = s["wait"], s["cooldown_counter"]
            lr.best = _num(s["best"])
        self.rows = state["history"]
        self.resumed_from = state["epoch"]
        self.seconds_before = float(state.get("seconds", 0.0))
        self.machines_before = state.get("machines", [None])
        self.model._initial_epoch = state["epoch"]  # what BackupAndRestore sets; fit() reads it

    # ---- save ------------------------------------------------------------------------------
    def on_epoch_end(self, epoch, logs=None):
        logs = dict(logs or {})
        lr = logs.pop("learning_rate", None)  # ReduceLROnPlateau logs the rate this epoch used
        if lr is None:
            lr = keras.ops.convert_to_numpy(self.model.optimizer.learning_rate)
        row = {"epoch": epoch, "learning_rate": float(lr)}
        row.update({k: float(v) for k, v in sorted(logs.items())})
        self.rows.append(row)
        if self.directory is not None:
            self._save(epoch + 1)

    def _save(self, n_epochs: int):
        self.directory.mkdir(parents=True, exist_ok=True)
        weights = f"epoch{n_epochs:05d}.weights.h5"
        self.model.save_weights(self.directory / weights, overwrite=True)
        state = {"epoch": n_epochs, "weights": weights, "best_weights": None, "history": self.rows,
                 "seconds": self.seconds_before + time.perf_counter() - self._start,
                 "machines": self._machines()}  # fmt: skip
        es = self.early_stopping
        if es is not None:
            state["early_stopping"] = {
                "wait": int(es.wait),
                "best_epoch": int(es.best_epoch),
                "best": _json_num(es.best),
            }
            if es.best_weights is not None:
                best = f"best{int(es.best_epoch) + 1:05d}.npz"
                if not (self.directory / best).is_file():
                    save_npz(self.directory / best, es.best_weights)
                state["best_weights"] = best
        if self.plateau is not None:
            p = self.plateau
            state["plateau"] = {
                "wait": int(p.wait),
                "cooldown_counter": int(p.cooldown_counter),
                "best": _json_num(p.best),
                "monitor": p.monitor,
            }
        write_json(state, self.directory / STATE)  # the commit point
        keep = {STATE, weights, state["best_weights"]}
        for f in self.directory.iterdir():
            if f.name not in keep:
                f.unlink(missing_ok=True)
        self.write_history()

    def _machines(self) -> list:
        """The machines that trained its epochs, this one last (once for consecutive epochs)."""
        here, before = machine.machine(), self.machines_before
        return before if before and before[-1] == here else [*before, here]

    def discard(self):
        """Delete the checkpoint once the run is published: the commit point first, so a kill
        half-way through never leaves a state.json that names deleted files."""
        if self.directory is None:
            return
        (self.directory / STATE).unlink(missing_ok=True)
        shutil.rmtree(self.directory, ignore_errors=True)

    def write_history(self):
        """Write `history.csv` (one row per finished epoch, resumed epochs included)."""
        if self.rows:
            atomic_write_text(self.history_csv, history_text(self.rows))

    def restore_history(self):
        """The committed epochs' history alone (a finished stage that is not fitted again)."""
        state_path = self.directory / STATE
        if state_path.is_file():
            state = json.loads(state_path.read_text())
            self.rows, self.resumed_from = state["history"], len(state["history"])
            self.seconds_before = float(state.get("seconds", 0.0))
            self.machines_before = state.get("machines", [None])

    def history(self, key: str) -> np.ndarray:
        """All epochs' values of one logged quantity, e.g. "val_loss" (NaN where missing)."""
        return np.array([_num(r.get(key, math.nan)) for r in self.rows], dtype=float)


def history_text(rows: list[dict]) -> str:
    """history.csv's text: a header of the first row's keys, one line per epoch."""
    cols = list(rows[0])
    lines = [",".join(cols)] + [",".join(_csv(r.get(c)) for c in cols) for r in rows]
    return "\n".join(lines) + "\n"


def save_npz(path: Path, arrays):
    """np.savez through a temporary name, so a torn file never carries the final name."""
    buf = io.BytesIO()
    np.savez(buf, **{f"w{i}": a for i, a in enumerate(arrays)})
    tmp = path.with_name(f".{path.name}.tmp")
    tmp.write_bytes(buf.getvalue())
    os.replace(tmp, path)


def load_npz(path: Path) -> list:
    """The arrays `save_npz` wrote, in their order (a model's `get_weights()`)."""
    with np.load(path) as z:
        return [z[f"w{i}"] for i in range(len(z.files))]


def _json_num(x):
    """A float for JSON; inf/NaN/None become strings/None (JSON has no inf)."""
    if x is None:
        return None
    x = float(np.asarray(x))
    return x if math.isfinite(x) else str(x)


def _num(x):
    return None if x is None else float(x)


def _csv(v) -> str:
    if v is None:
        return ""
    return repr(float(v)) if not isinstance(v, int) else str(v)


def epoch_lines(label: str, epochs: int):
    """A callback printing one line per epoch that names its run (the runs of a pool share
    the output): `LABEL: epoch 12/80, loss 0.0123, val_loss 0.0145 (0.9 s)`."""
    clock = [time.perf_counter()]

    def line(epoch, logs):
        now = time.perf_counter()
        seconds, clock[0] = now - clock[0], now
        shown = "".join(f", {k} {logs[k]:.4g}" for k in ("loss", "val_loss") if k in (logs or {}))
        print(f"{label}: epoch {epoch + 1}/{epochs}{shown} ({seconds:.1f} s)", flush=True)

    return keras.callbacks.LambdaCallback(on_epoch_end=line)

def verbosity(quiet: bool) -> int:
    """Keras verbose: a live bar on a terminal, one line per epoch in a log file, none if quiet."""
    if quiet:
        return 0
    return 1 if sys.stdout.isatty() else 2


def _same_monitor(saved: dict, plateau) -> bool:
    """Whether a saved plateau state counted the quantity `plateau` monitors: a state saved
    before the monitor was recorded halved on a validation quantity, never the training loss
    (`selection.plateau`), so a run resumed under the training-loss rule starts its plateau
    afresh rather than comparing its loss with a free-run error."""
    if "monitor" in saved:
        return saved["monitor"] == plateau.monitor
    return plateau.monitor != "loss"
