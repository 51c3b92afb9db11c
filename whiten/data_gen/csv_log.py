"""Your own system: a CSV log (or one file per split) read into the splits every system has.

    python train.py --system csv --data log.csv --inputs u --outputs y [--split 0.6,0.2,0.2]
    python train.py --system csv --data train.csv --test test.csv --inputs u1,u2 --outputs y1,y2

Columns are picked by name (any others are ignored). A `t` column, if present, must increase; its
median step is the sampling time `dt`, and a step over 1.5 dt starts a new episode (windows never
straddle one); `--time NAME` reads another column as `t`. Without a time column the rows are
consecutive samples, `dt` = 1. `--decimate K` keeps every K-th row (and multiplies `dt` by K).

Splits, all in time order:
- `--data` alone: train / validation / test by `--split` fractions (default 0.6, 0.2, 0.2);
- `--data` and `--test` (no `--val`): validation is the last 20% of the training file;
- `--data` and `--val` (no `--test`): the training file is split into train and test by the
  first and last `--split` fractions;
- `--data`, `--val` and `--test`: one file each (`--split` then has nothing to split).
`--test-extrap` adds an extrapolating test file (the `test_extrap` split) in every case.

Every problem with a log is a `DataError` with one line naming the file: missing or unreadable
file, an absent column (the present ones listed), a non-numeric or non-finite value (column and
first bad row), a wanted column named twice in the header, a non-increasing `t`, a constant input
or output column in the training part (constant up to float64 rounding too), a column whose
standard deviation overflows float64, another sampling time or other columns in the `--val` /
`--test` files than in the training file, a split too short for one window, or
(`check_windows`) a scored part too short for its residual tests.
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd

from whiten.data_gen.io import DataError
from whiten.data_gen.system import System
from whiten.data_gen.windows import segments

DEFAULT_SPLIT = (0.6, 0.2, 0.2)
VAL_FRACTION = 0.2  # of the training file, when --test is given without --val
EPISODE_GAP = 1.5  # a step in t of more than this many dt starts a new episode
SAME_DT = 1e-3  # relative tolerance of "the same sampling time" across files


@dataclass(frozen=True)
class LogSpec:
    """Which files and columns make the system (the train.py options, parsed)."""

    name: str
    data: str
    inputs: tuple
    outputs: tuple
    val: str | None = None
    test: str | None = None
    test_extrap: str | None = None
    decimate: int = 1
    split: tuple = DEFAULT_SPLIT
    time: str | None = None  # the time column, if not `t`

    @property
    def files(self) -> dict:
        """{role: path as given} of the files that were given."""
        named = {"data": self.data, "val": self.val, "test": self.test}
        named["test_extrap"] = self.test_extrap
        return {k: v for k, v in named.items() if v}


def parse_split(text: str) -> tuple:
    """'0.6,0.2,0.2' -> (0.6, 0.2, 0.2): three fractions, each > 0, summing to 1."""
    try:
        parts = tuple(float(x) for x in text.split(","))
    except ValueError:
        raise DataError(f"--split: not a comma list of numbers: {text!r}") from None
    if len(parts) != 3:
        raise DataError(f"--split: three fractions (train, validation, test), got {text!r}")
    if min(parts) <= 0:
        raise DataError(f"--split: every part must be > 0 (none may be empty), got {text!r}")
    if abs(sum(parts) - 1) > 1e-6:
        raise DataError(f"--split: fractions must sum to 1, got {text!r} (sum {sum(parts):g})")
    return parts


def read_log(
    path,
    inputs,
    outputs,
    decimate: int = 1,
    increasing_t: bool = True,
    label: str | None = None,
    time: str | None = None,
) -> pd.DataFrame:
    """One log file: columns `t`, inputs, outputs (float), checked, decimated.

    `path` may also be a DataFrame already in memory (the Python API's), checked the same way
    and named `label` in the messages. `increasing_t=False` accepts a `t` that restarts at each
    episode (the built-in systems' files, which `windows.segments` cuts where `t` does not
    advance by dt). `time`: the file's time column, read as `t` (default: `t` if present; a
    time column that is named must be there).

    Raises:
        DataError: one line naming the file and the problem.
    """
    raw, path = _read_table(path, label)
    _check_columns(raw, path, [*inputs, *outputs], time)
    tname = time or "t"
    if time and time != "t":  # the named time column is read as t (a column t is not time)
        raw = raw.drop(columns=["t"], errors="ignore").rename(columns={time: "t"})
    wanted = [*inputs, *outputs]
    columns = (["t"] if "t" in raw.columns else []) + wanted
    frame = {c: _numbers(raw[c], path, tname if c == "t" else c) for c in columns}
    if "t" in frame and increasing_t:
        _check_increasing(frame["t"], path, tname)
    elif "t" not in frame:
        frame["t"] = np.arange(len(raw), dtype=float)
    df = pd.DataFrame({c: frame[c] for c in ["t", *wanted]}).iloc[::decimate]
    df = df.reset_index(drop=True)
    df.attrs["columns"] = list(raw.columns)  # every column of the file, for the files' check
    return df


def _read_table(path, label):
    """(the table with its column names stripped, the name messages give it): a DataFrame
    as it is, or a CSV file read."""
    if isinstance(path, pd.DataFrame):
        raw, path = path.reset_index(drop=True), label or "the DataFrame"
    else:
        path = Path(path)
        if not path.is_file():
            raise DataError(f"{path}: file not found")
        try:
            raw = pd.read_csv(path, low_memory=False)
        except (pd.errors.ParserError, pd.errors.EmptyDataError, UnicodeDecodeError,
                OSError) as exc:  # fmt: skip
            first = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
            raise DataError(f"{path}: not a readable CSV ({first})") from None
    return raw.set_axis([str(c).strip() for c in raw.columns], axis=1), path


def _check_columns(raw, path, wanted, time):
    """Each wanted column (and the named time column) once in the header, and enough rows."""
    # the names as written (pandas has renamed a file's repeated name u to u.1)
    names = (
        raw.columns
        if not isinstance(path, Path)
        else pd.read_csv(path, header=None, nrows=1).iloc[0]
    )
    header = [str(c).strip() for c in names]
    twice = sorted({c for c in header if header.count(c) > 1} & {*wanted, time})
    if twice:
        raise DataError(f"{path}: column {twice[0]!r} appears more than once in the header")
    if len(raw) < 2:
        raise DataError(f"{path}: {len(raw)} data rows; a log needs many samples")
    missing = [c for c in [*wanted, *([time] if time else [])] if c not in raw.columns]
    if missing:
        raise DataError(
            f"{path}: no column {', '.join(repr(c) for c in missing)}; "
            f"the file has {', '.join(raw.columns)}"
        )


def _numbers(column, path, name) -> np.ndarray:
    """A column's values as finite floats, or a DataError naming the first bad row."""
    values = pd.to_numeric(column, errors="coerce").to_numpy(dtype=float)
    bad = np.flatnonzero(np.isnan(values) & column.notna().to_numpy())
    if bad.size:
        raise DataError(
            f"{path}: non-numeric value {str(column.iloc[bad[0]])!r} in column {name!r} at data "
            f"row {bad[0] + 1}"
        )
    bad = np.flatnonzero(~np.isfinite(values))
    if bad.size:
        raise DataError(f"{path}: NaN or inf in column {name!r} at data row {bad[0] + 1}")
    return values


def _check_increasing(t, path, name):
    bad = np.flatnonzero(np.diff(t) <= 0)
    if bad.size:
        raise DataError(
            f"{path}: column {name!r} does not increase at data row {bad[0] + 2} "
            f"({t[bad[0]]:g} then {t[bad[0] + 1]:g})"
        )


def sampling_time(df: pd.DataFrame) -> float:
    """The median step of `t` (1 for a single row): the sampling time, robust to a jittering
    clock and to the few large steps of gaps."""
    steps = np.diff(df["t"].to_numpy())
    return float(np.median(steps)) if steps.size else 1.0


def regular(df: pd.DataFrame, dt: float) -> pd.DataFrame:
    """`t` on the grid of `dt` inside each episode, so that `windows.segments` cuts the episodes
    where the log has a gap (a step larger than `EPISODE_GAP` dt) and nowhere else."""
    t = df["t"].to_numpy()
    steps = np.diff(t)
    gap = np.concatenate([[False], steps > EPISODE_GAP * dt])
    # each episode's rows get t0 + k dt; a gap adds one more dt so that it stays a break
    k = np.arange(len(t), dtype=float) + np.cumsum(gap)
    out = df.copy()
    out["t"] = t[0] + k * dt
    return out


def _cut(df, fractions):
    """Consecutive parts of `df` by fractions (rounded at each cumulative edge)."""
    edges = np.round(np.cumsum([0.0, *fractions]) * len(df)).astype(int)
    edges[-1] = len(df)
    return [df.iloc[a:b].reset_index(drop=True) for a, b in zip(edges[:-1], edges[1:], strict=True)]


def load(spec: LogSpec, given: dict | None = None) -> tuple[System, dict]:
    """(the log's `System`, {split: DataFrame}) for a `LogSpec` (see the module docstring).
    `given`: {role: DataFrame} in memory in place of the files (the Python API's frames, each
    named in messages by its `spec.files` entry), read and checked the same way."""
    read = {
        role: read_log(
            given[role] if given else path,
            spec.inputs,
            spec.outputs,
            spec.decimate,
            label=path if given else None,
            time=spec.time,
        )  # fmt: skip
        for role, path in spec.files.items()
    }
    train_file = read["data"]
    dt = sampling_time(train_file)
    _check_like_training(spec, read, dt)
    frames = _splits(spec, read)
    check_length(spec, frames, 2, "2 (a log needs many samples in each part)")
    frames = {split: regular(df, dt) for split, df in frames.items()}
    _check_values(spec, frames)
    return system(spec, dt, tuple(frames)), frames


def _check_like_training(spec: LogSpec, read: dict, dt: float):
    """Every other file has the training file's columns and sampling time."""
    columns = read["data"].attrs["columns"]
    for role, df in read.items():
        if role == "data":
            continue
        if set(df.attrs["columns"]) != set(columns):
            raise DataError(
                f"{spec.files[role]}: columns {df.attrs['columns']} differ from the training "
                f"file's {columns}"
            )
        step = sampling_time(df)
        if len(df) > 1 and not np.isclose(step, dt, rtol=SAME_DT):
            raise DataError(
                f"{spec.files[role]}: sampled every {step:g}, the training file every {dt:g}"
            )


def _splits(spec: LogSpec, read: dict) -> dict:
    """{split: DataFrame}: the files given, the parts not given cut from the training file."""
    train_file = read["data"]
    a, b, c = spec.split
    if "val" not in read and "test" not in read:
        frames = dict(
            zip(("train", "val", "test_interp"), _cut(train_file, spec.split), strict=True)
        )
    elif "val" not in read:
        train, val = _cut(train_file, (1 - VAL_FRACTION, VAL_FRACTION))
        frames = {"train": train, "val": val, "test_interp": read["test"]}
    elif "test" not in read:
        train, test = _cut(train_file, (a / (a + c), c / (a + c)))
        frames = {"train": train, "val": read["val"], "test_interp": test}
    else:
        frames = {"train": train_file, "val": read["val"], "test_interp": read["test"]}
    if "test_extrap" in read:
        frames["test_extrap"] = read["test_extrap"]
    return frames


def _check_values(spec: LogSpec, frames: dict):
    """Every column's spread finite in every part, and no training column constant."""
    for (split, df), c in itertools.product(frames.items(), (*spec.inputs, *spec.outputs)):
        with np.errstate(over="ignore", invalid="ignore"):
            spread = np.std(df[c].to_numpy())
        if not np.isfinite(spread):
            raise DataError(
                f"{spec.name}: column {c!r} of the {split} part is too large for its statistics "
                "in float64 (its standard deviation overflows); rescale it"
            )
    for c in (*spec.inputs, *spec.outputs):
        x = frames["train"][c].to_numpy()
        if np.ptp(x) <= CONSTANT_SPREAD * np.max(np.abs(x)):  # ptp 0, or rounding of its values
            kind = "input" if c in spec.inputs else "output"
            spread = f" up to {np.ptp(x):.1g}" if np.ptp(x) else ""
            raise DataError(
                f"{spec.data}: {kind} column {c!r} is constant{spread} in the training part "
                f"({x[0]:g}); nothing can be learned from it"
            )


# A training column whose range is within this fraction of its largest value is constant: its
# changes are float64 rounding (eps 2.2e-16) of its values, and standardizing would blow them
# up to unit variance. A float32 log's last bit (1.2e-7) is kept as a change.
CONSTANT_SPREAD = 1e-12


def check_length(spec: LogSpec, frames: dict, need: int, what: str | None = None):
    """Every split must hold `need` samples (default wording: one window, `need` = lb + lf)."""
    for split, df in frames.items():
        if len(df) < need:
            raise DataError(
                f"{spec.name}: the {split} part has {len(df)} samples after decimation and "
                f"splitting, fewer than {what or f'one window (lb + lf = {need})'}"
            )


def check_windows(name: str, frames: dict, dt: float, lb: int, lf: int, need: int, hint=""):
    """Every part but the training one must give `need` windows of lb + lf samples, counted
    inside its episodes as the evaluation cuts them (`windows.window_starts`); the message says
    how many samples one stretch needs, then `hint`. A part named "" is a whole file."""
    for split, df in frames.items():
        if split == "train":
            continue
        stretches = [b - a for a, b in segments(df["t"].to_numpy(), dt)]
        got = sum(max(0, n - lb - lf + 1) for n in stretches)
        if got < need:
            least = lb + lf + need - 1
            where = f"{name}: the {split} part" if split else name  # "": a whole file
            raise DataError(
                f"{where} gives {got} window{'s' * (got != 1)} of lb + lf = "
                f"{lb + lf} samples "
                f"(its longest stretch has {max(stretches, default=0)} samples); its residual "
                f"tests need {need}: at least {least} samples in one stretch{hint}"
            )


def system(spec: LogSpec, dt: float, splits: tuple) -> System:
    """The `System` record of a log, so that it travels the path of the built-in systems."""

    def describe():
        return {
            "source": "CSV log",
            "files": spec.files,
            "decimate": spec.decimate,
            "split": list(spec.split),
            "dt": dt,
            "time": spec.time,
        }

    return System(
        name=spec.name,
        columns=("t", *spec.inputs, *spec.outputs),
        inputs=tuple(spec.inputs),
        outputs=tuple(spec.outputs),
        dt=dt,
        generate=_measured,
        describe=describe,
        splits=splits,
    )


def _measured(split, n, rng, noise=True):
    raise NotImplementedError("a CSV log is measured data: read it with data_gen.csv_log.load()")
