# SPDX-License-Identifier: GPL-3.0-or-later
"""``pip install ./bindings/python`` builds libfluxcal and libfluxcal-file
with the project's CMake (scikit-build-core) and ships them inside the
package: fluxcal/_lib/libfluxcal.so.1, with GSL linked in, that needs nothing
but libc and libm, and fluxcal/_lib/libfluxcal-file.so.1, which finds it
beside itself and needs jansson (auditwheel repair grafts it into the wheel);
each exports nothing but its API. scripts/test.sh installs the repaired wheel
into a clean venv and runs this suite against it with FLUXCAL_EXPECT_BUNDLED=1;
then the installed package must be using its own libraries."""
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
ABI = PROJECT.parents[1] / "abi"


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


def check_self_contained(folder: Path) -> None:
    """The package's two libraries: what each needs and exports, and the
    second loading beside the first."""
    for name, symbols in (("libfluxcal.so.1", "libfluxcal.symbols"),
                          ("libfluxcal-file.so.1", "libfluxcal-file.symbols")):
        needed, exports = needed_and_exports(folder / name)
        if name == "libfluxcal.so.1":
            assert needed == ["libc.so.6", "libm.so.6"], needed
        else:
            others = [n for n in needed if n not in ("libc.so.6", "libm.so.6", "libfluxcal.so.1")]
            assert "libfluxcal.so.1" in needed and len(others) == 1, needed
            assert others[0].startswith("libjansson"), needed
        expected = {line.strip() for line in (ABI / symbols).read_text().splitlines()
                    if line.strip()}
        assert exports == expected, sorted(exports ^ expected)
    resolved = subprocess.run(["ldd", str(folder / "libfluxcal-file.so.1")], capture_output=True,
                              text=True, check=True).stdout
    assert f"libfluxcal.so.1 => {folder / 'libfluxcal.so.1'}" in resolved, resolved


def test_the_installed_package_uses_its_own_library():
    if os.environ.get("FLUXCAL_EXPECT_BUNDLED") != "1":
        pytest.skip("the suite runs on the source tree (scripts/test.sh's wheel job sets "
                    "FLUXCAL_EXPECT_BUNDLED=1)")
    package = Path(fluxcal.__file__).resolve().parent
    assert "site-packages" in package.parts, package
    assert Path(fluxcal.library_path) == package / "_lib" / "libfluxcal.so.1"
    assert Path(fluxcal.file_library_path) == package / "_lib" / "libfluxcal-file.so.1"
    assert fluxcal.library_version == fluxcal.__version__
    check_self_contained(package / "_lib")
    resolved = subprocess.run(["ldd", fluxcal.file_library_path], capture_output=True, text=True,
                              check=True).stdout
    jansson = [line for line in resolved.splitlines() if "libjansson" in line]
    assert jansson and str(package.parent) in jansson[0], resolved  # grafted into the wheel


def test_pip_builds_a_wheel_with_the_library_inside(tmp_path):
    pytest.importorskip("scikit_build_core")
    if "asan" in os.environ.get("LD_PRELOAD", ""):
        pytest.skip("under the sanitizers the compiler would run instrumented too; the wheel "
                    "job of scripts/test.sh builds it")
    out = tmp_path / "dist"
    env = {k: v for k, v in os.environ.items()
           if k not in ("PYTHONPATH", "FLUXCAL_LIBRARY", "FLUXCAL_FILE_LIBRARY")}
    build = subprocess.run([sys.executable, "-m", "pip", "wheel", "--no-deps",
                            "--no-build-isolation", "--no-index", "-q", "-w", str(out),
                            str(PROJECT)], capture_output=True, text=True, env=env)
    assert build.returncode == 0, build.stdout + build.stderr
    (wheel,) = out.glob("fluxcal-*.whl")
    assert wheel.name == f"fluxcal-{fluxcal.__version__}-py3-none-linux_x86_64.whl"
    names = zipfile.ZipFile(wheel).namelist()
    assert sorted(n for n in names if ".so" in n) == ["fluxcal/_lib/libfluxcal-file.so.1",
                                                      "fluxcal/_lib/libfluxcal.so.1"]
    assert "fluxcal/py.typed" in names and "fluxcal/__init__.py" in names
    target = tmp_path / "site"
    install = subprocess.run([sys.executable, "-m", "pip", "install", "--no-deps", "--no-index",
                              "-q", "--target", str(target), str(wheel)], capture_output=True,
                             text=True)
    assert install.returncode == 0, install.stdout + install.stderr
    check_self_contained(target / "fluxcal" / "_lib")
    env.update(PYTHONPATH=str(target), LD_LIBRARY_PATH="")
    out = subprocess.run([sys.executable, "-c", "import fluxcal; r = fluxcal.simulate(); "
                          "print(fluxcal.library_path); print(fluxcal.file_library_path); "
                          "print(fluxcal.fit(r.samples, field=5e4).to_json().count('\\n'))"],
                         capture_output=True, text=True, env=env, cwd=target, check=True).stdout
    lines = out.split()
    assert lines[:2] == [str(target / "fluxcal" / "_lib" / "libfluxcal.so.1"),
                         str(target / "fluxcal" / "_lib" / "libfluxcal-file.so.1")]
    assert int(lines[2]) > 100
