"""whiten: system identification with the Ljung-Box whitening loss, as a package.

    from whiten import Identifier
    m = Identifier(formulation="simulation").fit(df, inputs=["u"], outputs=["y"])

The Python API is `whiten.api`; the command lines are `whiten.train`, `whiten.predict`,
`whiten.sweep` and `whiten.report` (`python train.py`, `python predict.py`, `python sweep.py` and
`python -m report` in the repository, `whiten-train`, `whiten-predict`, `whiten-sweep` and
`whiten-report` once installed). Importing the package loads nothing heavy: `Identifier` and its
companions import TensorFlow on first use.
"""

__version__ = "0.1.0"
__all__ = ["Identifier", "InputError", "Residuals"]


def __getattr__(name):
    if name in __all__:
        from whiten import api

        return getattr(api, name)
    raise AttributeError(f"module 'whiten' has no attribute {name!r}")
