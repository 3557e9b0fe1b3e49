"""The controller's shared library (the flat C ABI of ``<name>_<sfx>_abi.h``) through :mod:`ctypes`.

What a Python DAQ program (or a test) does with the library LabVIEW calls: load it, ask the
state's size, create a handle, and call reset, set_shaper and step with scalars.
:class:`AbiController` has the simulator's ``Controller`` shape, so the library runs the
closed loop against the nonlinear plant like the references and the cffi build.
"""

from __future__ import annotations

import ctypes
from pathlib import Path

__all__ = ["AbiController", "load_abi", "ABI_VERSION"]

ABI_VERSION = 1


def _declare(lib, abi: str, real) -> None:
    h = ctypes.c_void_p
    sig = {
        "abi_version": (ctypes.c_uint32, []), "state_bytes": (ctypes.c_uint32, []),
        "period_s": (ctypes.c_double, []), "create": (h, []), "destroy": (None, [h]),
        "init": (ctypes.c_int32, [h, ctypes.c_uint32]), "reset": (None, [h, real, ctypes.c_uint32]),
        "step": (ctypes.c_uint32, [h, real, ctypes.c_uint32]), "set_shaper": (None, [h, ctypes.c_int32]),
        "command": (real, [h]), "status": (ctypes.c_uint32, [h]), "direction": (ctypes.c_uint32, [h]),
    }
    for name, (res, args) in sig.items():
        fn = getattr(lib, f"{abi}_{name}")
        fn.restype = res
        fn.argtypes = args


class AbiController:
    """One controller state in the library (a handle from ``_create``, freed by :meth:`close`)."""

    def __init__(self, lib, abi: str):
        self._lib = lib
        self._abi = abi
        self._handle = getattr(lib, f"{abi}_create")()
        if not self._handle:
            raise MemoryError(f"{abi}_create returned NULL")
        h = ctypes.c_void_p(self._handle)
        self._h = h
        step, reset, shaper = (getattr(lib, f"{abi}_{n}") for n in ("step", "reset", "set_shaper"))
        command, status, direction = (getattr(lib, f"{abi}_{n}") for n in ("command", "status", "direction"))
        self.step = lambda reference, raw: step(h, reference, raw)
        self.reset = lambda reference, raw: reset(h, reference, raw)
        self.set_shaper = lambda enabled: shaper(h, 1 if enabled else 0)
        self._command, self._status, self._direction = command, status, direction

    @property
    def command(self) -> float:
        return self._command(self._h)

    @property
    def status(self) -> int:
        return self._status(self._h)

    @property
    def direction(self) -> int:
        return self._direction(self._h)

    def close(self) -> None:
        if self._handle:
            getattr(self._lib, f"{self._abi}_destroy")(self._h)
            self._handle = None

    def __del__(self):
        self.close()


def load_abi(path: str | Path, abi: str, ctype: str):
    """The library at ``path`` with the ABI's functions declared: ``abi`` the prefix (``<name>_<sfx>``),
    ``ctype`` the reference's and command's C type (``"double"`` or ``"float"``)."""
    lib = ctypes.CDLL(str(path))
    _declare(lib, abi, ctypes.c_double if ctype == "double" else ctypes.c_float)
    version = getattr(lib, f"{abi}_abi_version")()
    if version != ABI_VERSION:
        raise RuntimeError(f"{path}: got ABI version {version}, expected {ABI_VERSION}")
    return lib
