#!/usr/bin/env bash
# The CIFAR-10 runs behind results/tables/cifar10_test.md (quick profile): MSE vs MSE + 2-D LJB,
# without and with input noise (sigma 0.1). CIFAR_DIR names the local copy (train.py --help,
# --cifar-dir); the committed runs read a JPEG re-encoding of CIFAR-10 in the image-folder layout.
set -euo pipefail
cd "$(dirname "$0")/.."
C="python train.py --system cifar10 --profile quick --quiet --no-report --loss mse+ljb"
DIR=(${CIFAR_DIR:+--cifar-dir "$CIFAR_DIR"})
$C "${DIR[@]}"
$C "${DIR[@]}" --noise 0.1
python -m report --out results
