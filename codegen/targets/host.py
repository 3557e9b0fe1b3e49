"""The host twin of the bare-metal image: the same sources and driver contract, built with the host's C compiler.

It reads and writes exactly the records that :func:`codegen.targets.run_trace`
does, so the target's output can be compared with the host's byte for byte.
Compiled with the same mandatory flags (``-std=c99 -ffp-contract=off -Wall
-Wextra -Werror``); on x86-64 float and double arithmetic is IEEE binary32 /
binary64 through SSE2, with no excess precision.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import tempfile
from dataclasses import dataclass
from pathlib import Path
from collections.abc import Iterable, Mapping, Sequence

from codegen.errors import ToolchainError
from codegen.targets.image import ADAPTER_HEADER, OPT_LEVELS, _check_cflags
from codegen.targets.toolchain import baremetal_dir, run_tool

__all__ = ["HostImage", "build_host", "run_trace_host", "HOST_CFLAGS"]

HOST_CFLAGS = ("-std=c99", "-ffp-contract=off", "-Wall", "-Wextra", "-Werror")


@dataclass(frozen=True)
class HostImage:
    """A host executable ``host_trace TRACE_IN TRACE_OUT`` built from the caller's sources."""

    exe: Path
    cflags: tuple[str, ...]
    build_dir: Path


def build_host(
    sources: Iterable[str | os.PathLike],
    include_dirs: Iterable[str | os.PathLike] = (),
    opt: str = "-O2",
    extra_cflags: Sequence[str] = (),
    *,
    build_dir: str | os.PathLike | None = None,
    defines: Mapping[str, str | int] | None = None,
    cc: str | None = None,
) -> HostImage:
    """Build the host twin with ``cc`` (default: ``$CC`` or ``cc``).

    Raises
    ------
    ValueError
        Bad arguments (as :func:`codegen.targets.build_image`).
    codegen.errors.ToolchainError
        No host compiler, or the build failed.
    """
    if opt not in OPT_LEVELS:
        raise ValueError(f"opt: got {opt!r}, expected one of {', '.join(OPT_LEVELS)}")
    extra = tuple(extra_cflags)
    _check_cflags(extra)
    compiler = cc or os.environ.get("CC") or "cc"
    if shutil.which(compiler) is None:
        raise ToolchainError(f"host C compiler {compiler!r} not found on PATH")
    incs = [Path(d).resolve() for d in include_dirs]
    if not any((d / ADAPTER_HEADER).is_file() for d in incs):
        raise ValueError(f"include_dirs: none holds {ADAPTER_HEADER}")
    out = Path(build_dir) if build_dir is not None else Path(tempfile.mkdtemp(prefix="codegen-host-"))
    out.mkdir(parents=True, exist_ok=True)
    exe = out.resolve() / "host_trace"
    define_flags = tuple(f"-D{k}={v}" for k, v in sorted((defines or {}).items()))
    cflags = HOST_CFLAGS + (opt,) + extra + define_flags
    srcs = [str(Path(s).resolve()) for s in sources] + [str(baremetal_dir() / "host_main.c")]
    run_tool([compiler, *cflags, *(f"-I{d}" for d in incs), *srcs, "-lm", "-o", str(exe)],
             what="host build")
    return HostImage(exe=exe, cflags=cflags, build_dir=out.resolve())


def run_trace_host(host: HostImage, input_bytes: bytes, *, timeout: float = 120.0) -> bytes:
    """Run the host twin over the input records; return the output records."""
    with tempfile.TemporaryDirectory(prefix="codegen-host-run-") as tmp:
        src, dst = Path(tmp) / "trace_in.bin", Path(tmp) / "trace_out.bin"
        src.write_bytes(bytes(input_bytes))
        try:
            proc = subprocess.run([str(host.exe), str(src), str(dst)], capture_output=True,
                                  text=True, timeout=timeout, check=False)
        except subprocess.TimeoutExpired:
            raise ToolchainError(f"host trace run timed out after {timeout} s") from None
        if proc.returncode != 0:
            raise ToolchainError(f"host trace run failed ({proc.returncode}): {proc.stderr.strip()}")
        return dst.read_bytes()
