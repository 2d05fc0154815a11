# SPDX-License-Identifier: GPL-3.0-or-later
"""``pip install ./bindings/python`` builds libfluxcal with the project's
CMake (scikit-build-core) and ships it inside the package: one file,
fluxcal/_lib/libfluxcal.so.1, with GSL linked in, that needs nothing but libc
and libm and exports nothing but the API. scripts/test.sh installs the wheel
that way into a clean venv and runs this suite against it with
FLUXCAL_EXPECT_BUNDLED=1; then the installed package must be using its own
library."""
from __future__ import annotations

import os
import re
import subprocess
import sys
import zipfile
from pathlib import Path

import fluxcal
import pytest

PROJECT = Path(__file__).resolve().parents[1]
ABI_SYMBOLS = PROJECT.parents[1] / "abi" / "libfluxcal.symbols"


def needed_and_exports(library: Path):
    """The shared objects it needs and the symbols it exports (readelf)."""
    dynamic = subprocess.run(["readelf", "-d", str(library)], capture_output=True, text=True,
                             check=True).stdout
    needed = sorted(re.findall(r"\(NEEDED\)\s+Shared library: \[([^\]]+)\]", dynamic))
    table = subprocess.run(["readelf", "--dyn-syms", "-W", str(library)], capture_output=True,
                           text=True, check=True).stdout
    exports = set()
    for line in table.splitlines():
        fields = line.split()
        if len(fields) >= 8 and fields[6] not in ("UND", "ABS") and fields[4] == "GLOBAL" and \
                fields[3] in ("FUNC", "OBJECT"):
            exports.add(fields[7])
    return needed, exports


def check_self_contained(library: Path) -> None:
    needed, exports = needed_and_exports(library)
    assert needed == ["libc.so.6", "libm.so.6"], needed
    expected = {line.strip() for line in ABI_SYMBOLS.read_text().splitlines() if line.strip()}
    assert exports == expected, sorted(exports ^ expected)


def test_the_installed_package_uses_its_own_library():
    if os.environ.get("FLUXCAL_EXPECT_BUNDLED") != "1":
        pytest.skip("the suite runs on the source tree (scripts/test.sh's wheel job sets "
                    "FLUXCAL_EXPECT_BUNDLED=1)")
    package = Path(fluxcal.__file__).resolve().parent
    assert "site-packages" in package.parts, package
    assert Path(fluxcal.library_path) == package / "_lib" / "libfluxcal.so.1"
    assert fluxcal.library_version == fluxcal.__version__
    check_self_contained(Path(fluxcal.library_path))


def test_pip_builds_a_wheel_with_the_library_inside(tmp_path):
    pytest.importorskip("scikit_build_core")
    if "asan" in os.environ.get("LD_PRELOAD", ""):
        pytest.skip("under the sanitizers the compiler would run instrumented too; the wheel "
                    "job of scripts/test.sh builds it")
    out = tmp_path / "dist"
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "FLUXCAL_LIBRARY")}
    build = subprocess.run([sys.executable, "-m", "pip", "wheel", "--no-deps",
                            "--no-build-isolation", "--no-index", "-q", "-w", str(out),
                            str(PROJECT)], capture_output=True, text=True, env=env)
    assert build.returncode == 0, build.stdout + build.stderr
    (wheel,) = out.glob("fluxcal-*.whl")
    assert wheel.name == f"fluxcal-{fluxcal.__version__}-py3-none-linux_x86_64.whl"
    names = zipfile.ZipFile(wheel).namelist()
    assert [n for n in names if ".so" in n] == ["fluxcal/_lib/libfluxcal.so.1"]
    assert "fluxcal/py.typed" in names and "fluxcal/__init__.py" in names
    target = tmp_path / "site"
    install = subprocess.run([sys.executable, "-m", "pip", "install", "--no-deps", "--no-index",
                              "-q", "--target", str(target), str(wheel)], capture_output=True,
                             text=True)
    assert install.returncode == 0, install.stdout + install.stderr
    check_self_contained(target / "fluxcal" / "_lib" / "libfluxcal.so.1")
    env.update(PYTHONPATH=str(target), LD_LIBRARY_PATH="")
    out = subprocess.run([sys.executable, "-c", "import fluxcal; r = fluxcal.simulate(); "
                          "print(fluxcal.library_path); "
                          "print(fluxcal.fit(r.samples, field=5e4).samples)"],
                         capture_output=True, text=True, env=env, cwd=target, check=True).stdout
    assert out.split() == [str(target / "fluxcal" / "_lib" / "libfluxcal.so.1"), "80"]
