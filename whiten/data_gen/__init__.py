"""Datasets for the paper's systems: simulate, write CSV + meta.json, read back with checks.

`SYSTEMS` is the one registry of systems. `python -m data_gen --system S --out DIR --seed K` writes
`train.csv`, `val.csv`, `test_interp.csv`, `test_extrap.csv` and `meta.json` into DIR.
"""

from __future__ import annotations

import hashlib
import shutil
import tempfile
from pathlib import Path

import numpy as np

from whiten.data_gen import dc_generator, dc_motor, double_pendulum, pendulum
from whiten.data_gen.io import DataError, read_csv, read_json, write_csv, write_json
from whiten.data_gen.system import DEFAULT_SIZES, SPLITS, System

__all__ = ["SYSTEMS", "SIMULATED", "DataError", "System", "generate_dataset", "load_splits"]

VERSION = 1  # bump when a generator changes what it writes
SYSTEMS: dict[str, System] = {
    m.SYSTEM.name: m.SYSTEM for m in (pendulum, double_pendulum, dc_motor, dc_generator)
}
SIMULATED = ("pendulum", "double_pendulum", "dc_motor")


def split_rng(seed: int, split: str) -> np.random.Generator:
    """Each split has its own stream, so changing one split's size leaves the others alone."""
    return np.random.default_rng([seed, SPLITS.index(split)])


def generate_dataset(
    system: str,
    out,
    seed: int = 0,
    sizes: dict | None = None,
    noise: bool = True,
    progress: bool = False,
    process_noise: float = 0.0,
) -> Path:
    """Simulate every split of `system` and write it to `out` (a folder that must not exist yet).

    The files are written in a temporary sibling folder that is renamed to `out` at the end, so
    `out` is either complete or absent.
    """
    sizes = _checked(system, sizes, process_noise)
    spec = SYSTEMS[system]
    options = {"process_noise": float(process_noise)} if process_noise else {}
    out = Path(out)
    if out.exists():
        raise FileExistsError(f"{out} already exists")
    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(prefix=f".{out.name}.", dir=out.parent))
    try:
        digests = {}
        splits = SPLITS
        if progress:
            from tqdm import tqdm

            splits = tqdm(SPLITS, desc=f"{system}", unit="split")
        for split in splits:
            df = spec.generate(
                split, int(sizes[split]), split_rng(seed, split), noise=noise, **options
            )
            path = write_csv(df, tmp / f"{split}.csv")
            digests[split] = hashlib.sha256(path.read_bytes()).hexdigest()
        meta = {"system": system, "version": VERSION, "seed": seed,
                "sizes": {s: int(sizes[s]) for s in SPLITS}, "noise": noise,
                "process_noise": float(process_noise), **_described(spec), "sha256": digests,
                "description": spec.describe()}  # fmt: skip
        write_json(meta, tmp / "meta.json")
        tmp.rename(out)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    return out


def _checked(system: str, sizes: dict | None, process_noise: float) -> dict:
    """The sizes of every split (the defaults where not given), or a ValueError."""
    if system not in SIMULATED:
        raise ValueError(
            f"unknown simulated system {system!r}; choose one of {', '.join(SIMULATED)}"
        )
    if process_noise and system != "pendulum":
        raise ValueError(f"process noise is a pendulum option, not one of {system}")
    if process_noise < 0:
        raise ValueError(f"process noise must be >= 0, got {process_noise}")
    sizes = {**DEFAULT_SIZES, **(sizes or {})}
    for split, n in sizes.items():
        if split not in SPLITS:
            raise ValueError(f"unknown split {split!r}")
        if int(n) < 1:
            raise ValueError(f"size of {split} must be positive, got {n}")
    return sizes


def _described(spec) -> dict:
    """meta.json's description of a system's columns and sampling time."""
    return {"dt": spec.dt, "columns": list(spec.columns), "inputs": list(spec.inputs),
            "outputs": list(spec.outputs), "relative": list(spec.relative)}  # fmt: skip


def load_splits(system: str, data_dir=None, min_rows: int = 1, process_noise=None) -> dict:
    """Read and check every split of `system`: `{split: DataFrame}`.

    Simulated systems read `data_dir/<split>.csv` (checked against `meta.json`: columns, length);
    `dc_generator` reads the real logs from `data_dir` (or its default location). With
    `process_noise` given, the dataset must have been made with that disturbance.

    Raises:
        DataError: one line naming the file and the problem.
    """
    spec = SYSTEMS[system]
    if system == "dc_generator":
        return dc_generator.splits(data_dir)
    data_dir = Path(data_dir)
    meta = read_json(data_dir / "meta.json")
    if meta.get("system") != system:
        raise DataError(
            f"{data_dir / 'meta.json'}: holds system {meta.get('system')!r}, not {system!r}"
        )
    made = float(meta.get("process_noise", 0.0))
    if process_noise is not None and made != process_noise:
        raise DataError(
            f"{data_dir / 'meta.json'}: made with process noise {made:g}, not {process_noise:g}; "
            "pass another --data-dir"
        )
    frames = {}
    for split in spec.splits:
        path = data_dir / f"{split}.csv"
        df = read_csv(path, spec.columns, min_rows=min_rows)
        expected = meta.get("sizes", {}).get(split)
        if expected is not None and len(df) != expected:
            raise DataError(f"{path}: {len(df)} rows, meta.json says {expected} (truncated file?)")
        frames[split] = df
    return frames
