"""A fitted model's file in a run folder: a network's `model.keras`, a classical peer's
`peer.json` (its terms and coefficients, `peers.to_json`). `save` writes the file of whichever
model it is given, `load` reads whichever file a folder holds: the run store (train.py), the
Python API and predict.py keep and read every fitted model through these two. A scored model
(`formulations.Predictor`) keeps its `Saved`: the model as it was fitted and its normalization,
what `formulations.load` reads back."""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

from whiten.data_gen.io import write_json

NETWORK, PEER, NORMALIZATION = "model.keras", "peer.json", "normalization.json"


@dataclass(frozen=True)
class Saved:
    """The files a predictor is read back from (`formulations.load`): its fitted model (a Keras
    network as it trained, a peer) and its normalization (normalization.json)."""

    model: object
    normalization: dict

    def save(self, folder: Path) -> Path:
        """Write both into `folder`; returns the model's file."""
        write_json(self.normalization, folder / NORMALIZATION)
        return save(self.model, folder)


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
    return load_model(folder / NETWORK)


def load_model(path):
    """A run's saved `model.keras` (uncompiled: scoring needs no loss). Keras finds a custom
    layer only once its registering decorator has run, so the simulation model's module is
    imported first, in a fresh process too."""
    import keras

    from whiten import (
        onestep,
        simulation,  # noqa: F401  registers NeuralStateSpace and its residual MLPs
    )

    onestep.Rollout  # noqa: B018  registers the one-step rollout layer
    if keras.backend.backend() == "tensorflow":
        import tensorflow as tf

        tf.get_logger().setLevel("ERROR")  # no retracing chatter from scoring several models
    return keras.models.load_model(path, compile=False)
