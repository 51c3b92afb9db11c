"""`python -m data_gen`: the command of `whiten.data_gen`."""

import sys

from whiten.data_gen.__main__ import main

if __name__ == "__main__":
    sys.exit(main())
