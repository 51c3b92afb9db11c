#!/usr/bin/env bash
# The CIFAR-10 runs behind results/tables/cifar10_test.md (quick profile, on the JPEG copy in
# ../shared/data/cifar10-jpeg/): MSE vs MSE + 2-D LJB, without and with input noise (sigma 0.1).
set -euo pipefail
cd "$(dirname "$0")"
C="python train.py --system cifar10 --profile quick --quiet --no-report --loss mse+ljb"
$C --cifar-dir "${CIFAR_DIR:-../shared/data/cifar10-jpeg}"
$C --cifar-dir "${CIFAR_DIR:-../shared/data/cifar10-jpeg}" --noise 0.1
python -m report --out results
