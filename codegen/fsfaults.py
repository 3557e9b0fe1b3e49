"""File-system faults as one-line problems.

A fault is reported as ``<path>: got <what was found>, expected <what is needed>``
with the path in full (a :class:`~codegen.errors.Problem` shortens long values,
and the path is the part a user needs) and the found value unquoted, for
example ``out/x: got EROFS (Read-only file system), expected a folder codegen
can write``.
"""

from __future__ import annotations

import errno
from pathlib import Path

from codegen.errors import Problem

__all__ = ["Found", "os_reason", "fs_problem"]


class Found(str):
    """A description of what was found, shown without quotes in a problem line."""

    def __repr__(self) -> str:
        return str(self)


def os_reason(exc: OSError) -> Found:
    """``ENAME (strerror)`` of an :class:`OSError`, for example ``EACCES (Permission denied)``."""
    name = errno.errorcode.get(exc.errno, "") if exc.errno is not None else ""
    text = exc.strerror or exc.__class__.__name__
    return Found(f"{name} ({text})" if name else text)


def fs_problem(path: str | Path, found: str | OSError, expected: str, option: str | None = None) -> Problem:
    """The problem of ``path``; ``option`` (a CLI option, for example ``--out``) is named after what was expected."""
    found = os_reason(found) if isinstance(found, OSError) else Found(found)
    return Problem(str(path), found, expected + (f" (given by {option})" if option else ""))
