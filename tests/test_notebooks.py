"""Every notebook in notebooks/ executes top to bottom (on synthetic results) without raising."""

import os
from pathlib import Path

import pytest

from tests.test_report import fake_run

nbclient = pytest.importorskip("nbclient")
nbformat = pytest.importorskip("nbformat")
ROOT = Path(__file__).resolve().parents[1]
NOTEBOOKS = sorted((ROOT / "notebooks").glob("*.ipynb"))


@pytest.fixture(scope="module")
def results(tmp_path_factory):
    import report

    root = tmp_path_factory.mktemp("results")
    for w in (0.0, 1e-4, 1e-3, 1e-2):
        lv = "mse" if w == 0 else f"mse+ljb-w{w:g}"
        for seed in (0, 1):
            fake_run(root, "pendulum", "lstm", lv, seed, 0.1 + w, 2.0 - 100 * w)
    assert report.default_ljb_variant("pendulum") in {f"mse+ljb-w{w:g}" for w in (1e-4, 1e-3, 1e-2)}
    return root


@pytest.mark.parametrize("path", NOTEBOOKS, ids=[p.name for p in NOTEBOOKS])
def test_notebook_executes(path, results, monkeypatch):
    monkeypatch.setenv("WHITEN_RESULTS", str(results))
    nb = nbformat.read(path, as_version=4)
    assert all(not c.get("outputs") for c in nb.cells if c.cell_type == "code"), "strip outputs"
    client = nbclient.NotebookClient(
        nb, timeout=120, kernel_name="python3", resources={"metadata": {"path": str(path.parent)}}
    )
    client.execute(env=dict(os.environ))
    images = [
        o
        for c in nb.cells
        if c.cell_type == "code"
        for o in c.outputs
        if "image/png" in o.get("data", {})
    ]
    assert images, "the notebook drew no figure"
