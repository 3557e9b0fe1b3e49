"""Compile C into a Python extension with cffi (API mode), cached by content hash.

Used for the generated controller C (equivalence tests, ``codegen verify``) and
for the plant kernel of the simulator. The build directory is named after a
SHA-256 of everything that determines the binary (module name, cdef, sources,
flags, compiler, Python and cffi versions), so a repeated run imports the
existing extension instead of recompiling, and two processes building the same
module at once cannot see a half-written file (the finished extension is moved
into place with an atomic rename).

Floating-point flags: every build gets ``-ffp-contract=off`` (GCC contracts
``a*b + c`` into a fused multiply-add by default in GNU C modes and ignores the
``FP_CONTRACT`` pragma) and never ``-ffast-math``. Python's own CFLAGS add
``-fwrapv``; fixed-point builds override it with ``-fno-wrapv`` so that the
sanitizer sees signed overflow.
"""

from __future__ import annotations

import hashlib
import importlib.machinery
import importlib.util
import os
import subprocess
import sys
import tempfile
from dataclasses import dataclass, field
from functools import cache
from pathlib import Path
from typing import Any

from codegen.errors import BuildError, ToolchainError
from codegen.fsfaults import fs_problem

__all__ = ["CModule", "build_module", "cache_dir", "compiler_version", "FLOAT_FLAGS", "WARNING_FLAGS"]

FLOAT_FLAGS = ("-O2", "-ffp-contract=off", "-fno-fast-math")
WARNING_FLAGS = ("-std=c99", "-Wall", "-Wextra", "-Wpedantic", "-Wconversion", "-Wshadow")


def cache_dir() -> Path:
    """Root of the build cache: ``$CODEGEN_CACHE_DIR`` or ``~/.cache/codegen``."""
    root = os.environ.get("CODEGEN_CACHE_DIR")
    if root:
        return Path(root)
    return Path(os.environ.get("XDG_CACHE_HOME", Path.home() / ".cache")) / "codegen"


@cache
def compiler_version(cc: str) -> str:
    """The first line of ``cc --version`` (part of every build's cache key)."""
    return _compiler_version(cc)


@cache
def _compiler_version(cc: str) -> str:
    try:
        out = subprocess.run([cc, "--version"], capture_output=True, text=True, check=True).stdout
    except (OSError, subprocess.CalledProcessError) as exc:
        raise ToolchainError(f"C compiler {cc!r} not usable: {exc}") from None
    return out.splitlines()[0] if out else cc


@dataclass
class CModule:
    """A compiled cffi module: its ``ffi`` and ``lib`` objects and where it lives."""

    name: str
    ffi: Any               # cffi.FFI (cffi has no type information)
    lib: Any               # the compiled extension: its C functions as attributes
    path: Path
    compiled: bool = field(default=False)  # True if this call compiled it (False: cache hit)


def build_module(name: str, cdef: str, source: str, *, sources: dict[str, str] | None = None,
                 headers: dict[str, str] | None = None, include_dirs: tuple[str, ...] = (),
                 extra_compile_args: tuple[str, ...] = (),
                 extra_link_args: tuple[str, ...] = (), env: dict[str, str] | None = None) -> CModule:
    """Compile (or reuse) a cffi API-mode extension and import it.

    Parameters
    ----------
    name : str
        Base name of the extension module (a Python identifier).
    cdef : str
        Declarations for cffi.
    source : str
        The C text of the module body (``ffi.set_source``).
    sources : dict, optional
        Extra C files ``{file name: text}`` written beside the module and compiled with it.
    headers : dict, optional
        Files ``{file name: text}`` written beside the module but not compiled (headers, includes).
    include_dirs, extra_compile_args, extra_link_args : tuple of str
    env : dict, optional
        Extra environment for the compiler (for example ``CC``).
    """
    import cffi

    sources = dict(sources or {})
    headers = dict(headers or {})
    cc = (env or {}).get("CC") or os.environ.get("CC", "gcc")
    flags = tuple(FLOAT_FLAGS) + tuple(extra_compile_args)
    h = hashlib.sha256()
    for part in (name, cdef, source, repr(sorted(sources.items())), repr(sorted(headers.items())), repr(include_dirs),
                 repr(flags), repr(extra_link_args), _compiler_version(cc), sys.version, cffi.__version__,
                 repr(sorted((env or {}).items()))):
        h.update(part.encode())
        h.update(b"\0")
    for inc in include_dirs:
        for hdr in sorted(Path(inc).glob("*.h")):
            h.update(hdr.name.encode())
            h.update(hdr.read_bytes())
    key = h.hexdigest()[:20]
    modname = f"_{name}_{key}"
    folder = cache_dir() / "cffi" / key
    suffix = importlib.machinery.EXTENSION_SUFFIXES[0]
    target = folder / f"{modname}{suffix}"
    compiled = False
    if not target.exists():
        try:
            _compile(name, cdef, source, sources, headers, include_dirs, flags, extra_link_args, env, modname,
                     folder, target)
        except OSError as exc:  # the cache folder cannot be made or written: one line, not a traceback
            raise BuildError(fs_problem(cache_dir(), exc, "a writable folder for the C build cache (set by "
                                                           "CODEGEN_CACHE_DIR)").line()) from None
        compiled = True
    spec = importlib.util.spec_from_file_location(modname, target)
    module = sys.modules.get(modname)
    if module is None:
        assert spec is not None and spec.loader is not None     # an extension module file: always loadable
        module = importlib.util.module_from_spec(spec)
        spec.loader.exec_module(module)
        sys.modules[modname] = module
    return CModule(name=name, ffi=module.ffi, lib=module.lib, path=target, compiled=compiled)


def _compile(name, cdef, source, sources, headers, include_dirs, flags, extra_link_args, env, modname, folder,
             target) -> None:
    """Compile the module in a scratch folder inside ``folder`` and move the extension to ``target``."""
    import cffi

    folder.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(dir=folder) as tmp:
        for fname, text in {**headers, **sources}.items():
            (Path(tmp) / fname).write_text(text)
        ffi = cffi.FFI()
        ffi.cdef(cdef)
        ffi.set_source(modname, source, sources=[str(Path(tmp) / f) for f in sources],
                       include_dirs=[tmp, *include_dirs], extra_compile_args=list(flags),
                       extra_link_args=list(extra_link_args))
        old_env = {k: os.environ.get(k) for k in (env or {})}
        try:
            os.environ.update(env or {})
            built = ffi.compile(tmpdir=tmp, verbose=False)
        except Exception as exc:  # distutils raises CompileError/LinkError (not builtins we can name here)
            raise ToolchainError(f"cffi build of {name} failed: {exc}") from None
        finally:
            for k, v in old_env.items():
                if v is None:
                    os.environ.pop(k, None)
                else:
                    os.environ[k] = v
        os.replace(built, target)
