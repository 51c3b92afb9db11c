"""The systems and their data, kept at the top of the repository: the code is `whiten.data_gen`
(`python -m data_gen --system pendulum` writes `data/pendulum/`)."""

from whiten.data_gen import *  # noqa: F403
from whiten.data_gen import __all__  # noqa: F401
