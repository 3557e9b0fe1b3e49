"""Render a design's generated files for one target.

:func:`generate` returns ``{file name: bytes}`` for a target folder: the
header and source from the target's templates, the hand-written runtime files
copied verbatim, the build fragments and ``manifest.json`` (the render
context, the file hashes and sizes). Same design in, same bytes out: no
timestamps, sorted JSON keys, ``\\n`` line ends, and nothing that depends on
how the design's path was spelled (the manifest records its base name,
:func:`codegen.emit.ctext.source_label`).

What a template may print is checked as it prints it (:func:`_finalize`):
strings, which the contexts build from validated names, escaped free text
and :mod:`codegen.emit.literals`, and integers that went through ``|fits``
(checked against the C type they initialize) or ``|text`` (prose in a comment).
"""

from __future__ import annotations

import hashlib
import json
from functools import cache

import jinja2

from codegen.design import Design
from codegen.emit.compliance import check_sheet, compliance_doc
from codegen.emit.ctext import source_label
from codegen.emit.literals import fit_int
from codegen.errors import BuildError
from codegen.numeric import TARGET_NAMES, numeric_target
from codegen.resources import templates_dir
from codegen.tables import ControllerTables, controller_tables

__all__ = ["generate", "TARGETS", "api_section", "render_context", "template_env"]

TARGETS = TARGET_NAMES  # every numeric target (codegen.numeric), in registry order
API_BEGIN = "/* BEGIN API"
API_END = "/* END API */"


class _TypedInt(int):
    """An integer a template has checked against the C type it is written into (``|fits``) or marked
    as prose (``|text``); the only integers :func:`_finalize` lets through."""


def _fits(value, ctype: str, what: str):
    """Template filter: ``value`` (an int, or a list of ints) unchanged, checked to fit ``ctype``.

    ``what`` names the C object it initializes, for the message. The contexts check the
    design-driven integers first with design-file field names (:mod:`codegen.emit.layout`); this is
    the net under every integer a template prints into C.
    """
    hint = "a value of the generated C that this design takes out of its C type"
    if isinstance(value, (list, tuple)):
        return [_TypedInt(fit_int(v, ctype, f"{what}[{i}]", hint=hint)) for i, v in enumerate(value)]
    return _TypedInt(fit_int(value, ctype, what, hint=hint))


def _text(value):
    """Template filter: an integer printed in a comment or a string, never compiled as a value."""
    if isinstance(value, bool) or not isinstance(value, int):
        raise TypeError(f"|text takes an int, got {value!r}")
    return _TypedInt(value)


def _finalize(value):
    """Every ``{{ ... }}`` passes here: only text and checked integers reach the C.

    Strings come from the contexts, which escape the design's free text (:mod:`codegen.emit.ctext`)
    and format every real through :mod:`codegen.emit.literals`; an integer must have gone through
    ``|fits(ctype, what)`` or ``|text``. Anything else (a raw int, a float, a bool, None) is a
    template bug.
    """
    if isinstance(value, (str, _TypedInt, jinja2.Undefined)):
        return value
    raise TypeError(f"a template printed {value!r} ({type(value).__name__}): integers go through "
                    f"|fits(ctype, what) or |text, reals through codegen.emit.literals")


@cache
def _env() -> jinja2.Environment:
    env = jinja2.Environment(loader=jinja2.FileSystemLoader(str(templates_dir())), undefined=jinja2.StrictUndefined,
                             keep_trailing_newline=True, autoescape=False, finalize=_finalize)
    env.filters.update(fits=_fits, text=_text)
    return env


def template_env() -> jinja2.Environment:
    """The jinja2 environment of every C template (strict: only text and checked integers print)."""
    return _env()


def render_context(design: Design, target: str, tables: ControllerTables | None = None) -> dict:
    """The plain-data context the target's templates render."""
    t = numeric_target(target, "target")
    tables = tables or controller_tables(design)
    if t.fixed:
        from codegen.emit.fixed_context import fixed_render_context

        return fixed_render_context(design, t.name, tables)
    from codegen.emit.float_context import float_context

    return float_context(design, tables, t.name)


def api_section(header: str) -> str:
    """The declarations between the header's BEGIN API and END API markers (the cffi cdef)."""
    start = header.index(API_BEGIN)
    start = header.index("\n", start) + 1
    end = header.index(API_END)
    return header[start:end]


def generate(design: Design, target: str, tables: ControllerTables | None = None, *,
             compliance: dict | None = None) -> dict[str, bytes]:
    """All files of ``DIR/<design>/<target>/`` as {name: bytes}.

    A design with a synthesized G or F also gets ``synthesized.json``, the synthesis record
    (:class:`codegen.design.synthesized.SynthesisRecord`), and says so in the header's provenance block.
    ``compliance``, a measured sheet (:func:`codegen.proof.compliance.compliance_sheet`), goes into
    the header's comment and the manifest (it changes no code).
    """
    if not design.resolved:
        raise BuildError("design: got a design with an unresolved synthesized controller or prefilter, expected one "
                         "resolved by codegen.design.synthesized.resolve_sources (load_design does it)")
    ctx = render_context(design, target, tables)
    if compliance is not None:
        check_sheet(compliance, ctx)
    ctx["compliance_doc"] = compliance_doc(ctx, compliance)
    env = _env()
    family = ctx.get("family", "float")
    files: dict[str, str] = {
        ctx["file_h"]: env.get_template(f"{family}/header.h.j2").render(ctx),
        ctx["file_c"]: env.get_template(f"{family}/source.c.j2").render(ctx),
        "build.mk": env.get_template(f"{family}/build.mk.j2").render(ctx),
        "build.cmake": env.get_template(f"{family}/build.cmake.j2").render(ctx),
    }
    runtime = templates_dir() / "runtime"
    for name in ctx["runtime_files"]:
        files[name] = (runtime / name).read_text()
    out = {name: text.encode() for name, text in files.items()}
    if design.synthesis is not None:
        # the QFT engine's G and F this C was built from: `codegen check` takes the committed one as the result
        from codegen.design.synthesis_record import RECORD_FILE

        out[RECORD_FILE] = design.synthesis.to_bytes()
    manifest = {
        "generator": "codegen", "generator_version": ctx["generator_version"], "target": target,
        "design": {"name": design.name, "source": source_label(design.source), "sha256": design.sha256},
        "files": {name: hashlib.sha256(data).hexdigest() for name, data in sorted(out.items())},
        "sizes": {"state_bytes": ctx["state_bytes"], "const_table_bytes": ctx["const_table_bytes"]},
        "context": ctx,
    }
    if compliance is not None:
        manifest["compliance"] = compliance
    if design.synthesis is not None:
        manifest["design"]["sources"] = {"controller": design.controller_source, "prefilter": design.prefilter_source}
    out["manifest.json"] = (json.dumps(manifest, indent=2, sort_keys=True) + "\n").encode()
    return out
