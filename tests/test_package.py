"""The package installs: its wheel holds every module and data file the code reads, the pinned
requirements name every library it imports, and it imports from outside the repository."""

import ast
import os
import shutil
import subprocess
import sys
import tomllib
import zipfile
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PACKAGE = ROOT / "whiten"
PYPROJECT = tomllib.loads((ROOT / "pyproject.toml").read_text())
# Imported names that are not their distribution's name.
DISTRIBUTIONS = {"PIL": "pillow", "yaml": "pyyaml"}


def pinned() -> set[str]:
    names = set()
    for line in (ROOT / "requirements.txt").read_text().splitlines():
        line = line.split("#")[0].strip()
        if line:
            names.add(line.split("==")[0].lower())
    return names


def imported_libraries() -> set[str]:
    """Top-level names imported anywhere in the package (function-level imports included)."""
    names = set()
    for path in PACKAGE.rglob("*.py"):
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.Import):
                names |= {a.name.split(".")[0] for a in node.names}
            elif isinstance(node, ast.ImportFrom) and not node.level:
                names.add(node.module.split(".")[0])
    return names - set(sys.stdlib_module_names) - {"whiten"}


def test_the_requirements_name_every_library_the_package_imports():
    libraries = imported_libraries()
    assert {"keras", "numpy", "sysidentpy", "statsmodels", "ray"} <= libraries  # the scan works
    missing = {DISTRIBUTIONS.get(n, n).lower() for n in libraries} - pinned()
    assert not missing, f"imported but not in requirements.txt: {sorted(missing)}"
    dynamic = PYPROJECT["tool"]["setuptools"]["dynamic"]
    assert dynamic["dependencies"]["file"] == ["requirements.txt"]


def test_every_folder_of_the_package_is_a_package_and_its_data_files_are_declared():
    found = PYPROJECT["tool"]["setuptools"]["packages"]["find"]["include"]
    assert found == ["whiten", "whiten.*"]
    data = PYPROJECT["tool"]["setuptools"]["package-data"]
    for path in sorted(PACKAGE.rglob("*")):
        if "__pycache__" in path.parts or path.suffix == ".pyc":
            continue
        if path.is_dir() and any(path.glob("*.py")):
            assert (path / "__init__.py").is_file(), f"{path} lacks __init__.py"
        elif path.is_file() and path.suffix != ".py":
            owner = ".".join(path.parent.relative_to(ROOT).parts)
            while owner not in data:  # a data file of a sub-folder is declared by its package
                owner = owner.rpartition(".")[0]
                assert owner, f"{path.relative_to(ROOT)} is not in [tool.setuptools.package-data]"
            rel = path.relative_to(ROOT / owner.replace(".", "/"))
            assert any(rel.match(p) for p in data[owner]), f"{rel} not declared for {owner}"


def _wheel(tmp: Path) -> Path:
    """Build the wheel from a copy of what the build reads (the repository stays untouched)."""
    src = tmp / "src"
    shutil.copytree(PACKAGE, src / "whiten", ignore=shutil.ignore_patterns("__pycache__"))
    for name in ("pyproject.toml", "README.md", "requirements.txt"):
        shutil.copy(ROOT / name, src / name)
    cmd = [sys.executable, "-m", "pip", "wheel", "-q", "--no-deps", "--no-build-isolation",
           str(src), "-w", str(tmp / "dist")]  # fmt: skip
    subprocess.run(cmd, check=True, capture_output=True, cwd=tmp)
    (wheel,) = (tmp / "dist").glob("whiten-*.whl")
    return wheel


IMPORT_ALL = """
import importlib, pkgutil, sys, whiten
assert not any(p and "{root}" == p for p in sys.path), sys.path
assert whiten.__file__.startswith({site!r}), whiten.__file__
for m in pkgutil.walk_packages(whiten.__path__, "whiten."):
    importlib.import_module(m.name)
from whiten import Identifier, InputError
from whiten.data_gen import dc_generator
from whiten.report import tables
assert dc_generator.RECORD.is_file() and tables.PAPER_CSV.is_file()
print("ok")
"""


def test_the_wheel_imports_from_outside_the_repository(tmp_path):
    wheel = _wheel(tmp_path)
    site = tmp_path / "site"
    zipfile.ZipFile(wheel).extractall(site)  # a pure-Python wheel installs by unpacking
    entry = (next(site.glob("*.dist-info")) / "entry_points.txt").read_text()
    for script in ("whiten-train", "whiten-predict", "whiten-sweep", "whiten-report"):
        assert f"{script} = whiten." in entry
    env = {**os.environ, "PYTHONPATH": str(site), "TF_CPP_MIN_LOG_LEVEL": "3"}
    code = IMPORT_ALL.format(root=ROOT, site=str(site))
    away = tmp_path / "elsewhere"
    away.mkdir()
    done = subprocess.run([sys.executable, "-c", code], cwd=away, env=env, capture_output=True,
                          text=True)  # fmt: skip
    assert done.returncode == 0 and done.stdout.strip() == "ok", done.stderr[-2000:]


@pytest.mark.slow
def test_pip_install_of_a_clone_in_a_fresh_environment(tmp_path):
    """`pip install .` in a new virtual environment (downloads the pinned requirements)."""
    clone = tmp_path / "clone"
    subprocess.run(["git", "clone", "-q", str(ROOT), str(clone)], check=True)
    venv = tmp_path / "venv"
    subprocess.run([sys.executable, "-m", "venv", str(venv)], check=True)
    pip = [str(venv / "bin/python"), "-m", "pip", "install", "-q"]
    subprocess.run([*pip, str(clone)], check=True, capture_output=True)
    away = tmp_path / "elsewhere"
    away.mkdir()
    code = "from whiten import Identifier; import whiten.train; print(Identifier.__module__)"
    done = subprocess.run([str(venv / "bin/python"), "-c", code], cwd=away, capture_output=True,
                          text=True)  # fmt: skip
    assert done.stdout.strip() == "whiten.api", done.stderr[-2000:]
    helped = subprocess.run([str(venv / "bin/whiten-train"), "--help"], capture_output=True,
                            text=True, cwd=away)  # fmt: skip
    assert helped.returncode == 0 and "--system" in helped.stdout
