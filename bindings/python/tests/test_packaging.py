# SPDX-License-Identifier: GPL-3.0-or-later
"""``pip install ./bindings/python`` works without a compiler: the wheel is
pure Python, and a wheel with a bundled library is tagged for the platform
and loads its own library."""
from __future__ import annotations

import os
import shutil
import subprocess
import sys
import zipfile
from pathlib import Path

import pytest
from conftest import tool

PROJECT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module", autouse=True)
def needs_setuptools():
    pytest.importorskip("setuptools", minversion="64")


def pip(args) -> None:
    result = subprocess.run([sys.executable, "-m", "pip", *args], capture_output=True,
                            text=True)
    assert result.returncode == 0, f"pip {' '.join(args)}:\n{result.stdout}{result.stderr}"


def build_wheel(tmp_path: Path, bundle: Path = None) -> Path:
    # A copy, so that setuptools' build/ and egg-info stay out of the tree.
    tree = tmp_path / "tree"
    shutil.copytree(PROJECT, tree, ignore=shutil.ignore_patterns(
        "tests", "build", "*.egg-info", "__pycache__", "libfluxcal.so*", "CMakeLists.txt"))
    if bundle is not None:
        shutil.copy(bundle, tree / "src" / "fluxcal" / "_lib" / "libfluxcal.so.1")
    out = tmp_path / "dist"
    pip(["wheel", "--no-deps", "--no-build-isolation", "--no-index", "-q", "-w", str(out),
         str(tree)])
    (wheel,) = out.glob("fluxcal-*.whl")
    return wheel


def install(wheel: Path, tmp_path: Path) -> Path:
    target = tmp_path / "site"
    pip(["install", "--no-deps", "--no-index", "-q", "--target", str(target), str(wheel)])
    return target


def run_in(target: Path, code: str, **env_changes) -> str:
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "FLUXCAL_LIBRARY")}
    env.update(PYTHONPATH=str(target), **env_changes)
    return subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          env=env, cwd=target, check=True).stdout


def test_pure_python_wheel(tmp_path):
    wheel = build_wheel(tmp_path)
    assert wheel.name == "fluxcal-1.3.0-py3-none-any.whl"
    names = zipfile.ZipFile(wheel).namelist()
    assert "fluxcal/py.typed" in names and "fluxcal/__init__.py" in names
    assert not [n for n in names if ".so" in n]
    target = install(wheel, tmp_path)
    out = run_in(target, "import fluxcal; r = fluxcal.simulate(); "
                 "print(fluxcal.__file__); print(fluxcal.fit(r.samples, field=5e4).samples)",
                 FLUXCAL_LIBRARY=tool("FLUXCAL_LIBRARY"))
    assert out.split() == [str(target / "fluxcal" / "__init__.py"), "80"]


def test_wheel_with_the_library_inside(tmp_path):
    wheel = build_wheel(tmp_path, bundle=Path(tool("FLUXCAL_LIBRARY")))
    assert "none-any" not in wheel.name and "linux" in wheel.name
    assert "fluxcal/_lib/libfluxcal.so.1" in zipfile.ZipFile(wheel).namelist()
    target = install(wheel, tmp_path)
    out = run_in(target, "import fluxcal; print(fluxcal.library_path)", LD_LIBRARY_PATH="")
    assert Path(out.strip()) == target / "fluxcal" / "_lib" / "libfluxcal.so.1"
