#!/usr/bin/env bash
# The paper-profile runs behind results/paper/ (up to 1000 epochs, plateau 10, early stopping 30,
# every training window), made on 2 CPU cores for want of a GPU: the pendulum only, Dense, RNN and
# LSTM, one seed. They answer one question: does training as long as the paper change the verdicts
# that the quick profile gives? The full paper profile is `--profile paper` on every system with
# seeds 0-9 (README, "Sweeps").
set -euo pipefail
cd "$(dirname "$0")"
python sweep.py --profile paper --workers "${WORKERS:-2}" --no-report --out results/paper \
    --systems pendulum --models dense,rnn,lstm --seeds 0
python -m report --out results/paper
