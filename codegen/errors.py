"""Exceptions raised by the codegen library.

Every exception subclasses a builtin (``ValueError`` or ``RuntimeError``) so that
callers who do not know this package can still catch them, the way
python-control does. The command-line interface turns :class:`DesignError` and
:class:`BuildError` into one line per problem on stderr and exit status 2.
"""

from __future__ import annotations

from dataclasses import dataclass

__all__ = ["Problem", "DesignError", "BuildError", "ToolchainError", "VerdictError"]

_MISSING = object()


@dataclass(frozen=True)
class Problem:
    """One bad field: where it is, what was found, what was expected.

    Parameters
    ----------
    path : str
        Dotted field path in the design file, for example ``plant.parameters.m``
        or ``shaper.modes[1].zeta``.
    value : object
        The offending value as read (``Problem.MISSING`` when the field is absent).
    expected : str
        What a valid value looks like, with units, for example
        ``"a number > 0 (kg)"``.
    argument : bool
        ``path`` names a function argument (``duration_s``), not a design field: a front end may
        show it under its own name (the command line shows ``--duration``).
    """

    path: str
    value: object
    expected: str
    argument: bool = False

    MISSING = _MISSING

    def line(self) -> str:
        """The one-line message: ``<path>: got <value>, expected <expected>``."""
        if self.value is _MISSING:
            got = "missing"
        else:
            got = f"got {_short_repr(self.value)}"
        return f"{self.path}: {got}, expected {self.expected}"


def _short_repr(value: object, limit: int = 60) -> str:
    text = " ".join(repr(value).split())     # one line, whatever the object's repr spans
    if len(text) > limit:
        text = text[: limit - 3] + "..."
    return text


class DesignError(ValueError):
    """A design file (or a design built in Python) is invalid.

    Holds every :class:`Problem` found, so that a user fixes them all in one
    pass. ``str(err)`` is the problems' lines joined by newlines: one line per
    bad field.
    """

    def __init__(self, problems: list[Problem] | Problem):
        if isinstance(problems, Problem):
            problems = [problems]
        if not problems:
            raise ValueError("DesignError needs at least one Problem")
        self.problems: list[Problem] = list(problems)
        super().__init__("\n".join(p.line() for p in self.problems))

    @classmethod
    def single(cls, path: str, value: object, expected: str) -> DesignError:
        """Build an error for one field."""
        return cls([Problem(path, value, expected)])

    def lines(self) -> list[str]:
        """One message line per problem."""
        return [p.line() for p in self.problems]


class BuildError(ValueError):
    """A valid design cannot be turned into code for the requested target.

    For example, a fixed-point format that cannot hold the guaranteed range of
    a signal. The message is one line naming the field and the numbers.
    """

    def lines(self) -> list[str]:
        return [str(self)]


class VerdictError(RuntimeError):
    """A computation that ended in a failed verdict rather than on bad input (the QFT synthesis
    finding no admissible controller): one line ``field: got ..., expected ...``; the command line
    prints it and exits 1."""


class ToolchainError(RuntimeError):
    """A compiler, emulator or other external tool failed or is missing."""
