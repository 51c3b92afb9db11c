"""Every notebook in notebooks/ executes top to bottom (on synthetic results, the Python API's on
the shipped record with the smoke profile) without raising."""

import json
import os
from pathlib import Path

import numpy as np
import pytest

from tests.fakes import run_key
from tests.test_report import fake_run

nbclient = pytest.importorskip("nbclient")
nbformat = pytest.importorskip("nbformat")
ROOT = Path(__file__).resolve().parents[1]
NOTEBOOKS = sorted((ROOT / "notebooks").glob("*.ipynb"))


def fake_image_run(root, variant, loss_variant, rng):
    folder = root / "runs" / "cifar10" / variant / loss_variant / "seed0"
    folder.mkdir(parents=True)
    split = {
        "n_images": 8,
        "mse": 0.01,
        "mse_255": 650.25,
        "ljb_q2d": 50.0,
        "ljb_q2d_window": 40.0,
        "psnr": 20.0,
        "ssim": 0.5,
        "data_source": "synthetic",
    }
    m = {
        "key": run_key("cifar10", variant, loss_variant),
        "status": "ok",
        "system": "cifar10",
        "model": "autoencoder",
        "seed": 0,
        "loss": "mse" if loss_variant == "mse" else "mse+ljb",
        "model_variant": variant,
        "loss_variant": loss_variant,
        "outputs": ["rgb"],
        "splits": {"val": split, "test": split},
    }
    (folder / "metrics.json").write_text(json.dumps(m))
    imgs = rng.uniform(size=(3, 8, 32, 32, 3)).astype("float32")
    np.savez(folder / "samples.npz", clean=imgs[0], input=imgs[1], reconstruction=imgs[2])


@pytest.fixture(scope="module")
def results(tmp_path_factory):
    from whiten.report.runs import default_ljb_variant

    root = tmp_path_factory.mktemp("results")
    for w in (0.0, 1e-4, 1e-3, 1e-2):
        lv = "mse" if w == 0 else f"mse+ljb-w{w:g}"
        for seed in (0, 1):
            fake_run(root, "pendulum", "lstm", lv, seed, 0.1 + w, 2.0 - 100 * w)
    assert default_ljb_variant("pendulum") in {f"mse+ljb-w{w:g}" for w in (1e-4, 1e-3, 1e-2)}
    rng = np.random.default_rng(0)
    for variant in ("autoencoder", "autoencoder-noise0.1"):
        for lv in ("mse", "mse+ljb-w1e-05"):
            fake_image_run(root, variant, lv, rng)
    return root


@pytest.fixture(scope="module")
def data_root(tmp_path_factory):
    from whiten.data_gen import generate_dataset

    root = tmp_path_factory.mktemp("data")
    sizes = {"train": 300, "val": 200, "test_interp": 200, "test_extrap": 200}
    generate_dataset("pendulum", root / "pendulum", 0, sizes)
    return root


@pytest.mark.parametrize("path", NOTEBOOKS, ids=[p.name for p in NOTEBOOKS])
def test_notebook_executes(path, results, data_root, monkeypatch):
    monkeypatch.setenv("WHITEN_RESULTS", str(results))
    monkeypatch.setenv("WHITEN_DATA", str(data_root))
    monkeypatch.setenv("WHITEN_PROFILE", "smoke")  # python_api: seconds per model
    nb = nbformat.read(path, as_version=4)
    assert all(not c.get("outputs") for c in nb.cells if c.cell_type == "code"), "strip outputs"
    # The timeout guards against a hung kernel only (a cell of python_api trains three models:
    # about a minute alone, several on a busy CI machine); speed is not asserted in tests.
    client = nbclient.NotebookClient(
        nb, timeout=900, kernel_name="python3", resources={"metadata": {"path": str(path.parent)}}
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
