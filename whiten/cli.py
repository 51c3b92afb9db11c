"""The command line of every entry point, made from dataclass fields: options stated once.

- `opt`: a dataclass field that is also a CLI option (its default and help, once);
  `build_parser` makes the argparse parser from a dataclass's fields and `from_argv` parses argv
  into it (the dataclass validates itself in `__post_init__`).
- `UsageError`: a bad option, one line and exit code 2; `parse_seeds`, `split_list`: the option
  texts every entry point reads.
"""

from __future__ import annotations

import argparse
import dataclasses
import os
import sys
from dataclasses import field
from pathlib import Path

from whiten.data_gen.io import InputError


class UsageError(InputError):
    """A bad option or combination of options: reported in one line, exit code 2."""


def check_writable(out: Path, flag: str = "--out"):
    """`flag`'s path (or the folder it will be made in) must be writable; nothing is created
    here."""
    folder = out
    while not folder.exists() and folder != folder.parent:
        folder = folder.parent
    if not folder.is_dir() or not os.access(folder, os.W_OK | os.X_OK):
        why = "not a folder" if folder.exists() and not folder.is_dir() else "permission denied"
        raise UsageError(f"{flag} {out}: not writable ({folder}: {why})")


def parse_seeds(text: str) -> tuple:
    """'0-9' -> (0..9), '0,3,5' -> (0, 3, 5), '2' -> (2,)."""
    seeds = []
    try:
        for part in text.split(","):
            part = part.strip()
            if "-" in part:
                a, b = part.split("-")
                seeds.extend(range(int(a), int(b) + 1))
            else:
                seeds.append(int(part))
    except ValueError:
        raise UsageError(f"--seeds: cannot read {text!r}; use e.g. 0-9 or 0,3,5") from None
    if not seeds or min(seeds) < 0:
        raise UsageError(f"--seeds: {text!r} gives no non-negative seed")
    return tuple(dict.fromkeys(seeds))


def split_list(text: str, allowed, flag: str) -> tuple:
    """'a, b,a' -> ('a', 'b'), each checked against `allowed`."""
    items = tuple(dict.fromkeys(s.strip() for s in text.split(",") if s.strip()))
    bad = [s for s in items if s not in allowed]
    if bad or not items:
        raise UsageError(
            f"{flag}: unknown {bad[0] if bad else 'empty'!r}; choose from {', '.join(allowed)}"
        )
    return items


def opt(default, help: str, *, flag: str | None = None, type=None, choices=None):
    """A dataclass field that is also a CLI option: its default and its help, stated once.

    A bool field is a switch: `--name` when the default is False, `flag` (e.g. `--no-report`)
    when the default is True; with `type=bool` and the default None (decided from the other
    options), both `--name` and `--no-name`. Other fields take a value of `type` (default: the
    default's type).
    """
    return field(
        default=default, metadata={"help": help, "flag": flag, "type": type, "choices": choices}
    )


class _Parser(argparse.ArgumentParser):
    def error(self, message):  # one line, exit 2 (argparse prints the usage block otherwise)
        raise UsageError(message)


def build_parser(cls, prog: str, description: str) -> argparse.ArgumentParser:
    """An argparse parser with one option per `opt` field of the dataclass `cls`; the fields of
    each dataclass `cls` is made of (e.g. `options.DataOptions`) are one group of `--help`,
    titled by the first words of its docstring."""
    p = _Parser(prog=prog, description=description)
    groups = {}
    for f in dataclasses.fields(cls):
        meta = f.metadata
        if "help" not in meta:
            continue
        base = next((b for b in reversed(cls.__mro__)
                     if f.name in vars(b).get("__annotations__", {})), cls)  # fmt: skip
        if base is not cls and base not in groups:
            title = (base.__doc__ or base.__name__).split(":")[0].split(".")[0].strip()
            groups[base] = p.add_argument_group(title)
        add = groups[base].add_argument if base is not cls else p.add_argument
        flag = meta["flag"] or "--" + f.name.replace("_", "-")
        if meta["type"] is bool:  # default None (decided from the other options): --x / --no-x
            add(flag, dest=f.name, action=argparse.BooleanOptionalAction, default=None,
                help=meta["help"])  # fmt: skip
            continue
        if isinstance(f.default, bool):
            action = "store_false" if f.default else "store_true"
            add(flag, dest=f.name, action=action, default=f.default, help=meta["help"])
            continue
        shown = "" if f.default is None else f" (default: {f.default})"
        add(flag, dest=f.name, default=f.default, type=meta["type"] or type(f.default),
            choices=meta["choices"], help=meta["help"] + shown)  # fmt: skip
    return p


def from_argv(cls, argv, prog: str, description: str):
    """Parse argv (default `sys.argv[1:]`) into `cls`; the dataclass validates itself."""
    argv = list(sys.argv[1:] if argv is None else argv)
    ns = build_parser(cls, prog, description).parse_args(argv)
    names = {f.name for f in dataclasses.fields(cls)}
    extra = {"argv": tuple(argv)} if "argv" in names else {}
    return cls(**vars(ns), **extra)
