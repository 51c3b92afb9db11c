#!/usr/bin/env bash
# The runs behind the committed results/ (quick profile; WORKERS single-threaded workers, default 2).
# Finished runs are skipped, so this script can be rerun after an interruption; each run's exact
# train.py command is in its config.json. The same runs can be made one at a time with train.py
# (python train.py --system S --model M --loss L --ljb-weight W --seeds K ...).
set -euo pipefail
cd "$(dirname "$0")/.."
S="python sweep.py --profile quick --workers ${WORKERS:-2} --no-report"

# Paper Tables 1-5: four families x {MSE, MSE+LJB (lambda = 1e-3)}, seeds 0-4.
$S --systems pendulum,dc_motor,double_pendulum --seeds 0-4
# LJB-weight sweep for the LSTM (lambda = 0 is the MSE run), seeds 0-2, plus the MSE-scaled form.
$S --systems pendulum --models lstm --ljb-weights 1e-4,1e-3,1e-2,1e-1 --seeds 0-2
$S --systems pendulum --models lstm --losses mse+ljb-scaled --ljb-weights 1 --seeds 0-1
# Real DC motor/generator logs (1,000 samples after decimation: small batches, more epochs).
$S --systems dc_generator --models lstm,dense --seeds 0-2 \
   --train-args "--batch-size 32 --epochs 150 --es-patience 15 --lr-patience 5"
# The same record with the one-step formulation and a small residual MLP (a linear map plus two
# tanh layers, not the paper's; look-backs 2-4, the best is picked on validation in
# REPRODUCTION.md): what 400 training samples need.
for LB in 2 3 4; do
  $S --systems dc_generator --models mlp --seeds 0-2 --train-args "--formulation onestep \
     --lb $LB --batch-size 32 --epochs 400 --es-patience 40 --lr-patience 10 --lr 0.003"
done
# The same MLP at lb 2, refined on its own 10-step simulation error after the teacher-forced
# training (--rollout; folder suffix -onestep-rollout); the report chooses on validation.
$S --systems dc_generator --models mlp --seeds 0-2 --train-args "--formulation onestep \
   --lb 2 --batch-size 32 --epochs 400 --es-patience 40 --lr-patience 10 --lr 0.003 --rollout"
# The simulated systems with the one-step formulation and the small MLP (not the paper's),
# trained long enough for its updates: batch 64, up to 300 epochs (at 100 the pendulum's
# validation loss still fell at the last epoch), seeds 0-2; the same batch, epochs and patience
# on all three (each its own learning rate).
$S --systems pendulum,double_pendulum,dc_motor --models mlp --seeds 0-2 \
   --train-args "--formulation onestep \
   --batch-size 64 --epochs 300 --es-patience 20 --lr-patience 8"
# The same MLP predicting every output as its change from the last observation (--delta; folder
# suffix -onestep-delta), on the double pendulum and the DC motor; which of the two is a
# system's best network is chosen on validation by the report. Not on the pendulum, where a
# seed-0 run was 1.5 / 2.5 / 2.2x the plain one's validation RMSE per output.
$S --systems double_pendulum,dc_motor --models mlp --seeds 0-2 \
   --train-args "--formulation onestep --delta \
   --batch-size 64 --epochs 300 --es-patience 20 --lr-patience 8"
# Both again with hidden layers of 128 (--width 128; folder suffix -onestep-wd128, and
# -onestep-wd128-delta) beside the 64 above; the report chooses among them on validation.
$S --systems pendulum,double_pendulum,dc_motor --models mlp --seeds 0-2 \
   --train-args "--formulation onestep --width 128 \
   --batch-size 64 --epochs 300 --es-patience 20 --lr-patience 8"
$S --systems double_pendulum,dc_motor --models mlp --seeds 0-2 \
   --train-args "--formulation onestep --delta --width 128 \
   --batch-size 64 --epochs 300 --es-patience 20 --lr-patience 8"
# The pendulum's width-128 MLP refined on its own 10-step simulation error after that training
# (--rollout; folder suffix -onestep-rollout-wd128), chosen against the others on validation.
$S --systems pendulum --models mlp --seeds 0-2 \
   --train-args "--formulation onestep --width 128 --rollout \
   --batch-size 64 --epochs 300 --es-patience 20 --lr-patience 8"
# The width-128 one-step MLPs (the DC motor's with --delta, its best without the option) with
# their linear map fixed to the least-squares one-step (ARX) fit of the training samples and
# only the tanh layers trained (--arx-linear; folder suffix -onestep-arxlin), chosen against
# the others on validation.
$S --systems pendulum,double_pendulum --models mlp --seeds 0-2 \
   --train-args "--formulation onestep --arx-linear --width 128 \
   --batch-size 64 --epochs 300 --es-patience 20 --lr-patience 8"
$S --systems dc_motor --models mlp --seeds 0-2 \
   --train-args "--formulation onestep --arx-linear --delta --width 128 \
   --batch-size 64 --epochs 300 --es-patience 20 --lr-patience 8"
# The simulation formulation (not the paper's): a neural state-space model trained on its
# simulation error over T = 50 steps (SUBNET's structure), batch, epochs and patience by the size
# rule (recipe.training_budget), MSE and MSE+LJB.
$S --systems dc_generator --models mlp --seeds 0-2 --train-args "--formulation simulation"
$S --systems pendulum,dc_motor,double_pendulum --models mlp --seeds 0-1 \
   --train-args "--formulation simulation"
# The same with a horizon of T = 20 (folder suffix -sim-T20), beside T = 50; which of the two is
# the system's best network is chosen on validation by the report. These systems' tables score
# 10-step forecasts; over T = 50 the pendulum's seed 0 never got its training loss (normalized
# MSE) below 0.23 at batch 256; T = 20 is 1.2-3.5x closer to the oracle on validation on all
# three (at the size rule's batch 64 since 2026-12-22).
$S --systems pendulum,dc_motor,double_pendulum --models mlp --seeds 0-1 \
   --train-args "--formulation simulation --horizon 20"
# Paper Tables 7-8: LSTM with dropout (0.1 input, 0.25 recurrent) or L2 (1e-3), with/without LJB.
$S --systems dc_motor --models lstm --regularizers dropout,l2
# The LSTM weight sweep on the other two systems, seeds 0-2.
$S --systems double_pendulum,dc_motor --models lstm --ljb-weights 1e-4,1e-3,1e-2,1e-1 --seeds 0-2
# The DC motor's interpolation RMSE never doubled up to 0.1: one decade more.
$S --systems dc_motor --models lstm --ljb-weights 1 --seeds 0-2
# Where the best predictor is not white: the LSTM with a random disturbance torque on the pendulum
# (std 0.3 N m per step, unknown to every model and to the oracle), and with the paper-literal
# inputs (the future torque unknown), seeds 0-4.
$S --systems pendulum --models lstm --seeds 0-4 --train-args "--process-noise 0.3"
$S --systems pendulum --models lstm --seeds 0-4 --train-args=--no-future-inputs
python -m report --out results
# The CSV path's defaults (simulation and one-step MLP, MSE and MSE+LJB, the peers) on the shipped
# DC-generator record as a log of your own, with the built-in split: results/example_log/, its
# tables and reports/dc_generator_log/REPORT.md.
python train.py --system csv --data whiten/data_gen/records/dc_generator.csv --inputs u --outputs y \
    --split 0.4,0.1,0.5 --name dc_generator_log --out results/example_log
