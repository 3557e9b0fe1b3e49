"""Field-by-field validation of a parsed TOML document.

A :class:`Reader` wraps one table of the design file and knows its dotted path.
Section parsers ask it for typed fields (``reader.number("m", unit="kg", gt=0)``);
every bad field is recorded as a :class:`~codegen.errors.Problem` in a list
shared by the whole document and the parser carries on, so that one run reports
every problem. A bad field reads as ``None``; parsers must not compute with the
values until :meth:`Reader.raise_if_problems` has passed.

Keys that no parser asked for are reported by :meth:`Reader.finish` as
unknown keys: a misspelt field never goes silently unused.
"""

from __future__ import annotations

import math
import re
from collections.abc import Iterable, Mapping, Sequence
from typing import Any, TypeGuard

from codegen.errors import DesignError, Problem

__all__ = ["Reader", "REQUIRED", "is_finite_number"]


class _Required:
    def __repr__(self) -> str:
        return "REQUIRED"


REQUIRED: Any = _Required()


def _is_number(value: object) -> TypeGuard[int | float]:
    return isinstance(value, (int, float)) and not isinstance(value, bool)


def is_finite_number(value: object) -> bool:
    """Whether ``value`` is an int or float (not a bool) that converts to a finite float.

    TOML integers are unbounded: one beyond the float range (about 1.8e308) is
    not a number the engines can use, and ``math.isfinite`` would raise
    OverflowError on it rather than answer.
    """
    if not _is_number(value):
        return False
    try:
        return math.isfinite(float(value))
    except OverflowError:
        return False


def _bounds_text(gt, ge, lt, le, *, exact: bool = False) -> str:
    """``> 0 and <= 1e+06``; ``exact`` prints integer bounds in full (16777216, not 1.67772e+07)."""
    def fmt(v) -> str:
        return str(v) if exact and isinstance(v, int) else f"{v:g}"

    parts = []
    if gt is not None:
        parts.append(f"> {fmt(gt)}")
    if ge is not None:
        parts.append(f">= {fmt(ge)}")
    if lt is not None:
        parts.append(f"< {fmt(lt)}")
    if le is not None:
        parts.append(f"<= {fmt(le)}")
    return " and ".join(parts)


def _in_bounds(x: float, gt, ge, lt, le) -> bool:
    return not (
        (gt is not None and not x > gt)
        or (ge is not None and not x >= ge)
        or (lt is not None and not x < lt)
        or (le is not None and not x <= le)
    )


class Reader:
    """Typed, path-aware access to one table of the design document.

    Parameters
    ----------
    data : Mapping
        The table, as returned by :mod:`tomllib`.
    path : str
        Dotted path of the table in the document ("" for the root).
    problems : list of Problem, optional
        Shared list that collects problems; a new one is made for the root.
    """

    def __init__(self, data: Mapping[str, Any], path: str = "", problems: list[Problem] | None = None):
        self._data = data
        self.path = path
        self.problems: list[Problem] = [] if problems is None else problems
        self._used: set[str] = set()
        self._children: list[Reader] = []

    # ----------------------------------------------------------------- basics
    def field_path(self, key: str | int) -> str:
        """Dotted path of a key (or ``[i]`` index) under this table."""
        if isinstance(key, int):
            return f"{self.path}[{key}]"
        return f"{self.path}.{key}" if self.path else key

    def has(self, key: str) -> bool:
        """Whether the key is present (does not mark it used)."""
        return key in self._data

    def keys(self) -> list[str]:
        return list(self._data.keys())

    def problem(self, key: str | None, value: object, expected: str) -> None:
        """Record a problem with a field of this table (``key=None``: the table itself)."""
        path = self.path if key is None else self.field_path(key)
        self.problems.append(Problem(path or "<root>", value, expected))

    def _get(self, key: str, default, expected: str):
        self._used.add(key)
        if key in self._data:
            return True, self._data[key]
        if default is REQUIRED:
            self.problems.append(Problem(self.field_path(key), Problem.MISSING, expected))
            return False, None
        return False, default

    # ---------------------------------------------------------------- scalars
    def number(self, key: str, *, unit: str, default=REQUIRED, gt=None, ge=None, lt=None, le=None) -> float | None:
        """A finite real number with a unit, optionally bounded."""
        bounds = _bounds_text(gt, ge, lt, le)
        expected = f"a number{(' ' + bounds) if bounds else ''} ({unit})"
        present, value = self._get(key, default, expected)
        if not present:
            return value
        if not is_finite_number(value) or not _in_bounds(float(value), gt, ge, lt, le):
            self.problem(key, value, expected)
            return None
        return float(value)

    def integer(self, key: str, *, unit: str = "", default=REQUIRED, ge=None, le=None,
                choices: Sequence[int] | None = None) -> int | None:
        """An integer, optionally bounded or from a fixed set."""
        if choices is not None:
            expected = "one of " + ", ".join(str(c) for c in choices)
        else:
            bounds = _bounds_text(None, ge, None, le, exact=True)
            expected = f"an integer{(' ' + bounds) if bounds else ''}"
        if unit:
            expected += f" ({unit})"
        present, value = self._get(key, default, expected)
        if not present:
            return value
        ok = isinstance(value, int) and not isinstance(value, bool)
        if ok and choices is not None:
            ok = value in choices
        if ok and not _in_bounds(value, None, ge, None, le):
            ok = False
        if not ok:
            self.problem(key, value, expected)
            return None
        return int(value)

    def boolean(self, key: str, *, default=REQUIRED) -> bool | None:
        expected = "true or false"
        present, value = self._get(key, default, expected)
        if not present:
            return value
        if not isinstance(value, bool):
            self.problem(key, value, expected)
            return None
        return value

    def string(self, key: str, *, default=REQUIRED, choices: Iterable[str] | None = None, pattern: str | None = None,
               what: str = "a string") -> str | None:
        """A string, optionally one of ``choices`` or matching ``pattern``."""
        choices = list(choices) if choices is not None else None
        if choices is not None:
            expected = "one of " + ", ".join(repr(c) for c in choices)
        else:
            expected = what
        present, value = self._get(key, default, expected)
        if not present:
            return value
        ok = isinstance(value, str)
        if ok and choices is not None:
            ok = value in choices
        if ok and pattern is not None:
            ok = re.fullmatch(pattern, value) is not None
        if not ok:
            self.problem(key, value, expected)
            return None
        return value

    # ------------------------------------------------------------------ lists
    def number_list(self, key: str, *, unit: str, default=REQUIRED, min_len: int = 0, max_len: int | None = None,
                    gt=None, ge=None, lt=None, le=None, increasing: bool = False) -> list[float] | None:
        """A list of finite numbers, each bounded, optionally strictly increasing."""
        bounds = _bounds_text(gt, ge, lt, le)
        size = f"at least {min_len} " if min_len else ""
        if max_len is not None and max_len == min_len:
            size = f"exactly {min_len} "
        elif max_len is not None:
            size = f"at least {min_len} and at most {max_len} " if min_len else f"at most {max_len} "
        order = ", strictly increasing" if increasing else ""
        expected = f"a list of {size}numbers{(' ' + bounds) if bounds else ''}{order} ({unit})"
        present, value = self._get(key, default, expected)
        if not present:
            return value
        ok = isinstance(value, list) and len(value) >= min_len and (max_len is None or len(value) <= max_len)
        if ok:
            ok = all(is_finite_number(v) and _in_bounds(float(v), gt, ge, lt, le) for v in value)
        if ok and increasing:
            ok = all(b > a for a, b in zip(value, value[1:]))
        if not ok:
            self.problem(key, value, expected)
            return None
        return [float(v) for v in value]

    def raw(self, key: str, *, default=REQUIRED, expected: str = "a value") -> Any:
        """The value as parsed, unchecked (for fields with their own parser)."""
        _, value = self._get(key, default, expected)
        return value

    # ----------------------------------------------------------------- tables
    def section(self, key: str, *, required: bool = True) -> Reader | None:
        """A sub-table as a child reader (``None`` if absent and optional, or not a table)."""
        expected = "a table"
        present, value = self._get(key, REQUIRED if required else None, expected)
        if not present:
            return None
        if not isinstance(value, Mapping):
            self.problem(key, value, expected)
            return None
        child = Reader(value, self.field_path(key), self.problems)
        self._children.append(child)
        return child

    def table_list(self, key: str, *, default=REQUIRED, min_len: int = 0) -> list[Reader] | None:
        """An array of tables (``[[key]]`` or a list of inline tables), one reader each."""
        expected = f"a list of {f'at least {min_len} ' if min_len else ''}tables"
        present, value = self._get(key, default, expected)
        if not present:
            return value
        if not isinstance(value, list) or len(value) < min_len or not all(isinstance(v, Mapping) for v in value):
            self.problem(key, value, expected)
            return None
        readers = [Reader(v, f"{self.field_path(key)}[{i}]", self.problems) for i, v in enumerate(value)]
        self._children.extend(readers)
        return readers

    # -------------------------------------------------------------- finishing
    def finish(self) -> None:
        """Report keys nobody asked for, in this table and every child read from it."""
        for key in self._data:
            if key not in self._used:
                self.problems.append(Problem(self.field_path(key), self._data[key], "no such key (unknown key)"))
        for child in self._children:
            child.finish()
        self._children = []

    def raise_if_problems(self) -> None:
        """Raise :class:`DesignError` with every problem collected so far."""
        if self.problems:
            raise DesignError(list(self.problems))
