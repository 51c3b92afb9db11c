"""The mean of several seeds' models: one predictor, scored as any other.

    p = MeanPredictor([p0, p1, p2], seeds=(0, 1, 2))   # the seeds' `Predictor`s
    p.free_run(segment, spec)    # (1/K) sum_k p_k.free_run(segment, spec)
    p.predict_windows(w, spec)   # (1/K) sum_k p_k.predict_windows(w, spec)
    p.save(folder); load(folder, load_one)   # members/seed<k>/ holds each member's files

The K members are runs that differ only in their seed (the same data, windows and
normalization): averaging their simulations cancels what each owes to its seed. A seed whose
free run over the validation part diverged is left out (`averaged`): it would make the mean
diverge; a member that diverges only on a test part still makes the mean diverge there, and the
evaluation counts it so.
"""

from __future__ import annotations

import json
import shutil
from dataclasses import dataclass
from pathlib import Path

import numpy as np

MEMBERS = "members"  # the folder of the members' files
MEMBERS_JSON = "members.json"  # {"seeds": [...]}: which seeds, in order


def member_dir(folder: Path, seed: int) -> Path:
    return Path(folder) / MEMBERS / f"seed{seed}"


def is_ensemble(folder: Path) -> bool:
    """A folder that holds the mean of several seeds' models (`MeanPredictor.save`)."""
    return (Path(folder) / MEMBERS_JSON).is_file()


def averaged(metrics: dict) -> bool:
    """Whether a finished seed joins the mean: its free run over the validation part stayed
    finite (a run stored without that free run does)."""
    return bool(metrics["splits"].get("val", {}).get("free_run", {}).get("finite", True))


def mean_of(values: list) -> np.ndarray:
    """The members' predictions averaged: `(1/K) sum_k values[k]`, same shape as each."""
    return np.mean(np.stack([np.asarray(v, dtype=float) for v in values]), axis=0)


@dataclass
class MeanPredictor:
    """The `formulations.Predictor` of K members: each call is the mean of the members'."""

    members: list
    seeds: tuple

    def __post_init__(self):
        if len(self.members) < 2 or len(self.members) != len(self.seeds):
            raise ValueError("MeanPredictor: two members or more, one seed each")

    @property
    def norm(self):
        return self.members[0].norm  # the same training normalization for every member

    @property
    def look_back(self) -> int | None:
        return self.members[0].look_back

    def predict_windows(self, w, spec, batch_size=None) -> np.ndarray:
        return mean_of([m.predict_windows(w, spec, batch_size) for m in self.members])

    def free_run(self, segment, spec) -> np.ndarray:
        return mean_of([m.free_run(segment, spec) for m in self.members])

    def count_params(self) -> int:
        return sum(m.count_params() for m in self.members)

    def save(self, folder) -> None:
        """Each member's files into `members/seed<k>/`, `members.json`, and the (shared)
        normalization.json beside them."""
        for seed, m in zip(self.seeds, self.members, strict=True):
            member_dir(folder, seed).mkdir(parents=True, exist_ok=True)
            m.save(member_dir(folder, seed))
        _index(Path(folder), self.seeds)


def copy_members(folder: Path, sources: dict) -> None:
    """What `MeanPredictor.save` writes, from the members' run folders `{seed: folder}` (their
    model files as they are, byte for byte)."""
    from whiten.model_files import NETWORK, NORMALIZATION, PEER

    for seed, source in sources.items():
        member_dir(folder, seed).mkdir(parents=True, exist_ok=True)
        for name in (NETWORK, PEER, NORMALIZATION):
            if (Path(source) / name).is_file():
                shutil.copyfile(Path(source) / name, member_dir(folder, seed) / name)
    _index(Path(folder), tuple(sources))


def _index(folder: Path, seeds: tuple) -> None:
    first = member_dir(folder, seeds[0]) / "normalization.json"
    (folder / "normalization.json").write_text(first.read_text())
    (folder / MEMBERS_JSON).write_text(json.dumps({"seeds": list(seeds)}) + "\n")


def seeds_of(folder: Path) -> tuple:
    return tuple(json.loads((Path(folder) / MEMBERS_JSON).read_text())["seeds"])


def load(folder: Path, load_one) -> MeanPredictor:
    """The `MeanPredictor` a folder holds; `load_one(member_folder, seed)` reads one member."""
    seeds = seeds_of(folder)
    return MeanPredictor([load_one(member_dir(folder, s), s) for s in seeds], seeds)
