"""The offline CIFAR-10 loader: official pickle layout, checksum refusal, image folders, errors."""

import io
import pickle
import tarfile

import numpy as np
import pytest
from PIL import Image

from whiten.data_gen import cifar10


def fake_batches(folder, n=4, seed=0):
    """A tiny dataset in the official layout (row-major planes: 1024 R, 1024 G, 1024 B)."""
    rng = np.random.default_rng(seed)
    out = folder / "cifar-10-batches-py"
    out.mkdir(parents=True)
    images = {}
    for name in cifar10.BATCH_MD5:
        data = rng.integers(0, 256, (n, 3072), dtype=np.uint8)
        labels = rng.integers(0, 10, n).tolist()
        (out / name).write_bytes(pickle.dumps({b"data": data, b"labels": labels}))
        images[name] = (data, labels)
    return images


def test_pickles_are_refused_unless_they_match_the_official_checksums(tmp_path):
    images = fake_batches(tmp_path)
    with pytest.raises(cifar10.CifarError, match="checksum") as info:
        cifar10.load(tmp_path)
    assert "\n" not in str(info.value) and "--allow-unverified-pickle" in str(info.value)
    data = cifar10.load(tmp_path, allow_unverified=True)
    assert data["x_train"].shape == (20, 32, 32, 3) and data["x_test"].shape == (4, 32, 32, 3)
    raw, labels = images["test_batch"]
    # Pixel (row 0, col 1) of image 0: R at index 1, G at 1024 + 1, B at 2048 + 1.
    np.testing.assert_array_equal(data["x_test"][0, 0, 1], raw[0, [1, 1025, 2049]])
    np.testing.assert_array_equal(data["y_test"], labels)
    assert "pickles" in data["source"] and str(tmp_path) not in data["source"]  # no machine path


def test_tampered_batch_is_refused(tmp_path, monkeypatch):
    fake_batches(tmp_path)
    sums = {
        n: cifar10._md5((tmp_path / "cifar-10-batches-py" / n).read_bytes())
        for n in cifar10.BATCH_MD5
    }
    monkeypatch.setattr(cifar10, "BATCH_MD5", sums)  # now these files are "official"
    assert cifar10.load(tmp_path)["x_train"].shape[0] == 20
    path = tmp_path / "cifar-10-batches-py" / "data_batch_3"
    path.write_bytes(path.read_bytes()[:-1] + b"\x00")
    with pytest.raises(cifar10.CifarError, match="data_batch_3"):
        cifar10.load(tmp_path)


def write_images(root, fmt="PNG"):
    rng = np.random.default_rng(1)
    arrays = {}
    for split, n in (("train", 3), ("test", 2)):
        for cls in ("cat", "airplane"):
            (root / split / cls).mkdir(parents=True)
            for i in range(n):
                a = rng.integers(0, 256, (32, 32, 3), dtype=np.uint8)
                Image.fromarray(a).save(root / split / cls / f"{i:04d}.png", format=fmt)
                arrays[(split, cls, i)] = a
    return arrays


def test_image_folder_and_its_archive_give_the_same_arrays(tmp_path):
    arrays = write_images(tmp_path / "tree")
    data = cifar10.load(tmp_path / "tree")
    assert data["x_train"].shape == (6, 32, 32, 3)
    # CIFAR-10's class order: airplane = 0 comes before cat = 3.
    np.testing.assert_array_equal(data["y_train"], [0, 0, 0, 3, 3, 3])
    np.testing.assert_array_equal(data["x_test"][2], arrays[("test", "cat", 0)])  # PNG: lossless
    archive = tmp_path / "packed"
    archive.mkdir()
    with tarfile.open(archive / "images.tar.gz", "w:gz") as tar:
        tar.add(tmp_path / "tree" / "train", arcname="cifar/train")
        tar.add(tmp_path / "tree" / "test", arcname="cifar/test")
    packed = cifar10.load(archive)
    for key in ("x_train", "y_train", "x_test", "y_test"):
        np.testing.assert_array_equal(packed[key], data[key])
    assert packed["source"] == "image-folder archive images.tar.gz (re-encoded images)"


def test_missing_data_says_where_to_put_it(tmp_path, monkeypatch):
    monkeypatch.delenv(cifar10.ENV_VAR, raising=False)
    monkeypatch.setenv("KERAS_HOME", str(tmp_path / "keras"))
    monkeypatch.setattr(cifar10, "download", lambda: None)  # no network
    with pytest.raises(cifar10.CifarError) as info:
        cifar10.load()
    msg = str(info.value)
    assert "cifar-10-batches-py" in msg and "WHITEN_CIFAR10_DIR" in msg and "\n" not in msg
    assert "not downloadable" in msg
    monkeypatch.setenv(cifar10.ENV_VAR, str(tmp_path / "env"))
    write_images(tmp_path / "env")
    assert cifar10.load()["x_test"].shape == (4, 32, 32, 3)


def test_keras_download_is_the_last_resort(tmp_path, monkeypatch):
    monkeypatch.delenv(cifar10.ENV_VAR, raising=False)
    monkeypatch.setenv("KERAS_HOME", str(tmp_path / "keras"))
    fake = {"x_train": np.zeros((2, 32, 32, 3), np.uint8), "source": "keras"}
    monkeypatch.setattr(cifar10, "download", lambda: fake)
    assert cifar10.load() is fake  # nothing local: keras.datasets
    with pytest.raises(cifar10.CifarError):  # a folder the user named is never replaced by it
        cifar10.load(tmp_path / "named")
    write_images(tmp_path / "keras" / "datasets")
    assert cifar10.load()["x_test"].shape == (4, 32, 32, 3)  # a local copy comes first


def test_unverified_archive_is_refused(tmp_path):
    buf = io.BytesIO()
    with tarfile.open(fileobj=buf, mode="w:gz") as tar:
        info = tarfile.TarInfo("cifar-10-batches-py/readme")
        info.size = 2
        tar.addfile(info, io.BytesIO(b"hi"))
    (tmp_path / "cifar-10-python.tar.gz").write_bytes(buf.getvalue())
    with pytest.raises(cifar10.CifarError, match="official archive"):
        cifar10.load(tmp_path)
