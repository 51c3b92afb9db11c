#!/usr/bin/env bash
# The runs behind the committed results/ (quick profile, 2 CPU cores). Every command skips runs
# that are already finished, so this script can be rerun after an interruption.
set -euo pipefail
cd "$(dirname "$0")"
T="python train.py --profile quick --quiet --no-report"

# Paper Tables 1-5: four families x {MSE, MSE+LJB (lambda = 1e-3)}, seeds 0-1.
$T --system pendulum
$T --system dc_motor
$T --system double_pendulum
# LJB-weight sweep for the LSTM (lambda = 0 is the MSE run), seeds 0-2, plus the MSE-scaled form.
for w in 1e-4 1e-3 1e-2 1e-1; do
  $T --system pendulum --model lstm --loss mse+ljb --ljb-weight $w --seeds 0-2
done
$T --system pendulum --model lstm --loss mse+ljb-scaled --ljb-weight 1 --seeds 0-1 --no-baseline
# Real DC motor/generator logs (1,000 samples after decimation: small batches, more epochs).
$T --system dc_generator --model lstm,dense --seeds 0-2 --batch-size 32 --epochs 150 \
   --es-patience 15 --lr-patience 5
# Paper Tables 7-8: LSTM with dropout (0.1 input, 0.25 recurrent) or L2 (1e-3), with/without LJB.
$T --system dc_motor --model lstm --dropout 0.1 --recurrent-dropout 0.25
$T --system dc_motor --model lstm --l2 1e-3
# Sweeps on the other two systems, as time allows.
for s in double_pendulum dc_motor; do
  for w in 1e-4 1e-2 1e-1; do
    $T --system $s --model lstm --loss mse+ljb --ljb-weight $w --seeds 0-1
  done
done
python -m report --out results
