"""Write the run key (`run_folders.RunKey`) into every metrics.json made before keys were stored.

    python scripts/backfill_run_keys.py [--out results] [--check]

A network run's key is made from its config.json (every option of the run); a reference's
(peer, oracle) from the train.py command stored in its config.json, as `train.py` makes it.
Each key must give back the run's folder names and the model and loss variants its
metrics.json already records, or the script stops and writes nothing. `--check`: write nothing,
exit 1 if a run lacks its key or holds another one (a key stored before a field of RunKey existed
reads that field's default, and is left as it is). Run once; running it again changes nothing.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from whiten.data_gen.io import write_json  # noqa: E402
from whiten.migration import run_of  # noqa: E402
from whiten.run_folders import RunKey  # noqa: E402


def key_of(folder: Path) -> RunKey:
    """The key of a run folder's run, of any format (`migration.run_of`)."""
    return RunKey.of(run_of(json.loads((folder / "config.json").read_text())))


def runs(out: Path):
    for root in sorted({p.parents[5] for p in out.rglob("runs/*/*/*/seed*/metrics.json")}):
        yield from sorted(root.glob("runs/*/*/*/seed*/metrics.json"))


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--out", default="results", help="results folder (its runs/ and below)")
    p.add_argument("--check", action="store_true", help="write nothing; exit 1 if a key is off")
    a = p.parse_args(argv)
    updates, bad = [], []
    for path in runs(Path(a.out)):
        folder = path.parent
        key = key_of(folder)
        m = json.loads(path.read_text())
        names = (key.system, key.model_variant, key.loss_variant)
        want = (folder.parents[2].name, folder.parents[1].name, folder.parent.name)
        recorded = (m["system"], m["model_variant"], m["loss_variant"])
        if names != want or recorded != want or key.seed != m["seed"]:
            bad.append(f"{folder}: the key gives {'/'.join(names)} seed {key.seed}")
        elif (
            "key" not in m
            or RunKey.from_json(m["key"]) != key  # a field added since reads its default
            or m["key"].get("seed") != key.seed  # the seed is stored, not compared
        ):
            updates.append((path, {"key": key.to_json(), **{k: v for k, v in m.items()
                                                            if k != "key"}}))  # fmt: skip
    for line in bad:
        print(line, file=sys.stderr)
    if bad:
        return 2
    if a.check:
        print(f"{len(updates)} runs lack their key or hold another one")
        return 1 if updates else 0
    for path, m in updates:
        stat = path.stat()
        write_json(m, path)
        os.utime(path, ns=(stat.st_atime_ns, stat.st_mtime_ns))  # quick_wall_time reads it
    print(f"wrote the key of {len(updates)} runs")
    return 0


if __name__ == "__main__":
    sys.exit(main())
