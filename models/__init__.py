"""Model builders, one registry: `MODELS[name](cfg, input_shape, output_shape) -> keras.Model`."""

from models.autoencoder import build_autoencoder
from models.timeseries import (
    ModelConfig,
    build_cnn,
    build_dense,
    build_linear,
    build_lstm,
    build_rnn,
)

MODELS = {
    "dense": build_dense,
    "rnn": build_rnn,
    "cnn": build_cnn,
    "lstm": build_lstm,
    "linear": build_linear,
    "autoencoder": build_autoencoder,  # images (CIFAR-10); not a train.py --model choice yet
}
# The four families of the paper's tables, in table order; "linear" is the DC-motor baseline.
PAPER_MODELS = ("dense", "rnn", "cnn", "lstm")
LABELS = {"dense": "Dense", "rnn": "RNN", "cnn": "1D-CNN", "lstm": "LSTM", "linear": "Linear"}

__all__ = ["MODELS", "PAPER_MODELS", "LABELS", "ModelConfig"]
