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


def _status(name: str, status: int, bases: tuple, doc: str) -> Type[Error]:
    return type(name, (Error, *bases), {"status": status, "__doc__": doc,
                                        "__module__": __name__})


# (name, status, the built-in kind it also is, what it means): one class per status.
InvalidArgumentError = _status("InvalidArgumentError", -1, (ValueError,),
                               "FLUXCAL_ERR_INVALID_ARGUMENT: a count was zero or an option "
                               "out of range.")
NonFiniteError = _status("NonFiniteError", -2, (ValueError,),
                         "FLUXCAL_ERR_NONFINITE: a sample, reference, option or parameter was "
                         "NaN or infinite.")
BadParamsError = _status("BadParamsError", -3, (ValueError,),
                         "FLUXCAL_ERR_BAD_PARAMS: the parameters are not an invertible sensor "
                         "model.")
WorkspaceTooSmallError = _status("WorkspaceTooSmallError", -4, (),
                                 "FLUXCAL_ERR_WORKSPACE_TOO_SMALL (only through the raw ctypes "
                                 "layer: the binding sizes every workspace itself).")
WorkspaceMisalignedError = _status("WorkspaceMisalignedError", -5, (),
                                   "FLUXCAL_ERR_WORKSPACE_MISALIGNED (only through the raw "
                                   "ctypes layer).")
VersionError = _status("VersionError", -6, (),
                       "FLUXCAL_ERR_VERSION: a struct version the loaded library does not know.")
TooFewSamplesError = _status("TooFewSamplesError", -7, (ValueError,),
                             "FLUXCAL_ERR_TOO_FEW_SAMPLES: fewer than 10 samples to fit.")
NoConvergenceError = _status("NoConvergenceError", -9, (),
                             "FLUXCAL_ERR_NO_CONVERGENCE: the iteration limit came first.")
NotPositiveDefiniteError = _status("NotPositiveDefiniteError", -10, (ValueError,),
                                   "FLUXCAL_ERR_NOT_POSITIVE_DEFINITE: a given covariance is not "
                                   "symmetric positive definite.")
BadReferenceError = _status("BadReferenceError", -11, (ValueError,),
                            "FLUXCAL_ERR_BAD_REFERENCE: a reference magnitude was zero or "
                            "negative.")
NumericalError = _status("NumericalError", -12, (ArithmeticError,),
                         "FLUXCAL_ERR_NUMERICAL: a step would have left the model; the state is "
                         "unchanged.")
GatedError = _status("GatedError", -13, (),
                     "FLUXCAL_ERR_GATED: the filter refused a sample beyond its innovation "
                     "gate; the state is unchanged.")
NoFieldError = _status("NoFieldError", -14, (ValueError,),
                       "FLUXCAL_ERR_NO_FIELD: the method needs the field's magnitude, a "
                       "constant or a per-sample reference.")
MissingColumnError = _status("MissingColumnError", -16, (ValueError,),
                             "FLUXCAL_ERR_MISSING_COLUMN: the calibration needs a column of the "
                             "readings that was not given (each reading's temperature).")
BufferTooSmallError = _status("BufferTooSmallError", -17, (),
                              "FLUXCAL_ERR_BUFFER_TOO_SMALL (only through the raw ctypes layer: "
                              "the binding sizes every buffer itself).")
FileAccessError = _status("FileAccessError", -19, (OSError,),
                          "FLUXCAL_ERR_IO: the system refused to read or write a file.")
OutputExistsError = _status("OutputExistsError", -20, (FileExistsError,),
                            "FLUXCAL_ERR_EXISTS: the file to write exists (pass "
                            "overwrite=True).")
OutOfMemoryError = _status("OutOfMemoryError", -21, (MemoryError,),
                           "FLUXCAL_ERR_OUT_OF_MEMORY: an allocation in libfluxcal-file failed.")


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
    """FLUXCAL_ERR_BAD_FILE: a calibration file that cannot be read;
    ``path`` names it and the message, libfluxcal-file's, says what is wrong."""
    status = -18

    def __init__(self, message: str, status: Optional[int] = None, path: str = ""):
        super().__init__(message, status)
        self.path = path



class CalibrationWarning(UserWarning):
    """A calibration was found but something about it deserves a look (it
    is also in ``Calibration.warnings`` and in the file)."""


BY_STATUS: Dict[int, Type[Error]] = {
    cls.status: cls for cls in (
        InvalidArgumentError, NonFiniteError, BadParamsError, WorkspaceTooSmallError,
        WorkspaceMisalignedError, VersionError, TooFewSamplesError, UnobservableError,
        NoConvergenceError, NotPositiveDefiniteError, BadReferenceError, NumericalError,
        GatedError, NoFieldError, OutliersError, MissingColumnError, BufferTooSmallError,
        CalibrationFileError, FileAccessError, OutputExistsError, OutOfMemoryError)
}


def error(status: int, context: str = "", message: Optional[str] = None) -> Error:
    """The exception for a status, its message the library's (message, when
    given, is one a library call wrote)."""
    text = message if message is not None else _native.message(status)
    if context:
        text = f"{context}: {text}"
    return BY_STATUS.get(status, Error)(text, status)


def check(status: int, context: str = "") -> None:
    """Raise the status's exception unless it is FLUXCAL_OK."""
    if status != 0:
        raise error(status, context)
