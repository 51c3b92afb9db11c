"""A fitted model's file in a run folder: a network's `model.keras`, a classical peer's
`peer.json` (its terms and coefficients, `peers.to_json`). `save` writes the file of whichever
model it is given, `load` reads whichever file a folder holds: the run store (train.py), the
Python API and predict.py keep and read every fitted model through these two."""

from __future__ import annotations

import json
from pathlib import Path

from whiten.data_gen.io import write_json

NETWORK, PEER = "model.keras", "peer.json"


def save(model, folder: Path) -> Path:
    """Write `model` into `folder`; returns the file written."""
    from whiten import peers

    if isinstance(model, peers.PolynomialPeer):
        write_json(peers.to_json(model), folder / PEER)
        return folder / PEER
    model.save(folder / NETWORK)
    return folder / NETWORK


def load(folder: Path):
    """The fitted model a run folder holds: its peer, or its Keras network (uncompiled)."""
    if (folder / PEER).is_file():
        from whiten import peers

        return peers.from_json(json.loads((folder / PEER).read_text()))
    from whiten import formulations

    return formulations.load_model(folder / NETWORK)
