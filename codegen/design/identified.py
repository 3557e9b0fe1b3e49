"""Identified modes written into a design file's ``[shaper]`` table, the rest of the file kept byte for byte.

``codegen identify --write`` puts the modes it fitted into the file the user named: ``mode_source =
"identified"``, ``explicit_modes`` and the trace's SHA-256 (``identified_trace_sha256``) replace those
keys of the ``[shaper]`` table (wherever they stand in it, a multi-line array included) and are written
right under its header; every other line, comment and blank of the file is left as it was (the replaced
lines go with their comments, a multi-line ``explicit_modes`` array's included). The new text must read
back as a valid design before it is written.
"""

from __future__ import annotations

import re
import tomllib

from codegen.errors import DesignError, Problem

__all__ = ["with_identified_modes", "KEYS"]

KEYS = ("mode_source", "explicit_modes", "identified_trace_sha256")
_HEADER = re.compile(r"^\s*\[\s*shaper\s*\]\s*(#.*)?$")
_ANY_HEADER = re.compile(r"^\s*\[")
_KEY = re.compile(r"^\s*(?P<key>[A-Za-z0-9_-]+|\"[^\"]*\"|'[^']*')\s*=")


def _depth_change(line: str) -> int:
    """Net ``[`` minus ``]`` of a TOML line outside strings and comments."""
    depth, quote, i = 0, None, 0
    while i < len(line):
        c = line[i]
        if quote:
            if c == "\\" and quote == '"':
                i += 1
            elif line.startswith(quote, i):
                quote = None
        elif c in "\"'":
            quote = c
        elif c == "#":
            break
        elif c == "[":
            depth += 1
        elif c == "]":
            depth -= 1
        i += 1
    return depth


def with_identified_modes(text: str, modes, trace_sha256: str, *, path: str = "design") -> str:
    """``text`` with its ``[shaper]`` table's modes replaced by ``modes`` (objects with ``wn_rad_s`` and
    ``zeta``) identified from the trace of digest ``trace_sha256``.

    Raises DesignError (one problem at ``path``) when the file has no ``[shaper]`` table header to write into.
    """
    # Lines end at "\n" only: str.splitlines also breaks at U+2028 and NEL, which a TOML comment may hold.
    lines = re.findall(r"[^\n]*\n|[^\n]+", text)
    try:
        doc = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise DesignError([Problem(path, str(exc)[:80], "a design file that reads as TOML")]) from None
    starts = [i for i, ln in enumerate(lines) if _HEADER.match(ln)]
    if "shaper" not in doc or len(starts) != 1:
        raise DesignError([Problem(f"{path}.shaper", Problem.MISSING if "shaper" not in doc else "not a [shaper] "
                                   "table header", "a [shaper] table (a line [shaper]) to write the identified "
                                                   "modes into")])
    if isinstance(doc["shaper"], dict) and "schedule" in doc["shaper"]:
        # identified modes are one operating point's; a scheduled shaper computes its modes at every grid value
        raise DesignError([Problem(f"{path}.shaper.schedule", doc["shaper"]["schedule"].get("parameter", "a table")
                                   if isinstance(doc["shaper"]["schedule"], dict) else "a table",
                                   "no [shaper.schedule] in a file identified modes are written into (a "
                                   "scheduled shaper is designed at the modes computed at each value; remove "
                                   "the table to shape from the identified modes)")])
    start = starts[0]
    end, depth = len(lines), 0
    for i in range(start + 1, len(lines)):
        if depth == 0 and _ANY_HEADER.match(lines[i]):      # the next table (not a line inside an array)
            end = i
            break
        depth += _depth_change(lines[i])
    kept, i = [], start + 1
    while i < end:
        m = _KEY.match(lines[i])
        if m and m["key"].strip("\"'") in KEYS:
            depth = _depth_change(lines[i])
            i += 1
            while depth > 0 and i < end:        # a multi-line array of the dropped key
                depth += _depth_change(lines[i])
                i += 1
            continue
        kept.append(lines[i])
        i += 1
    newline = "\r\n" if lines[start].endswith("\r\n") else "\n"
    entries = ", ".join(f"{{ wn_rad_s = {float(m.wn_rad_s)!r}, zeta = {float(m.zeta)!r} }}" for m in modes)
    block = [f'mode_source = "identified"{newline}',
             f"explicit_modes = [{entries}]{newline}",
             f'identified_trace_sha256 = "{trace_sha256}"{newline}']
    head = lines[start] if lines[start].endswith(("\n", "\r\n")) else lines[start] + newline
    out = "".join(lines[:start] + [head] + block + kept + lines[end:])
    try:
        tomllib.loads(out)
    except tomllib.TOMLDecodeError:
        # the keys were written in a form this line editor does not rewrite ([[shaper.explicit_modes]] tables,
        # quoted or dotted keys): refuse rather than guess
        raise DesignError([Problem(f"{path}.shaper", "keys in another form", "a [shaper] table whose mode_source, "
                                   "explicit_modes and identified_trace_sha256 (if any) are plain keys of it, "
                                   "explicit_modes an inline array (not [[shaper.explicit_modes]] tables)")]) from None
    return out
