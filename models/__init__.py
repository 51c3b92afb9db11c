"""The model builders, kept at the top of the repository: the code is `whiten.models`."""

from whiten.models import *  # noqa: F403
from whiten.models import __all__  # noqa: F401
