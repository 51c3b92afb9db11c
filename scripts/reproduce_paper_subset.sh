#!/usr/bin/env bash
# The paper-profile runs behind results/paper/ (up to 1000 epochs, plateau 10, early stopping 30,
# every training window): the pendulum only, Dense, RNN and LSTM, one seed. They answer one
# question: does training as long as the paper change the verdicts that the quick profile gives?
# The full paper profile is `--profile paper` on every system with seeds 0-9 (docs/training.md, "Sweeps").
# The committed LSTM + LJB run was finished with `--epochs 240` (the command in its config.json):
# by then its learning rate had decayed to 3e-7 while its validation loss still fell by ~3e-8 per
# epoch, so EarlyStopping (min_delta 0) would not have stopped it for hundreds of epochs. The
# other five runs stopped by EarlyStopping (116-314 epochs).
set -euo pipefail
cd "$(dirname "$0")/.."
python sweep.py --profile paper --workers "${WORKERS:-2}" --no-report --out results/paper \
    --systems pendulum --models dense,rnn,lstm --seeds 0
python -m report --out results/paper
