"""Stored runs of every format, read by one function.

A run folder's config.json (a network's or a reference's) and a saved Identifier's config
carry `format`, the version of what they store; `migrate` turns a stored config of any version
into today's, so that every reader (predict.py, the Python API, the run keys' backfill) rebuilds
an older run as it was trained, with no compatibility code of its own.

Versions:
- 1 (no `format` field): the runs made before `--arx-linear` existed, which leave it out; it was
  off. Every committed run under results/ made before the package is of this version.
- 2: `format` is stored, and every option.
"""

from __future__ import annotations

from whiten.data_gen.io import DataError

FORMAT = 2
# What a version-1 config meant by leaving an option out (the options it predates).
FILLED = {1: {"arx_linear": False}}


def migrate(config: dict) -> dict:
    """A stored run config of any version as version `FORMAT` stores it (a new dict)."""
    version = config.get("format", 1)
    if not isinstance(version, int) or version > FORMAT:
        raise DataError(
            f"a run stored in format {version!r}; this whiten reads formats 1-{FORMAT}: update it"
        )
    out = dict(config)
    for v in range(version, FORMAT):
        for k, value in FILLED.get(v, {}).items():
            out.setdefault(k, value)
    out["format"] = FORMAT
    return out


def predated(config: dict) -> dict:
    """The options a stored config predates (left out, filled by `migrate`) and their values."""
    version = config.get("format", 1)
    return {k: value for v in range(version, FORMAT) for k, value in FILLED.get(v, {}).items()
            if k not in config}  # fmt: skip
