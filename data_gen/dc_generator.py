"""Real DC motor/generator logs (Lacerda Junior et al., 2017; sysidentpy-data, MIT).

`x_cc.csv` is the input (0 or 5 V, switching every 500 samples) and `y_cc.csv` the output, one value
per line after one header line. The files stay in `../shared/data/dc_generator/` (or wherever
`--dc-generator-dir` or `$WHITEN_DC_GENERATOR_DIR` points); they are read in place and never copied
into the repository.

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

from data_gen.io import DataError
from data_gen.system import System

DEFAULT_DIR = Path(__file__).resolve().parents[1].parent / "shared" / "data" / "dc_generator"
ENV_VAR = "WHITEN_DC_GENERATOR_DIR"
DECIMATE = 500
COLUMNS = ("t", "u", "y")
SPLITS = ("train", "val", "test_interp")
EARLY_STOP_FRACTION = 0.2  # of the training half, held out for early stopping


def data_dir(path=None) -> Path:
    return Path(path or os.environ.get(ENV_VAR) or DEFAULT_DIR)


def _read_column(path: Path) -> np.ndarray:
    if not path.is_file():
        raise DataError(
            f"{path}: file not found; put x_cc.csv and y_cc.csv from sysidentpy-data there, or "
            f"point --data-dir or ${ENV_VAR} at their folder"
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
