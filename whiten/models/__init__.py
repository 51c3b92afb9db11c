"""Model builders, one registry: `MODELS[name](cfg, input_shape, output_shape) -> keras.Model`."""

from whiten.models.autoencoder import build_autoencoder
from whiten.models.timeseries import (
    ModelConfig,
    build_cnn,
    build_dense,
    build_linear,
    build_lstm,
    build_mlp,
    build_rnn,
)

MODELS = {
    "dense": build_dense,
    "rnn": build_rnn,
    "cnn": build_cnn,
    "lstm": build_lstm,
    "linear": build_linear,
    "mlp": build_mlp,  # not the paper's: a small one-step network for small records
    "autoencoder": build_autoencoder,  # images: --system cifar10 (its only model)
}

__all__ = ["MODELS", "ModelConfig"]
