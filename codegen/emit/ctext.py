"""Free text from a design file made safe for a C block comment, and the design's provenance label.

The header's provenance block quotes the design's ``description`` and where the
design came from inside ``/* ... */``. Text from a design file is the user's,
so it is escaped, never pasted: :func:`comment_text` returns one line of
printable ASCII in which no comment can end (``*/``) or begin (``/*``, ``//``,
both of which MISRA C also forbids inside a comment), no trigraph can form
(``??/`` is a backslash in C89 to C17 and would splice lines), and no backslash
ends the line. Non-ASCII characters are escaped rather than refused, so that
``Kran für Nutzlast`` still builds (as ``Kran f\\u00fcr Nutzlast``).

:func:`source_label` is what the generated files say about where the design
came from: ``<builtin:NAME>`` for a shipped design, else the file's base name.
The path as spelled on the command line (``A.toml``, ``./A.toml``,
``/home/me/A.toml``) and the working directory must not change the output,
and the design's SHA-256, written beside it, already identifies the content.
"""

from __future__ import annotations

from pathlib import PurePosixPath

__all__ = ["comment_text", "source_label", "source_context", "COMMENT_TEXT_LIMIT", "TRUNCATED"]

COMMENT_TEXT_LIMIT = 200
"""Most characters :func:`comment_text` returns (the escaped text, including :data:`TRUNCATED`)."""

TRUNCATED = " [...]"
"""Appended to a text cut at :data:`COMMENT_TEXT_LIMIT`."""

_PAIRS = frozenset({"*/", "/*", "//", "??"})
"""Two characters that must never be adjacent in the output: comment end, comment starts, trigraph lead-in."""


def _tokens(text: str) -> list[str]:
    """Whitespace runs collapsed to one space; each other character printable ASCII or one escape."""
    out: list[str] = []
    for ch in " ".join(text.split()):
        cp = ord(ch)
        if ch == "\\":
            out.append("\\x5c")     # every backslash written starts an escape: never one at the line end
        elif 0x20 <= cp < 0x7F:
            out.append(ch)
        elif cp < 0x80:
            out.append(f"\\x{cp:02x}")
        elif cp < 0x10000:
            out.append(f"\\u{cp:04x}")
        else:
            out.append(f"\\U{cp:08x}")
    return out


def comment_text(text: str, *, limit: int = COMMENT_TEXT_LIMIT) -> str:
    """``text`` as one line that is safe anywhere inside a C block comment between spaces or line ends.

    Parameters
    ----------
    text : str
        Free text from the design file (any Unicode, any length).
    limit : int, optional
        Most characters of the result; a longer text is cut at a whole character and ends
        with :data:`TRUNCATED`.

    Returns
    -------
    str
        Printable ASCII (0x20 to 0x7E) only. Whitespace runs (newlines included) become one
        space; other control and non-ASCII characters become ``\\xNN``, ``\\uNNNN`` or
        ``\\UNNNNNNNN``, a backslash ``\\x5c``; a space separates any two characters that would
        read ``*/``, ``/*``, ``//`` or ``??``. Neither end is a space.
    """
    tokens: list[str] = []
    for tok in _tokens(text):
        if tokens and (tokens[-1][-1] + tok[0]) in _PAIRS:
            tokens.append(" ")
        tokens.append(tok)
    out = "".join(tokens)
    if len(out) <= limit:
        return out
    kept, size = [], 0
    for tok in tokens:
        if size + len(tok) > limit - len(TRUNCATED):
            break
        kept.append(tok)
        size += len(tok)
    return "".join(kept).rstrip() + TRUNCATED


def source_label(source: str) -> str:
    """Where the design came from, as the generated files record it.

    Parameters
    ----------
    source : str
        :attr:`codegen.design.Design.source`: ``<builtin:NAME>`` or the path as given.

    Returns
    -------
    str
        ``<builtin:NAME>`` unchanged, else the file's base name (``designs/A.toml``,
        ``./designs/A.toml`` and ``/abs/designs/A.toml`` all give ``A.toml``). Not yet
        escaped for C: pass it through :func:`comment_text`.
    """
    if source.startswith("<builtin:"):
        return source
    return PurePosixPath(source).name or source


def source_context(design, target: str) -> dict:
    """The header's provenance lines, escaped for a comment.

    ``source_lines``: where G and F come from (the design file, or the QFT engine with its seed);
    ``build_command``: the command that rebuilds these files (``--design`` named unless it is the default).
    """
    from codegen.design import design_argument
    from codegen.design.synthesized import provenance_lines

    arg = design_argument(source_label(design.source))     # a file by its base name, like the provenance
    option = f"--design {arg} " if arg else ""
    return {"source_lines": [comment_text(line) for line in provenance_lines(design)],
            "build_command": comment_text(f"codegen build {option}--target {target}")}
