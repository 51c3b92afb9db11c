"""`python train.py`: the command of `whiten.train` (`whiten-train` installed)."""

import sys

from whiten.train import main

if __name__ == "__main__":
    sys.exit(main())
