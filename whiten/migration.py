"""Stored runs of every format, read by one function.

A run folder's config.json (a network's or a reference's) and a saved Identifier's config
carry `format`, the version of what they store; `migrate` turns a stored config of any version
into today's, so that every reader (predict.py, the Python API, the run keys' backfill) rebuilds
an older run as it was trained, with no compatibility code of its own.

Versions:
- 1 (no `format` field): the runs made before `--arx-linear` existed, which leave it out; it was
  off. Every committed run under results/ made before the package is of this version.
- 2: `format` is stored, and every option of the command (the flat `command.Config`, with what
  its defaults resolved to for the run).
- 3: the run itself (`run`: `runspec.RunSpec.to_json`), which holds only what acts on it.
- 4: the run's budget states its plateau halving (`Budget.lr_monitor`, `lr_threshold`,
  `lr_relative`, `lr_floor`), which version 3 left to the code: Keras' own on the validation
  loss, or, for a simulation model kept on its free run, on its training loss with a 1%
  relative threshold and a floor of 1/16 of the rate (`PLATEAU_V3`; the committed runs of
  version 3 were all trained so, and the kept-on-the-free-run runs of the night before that
  rule, none committed, read back as if they were).

`run_of(stored)` is the run of a stored config of any version: `RunSpec.from_json` of its
`run`; an older config's run is made from its options as `plan.expand` makes it, with the
budget it stored (resolved: its learning rate and batch, its epochs and patiences or else
its profile's), and a reference's from its command (its words).
"""

from __future__ import annotations

import shlex

from whiten.data_gen.io import DataError

FORMAT = 4
# What a version-1 config meant by leaving an option out (the options it predates).
FILLED = {1: {"arx_linear": False}}
# A version-3 run's plateau halving, by what kept its weights (its budget's `select`).
PLATEAU_V3 = {
    "loss": {"lr_monitor": "val_loss", "lr_threshold": 1e-4, "lr_relative": False, "lr_floor": 0.0},
    "free_run": {"lr_monitor": "loss", "lr_threshold": 0.01, "lr_relative": True,
                 "lr_floor": 1 / 16},
}  # fmt: skip


def migrate(config: dict) -> dict:
    """A stored run config of any version as version `FORMAT` stores it (a new dict)."""
    version = config.get("format", 1)
    if not isinstance(version, int) or version > FORMAT:
        raise DataError(
            f"a run stored in format {version!r}; this whiten reads formats 1-{FORMAT}: update it"
        )
    out = dict(config)
    for v in range(version, FORMAT):
        for k, value in FILLED.get(v, {}).items():
            out.setdefault(k, value)
    if version < 3:
        out["run"] = _run_v2(out).to_json()
    elif version == 3 and out["run"].get("budget") is not None:
        budget = out["run"]["budget"]
        filled = {**PLATEAU_V3[budget.get("select", "loss")], **budget}
        out["run"] = {**out["run"], "budget": filled}
    out["format"] = FORMAT
    return out


def run_of(config: dict):
    """The `runspec.RunSpec` of a stored run config of any version."""
    from whiten.runspec import RunSpec

    return RunSpec.from_json(migrate(config)["run"])


def _run_v2(stored: dict):
    """The run of a version-1 or -2 config (its flat options)."""
    import dataclasses

    from whiten import plan
    from whiten.command import Config, parse_args
    from whiten.runspec import Budget, Reference, RunSpec

    if stored.get("reference"):  # its command, as train.py fitted it beside its networks
        argv = stored.get("argv") or shlex.split(stored["command"])[2:]  # "python train.py ..."
        base = plan.reference_base(parse_args(list(argv), check=False))
        return dataclasses.replace(base, model=Reference(stored["model"]))
    names = {f.name for f in dataclasses.fields(Config)} - {"argv"}
    given = {k: v for k, v in stored.items() if k in names}  # loss: the run's own
    cfg = Config(**{**given, "seeds": str(stored["seed"]), "baseline": False})
    settings = stored.get("profile_settings") or {}
    budget = Budget(
        lr=stored["learning_rate"],
        batch_size=stored["batch_size"],
        epochs=stored.get("epochs") or settings["epochs"],
        es_patience=stored.get("es_patience") or settings["es_patience"],
        lr_patience=stored.get("lr_patience") or settings["lr_patience"],
        jit_compile=stored.get("jit_compile", False),
    )
    loss, model = plan.loss_of(cfg, stored["loss"]), plan.model_of(cfg, stored["model"])
    return RunSpec(data=plan.data_of(cfg), window=plan.window_of(cfg), loss=loss, model=model,
                   budget=budget, profile=cfg.profile, seed=stored["seed"])  # fmt: skip
