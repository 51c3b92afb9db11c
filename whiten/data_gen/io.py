"""CSV and JSON I/O shared by every system: atomic writes, validated reads, one-line errors."""

from __future__ import annotations

import json
import os
import tempfile
from pathlib import Path

import numpy as np
import pandas as pd

# Enough digits to round-trip float32 exactly and keep the files byte-identical for one seed.
FLOAT_FORMAT = "%.9g"


class InputError(ValueError):
    """Bad input from the user (an option, a file, a frame): one line, exit code 2 in a CLI."""


class DataError(InputError):
    """A data file is missing or malformed. The message is one line naming the file."""


def atomic_write_text(path, text: str) -> Path:
    """Write `text` to `path` through a temporary file in the same folder, then rename."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    try:
        with os.fdopen(fd, "w", newline="") as f:
            f.write(text)
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    return path


def write_csv(df: pd.DataFrame, path) -> Path:
    return atomic_write_text(path, df.to_csv(index=False, float_format=FLOAT_FORMAT))


def write_json(obj, path) -> Path:
    return atomic_write_text(path, json.dumps(obj, indent=2, sort_keys=True) + "\n")


def read_csv(path, columns, min_rows: int = 1) -> pd.DataFrame:
    """Read a CSV and check it: the expected columns in order, enough rows, finite numbers.

    Raises:
        DataError: with a one-line message naming the file and the problem.
    """
    path = Path(path)
    if not path.is_file():
        raise DataError(f"{path}: file not found")
    try:
        df = pd.read_csv(path)
    except (pd.errors.ParserError, pd.errors.EmptyDataError, UnicodeDecodeError) as exc:
        first = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
        raise DataError(f"{path}: not a readable CSV ({first})") from None
    if list(df.columns) != list(columns):
        raise DataError(f"{path}: columns {list(df.columns)}, expected {list(columns)}")
    if len(df) < min_rows:
        raise DataError(f"{path}: {len(df)} rows, need at least {min_rows}")
    bad = [c for c in df.columns if not pd.api.types.is_numeric_dtype(df[c])]
    if bad:
        raise DataError(f"{path}: non-numeric values in column(s) {', '.join(bad)}")
    values = df.to_numpy(dtype=float)
    if not np.all(np.isfinite(values)):
        row, col = np.argwhere(~np.isfinite(values))[0]
        raise DataError(f"{path}: NaN or inf in column {df.columns[col]!r} at data row {row + 1}")
    return df


def read_json(path) -> dict:
    path = Path(path)
    if not path.is_file():
        raise DataError(f"{path}: file not found")
    try:
        return json.loads(path.read_text())
    except json.JSONDecodeError as exc:
        raise DataError(f"{path}: not valid JSON ({exc.msg} at line {exc.lineno})") from None


def save_figure(fig, path, dpi: int = 110) -> Path:
    """Save a matplotlib figure as PNG through a temporary file, close it, return the path."""
    import matplotlib.pyplot as plt

    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(path.stem + ".tmp.png")
    fig.tight_layout()
    fig.savefig(tmp, dpi=dpi)
    plt.close(fig)
    tmp.replace(path)
    return path
