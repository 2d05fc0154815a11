# SPDX-License-Identifier: GPL-3.0-or-later
"""Shared fixtures. ctest runs this suite with FLUXCAL_LIBRARY (the built
library), FLUXCAL_CLI, FLUXCAL_LAYOUT_PROBE, FLUXCAL_FAKE_V2 and
FLUXCAL_SOURCE_DIR set; a test that needs one of them skips without it."""
from __future__ import annotations

import os
import subprocess
from pathlib import Path
from typing import List, Optional, Tuple

import numpy as np
import pytest

SOURCE_DIR = Path(os.environ.get("FLUXCAL_SOURCE_DIR", Path(__file__).resolve().parents[3]))
REALDATA = SOURCE_DIR.parent / "shared" / "realdata"


def tool(variable: str) -> str:
    path = os.environ.get(variable)
    if not path or not Path(path).exists():
        pytest.skip(f"{variable} is not set (ctest sets it)")
    return path


@pytest.fixture(scope="session")
def cli() -> str:
    return tool("FLUXCAL_CLI")


@pytest.fixture(scope="session")
def realdata() -> Path:
    if not REALDATA.is_dir():
        pytest.skip(f"no real recordings at {REALDATA} (only in the project's workspace)")
    return REALDATA


def run_cli(cli: str, *args: str, check: bool = True) -> subprocess.CompletedProcess:
    env = dict(os.environ, LC_ALL="C", SOURCE_DATE_EPOCH="0")
    result = subprocess.run([cli, *args], capture_output=True, text=True, env=env)
    if check and result.returncode != 0:
        raise AssertionError(f"fluxcal-cli {' '.join(args)} failed ({result.returncode}):\n"
                             f"{result.stderr}")
    return result


def read_samples(path: Path) -> Tuple[np.ndarray, Optional[np.ndarray], List[str], np.ndarray]:
    """A sample file as the CLI writes it: (raw (N,3), ref (N,) or None,
    the header's columns, every column as float where it parses)."""
    header: Optional[List[str]] = None
    rows: List[List[str]] = []
    with open(path, encoding="utf-8") as f:
        for line in f:
            if line.startswith("#") or not line.strip():
                continue
            fields = [x.strip() for x in line.rstrip("\r\n").split(",")]
            if header is None:
                header = fields
            else:
                rows.append(fields)
    assert header is not None
    columns = {name: i for i, name in enumerate(header)}
    table = np.array([[float(row[columns[c]]) for c in header if c in
                       ("t", "bx", "by", "bz", "ref")] for row in rows])
    kept = [c for c in header if c in ("t", "bx", "by", "bz", "ref")]
    raw = np.ascontiguousarray(table[:, [kept.index(c) for c in ("bx", "by", "bz")]])
    ref = np.ascontiguousarray(table[:, kept.index("ref")]) if "ref" in kept else None
    return raw, ref, kept, table


def acquire(cli: str, path: Path, uri: str) -> Path:
    run_cli(cli, "acquire", "--device", uri, "--output", str(path))
    return path


def dof_widening(dof):
    """t_dof(Phi(3)) / 3 by the Cornish-Fisher series (calibrate.h): the
    factor the calibration pipeline applies to the 1-sigma values of an
    estimated noise with dof residual degrees of freedom (dof > 100 here)."""
    z, v = 3.0, float(dof)
    return (z + (z ** 3 + z) / (4 * v) + (5 * z ** 5 + 16 * z ** 3 + 3 * z) / (96 * v * v)
            + (3 * z ** 7 + 19 * z ** 5 + 17 * z ** 3 - 15 * z) / (384 * v ** 3)
            + (79 * z ** 9 + 776 * z ** 7 + 1482 * z ** 5 - 1920 * z ** 3 - 945 * z)
            / (92160 * v ** 4)) / z
