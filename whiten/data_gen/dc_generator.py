"""Real DC motor/generator logs (Lacerda Junior et al., 2017; sysidentpy-data, MIT).

`x_cc.csv` is the input (0 or 5 V) and `y_cc.csv` the output, one value per line after one header
line, 500,000 samples each. The repository ships the record decimated by 500 (`records/
dc_generator.csv`: 1,000 rows of u, y, with its MIT notice); that is what `load()` reads unless a
folder with the full logs is given (`--data-dir`, or `$WHITEN_DC_GENERATOR_DIR`), which it then
decimates itself to the same samples.

Default split, the peers' protocol (SysIdentPy examples): decimate by 500, first half for training,
second half for validation. Training here needs its own early-stopping set, so `splits()` carves the
last 20% of the training half off as `val` and reports on the peers' validation half as
`test_interp`; there is no extrapolating set.
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
import pandas as pd

from whiten.data_gen.io import DataError
from whiten.data_gen.system import System

RECORD = Path(__file__).resolve().parent / "records" / "dc_generator.csv"  # decimated by 500
ENV_VAR = "WHITEN_DC_GENERATOR_DIR"
DECIMATE = 500
COLUMNS = ("t", "u", "y")
SPLITS = ("train", "val", "test_interp")
EARLY_STOP_FRACTION = 0.2  # of the training half, held out for early stopping


def data_dir(path=None) -> Path | None:
    """The folder of the full logs, or None for the shipped decimated record."""
    folder = path or os.environ.get(ENV_VAR)
    return Path(folder) if folder else None


def _read_column(path: Path) -> np.ndarray:
    if not path.is_file():
        raise DataError(
            f"{path}: file not found; --data-dir or ${ENV_VAR} must name a folder with the full "
            "x_cc.csv and y_cc.csv from sysidentpy-data (leave both unset: the shipped record)"
        )
    try:
        values = pd.read_csv(path).iloc[:, 0].to_numpy(dtype=float)
    except (ValueError, pd.errors.ParserError, pd.errors.EmptyDataError) as exc:
        raise DataError(f"{path}: not a one-column numeric CSV ({exc})") from None
    if values.size == 0 or not np.all(np.isfinite(values)):
        raise DataError(f"{path}: empty or contains NaN/inf")
    return values


def load(path=None, decimate: int = DECIMATE) -> pd.DataFrame:
    """The whole record, decimated: columns t (decimated sample index), u, y."""
    folder = data_dir(path)
    if folder is None:
        if decimate % DECIMATE:
            raise DataError(
                f"{RECORD}: decimated by {DECIMATE}; pass the full logs to use {decimate}"
            )
        record = pd.read_csv(RECORD)
        u, y = (record[c].to_numpy(dtype=float)[:: decimate // DECIMATE] for c in ("u", "y"))
    else:
        u = _read_column(folder / "x_cc.csv")
        y = _read_column(folder / "y_cc.csv")
        if u.size != y.size:
            raise DataError(f"{folder}: x_cc.csv has {u.size} samples but y_cc.csv has {y.size}")
        u, y = u[::decimate], y[::decimate]
    return pd.DataFrame({"t": np.arange(u.size, dtype=float), "u": u, "y": y})


def peers_split(path=None, decimate: int = DECIMATE):
    """The peers' protocol: (first half, second half) of the decimated record."""
    df = load(path, decimate)
    half = len(df) // 2
    return df.iloc[:half].reset_index(drop=True), df.iloc[half:].reset_index(drop=True)


def splits(path=None, decimate: int = DECIMATE) -> dict:
    """train / val (early stopping, inside the training half) / test_interp (second half)."""
    first, second = peers_split(path, decimate)
    cut = int(round(len(first) * (1 - EARLY_STOP_FRACTION)))
    return {
        "train": first.iloc[:cut].reset_index(drop=True),
        "val": first.iloc[cut:].reset_index(drop=True),
        "test_interp": second,
    }


def generate(split, n, rng, noise=True):
    raise NotImplementedError("dc_generator is measured data: use data_gen.dc_generator.splits()")


def describe() -> dict:
    return {
        "source": "sysidentpy-data DC motor/generator (x_cc.csv, y_cc.csv), MIT licence",
        "shipped": "data_gen/records/dc_generator.csv (decimated by 500)",
        "decimate": DECIMATE,
        "split": "peers: halves; last 20% of the first half held out for early stopping",
    }


SYSTEM = System(
    name="dc_generator",
    columns=COLUMNS,
    inputs=("u",),
    outputs=("y",),
    dt=1.0,
    generate=generate,
    describe=describe,
    splits=SPLITS,
)
