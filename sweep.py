"""`python sweep.py`: the command of `whiten.sweep` (`whiten-sweep` installed)."""

import sys

from whiten.sweep import main

if __name__ == "__main__":
    sys.exit(main())
