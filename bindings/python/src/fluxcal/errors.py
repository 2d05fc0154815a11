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


def _status(name: str, status: int, *bases: type) -> Type[Error]:
    """A class for a status, documented in the library's own words."""
    doc = f"{_native.status_name(status)}: {_native.message(status)}."
    return type(name, (Error, *bases), {"status": status, "__doc__": doc,
                                        "__module__": __name__})


# One class per status, each also the built-in kind of error it is.
InvalidArgumentError = _status("InvalidArgumentError", -1, ValueError)
NonFiniteError = _status("NonFiniteError", -2, ValueError)
BadParamsError = _status("BadParamsError", -3, ValueError)
WorkspaceTooSmallError = _status("WorkspaceTooSmallError", -4)  # the binding sizes workspaces
WorkspaceMisalignedError = _status("WorkspaceMisalignedError", -5)
VersionError = _status("VersionError", -6)
TooFewSamplesError = _status("TooFewSamplesError", -7, ValueError)
NoConvergenceError = _status("NoConvergenceError", -9)
NotPositiveDefiniteError = _status("NotPositiveDefiniteError", -10, ValueError)
BadReferenceError = _status("BadReferenceError", -11, ValueError)
NumericalError = _status("NumericalError", -12, ArithmeticError)
GatedError = _status("GatedError", -13)
NoFieldError = _status("NoFieldError", -14, ValueError)
MissingColumnError = _status("MissingColumnError", -16, ValueError)
BufferTooSmallError = _status("BufferTooSmallError", -17)  # the binding sizes buffers
FileAccessError = _status("FileAccessError", -19, OSError)
OutputExistsError = _status("OutputExistsError", -20, FileExistsError)
OutOfMemoryError = _status("OutOfMemoryError", -21, MemoryError)
ModelMismatchError = _status("ModelMismatchError", -22, ValueError)
UnitMismatchError = _status("UnitMismatchError", -23, ValueError)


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


#: Every class above (all direct subclasses of Error), by its status.
BY_STATUS: Dict[int, Type[Error]] = {cls.status: cls for cls in Error.__subclasses__()}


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
