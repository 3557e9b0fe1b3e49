"""The result of a QFT synthesis for one design, as it is cached and committed (``synthesized.json``).

:mod:`codegen.design.synthesized` computes, reads back and validates it; this module holds only the
value and its canonical bytes, so that :class:`codegen.design.schema.Design` can name its type.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field

from codegen.lti import TF

__all__ = ["SynthesisRecord", "RECORD_FORMAT", "RECORD_FILE"]

RECORD_FORMAT = "codegen-synthesis-1"
RECORD_FILE = "synthesized.json"
"""Name of the record in a generated target folder."""


@dataclass(frozen=True)
class SynthesisRecord:
    """The QFT engine's G and F for one design, as cached and committed.

    Attributes
    ----------
    key : str
        :func:`codegen.design.synthesized.record_key` of the design (hex SHA-256).
    design_sha256 : str
        SHA-256 of the design file's bytes.
    generator_version : str
        The codegen version that synthesized it.
    settings : dict
        The ``[qft.synthesis]`` and ``[qft.prefilter]`` options used, JSON values
        (:func:`codegen.design.synthesized.expected_settings`).
    controller, prefilter : TF or None
        The synthesized G(s) and F(s); None for the one that comes from the design file.
    """

    key: str
    design_sha256: str
    generator_version: str
    settings: dict = field(hash=False)        # a dict: the key, which hashes the design file, stands for it
    controller: TF | None = None
    prefilter: TF | None = None

    def to_dict(self) -> dict:
        return {"format": RECORD_FORMAT, "key": self.key, "design_sha256": self.design_sha256,
                "generator_version": self.generator_version, "settings": self.settings,
                "controller": None if self.controller is None else self.controller.to_dict(),
                "prefilter": None if self.prefilter is None else self.prefilter.to_dict()}

    def to_bytes(self) -> bytes:
        """Canonical JSON (sorted keys, shortest round-trip floats, ``\\n`` line ends): one record, one byte string."""
        return (json.dumps(self.to_dict(), indent=2, sort_keys=True, allow_nan=False) + "\n").encode()
