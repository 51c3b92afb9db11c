"""Run keys for the tests' hand-made metrics.json files, from the folder names they use.

The project never reads a key back from a name (`run_folders.RunKey` is stored data); the tests
write fake runs by their folder names, so this test-only reader turns those into keys, and checks
that the key gives the very names back.
"""

from whiten.recipe import IMAGE_SYSTEMS
from whiten.run_folders import RunKey

FLOAT_OPTIONS = {"do": "dropout", "rd": "recurrent_dropout", "l2": "l2", "pn": "process_noise",
                 "noise": "noise"}  # fmt: skip
INT_OPTIONS = {"lb": "lb", "lf": "lf", "nx": "nx", "T": "horizon", "wd": "width"}


def run_key(system: str, model_variant: str, loss_variant: str = "mse", seed: int = 0) -> dict:
    """The `key` entry of a fake run's metrics.json."""
    model, *options = _tokens(model_variant)
    fields = {"system": system, "model": model, "seed": seed, "image": system in IMAGE_SYSTEMS}
    for o in options:
        if o in ("onestep", "sim"):
            fields["formulation"] = "onestep" if o == "onestep" else "simulation"
        elif o == "pastinputs":
            fields["future_inputs"] = False
        elif o in ("delta", "rollout"):
            fields[o] = True
        elif o == "arxlin":
            fields["arx_linear"] = True
        else:
            tag = next(t for t in (*FLOAT_OPTIONS, *INT_OPTIONS) if o.startswith(t))
            kind = FLOAT_OPTIONS if tag in FLOAT_OPTIONS else INT_OPTIONS
            fields[kind[tag]] = (float if kind is FLOAT_OPTIONS else int)(o[len(tag) :])
    if loss_variant in ("mse", "none"):
        fields["loss"] = loss_variant
    else:
        loss, rest = loss_variant.split("-w")
        weight, *loss_options = _tokens("w" + rest)
        fields.update(loss=loss, weight=float(weight[1:]))
        for o in loss_options:
            if o[0] in "LK" and o[1:].isdigit():
                fields["lags" if o[0] == "L" else "spatial_lag"] = int(o[1:])
            else:
                fields["estimator"] = o
    key = RunKey(**fields)
    assert (key.model_variant, key.loss_variant) == (model_variant, loss_variant), key
    return key.to_json()


def _tokens(name: str) -> list:
    """'lstm-l21e-05-rd0.25' -> ['lstm', 'l21e-05', 'rd0.25'] (a '-' before a digit is an
    exponent's)."""
    out = []
    for part in name.split("-"):
        if out and part[:1].isdigit():
            out[-1] += "-" + part
        else:
            out.append(part)
    return out
