"""Design variants for the fixed-point tests, made from the built-in design file's text."""

from __future__ import annotations

import re
from importlib import resources

from codegen.design import load_design_text

__all__ = ["builtin_text", "variant", "VARIANTS"]


def builtin_text() -> str:
    return (resources.files("codegen.design") / "builtin" / "pendulum.toml").read_text()


def _set(text: str, key: str, value: str) -> str:
    """Replace the first ``key = ...`` line's value (keeps the comment)."""
    pat = re.compile(rf"^({re.escape(key)}\s*=\s*)([^#\n]*?)(\s*(#.*)?)$", re.M)
    new, n = pat.subn(lambda m: f"{m.group(1)}{value}{m.group(3)}", text, count=1)
    assert n == 1, key
    return new


def _drop_section(text: str, name: str) -> str:
    """Remove ``[name]`` and its sub-tables ``[name.*]``."""
    out, skip = [], False
    for line in text.splitlines(keepends=True):
        m = re.match(r"^\[([^\]]+)\]", line)
        if m:
            skip = m.group(1) == name or m.group(1).startswith(name + ".")
        if not skip:
            out.append(line)
    return "".join(out)


def _add_after(text: str, key: str, line: str) -> str:
    """Insert ``line`` after the first ``key = ...`` line."""
    pat = re.compile(rf"^{re.escape(key)}\s*=.*$", re.M)
    new, n = pat.subn(lambda m: f"{m.group(0)}\n{line}", text, count=1)
    assert n == 1, key
    return new


def variant(name: str, *, sets: dict | None = None, drop: tuple[str, ...] = (), extra: str = "",
            adds: dict | None = None):
    """The built-in design with fields replaced (``{key: toml value text}``), lines added after a key's
    line (``{key: line}``), sections dropped, text appended."""
    text = _set(builtin_text(), "name", f'"{name}"')
    for key, value in (sets or {}).items():
        text = _set(text, key, value)
    for key, line in (adds or {}).items():
        text = _add_after(text, key, line)
    for section in drop:
        text = _drop_section(text, section)
    text += extra
    return load_design_text(text.encode(), f"<test:{name}>")


VARIANTS = {
    # 32-bit counter, sparse shaper sampled every 3 ms, zero-order hold (b0 = 0 sections)
    "wide": dict(sets={"counter_bits": "32", "structure": '"sparse"', "period_s": "0.003", "method": '"zoh"'}),
    # no shaper, matched pole-zero, rounding instead of error feedback, a wider reference range
    "plain": dict(sets={"method": '"matched"', "reference_range": "[-0.55, 0.4]"}, drop=("shaper",),
                  extra="\n[fixed_point]\nerror_feedback = false\nheadroom = 0.5\n"),
    # a controller with a complex pole pair: one biquad, not split
    "cplx": dict(sets={"poles": "[[-23.3, 10.0]]"}),
    # the mirrored delay-line layout: the sparse shaper sampled every 2 ms, each sample stored twice
    "mirrored": dict(sets={"structure": '"sparse"', "period_s": "0.002"}, adds={"structure": 'layout = "mirrored"'}),
}
