"""`python predict.py`: the command of `whiten.predict` (`whiten-predict` installed)."""

import sys

from whiten.predict import main

if __name__ == "__main__":
    sys.exit(main())
