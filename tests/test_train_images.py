"""The CIFAR-10 autoencoder via train.py: smoke runs on a fake dataset in the official layout."""

import json

import numpy as np
import pytest

from tests.test_cifar10 import fake_batches
from whiten import train


@pytest.fixture(scope="module")
def cifar_dir(tmp_path_factory):
    root = tmp_path_factory.mktemp("cifar")
    fake_batches(root, n=20)
    return root


def args(cifar_dir, out, *extra):
    return [
        "--system",
        "cifar10",
        "--profile",
        "smoke",
        "--cifar-dir",
        str(cifar_dir),
        "--allow-unverified-pickle",
        "--out",
        str(out),
        "--quiet",
        *extra,
    ]


def test_smoke_runs_with_both_losses_write_metrics_and_samples(cifar_dir, tmp_path):
    """Denoising (noise 0.1); without noise: tests/test_sweep.py's cifar10 run."""
    assert train.main(args(cifar_dir, tmp_path, "--loss", "mse+ljb", "--noise", "0.1")) == 0
    runs = sorted((tmp_path / "runs" / "cifar10" / "autoencoder-noise0.1").glob("*/seed0"))
    assert [r.parent.name for r in runs] == ["mse", "mse+ljb-w1e-05"]
    for run in runs:
        m = json.loads((run / "metrics.json").read_text())
        assert m["status"] == "ok" and set(m["splits"]) == {"val", "test"}
        t = m["splits"]["test"]
        assert t["n_images"] == 20 and 0 < t["mse"] < 1 and np.isfinite(t["ljb_q2d"])
        assert t["mse_255"] == pytest.approx(t["mse"] * 255**2)
        assert 0 < t["psnr"] < 60 and -1 <= t["ssim"] <= 1
        samples = np.load(run / "samples.npz")
        assert samples["reconstruction"].shape == (8, 32, 32, 3)
        assert not np.array_equal(samples["input"], samples["clean"])
    table = (tmp_path / "tables" / "cifar10_test.md").read_text()
    assert "Paper, Table 6" in table and "| AutoEncoder+LJB (mse+ljb-w1e-05) | " in table
    assert (tmp_path / "figures" / "cifar10_reconstructions.png").is_file()


def test_unverified_pickles_are_refused_with_exit_2(cifar_dir, tmp_path, capsys):
    argv = [a for a in args(cifar_dir, tmp_path) if a != "--allow-unverified-pickle"]
    assert train.main(argv) == 2
    err = capsys.readouterr().err
    assert "checksum" in err and len(err.strip().splitlines()) == 1
    assert not (tmp_path / "runs").exists()


def test_image_flags_are_validated(cifar_dir, tmp_path, capsys):
    assert train.main(args(cifar_dir, tmp_path, "--model", "lstm")) == 2
    assert train.main(args(cifar_dir, tmp_path, "--noise", "-1")) == 2
    assert "--noise" in capsys.readouterr().err
