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


def test_a_run_resumed_on_another_machine_records_each(tmp_path, monkeypatch):
    """A run killed on one machine and resumed on another records both (`machines_before`,
    then `machine`), --compare names both and expects no exact match; resumed on the same
    machine it records one; a checkpoint that predates the record is 'not recorded'."""
    from tests.test_checkpoint import build, fit
    from whiten.checkpoint import STATE

    a = {"cpu": "Intel Xeon", "isa": ["avx", "avx2", "avx512f"], "tensorflow": "2.20.0",
         "keras": "3.12.0 (tensorflow)", "gpus": []}
    b = {**a, "cpu": "AMD EPYC", "isa": ["avx", "avx2"]}
    state = tmp_path / "run" / "backup" / STATE
    monkeypatch.setattr(machine, "machine", lambda: a)
    fit(build(), tmp_path / "run", 2)  # "killed" after 2 epochs on a
    assert json.loads(state.read_text())["machines"] == [a]
    monkeypatch.setattr(machine, "machine", lambda: b)
    ck, _, _ = fit(build(), tmp_path / "run", 4)  # resumed on b
    assert ck.resumed_from == 2 and ck.machines_before == [a]
    two = machine.recorded([ck.machines_before])
    assert two == {"machine": b, "machines_before": [a]} and machine.trained_on(two) == [a, b]
    ck, _, _ = fit(build(), tmp_path / "run", 6)  # resumed on b again
    assert ck.machines_before == [a, b] and machine.recorded([ck.machines_before]) == two
    assert json.loads(state.read_text())["machines"] == [a, b]  # b once for its epochs
    assert machine.recorded([[b], [a]]) == two  # a stage's machines after the first's
    assert machine.recorded([[b, a]]) == two  # a, then b, once each
    assert machine.entries([None, a, None, a]) == {"machine": a, "machines_before": [None]}
    old = json.loads(state.read_text())
    del old["machines"]  # a checkpoint written before machines were recorded
    state.write_text(json.dumps(old))
    ck, _, _ = fit(build(), tmp_path / "run", 7)
    assert machine.recorded([ck.machines_before]) == {"machine": b, "machines_before": [None]}

    mine, ref = tmp_path / "mine", tmp_path / "ref"
    shutil.copytree(REF / "runs", mine / "runs")
    shutil.copytree(REF / "runs", ref / "runs")
    _record(mine, b), _record(ref, b)
    one = json.loads((mine / RUN / "metrics.json").read_text())
    (mine / RUN / "metrics.json").write_text(json.dumps({**one, **two}))
    text = agreement.markdown(agreement.agreement(mine, ref), mine, ref)
    assert f"{mine}: {machine.describe(b)}; {machine.describe(a)}; {ref}" in text
    assert "Not known to be the same CPU" in text
