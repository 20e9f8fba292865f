"""Exceptions of the hymesh package.

Every error the library reports arrives as a :class:`HymeshError` carrying the library's message:

- :class:`HymeshValueError` (also a :class:`ValueError`): bad input -- a malformed array, an
  inconsistent animation, an impossible threshold, a malformed input file or a damaged stream;
- :class:`HymeshIOError` (also an :class:`OSError`): a file that cannot be read or written, with
  ``errno`` and ``filename`` set when the system gave them.
"""

from __future__ import annotations


class HymeshError(Exception):
    """Base class of every error raised by hymesh."""


class HymeshValueError(HymeshError, ValueError):
    """Bad input: arrays, options, an input file's contents, or a damaged ``.hym`` stream."""


class HymeshIOError(HymeshError, OSError):
    """A file could not be read or written."""

    def __init__(self, message: str, errno: int | None = None, filename: str | None = None) -> None:
        # One argument keeps str(e) the library's message; errno and filename are set after.
        super().__init__(message)
        self.errno = errno
        self.filename = filename

    def __str__(self) -> str:
        return str(self.args[0]) if self.args else ""


# Shown as hymesh.HymeshError etc. in tracebacks, where users import them from.
for _cls in (HymeshError, HymeshValueError, HymeshIOError):
    _cls.__module__ = "hymesh"
del _cls
