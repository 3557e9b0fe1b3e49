"""Build generated files into a cffi extension and drive it like a reference.

The cdef is the header's API section verbatim (:func:`codegen.emit.render.api_section`),
so the Python side cannot declare anything the header does not. Builds are cached by
content hash (:mod:`codegen.cbuild`).
"""

from __future__ import annotations

from dataclasses import dataclass

from codegen.cbuild import CModule, build_module
from codegen.emit.render import api_section

__all__ = ["GeneratedModule", "load_generated", "CController"]


@dataclass
class GeneratedModule:
    """A compiled target folder and the names needed to call it."""

    module: CModule
    context: dict

    @property
    def ffi(self):
        return self.module.ffi

    @property
    def lib(self):
        return self.module.lib

    def fn(self, block: str):
        """The C function ``<prefix>_<block>_<sfx>``."""
        ctx = self.context
        return getattr(self.lib, f"{ctx['prefix']}_{block}_{ctx['sfx']}")

    def new_state(self):
        return self.ffi.new(f"{self.context['state_type']} *")


def load_generated(files: dict[str, bytes], context: dict, *, extra_flags: tuple[str, ...] = (),
                   name_suffix: str = "", extra_cdef: str = "", extra_source: str = "") -> GeneratedModule:
    """Compile the C files of a generated folder (plus optional test helpers) and import them."""
    text = {k: v.decode() for k, v in files.items()}
    header = text[context["file_h"]]
    cdef = api_section(header) + extra_cdef
    c_files = {k: v for k, v in text.items() if k in context["c_files"]}
    headers = {k: v for k, v in text.items() if k.endswith((".h", ".inc"))}
    source = f'#include "{context["file_h"]}"\n' + extra_source
    mod = build_module(f"gen_{context['prefix']}_{context['sfx']}{name_suffix}", cdef, source, sources=c_files,
                       headers=headers, extra_compile_args=tuple(extra_flags))
    return GeneratedModule(mod, context)


class CController:
    """The compiled block with the simulator's ``Controller`` shape."""

    def __init__(self, gen: GeneratedModule):
        self.gen = gen
        self.s = gen.new_state()
        self._init = gen.fn("init")
        self._reset = gen.fn("reset")
        self._set_shaper = gen.fn("set_shaper")
        self._set_point = gen.fn("set_shaper_point") if gen.context.get("shaper_scheduled") else None
        self.step = self._bind(gen.fn("step"))
        self._command = gen.context["command"]
        self._sign_bit = bool(gen.context.get("sign_bit"))
        self._init(self.s)

    def _bind(self, fn):
        s = self.s

        def step(reference, raw):
            return fn(s, reference, raw)

        return step

    @property
    def command(self) -> float:
        """Command of the last step (plant-input units): the state's field named after the plant input."""
        return getattr(self.s, self._command)

    @property
    def direction(self) -> int:
        """Sign-bit PWM direction of the last step; 0 for another actuator (the state has no such field)."""
        return int(self.s.direction) if self._sign_bit else 0

    @property
    def status(self) -> int:
        return self.s.status

    def init(self) -> None:
        self._init(self.s)

    def reset(self, reference: float, raw: int) -> None:
        self._reset(self.s, reference, raw)

    def set_shaper(self, enabled: bool) -> None:
        self._set_shaper(self.s, bool(enabled))

    def set_shaper_point(self, point: int) -> bool:
        """A scheduled shaper's grid point (``<prefix>_set_shaper_point``); False without a schedule."""
        return bool(self._set_point(self.s, int(point))) if self._set_point is not None else False
