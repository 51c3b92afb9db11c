"""The machine a network's metrics.json records (`whiten.machine`), and what
`python -m report --compare` says of it."""

import json
import shutil
from pathlib import Path

from whiten import machine
from whiten.report import agreement

CPUINFO = """processor\t: 0
model name\t: AMD EPYC 9654 96-Core Processor
flags\t\t: fpu sse4_2 avx fma avx2 avx512f avx512_bf16 sha_ni
processor\t: 1
model name\t: AMD EPYC 9654 96-Core Processor
flags\t\t: fpu
"""


def test_cpuinfo_gives_the_model_and_the_instruction_sets_in_isa_order():
    name, isa = machine.cpu_info(CPUINFO)
    assert name == "AMD EPYC 9654 96-Core Processor"
    assert isa == ["sse4_2", "avx", "avx2", "fma", "avx512f", "avx512_bf16"]  # the first CPU's
    assert machine.cpu_info("model name : X\n") == ("X", None)  # flags unknown, not "none"
    m = {"cpu": name, "isa": isa, "tensorflow": "2.20.0", "keras": "3.12.0 (jax)",
         "gpus": ["NVIDIA H100 80GB HBM3"]}
    assert machine.describe(m) == (
        "AMD EPYC 9654 96-Core Processor (sse4_2, avx, avx2, fma, avx512f, avx512_bf16), "
        "TensorFlow 2.20.0, Keras 3.12.0 (jax), NVIDIA H100 80GB HBM3"
    )
    assert "instruction sets unknown" in machine.describe({**m, "isa": None})


REF = Path(__file__).resolve().parents[1] / "results" / "example_log"
RUN = "runs/dc_generator_log/mlp-sim/mse/seed0"


def _record(root: Path, m: dict):
    for path in (root / "runs").rglob("metrics.json"):
        path.write_text(json.dumps({**json.loads(path.read_text()), "machine": m}))


def test_compare_says_whether_the_networks_trained_on_the_same_machine(tmp_path):
    mine, ref = tmp_path / "mine", tmp_path / "ref"
    shutil.copytree(REF / "runs", mine / "runs")
    shutil.copytree(REF / "runs", ref / "runs")
    rows = agreement.agreement(mine, ref)
    unrecorded = agreement.markdown(rows, mine, ref)
    assert f"{mine}: not recorded; {ref}: not recorded" in unrecorded
    assert "Not known to be the same CPU" in unrecorded
    here = {"cpu": "AMD EPYC", "isa": ["avx", "avx2", "fma"], "tensorflow": "2.20.0",
            "keras": "3.12.0 (tensorflow)", "gpus": []}
    _record(mine, here), _record(ref, here)
    same = agreement.markdown(rows, mine, ref)
    described = "AMD EPYC (avx, avx2, fma), TensorFlow 2.20.0, Keras 3.12.0 (tensorflow), no GPU"
    assert f"{mine}: {described}; {ref}: {described}." in same
    assert "The same CPU, instruction sets and TensorFlow" in same
    one = json.loads((mine / RUN / "metrics.json").read_text())
    (mine / RUN / "metrics.json").write_text(json.dumps({**one, "machine": None}))
    partly = agreement.markdown(rows, mine, ref)  # one network of mine records none
    assert f"{mine}: {described}; not recorded; {ref}" in partly
    assert "Not known to be the same CPU" in partly
    _record(mine, {**here, "isa": [*here["isa"], "avx512f"]})
    assert "Not known to be the same CPU" in agreement.markdown(rows, mine, ref)
