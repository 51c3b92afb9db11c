"""The machine a network trained on, as its metrics.json records it (`machine`).

    machine() -> {"cpu": "AMD EPYC", "isa": ["avx", "avx2", "fma"], "tensorflow": "2.20.0",
                  "keras": "3.12.0 (tensorflow)", "gpus": []}

A network's numbers repeat to the last digit only where the CPU rounds as the one that made
them: TensorFlow's CPU kernels pick their code by the instruction sets the CPU has (AVX-512 or
not), and the rounding then differs from the first epoch on. `python -m report --compare` reads
this to say whether a reproduction's networks can be expected to match exactly. `isa` is None
where the CPU's flags cannot be read (no /proc/cpuinfo). `machine()` is first called once a
network has trained an epoch, after `pools.fix_threads` (it is cached). A run resumed on another
machine records the machines of its earlier epochs too (`machines_before`, from its checkpoint:
`recorded`, `trained_on`)."""

from __future__ import annotations

import functools
import platform
from pathlib import Path

# The instruction sets that change which CPU kernels TensorFlow (oneDNN, Eigen) runs.
ISA = ("sse4_2", "avx", "avx2", "fma", "avx512f", "avx512_vnni", "avx512_bf16", "amx_tile")


def cpu_info(text: str) -> tuple[str | None, list | None]:
    """(the first `model name`, the listed `ISA` among its `flags`) of /proc/cpuinfo's text."""
    name = flags = None
    for line in text.splitlines():
        key, _, value = line.partition(":")
        if key.strip() == "model name" and name is None:
            name = value.strip()
        elif key.strip() == "flags" and flags is None:
            flags = set(value.split())
    return name, None if flags is None else [f for f in ISA if f in flags]


@functools.cache
def machine() -> dict:
    """This machine's CPU model, its instruction sets among `ISA`, TensorFlow's and Keras'
    versions (and Keras' backend), and the GPUs TensorFlow runs on."""
    try:
        name, isa = cpu_info(Path("/proc/cpuinfo").read_text())
    except OSError:
        name, isa = None, None
    import keras
    import tensorflow as tf

    gpus = [tf.config.experimental.get_device_details(d).get("device_name", d.name)
            for d in tf.config.list_physical_devices("GPU")]  # fmt: skip
    return {"cpu": name or platform.processor() or platform.machine(), "isa": isa,
            "tensorflow": tf.__version__,
            "keras": f"{keras.__version__} ({keras.config.backend()})", "gpus": gpus}  # fmt: skip


def describe(m: dict) -> str:
    """One machine in words: 'AMD EPYC (avx, avx2, fma), TensorFlow 2.20.0, Keras 3.12.0
    (tensorflow), no GPU'."""
    isa = "instruction sets unknown" if m.get("isa") is None else ", ".join(m["isa"]) or "none"
    gpus = ", ".join(m.get("gpus") or []) or "no GPU"
    return (f"{m.get('cpu')} ({isa}), TensorFlow {m.get('tensorflow')}, Keras {m.get('keras')}, "
            f"{gpus}")  # fmt: skip


def entries(machines: list) -> dict:
    """metrics.json's entries for the machines that trained a network's epochs, in order (None:
    one that recorded none): the last is `machine`, each other one, once, `machines_before`."""
    last = [m for i, m in enumerate(machines) if m not in machines[i + 1 :]]
    return {"machine": last[-1], **({"machines_before": last[:-1]} if len(last) > 1 else {})}


def recorded(before) -> dict:
    """The entries (`entries`) of a network this process finished, after the machines of the
    epochs it resumed from (`before`: each checkpoint's `machines_before`)."""
    return entries([*(m for ms in before for m in ms), machine()])


def trained_on(metrics: dict) -> list:
    """Every machine a network's epochs trained on, as its metrics.json records them (None:
    not recorded; a run made before machines were recorded has only that)."""
    return [*metrics.get("machines_before", []), metrics.get("machine")]
