# SPDX-License-Identifier: GPL-3.0-or-later
"""The error model's nine parameters and the two directions through it.

Angles are degrees here, as in the calibration file and on screen, and
radians in the library; the conversions are math.radians/math.degrees,
the same operations fluxcal-cli performs (common/angles.h), so a value read
from a file reaches the library as the same double either way.
"""
from __future__ import annotations

import ctypes
import math
from typing import Optional, Sequence, Union

import numpy as np

from . import _arrays, _native
from .errors import check, error

ArrayLike = Union[np.ndarray, Sequence[Sequence[float]], Sequence[float]]

#: Multiplying a covariance row or column of an angle by this takes rad to deg.
_TO_DEG = np.array([1.0] * 6 + [180.0 / math.pi] * 3)
_TO_RAD = np.array([1.0] * 6 + [math.pi / 180.0] * 3)
def _frozen(values) -> np.ndarray:
    array = np.array(values, dtype=np.float64)
    array.flags.writeable = False
    return array


def covariance_to_deg(covariance_rad: np.ndarray) -> np.ndarray:
    """(nT^2, 1, rad^2) to (nT^2, 1, deg^2): the row's factor, then the column's."""
    return covariance_rad * _TO_DEG[:, None] * _TO_DEG[None, :]


def covariance_to_rad(covariance_deg: np.ndarray) -> np.ndarray:
    return covariance_deg * _TO_RAD[:, None] * _TO_RAD[None, :]


class Affine:
    """The correction as one affine map in the reading's frame and its polar
    decomposition (fluxcal_params_to_affine; docs/formats.md):
    B = matrix @ (B2 - offset_nT), matrix = (A K)^-1 = rotation @ symmetric.
    ``symmetric @ (B2 - offset_nT)`` is the corrected field seen from a frame
    turned by ``rotation``, by ``rotation_deg``: what tools that take a
    symmetric matrix (ArduPilot, PX4, MATLAB's magcal) apply."""

    __slots__ = ("offset_nT", "matrix", "symmetric", "rotation", "rotation_deg")

    def __init__(self, struct: _native.Affine):
        self.offset_nT = _frozen(np.frombuffer(struct.offset_nT))
        self.matrix = _frozen(np.frombuffer(struct.matrix).reshape(3, 3))
        self.symmetric = _frozen(np.frombuffer(struct.symmetric).reshape(3, 3))
        self.rotation = _frozen(np.frombuffer(struct.rotation).reshape(3, 3))
        self.rotation_deg = math.degrees(struct.rotation_rad)

    def __repr__(self) -> str:
        return (f"Affine(offset_nT={self.offset_nT.tolist()}, "
                f"rotation_deg={self.rotation_deg:.4g})")


class Parameters:
    """Zero bias (nT), scale factors and non-orthogonality angles (deg) of
    B2 = A K (B + b), A = [[1, alpha, beta], [0, 1, gamma], [0, 0, 1]],
    K = diag(kx, ky, kz). Immutable; checked by the library on creation
    (BadParamsError for a scale that is not positive or an angle beyond
    the small-angle model)."""

    __slots__ = ("_bias", "_scale", "_angles", "_struct")

    def __init__(self, bias_nT: ArrayLike = (0.0, 0.0, 0.0), scale: ArrayLike = (1.0, 1.0, 1.0),
                 nonorthogonality_deg: ArrayLike = (0.0, 0.0, 0.0)):
        self._bias = _frozen(_arrays.triple(bias_nT, "bias_nT"))
        self._scale = _frozen(_arrays.triple(scale, "scale"))
        self._angles = _frozen(_arrays.triple(nonorthogonality_deg, "nonorthogonality_deg"))
        struct = _native.Params()
        struct.bias_nT[:] = self._bias.tolist()
        struct.scale[:] = self._scale.tolist()
        struct.nonorth_rad[:] = [math.radians(a) for a in self._angles.tolist()]
        check(_native.lib.fluxcal_params_check(ctypes.byref(struct)), "calibration parameters")
        self._struct = struct

    @classmethod
    def _from_struct(cls, struct: _native.Params) -> "Parameters":
        """From the library's units, without a second check: the library
        made these."""
        x = np.frombuffer(struct, dtype=np.float64, count=9) * _TO_DEG
        x.flags.writeable = False
        return cls._from_degrees(x)

    @classmethod
    def _from_degrees(cls, x: np.ndarray) -> "Parameters":
        """From x in (nT, 1, deg), read-only, as the library made it (not
        checked again). The struct kept is rebuilt from the degrees, as
        reading them back from a file would."""
        self = cls.__new__(cls)
        self._bias, self._scale, self._angles = x[0:3], x[3:6], x[6:9]
        self._struct = None
        return self

    def _c(self) -> _native.Params:
        """The library's struct, made from the degrees when first needed (two
        threads that both make it make the same one)."""
        struct = self._struct
        if struct is None:
            struct = _native.Params.from_buffer_copy(
                np.concatenate([self._bias, self._scale, self._angles]) * _TO_RAD)
            self._struct = struct
        return struct

    @classmethod
    def paper_table1(cls) -> "Parameters":
        """The presets of the paper's Table 1 (the simulator's default sensor)."""
        struct = _native.Params()
        _native.lib.fluxcal_params_paper_table1(ctypes.byref(struct))
        return cls._from_struct(struct)

    @property
    def bias_nT(self) -> np.ndarray:
        """bx, by, bz in nT."""
        return self._bias

    @property
    def scale(self) -> np.ndarray:
        """kx, ky, kz (dimensionless)."""
        return self._scale

    @property
    def nonorthogonality_deg(self) -> np.ndarray:
        """alpha, beta, gamma in degrees."""
        return self._angles

    @property
    def vector(self) -> np.ndarray:
        """x = [bx by bz kx ky kz alpha beta gamma] in (nT, 1, deg)."""
        return _frozen(np.concatenate([self._bias, self._scale, self._angles]))

    def affine(self) -> Affine:
        """This correction as B = matrix @ (B2 - offset_nT), with the
        matrix's rotation and symmetric factors."""
        struct = _native.Affine()
        struct.version = _native.AFFINE_VERSION
        check(_native.lib.fluxcal_params_to_affine(ctypes.byref(self._c()),
                                                   ctypes.byref(struct)),
              "calibration parameters")
        return Affine(struct)

    def correct(self, samples: ArrayLike, out: Optional[np.ndarray] = None) -> np.ndarray:
        """Raw readings to the field: B = K^-1 A^-1 B2 - b, for an (N, 3)
        array or one (3,) reading. ``out`` (float64, C-contiguous, the same
        shape; may be the input itself) receives the result."""
        return map_rows(lambda n, raw, dst: _native.lib.fluxcal_correct_n(
            ctypes.byref(self._c()), n, raw, dst), samples, out, "samples")

    def forward(self, true_nT: ArrayLike, out: Optional[np.ndarray] = None) -> np.ndarray:
        """The field to what this sensor would read, without noise:
        B2 = A K (B + b)."""
        return map_rows(lambda n, raw, dst: _native.lib.fluxcal_forward_n(
            ctypes.byref(self._c()), n, raw, dst), true_nT, out, "true_nT")

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, Parameters):
            return NotImplemented
        return bool(np.array_equal(self.vector, other.vector))

    def __hash__(self) -> int:
        return hash(self.vector.tobytes())

    def __repr__(self) -> str:
        def show(v):
            return "(" + ", ".join(f"{x:.10g}" for x in v) + ")"
        return (f"Parameters(bias_nT={show(self._bias)}, scale={show(self._scale)}, "
                f"nonorthogonality_deg={show(self._angles)})")


def map_rows(function, values: ArrayLike, out: Optional[np.ndarray], what: str) -> np.ndarray:
    """function(n, in, out) over an (N, 3) array or one (3,) reading, into
    ``out`` (float64, C-contiguous, writeable, the same shape; may be the
    input itself) or a new array; its status raised."""
    array = _arrays._real(values, what)
    one = array.ndim == 1
    if array.shape != (3,) and (array.ndim != 2 or array.shape[1] != 3):
        raise ValueError(f"{what} must have shape (N, 3), or (3,) for one reading; got "
                         f"shape {array.shape}")
    if out is None:
        out = np.empty_like(array)
    elif not (isinstance(out, np.ndarray) and out.dtype == np.float64 and
              out.flags.c_contiguous and out.flags.writeable and out.shape == array.shape):
        raise ValueError(f"out must be a writeable C-contiguous float64 array of shape "
                         f"{array.shape}")
    status = function(1 if one else array.shape[0], _arrays.address(array), _arrays.address(out))
    if status != 0:
        raise error(status, what)
    return out
