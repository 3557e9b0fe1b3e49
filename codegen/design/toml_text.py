"""Design documents back to TOML text: what a design built in Python is hashed and parsed from.

A design made from keyword arguments (:func:`codegen.make_design`) goes through the same parser and
validation as a file: its document is written as TOML here, read back by :func:`tomllib.loads`, and
the bytes are what ``Design.sha256`` (the provenance of the generated C) is computed from. The
output is deterministic: keys in the document's order, floats in ``repr`` (shortest round trip).
"""

from __future__ import annotations

import json
import math
import re

__all__ = ["document_to_toml"]

_BARE_KEY = re.compile(r"^[A-Za-z0-9_-]+$")


def _key(k: str) -> str:
    if not isinstance(k, str):
        raise TypeError(f"a design document key must be a string, got {k!r}")
    return k if _BARE_KEY.match(k) else _string(k)


def _string(s: str) -> str:
    # JSON's escapes are TOML basic-string escapes; DEL is a control character TOML also refuses raw.
    return json.dumps(s, ensure_ascii=True).replace("\x7f", "\\u007f")


def _value(v) -> str:
    # exact types: a subclass's repr (numpy's ``np.float64(0.25)``) is not TOML
    if type(v) is bool:
        return "true" if v else "false"
    if type(v) is int:
        return str(v)
    if type(v) is float:
        if math.isnan(v):
            return "nan"
        if math.isinf(v):
            return "inf" if v > 0 else "-inf"
        return repr(v)
    if type(v) is str:
        return _string(v)
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(_value(x) for x in v) + "]"
    if isinstance(v, dict):
        return "{" + ", ".join(f"{_key(k)} = {_value(x)}" for k, x in v.items()) + "}"
    raise TypeError(f"a design document holds numbers, strings, booleans, lists and tables, got {v!r}")


def _table(path: list[str], table: dict, out: list[str]) -> None:
    scalars = [(k, v) for k, v in table.items() if not isinstance(v, dict)]
    tables = [(k, v) for k, v in table.items() if isinstance(v, dict)]
    if path and (scalars or not tables):
        out.append(f"\n[{'.'.join(_key(p) for p in path)}]")
    for k, v in scalars:
        out.append(f"{_key(k)} = {_value(v)}")
    for k, v in tables:
        _table([*path, k], v, out)


def document_to_toml(document: dict) -> str:
    """TOML text whose :func:`tomllib.loads` is ``document``.

    Parameters
    ----------
    document : dict
        Tables (dicts), strings, ints, floats, booleans and lists of them.
    """
    out: list[str] = []
    _table([], document, out)
    return "\n".join(out).lstrip("\n") + "\n"
