"""The LJB loss, kept at the top of the repository: its code is `whiten.losses`."""

from whiten.losses import *  # noqa: F403
from whiten.losses import __all__  # noqa: F401
