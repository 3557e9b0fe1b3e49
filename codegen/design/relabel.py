"""Modified designs for analysis: the design with some fields replaced, under a derived identity.

A variant is never a rewritten file: :func:`dataclasses.replace` on the validated
:class:`~codegen.design.Design`, its ``sha256`` derived from the design's and the
variant's label so that generated code and build caches never mistake it for the
design itself. Variants lift the ``shaper.max_buffer_samples`` guard to at least
:data:`VARIANT_MAX_BUFFER_SAMPLES` samples: they are analysed (reports, studies), not flashed.
"""

from __future__ import annotations

import hashlib
from dataclasses import replace

__all__ = ["relabel", "with_shaper", "VARIANT_MAX_BUFFER_SAMPLES"]

VARIANT_MAX_BUFFER_SAMPLES = 1 << 15


def relabel(design, label: str, **changes):
    """``design`` with ``changes`` (fields of the Design) under an identity derived from ``label``."""
    digest = hashlib.sha256(f"{design.sha256}:{label}".encode()).hexdigest()
    spec = changes.pop("shaper", design.shaper)
    if spec is not None:
        spec = replace(spec, max_buffer_samples=max(spec.max_buffer_samples, VARIANT_MAX_BUFFER_SAMPLES))
    return replace(design, sha256=digest, description=f"{design.description} [report variant: {label}]",
                   shaper=spec, **changes)


def with_shaper(design, label: str, **shaper_changes):
    """The design with fields of its ``[shaper]`` spec replaced (e.g. ``types=("zv",)``)."""
    return relabel(design, label, shaper=replace(design.shaper, **shaper_changes))
