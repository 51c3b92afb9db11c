"""CIFAR-10 from a local copy, in either layout users have; a download only as the last resort.

Where it looks, in order: the `path` argument (`--cifar-dir`), `$WHITEN_CIFAR10_DIR`, then Keras'
cache `$KERAS_HOME/datasets` (default `~/.keras/datasets`). Without a `path`, when none of these
holds CIFAR-10, it asks `keras.datasets.cifar10.load_data()`, which downloads the official archive
where the network allows it; where it does not, one line says where to put the data. In a folder
it accepts:

- the official pickles: `cifar-10-batches-py/{data_batch_1..5,test_batch}` or the archive
  `cifar-10-python.tar.gz`. Pickle runs code when loaded, so every file is checked against the
  official MD5 first and an unknown file is refused unless `allow_unverified=True`
  (`--allow-unverified-pickle`);
- an image folder: `train/<class>/*.png|jpg`, `test/<class>/*` (or a `.tar.gz` holding them), as in
  a JPEG re-encoding of CIFAR-10. Results measured on re-encoded images must say so (`source` in
  the returned dict does).

Images come back as uint8 `(N, 32, 32, 3)`, labels as int64 in CIFAR-10's class order.
"""

from __future__ import annotations

import hashlib
import io
import os
import pickle
import tarfile
from pathlib import Path

import numpy as np

from whiten.data_gen.io import DataError

ENV_VAR = "WHITEN_CIFAR10_DIR"
CLASSES = ("airplane", "automobile", "bird", "cat", "deer", "dog", "frog", "horse", "ship", "truck")
# The official files (as published with the dataset; torchvision checks the same sums).
BATCH_MD5 = {
    "data_batch_1": "c99cafc152244af753f735de768cd75f",
    "data_batch_2": "d4bba439e000b95fd0a9bffe97cbabec",
    "data_batch_3": "54ebc095f3ab1f0389bbae665268c751",
    "data_batch_4": "634d18415352ddfa80567beed471001a",
    "data_batch_5": "482c414d41f54cd18b22e5b47cb7c3cb",
    "test_batch": "40351d587109b95175f43aff81a1287e",
}
ARCHIVE_MD5 = "c58f30108f718f92721af3b95e74349a"
IMAGE_SUFFIXES = (".png", ".jpg", ".jpeg")


class CifarError(DataError):
    """CIFAR-10 is missing, refused or malformed (one line)."""


def candidates(path=None) -> list[Path]:
    if path:
        return [Path(path)]
    keras_home = Path(os.environ.get("KERAS_HOME", Path.home() / ".keras"))
    out = [Path(os.environ[ENV_VAR])] if os.environ.get(ENV_VAR) else []
    return out + [keras_home / "datasets"]


def _md5(data: bytes) -> str:
    return hashlib.md5(data).hexdigest()  # noqa: S324 (a checksum, not security)


def _unpickle(name: str, data: bytes, allow_unverified: bool, where: str):
    if _md5(data) != BATCH_MD5[name] and not allow_unverified:
        raise CifarError(
            f"{where}: {name} does not match the official CIFAR-10 checksum; refusing to unpickle "
            "it (pickle can run code). Pass --allow-unverified-pickle if you trust this file"
        )
    batch = pickle.loads(data, encoding="bytes")  # noqa: S301 (checked above)
    x = np.asarray(batch[b"data"], dtype=np.uint8).reshape(-1, 3, 32, 32).transpose(0, 2, 3, 1)
    return x, np.asarray(batch[b"labels"], dtype=np.int64)


def _from_batches(read, where, allow_unverified):
    parts = {name: _unpickle(name, read(name), allow_unverified, where) for name in BATCH_MD5}
    train = [parts[f"data_batch_{i}"] for i in range(1, 6)]
    return {
        "x_train": np.concatenate([p[0] for p in train]),
        "y_train": np.concatenate([p[1] for p in train]),
        "x_test": parts["test_batch"][0],
        "y_test": parts["test_batch"][1],
    }


def _decode(data: bytes) -> np.ndarray:
    from PIL import Image

    with Image.open(io.BytesIO(data)) as im:
        return np.asarray(im.convert("RGB"), dtype=np.uint8)


def _from_images(entries, where):
    """entries: iterable of (split, class_name, sort_key, bytes)."""
    splits = {"train": [], "test": []}
    for split, cls, key, data in entries:
        if split in splits:
            splits[split].append((cls, key, data))
    if not splits["train"] or not splits["test"]:
        raise CifarError(f"{where}: needs both train/<class>/ and test/<class>/ image folders")
    names = sorted({c for s in splits.values() for c, _, _ in s})
    order = list(CLASSES) if set(names) <= set(CLASSES) else names
    out = {}
    for split, items in splits.items():
        items.sort(key=lambda t: (order.index(t[0]), t[1]))
        x = np.stack([_decode(d) for _, _, d in items])
        if x.shape[1:] != (32, 32, 3):
            raise CifarError(f"{where}: {split} images are {x.shape[1:]}, expected 32x32 RGB")
        out[f"x_{split}"] = x
        out[f"y_{split}"] = np.array([order.index(c) for c, _, _ in items], dtype=np.int64)
    return out


def _image_entries_dir(root: Path):
    for split in ("train", "test"):
        for f in sorted((root / split).glob("*/*")):
            if f.suffix.lower() in IMAGE_SUFFIXES:
                yield split, f.parent.name, f.name, f.read_bytes()


def _image_entries_tar(tar: tarfile.TarFile):
    for member in tar:
        parts = Path(member.name).parts
        if (
            member.isfile()
            and len(parts) >= 3
            and Path(member.name).suffix.lower() in IMAGE_SUFFIXES
        ):
            split, cls = parts[-3], parts[-2]
            yield split, cls, parts[-1], tar.extractfile(member).read()


def load(path=None, allow_unverified: bool = False) -> dict:
    """Find and read CIFAR-10 (see the module docstring). Adds `source`, a one-line description."""
    searched = []
    for folder in candidates(path):
        searched.append(str(folder))
        batches = folder / "cifar-10-batches-py"
        if (batches / "test_batch").is_file():
            data = _from_batches(
                lambda n, b=batches: (b / n).read_bytes(), batches, allow_unverified
            )
            return {**data, "source": "official CIFAR-10 pickles (cifar-10-batches-py)"}
        archive = folder / "cifar-10-python.tar.gz"
        if archive.is_file():
            raw = archive.read_bytes()
            if _md5(raw) != ARCHIVE_MD5 and not allow_unverified:
                raise CifarError(
                    f"{archive}: not the official archive (checksum); refusing to unpickle its "
                    "contents. Pass --allow-unverified-pickle if you trust it"
                )
            with tarfile.open(fileobj=io.BytesIO(raw)) as tar:
                members = {Path(m.name).name: m for m in tar if m.isfile()}
                read = lambda n, t=tar, m=members: t.extractfile(m[n]).read()  # noqa: E731
                data = _from_batches(read, archive, True)
            return {**data, "source": f"official CIFAR-10 archive {archive.name}"}
        if (folder / "train").is_dir() and (folder / "test").is_dir():
            data = _from_images(_image_entries_dir(folder), folder)
            source = "image folder of class folders (re-encoded images, not the pickles)"
            return {**data, "source": source}
        for tgz in sorted(folder.glob("*.tar.gz")) if folder.is_dir() else []:
            if tgz.name == "cifar-10-python.tar.gz":
                continue
            with tarfile.open(tgz) as tar:
                data = _from_images(_image_entries_tar(tar), tgz)
            return {**data, "source": f"image-folder archive {tgz.name} (re-encoded images)"}
    if path is None:
        data = download()
        if data is not None:
            return data
    raise CifarError(
        f"CIFAR-10 not found in {', '.join(searched)}"
        + ("" if path else " and not downloadable (no network?)")
        + ": put cifar-10-batches-py/ (or "
        "cifar-10-python.tar.gz), or an image folder train/<class>/*.png and test/<class>/* (or a "
        f".tar.gz of it) there, or pass --cifar-dir / set ${ENV_VAR}"
    )


def download() -> dict | None:
    """The official CIFAR-10 through `keras.datasets.cifar10` (its cache, else a download), or None
    when that fails (no network, a partial file)."""
    try:
        from keras.datasets import cifar10 as keras_cifar10

        (x_train, y_train), (x_test, y_test) = keras_cifar10.load_data()
    except Exception:  # no network or a broken cache: the caller says where to put the data
        return None
    return {
        "x_train": x_train,
        "y_train": y_train.reshape(-1).astype(np.int64),
        "x_test": x_test,
        "y_test": y_test.reshape(-1).astype(np.int64),
        "source": "official CIFAR-10 via keras.datasets.cifar10",
    }
