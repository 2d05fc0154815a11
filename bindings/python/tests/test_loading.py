# SPDX-License-Identifier: GPL-3.0-or-later
"""Finding libfluxcal: $FLUXCAL_LIBRARY, then the package's own copy, then
the soname; a library of another major version is refused."""
from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest
from conftest import tool

PACKAGE = Path(__file__).resolve().parents[1] / "src" / "fluxcal"


def built_library() -> Path:
    """The library ctest built, or, for the installed wheel, its own."""
    if not os.environ.get("FLUXCAL_LIBRARY"):
        import fluxcal
        bundled = Path(fluxcal.library_path)
        if bundled.parent.name == "_lib" and bundled.exists():
            return bundled.resolve()
    return Path(tool("FLUXCAL_LIBRARY")).resolve()


def package_copy(tmp_path: Path, bundle: Path = None) -> Path:
    root = tmp_path / "site"
    shutil.copytree(PACKAGE, root / "fluxcal", ignore=shutil.ignore_patterns("libfluxcal.so*",
                                                                             "__pycache__"))
    if bundle is not None:
        shutil.copy(bundle, root / "fluxcal" / "_lib" / "libfluxcal.so.1")
    return root


def import_fluxcal(site: Path, explicit=None, search=""):
    env = {k: v for k, v in os.environ.items() if k not in ("FLUXCAL_LIBRARY", "PYTHONPATH")}
    env["PYTHONPATH"] = str(site)
    env["LD_LIBRARY_PATH"] = search
    if explicit is not None:
        env["FLUXCAL_LIBRARY"] = str(explicit)
    return subprocess.run([sys.executable, "-c",
                           "import fluxcal; print(fluxcal.library_path); "
                           "print(fluxcal.library_version)"],
                          capture_output=True, text=True, env=env, cwd=site)


def loaded(result) -> Path:
    assert result.returncode == 0, result.stderr
    return Path(result.stdout.split()[0]).resolve()


def import_error(result) -> str:
    assert result.returncode != 0
    last = result.stderr.strip().split("ImportError: ", 1)
    assert len(last) == 2, result.stderr
    return last[1]


def test_environment_variable_first(tmp_path):
    lib = built_library()
    site = package_copy(tmp_path, bundle=Path(tool("FLUXCAL_FAKE_V2")))
    assert loaded(import_fluxcal(site, explicit=lib)) == lib


def test_environment_variable_is_not_silently_replaced(tmp_path):
    site = package_copy(tmp_path, bundle=built_library())
    message = import_error(import_fluxcal(site, explicit=tmp_path / "absent.so"))
    assert f"FLUXCAL_LIBRARY={tmp_path / 'absent.so'}" in message and "unset it" in message


def test_other_major_version_is_refused(tmp_path):
    site = package_copy(tmp_path)
    message = import_error(import_fluxcal(site, explicit=tool("FLUXCAL_FAKE_V2")))
    assert "it is libfluxcal 2.0.0; this package needs 1.x" in message


def test_a_library_that_is_not_fluxcal(tmp_path):
    site = package_copy(tmp_path)
    message = import_error(import_fluxcal(site, explicit="libm.so.6"))
    assert "not libfluxcal 1.x: no fluxcal_" in message


def test_bundled_library_before_the_search_path(tmp_path):
    lib = built_library()
    bundled_from = tmp_path / "copy" / "libfluxcal.so.1"
    bundled_from.parent.mkdir()
    shutil.copy(lib, bundled_from)
    site = package_copy(tmp_path, bundle=bundled_from)
    assert loaded(import_fluxcal(site, search=str(lib.parent))) == \
        site / "fluxcal" / "_lib" / "libfluxcal.so.1"


def test_soname_through_the_loader_search(tmp_path):
    lib = built_library()
    site = package_copy(tmp_path)
    assert loaded(import_fluxcal(site, search=str(lib.parent))) == lib


def test_incompatible_bundle_falls_through_to_the_soname(tmp_path):
    lib = built_library()
    site = package_copy(tmp_path, bundle=Path(tool("FLUXCAL_FAKE_V2")))
    assert loaded(import_fluxcal(site, search=str(lib.parent))) == lib


def test_nothing_found_lists_what_was_tried(tmp_path):
    site = package_copy(tmp_path)
    result = import_fluxcal(site)
    if result.returncode == 0:
        pytest.skip(f"a libfluxcal.so.1 is installed on this system: {result.stdout.split()[0]}")
    message = import_error(result)
    lines = result.stderr.strip().splitlines()
    assert "libfluxcal not found; tried, in order:" in message
    tried = "\n".join(lines[-5:])
    assert "FLUXCAL_LIBRARY: not set" in tried
    assert f"{site / 'fluxcal' / '_lib' / 'libfluxcal.so.1'}: not bundled" in tried
    assert "libfluxcal.so.1: libfluxcal.so.1: cannot open shared object file" in tried
