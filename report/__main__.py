"""`python -m report --out results`: the command of `whiten.report` (`whiten-report` installed)."""

import sys

from whiten.report.__main__ import main

if __name__ == "__main__":
    sys.exit(main())
