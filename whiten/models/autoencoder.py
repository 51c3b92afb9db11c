"""The paper's convolutional autoencoder for 32 x 32 x 3 images (CIFAR-10).

Conv(64)-ReLU-Conv(64)-ReLU-BN-MaxPool, Conv(32)-ReLU-Conv(32)-ReLU-BN-MaxPool,
Conv(16)-ReLU-Conv(16)-ReLU-BN-MaxPool, Conv(16)-ReLU-Conv(16)-ReLU-BN-UpSampling,
Conv(32)-ReLU-Conv(32)-ReLU-BN-UpSampling, Conv(64)-ReLU-Conv(64)-ReLU-BN-UpSampling,
Conv(3)-Sigmoid; 3 x 3 kernels ("same" padding), 2 x 2 pooling and upsampling with stride 2.
"""

from __future__ import annotations

import keras
from keras import layers

# (filters, what follows the two convolutions and the BatchNorm)
BLOCKS = ((64, "pool"), (32, "pool"), (16, "pool"), (16, "up"), (32, "up"), (64, "up"))


def build_autoencoder(cfg=None, input_shape=(32, 32, 3), output_shape=None) -> keras.Model:
    """The paper's autoencoder; `cfg` is accepted for the MODELS signature and unused."""
    inputs = keras.Input(input_shape)
    x = inputs
    for i, (filters, after) in enumerate(BLOCKS):
        for j in range(2):
            x = layers.Conv2D(filters, 3, padding="same", activation="relu", name=f"conv{i}_{j}")(x)
        x = layers.BatchNormalization(name=f"bn{i}")(x)
        if after == "pool":
            x = layers.MaxPooling2D(2, strides=2, name=f"pool{i}")(x)
        else:
            x = layers.UpSampling2D(2, name=f"up{i}")(x)
    outputs = layers.Conv2D(input_shape[-1], 3, padding="same", activation="sigmoid", name="out")(x)
    return keras.Model(inputs, outputs, name="autoencoder")
