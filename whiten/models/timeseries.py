"""The paper's time-series models: Dense, SimpleRNN, 1D-CNN, LSTM (5 hidden layers each), a
linear baseline and a small residual MLP (a linear map plus two tanh layers, not the paper's:
for small records and the one-step formulation). Each maps a `(T_in, F)` window to
`(lf, n_outputs)`.

Sizes from the paper: Dense 256 units, RNN/LSTM 50 units, 1D-CNN 128 filters with kernel 2;
Batch Normalization after every layer but the last. Options: input and recurrent dropout (the
paper's regularizer study uses 0.1 and 0.25 on the LSTM; Dense and CNN get a Dropout layer of the
input rate after each hidden layer) and L2 weight decay on every weight matrix (the paper's 0.001).
"""

from __future__ import annotations

from dataclasses import dataclass

import keras
from keras import layers

HIDDEN_LAYERS = 5
UNITS = {"dense": 256, "rnn": 50, "lstm": 50, "cnn": 128}
KERNEL = 2  # 1D-CNN kernel size
# Keras defaults to 0.99, whose moving statistics need a few hundred steps to catch up; an epoch
# here is only 25-50 steps of 512, so inference statistics lagged training by several epochs.
BN_MOMENTUM = 0.9


@dataclass(frozen=True)
class ModelConfig:
    dropout: float = 0.0  # input dropout (recurrent layers) / Dropout layer rate (Dense, CNN)
    recurrent_dropout: float = 0.0  # recurrent layers only
    l2: float = 0.0  # L2 weight decay on every kernel (and recurrent kernel)
    hidden_layers: int = HIDDEN_LAYERS
    width: int = 64  # the mlp family's hidden units (recipe.MLP_WIDTH, --width)


def _reg(cfg):
    return keras.regularizers.L2(cfg.l2) if cfg.l2 > 0 else None


def _units(cfg, name):
    return UNITS[name]


def _head(x, cfg, output_shape):
    lf, n_out = output_shape
    x = layers.Dense(lf * n_out, kernel_regularizer=_reg(cfg), name="head")(x)
    return layers.Reshape((lf, n_out), name="forecast")(x)


def build_linear(cfg: ModelConfig, input_shape, output_shape) -> keras.Model:
    """Linear map from the flattened window to the forecast (the DC-motor table's baseline)."""
    inputs = keras.Input(input_shape)
    x = layers.Flatten()(inputs)
    return keras.Model(inputs, _head(x, cfg, output_shape), name="linear")


def build_dense(cfg: ModelConfig, input_shape, output_shape) -> keras.Model:
    inputs = keras.Input(input_shape)
    x = layers.Flatten()(inputs)
    for i in range(cfg.hidden_layers):
        x = layers.Dense(
            _units(cfg, "dense"), "relu", kernel_regularizer=_reg(cfg), name=f"dense_{i}"
        )(x)
        x = layers.BatchNormalization(momentum=BN_MOMENTUM, name=f"bn_{i}")(x)
        if cfg.dropout > 0:
            x = layers.Dropout(cfg.dropout)(x)
    return keras.Model(inputs, _head(x, cfg, output_shape), name="dense")


MLP_LAYERS = 2


def build_mlp(cfg: ModelConfig, input_shape, output_shape) -> keras.Model:
    """Not the paper's: a residual MLP on the flattened window z,
    `z -> W z + b + V tanh(W2 tanh(W1 z + b1) + b2) + c`, two tanh layers of `cfg.width` units
    (64 by default: a small network for the DC generator's 400 training samples), no
    BatchNorm (a one-step model for small records, where the paper's five layers of 256 with
    BatchNorm do not train). The linear map is the structure of the simulation model's
    networks (deepSI's `MLP_res_net`) and of a NARX with a linear part (what it changed:
    results/REPRODUCTION.md)."""
    inputs = keras.Input(input_shape)
    z = x = layers.Flatten()(inputs)
    for i in range(MLP_LAYERS):
        x = layers.Dense(cfg.width, "tanh", kernel_regularizer=_reg(cfg), name=f"dense_{i}")(x)
        if cfg.dropout > 0:
            x = layers.Dropout(cfg.dropout)(x)
    lf, n_out = output_shape
    linear = layers.Dense(lf * n_out, kernel_regularizer=_reg(cfg), name="linear")
    skip = layers.Reshape((lf, n_out), name="linear_forecast")(linear(z))
    out = layers.Add(name="residual")([_head(x, cfg, output_shape), skip])
    return keras.Model(inputs, out, name="mlp")


def build_cnn(cfg: ModelConfig, input_shape, output_shape) -> keras.Model:
    inputs = keras.Input(input_shape)
    x = inputs
    for i in range(cfg.hidden_layers):
        x = layers.Conv1D(
            _units(cfg, "cnn"),
            KERNEL,
            padding="causal",
            activation="relu",
            kernel_regularizer=_reg(cfg),
            name=f"conv_{i}",
        )(x)
        x = layers.BatchNormalization(momentum=BN_MOMENTUM, name=f"bn_{i}")(x)
        if cfg.dropout > 0:
            x = layers.Dropout(cfg.dropout)(x)
    x = layers.Flatten()(x)
    return keras.Model(inputs, _head(x, cfg, output_shape), name="cnn")


def _build_recurrent(cell, name, cfg: ModelConfig, input_shape, output_shape) -> keras.Model:
    inputs = keras.Input(input_shape)
    x = inputs
    for i in range(cfg.hidden_layers):
        last = i == cfg.hidden_layers - 1
        x = cell(
            _units(cfg, name),
            return_sequences=not last,
            dropout=cfg.dropout,
            recurrent_dropout=cfg.recurrent_dropout,
            kernel_regularizer=_reg(cfg),
            recurrent_regularizer=_reg(cfg),
            name=f"{name}_{i}",
        )(x)
        x = layers.BatchNormalization(momentum=BN_MOMENTUM, name=f"bn_{i}")(x)
    return keras.Model(inputs, _head(x, cfg, output_shape), name=name)


def build_rnn(cfg: ModelConfig, input_shape, output_shape) -> keras.Model:
    return _build_recurrent(layers.SimpleRNN, "rnn", cfg, input_shape, output_shape)


def build_lstm(cfg: ModelConfig, input_shape, output_shape) -> keras.Model:
    return _build_recurrent(layers.LSTM, "lstm", cfg, input_shape, output_shape)
