"""The static page: ``index.html`` from the ``metrics.json`` object, readable offline.

No script, no external resource: one inline stylesheet, PNGs beside the page in
``figures/``. Every number on the page is read from the metrics object, so the
page and ``metrics.json`` cannot disagree. Text is escaped; only this module and
:mod:`codegen.report.html_sections` produce markup.
"""

from __future__ import annotations

import html as _html

__all__ = ["Raw", "esc", "table", "figure", "badge", "CSS"]

CSS = """
body { font-family: system-ui, -apple-system, "Segoe UI", sans-serif; margin: 0 auto; max-width: 72rem;
       padding: 1rem 2rem 4rem; color: #1d1d1f; line-height: 1.45; }
h1 { font-size: 1.6rem; margin-bottom: 0.2rem; } h2 { margin-top: 2.5rem; border-bottom: 2px solid #ddd; }
h3 { margin-top: 1.6rem; } .meta { color: #555; font-size: 0.9rem; }
table { border-collapse: collapse; margin: 0.6rem 0 1rem; font-size: 0.88rem; }
th, td { border: 1px solid #ccc; padding: 0.25rem 0.55rem; text-align: left; vertical-align: top; }
th { background: #f3f3f5; } td.num { text-align: right; font-variant-numeric: tabular-nums; white-space: nowrap; }
td.paper, th.paper { background: #fff8e6; } .pass { color: #0a7d2c; font-weight: 600; }
.fail { color: #b3261e; font-weight: 600; } .note { background: #eef4ff; border-left: 4px solid #4a78d0;
padding: 0.5rem 0.9rem; margin: 0.8rem 0; } .missing { background: #fdf0ef; border-left: 4px solid #b3261e;
padding: 0.5rem 0.9rem; } figure { margin: 1rem 0 1.6rem; } figure img { max-width: 100%; height: auto;
border: 1px solid #e3e3e3; } figcaption { font-size: 0.88rem; color: #444; } nav ol { columns: 2; }
code { background: #f3f3f5; padding: 0 0.2rem; }
"""


class Raw(str):
    """Markup that :func:`esc` passes through unchanged."""


def esc(value) -> str:
    """HTML-escape ``value`` (str() of it) unless it is :class:`Raw`."""
    if isinstance(value, Raw):
        return str(value)
    return _html.escape(str(value), quote=True)


def badge(ok: bool, yes: str = "holds", no: str = "does not hold") -> Raw:
    """A coloured verdict."""
    return Raw(f'<span class="{"pass" if ok else "fail"}">{esc(yes if ok else no)}</span>')


def table(headers, rows, *, numeric=(), paper=()) -> str:
    """An HTML table; column indexes in ``numeric`` are right-aligned, in ``paper`` shaded as paper values."""
    def cls(j, base=""):
        names = [base] if base else []
        if j in numeric:
            names.append("num")
        if j in paper:
            names.append("paper")
        return f' class="{" ".join(names)}"' if names else ""

    head = "".join(f"<th{cls(j) if j in paper else ''}>{esc(h)}</th>" for j, h in enumerate(headers))
    body = "".join("<tr>" + "".join(f"<td{cls(j)}>{esc(c)}</td>" for j, c in enumerate(r)) + "</tr>" for r in rows)
    return f"<table><thead><tr>{head}</tr></thead><tbody>{body}</tbody></table>"


def figure(fig: dict) -> str:
    """A figure from ``{name, caption}``: the PNG in ``figures/`` with its caption."""
    src = "figures/" + fig["name"]
    return (f'<figure><img src="{esc(src)}" alt="{esc(fig["caption"])}" loading="eager">'
            f"<figcaption>{esc(fig['caption'])}</figcaption></figure>")
