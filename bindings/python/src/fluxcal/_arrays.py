# SPDX-License-Identifier: GPL-3.0-or-later
"""Turning what callers pass into the (N, 3) and (N,) float64 C-contiguous
arrays the library reads: no copy when the input already is one, one
conversion otherwise, and a clear error before any C call sees a bad shape."""
from __future__ import annotations

from typing import Optional

import numpy as np


def _real(value, what: str) -> np.ndarray:
    if value is None:
        raise TypeError(f"{what} must be an array of numbers, not None")
    array = value if isinstance(value, np.ndarray) else np.asarray(value)
    if array.dtype == np.float64:
        flags = array.flags
        if flags.c_contiguous and flags.aligned:
            return array
    if array.dtype.kind not in "fiu":
        raise TypeError(f"{what} must be real numbers; got an array of {array.dtype}")
    return np.ascontiguousarray(array, dtype=np.float64)


def samples(value, what: str = "samples") -> np.ndarray:
    """An (N, 3) array in nT."""
    array = _real(value, what)
    if array.ndim != 2 or array.shape[1] != 3:
        raise ValueError(f"{what} must have shape (N, 3): one x, y, z reading per row; "
                         f"got shape {array.shape}")
    return array


def sample(value, what: str = "sample") -> np.ndarray:
    """One reading, shape (3,)."""
    array = _real(value, what)
    if array.shape != (3,):
        raise ValueError(f"{what} must be one x, y, z reading, shape (3,); got shape "
                         f"{array.shape}")
    return array


def reference(value, n: int, what: str = "reference") -> Optional[np.ndarray]:
    """None, or an (N,) array of magnitudes matching N samples."""
    if value is None:
        return None
    array = _real(value, what)
    if array.shape != (n,):
        raise ValueError(f"{what} must have shape ({n},): one magnitude per sample; got shape "
                         f"{array.shape}")
    return array


def temperatures(value, n: int, what: str = "temperature") -> np.ndarray:
    """n temperatures in degC: one per reading, or one for all."""
    array = _real(value, what)
    if array.ndim == 0:
        return np.full(n, float(array))
    if array.shape != (n,):
        raise ValueError(f"{what} must be one temperature per reading, shape ({n},), or one for "
                         f"all; got shape {array.shape}")
    return array


def shaped(value, shape: tuple, what: str, finite: bool = False) -> np.ndarray:
    """An array of this shape; with finite, of finite numbers only (what
    the library would take as a parameter rather than a reading)."""
    array = _real(value, what)
    if array.shape != shape:
        raise ValueError(f"{what} must have shape {shape}; got shape {array.shape}")
    if finite and not np.isfinite(array).all():
        raise ValueError(f"{what} must be finite numbers")
    return array


def triple(value, what: str, finite: bool = False) -> np.ndarray:
    return shaped(value, (3,), f"{what} (three numbers: x, y, z)", finite)


def whole(value, what: str, low: int = -2**63, high: int = 2**63 - 1) -> int:
    """A whole number from low to high."""
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or \
            not low <= value <= high:
        raise ValueError(f"{what} must be a whole number from {low} to {high}, not {value!r}")
    return int(value)


def number(value, what: str) -> float:
    if type(value) is float or type(value) is int:
        return float(value)
    if isinstance(value, np.ndarray) and value.ndim == 0 and value.dtype.kind in "fiu":
        return float(value)
    if value is None or isinstance(value, (bool, np.bool_)) or \
            not isinstance(value, (int, float, np.integer, np.floating)):
        raise TypeError(f"{what} must be a number, not {type(value).__name__}")
    return float(value)


def address(array: Optional[np.ndarray]) -> Optional[int]:
    """The data pointer for a c_void_p argument (None becomes NULL)."""
    return None if array is None else array.ctypes.data
