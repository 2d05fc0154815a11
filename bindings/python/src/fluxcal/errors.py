# SPDX-License-Identifier: GPL-3.0-or-later
"""Exceptions: one class per libfluxcal status code, all under Error.

The classes for bad argument values also derive from ValueError, so code
that guards a call with ``except ValueError`` keeps working.
"""
from __future__ import annotations

from typing import Dict, Optional, Tuple, Type

from . import _native


class Error(Exception):
    """A libfluxcal call failed. ``status`` is the library's code (see
    fluxcal/status.h), ``status_name`` its enumerator; ``str()`` holds the
    library's message with what the binding knows of the context."""

    status: Optional[int] = None

    def __init__(self, message: str, status: Optional[int] = None):
        super().__init__(message)
        if status is not None:
            self.status = status

    @property
    def status_name(self) -> Optional[str]:
        return None if self.status is None else _native.status_name(self.status)


class InvalidArgumentError(Error, ValueError):
    """FLUXCAL_ERR_INVALID_ARGUMENT: a count was zero or an option out of range."""
    status = -1


class NonFiniteError(Error, ValueError):
    """FLUXCAL_ERR_NONFINITE: a sample, reference, option or parameter was NaN or infinite."""
    status = -2


class BadParamsError(Error, ValueError):
    """FLUXCAL_ERR_BAD_PARAMS: the parameters are not an invertible sensor model."""
    status = -3


class WorkspaceTooSmallError(Error):
    """FLUXCAL_ERR_WORKSPACE_TOO_SMALL (only through the raw ctypes layer:
    the binding sizes every workspace itself)."""
    status = -4


class WorkspaceMisalignedError(Error):
    """FLUXCAL_ERR_WORKSPACE_MISALIGNED (only through the raw ctypes layer)."""
    status = -5


class VersionError(Error):
    """FLUXCAL_ERR_VERSION: a struct version the loaded library does not know."""
    status = -6


class TooFewSamplesError(Error, ValueError):
    """FLUXCAL_ERR_TOO_FEW_SAMPLES: fewer than 10 samples to fit."""
    status = -7


class UnobservableError(Error):
    """FLUXCAL_ERR_UNOBSERVABLE: the attitudes do not determine some
    parameters. ``parameters`` names them (bx ... gamma), ``coverage``
    is the fraction of the sphere the readings cover, and ``determinable``
    the reduced model they would determine (fit's model=), or None."""
    status = -8

    def __init__(self, message: str, status: Optional[int] = None,
                 parameters: Tuple[str, ...] = (), coverage: Optional[float] = None,
                 determinable: Optional[str] = None):
        super().__init__(message, status)
        self.parameters = parameters
        self.coverage = coverage
        self.determinable = determinable


class NoConvergenceError(Error):
    """FLUXCAL_ERR_NO_CONVERGENCE: the iteration limit came first."""
    status = -9


class NotPositiveDefiniteError(Error, ValueError):
    """FLUXCAL_ERR_NOT_POSITIVE_DEFINITE: a given covariance is not symmetric positive definite."""
    status = -10


class BadReferenceError(Error, ValueError):
    """FLUXCAL_ERR_BAD_REFERENCE: a reference magnitude was zero or negative."""
    status = -11


class NumericalError(Error, ArithmeticError):
    """FLUXCAL_ERR_NUMERICAL: a step would have left the model; the state is unchanged."""
    status = -12


class GatedError(Error):
    """FLUXCAL_ERR_GATED: the filter refused a sample beyond its innovation
    gate; the state is unchanged."""
    status = -13


class NoFieldError(Error, ValueError):
    """FLUXCAL_ERR_NO_FIELD: the method needs the field's magnitude, a
    constant or a per-sample reference."""
    status = -14


class OutliersError(Error):
    """FLUXCAL_ERR_OUTLIERS: more than a quarter of the readings lie beyond
    the robust fit's outlier level; no calibration describes the recording
    as a whole. ``outliers`` and ``samples`` say how many of how many."""
    status = -15

    def __init__(self, message: str, status: Optional[int] = None, outliers: int = 0,
                 samples: int = 0):
        super().__init__(message, status)
        self.outliers = outliers
        self.samples = samples


class CalibrationFileError(Error, ValueError):
    """A calibration file that cannot be read: ``path`` names it and the
    message says what is wrong, in the words fluxcal-cli uses."""

    def __init__(self, message: str, path: str):
        super().__init__(message)
        self.path = path


BY_STATUS: Dict[int, Type[Error]] = {
    cls.status: cls for cls in (
        InvalidArgumentError, NonFiniteError, BadParamsError, WorkspaceTooSmallError,
        WorkspaceMisalignedError, VersionError, TooFewSamplesError, UnobservableError,
        NoConvergenceError, NotPositiveDefiniteError, BadReferenceError, NumericalError,
        GatedError, NoFieldError, OutliersError)
}


def error(status: int, context: str = "") -> Error:
    """The exception for a status, its message the library's."""
    text = _native.message(status)
    if context:
        text = f"{context}: {text}"
    return BY_STATUS.get(status, Error)(text, status)


def check(status: int, context: str = "") -> None:
    """Raise the status's exception unless it is FLUXCAL_OK."""
    if status != 0:
        raise error(status, context)
