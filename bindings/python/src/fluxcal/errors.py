# SPDX-License-Identifier: GPL-3.0-or-later
"""Exceptions: one class per libfluxcal status code, all under Error.

The classes for bad argument values also derive from ValueError, so code
that guards a call with ``except ValueError`` keeps working.
"""
from __future__ import annotations

from typing import Dict, Optional, Type

from . import _native

# Literal, for type checkers: the package re-exports these (fluxcal.__init__).
__all__ = [
    "BadParamsError", "BadReferenceError", "BufferTooSmallError", "CalibrationFileError",
    "CalibrationWarning", "Error", "FileAccessError", "GatedError", "InvalidArgumentError",
    "MissingColumnError", "ModelMismatchError", "NoConvergenceError", "NoFieldError",
    "NonFiniteError", "NotPositiveDefiniteError", "NumericalError", "OutliersError",
    "OutOfMemoryError", "OutputExistsError", "TooFewSamplesError", "UnitMismatchError",
    "UnobservableError", "VersionError", "WorkspaceMisalignedError", "WorkspaceTooSmallError",
]


class Error(Exception):
    """A libfluxcal call failed. ``status`` is the library's code (see
    fluxcal/status.h), ``status_name`` its enumerator; ``str()`` holds the
    library's message with what the binding knows of the context. Keyword
    details (a class's documented attributes) become attributes."""

    status: Optional[int] = None

    def __init__(self, message: str, status: Optional[int] = None, **details):
        super().__init__(message)
        if status is not None:
            self.status = status
        self.__dict__.update(details)

    @property
    def status_name(self) -> Optional[str]:
        return None if self.status is None else _native.status_name(self.status)


def _status(name: str, status: int, *bases: type, doc: str = "", **details) -> Type[Error]:
    """A class for a status, documented in the library's own words (and
    doc, for the details it carries, whose defaults are details)."""
    text = f"{_native.status_name(status)}: {_native.message(status)}. {doc}".strip()
    return type(name, (Error, *bases), {"status": status, "__doc__": text,
                                        "__module__": __name__, **details})


# One class per status, each also the built-in kind of error it is.
InvalidArgumentError = _status("InvalidArgumentError", -1, ValueError)
NonFiniteError = _status("NonFiniteError", -2, ValueError)
BadParamsError = _status("BadParamsError", -3, ValueError)
WorkspaceTooSmallError = _status("WorkspaceTooSmallError", -4)  # the binding sizes workspaces
WorkspaceMisalignedError = _status("WorkspaceMisalignedError", -5)
VersionError = _status("VersionError", -6)
TooFewSamplesError = _status("TooFewSamplesError", -7, ValueError)
UnobservableError = _status(
    "UnobservableError", -8, doc="``parameters`` names the parameters the attitudes do not "
    "determine (bx ... gamma), ``coverage`` is the fraction of the sphere the readings cover, "
    "and ``determinable`` the reduced model they would determine (fit's model=), or None.",
    parameters=(), coverage=None, determinable=None)
NoConvergenceError = _status("NoConvergenceError", -9)
NotPositiveDefiniteError = _status("NotPositiveDefiniteError", -10, ValueError)
BadReferenceError = _status("BadReferenceError", -11, ValueError)
NumericalError = _status("NumericalError", -12, ArithmeticError)
GatedError = _status("GatedError", -13)
NoFieldError = _status("NoFieldError", -14, ValueError)
OutliersError = _status(
    "OutliersError", -15, doc="No calibration describes the recording as a whole: "
    "``outliers`` of its ``samples`` lie beyond the robust fit's outlier level.",
    outliers=0, samples=0)
MissingColumnError = _status("MissingColumnError", -16, ValueError)
BufferTooSmallError = _status("BufferTooSmallError", -17)  # the binding sizes buffers
CalibrationFileError = _status(
    "CalibrationFileError", -18, ValueError, doc="``path`` names the file and the message, "
    "libfluxcal-file's, says what is wrong.", path="")
FileAccessError = _status("FileAccessError", -19, OSError)
OutputExistsError = _status("OutputExistsError", -20, FileExistsError)
OutOfMemoryError = _status("OutOfMemoryError", -21, MemoryError)
ModelMismatchError = _status("ModelMismatchError", -22, ValueError)
UnitMismatchError = _status("UnitMismatchError", -23, ValueError)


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
