"""Finding and running the external tools: the GNU Arm Embedded toolchain and QEMU.

Debian packages (a fresh machine installs them with ``apt-get install``):
``gcc-arm-none-eabi`` (compiler, pulls in ``binutils-arm-none-eabi``),
``libnewlib-arm-none-eabi`` (the C library with rdimon semihosting) and
``qemu-system-arm`` (the emulator).
"""

from __future__ import annotations

import functools
import os
import shutil
import subprocess
from pathlib import Path
from collections.abc import Sequence

from codegen.errors import ToolchainError

__all__ = [
    "DEBIAN_PACKAGES",
    "PREFIX",
    "tool",
    "run_tool",
    "toolchain_available",
    "versions",
    "baremetal_dir",
]

DEBIAN_PACKAGES = ("gcc-arm-none-eabi", "libnewlib-arm-none-eabi", "qemu-system-arm")
PREFIX = "arm-none-eabi-"
QEMU = "qemu-system-arm"
_REQUIRED = ("gcc", "objdump")


def tool(name: str) -> str:
    """Absolute path of a tool: ``"gcc"`` -> ``arm-none-eabi-gcc``; ``"qemu"`` -> ``qemu-system-arm``.

    Raises
    ------
    ToolchainError
        When the tool is not on PATH; the message names the Debian packages.
    """
    exe = QEMU if name == "qemu" else PREFIX + name
    found = shutil.which(exe)
    if found is None:
        raise ToolchainError(
            f"{exe} not found on PATH; install the Debian packages {' '.join(DEBIAN_PACKAGES)}"
        )
    return found


def run_tool(
    cmd: Sequence[str | os.PathLike],
    *,
    cwd: str | os.PathLike | None = None,
    timeout: float | None = 120.0,
    what: str | None = None,
) -> subprocess.CompletedProcess:
    """Run a tool, capture its output, raise :class:`ToolchainError` when it fails.

    The message holds the command line and the tool's stderr.
    """
    argv = [str(c) for c in cmd]
    label = what or Path(argv[0]).name
    try:
        proc = subprocess.run(
            argv, cwd=cwd, capture_output=True, text=True, timeout=timeout, check=False
        )
    except FileNotFoundError as exc:
        raise ToolchainError(f"{label}: cannot run {argv[0]}: {exc}") from None
    except subprocess.TimeoutExpired:
        raise ToolchainError(f"{label}: timed out after {timeout} s: {' '.join(argv)}") from None
    if proc.returncode != 0:
        raise ToolchainError(
            f"{label} failed (exit status {proc.returncode}): {' '.join(argv)}\n"
            f"{proc.stderr.strip()}"
        )
    return proc


@functools.lru_cache(maxsize=1)
def toolchain_available() -> tuple[bool, str]:
    """Whether the cross toolchain, newlib's rdimon and QEMU can be used here.

    Returns
    -------
    (bool, str)
        ``(True, "")`` when every tool is found, else ``(False, reason)`` where the
        reason names what is missing and the Debian packages that bring it.
    """
    missing = [PREFIX + t for t in _REQUIRED if shutil.which(PREFIX + t) is None]
    if shutil.which(QEMU) is None:
        missing.append(QEMU)
    if missing:
        return False, (
            f"not found on PATH: {', '.join(missing)} "
            f"(Debian packages: {' '.join(DEBIAN_PACKAGES)})"
        )
    try:
        proc = subprocess.run(
            [PREFIX + "gcc", "-print-file-name=rdimon.specs"],
            capture_output=True, text=True, timeout=30, check=False,
        )
    except (OSError, subprocess.TimeoutExpired) as exc:
        return False, f"{PREFIX}gcc does not run: {exc}"
    if proc.returncode != 0 or not os.path.isabs(proc.stdout.strip()):
        return False, (
            "newlib's rdimon.specs not found by arm-none-eabi-gcc "
            "(Debian package: libnewlib-arm-none-eabi)"
        )
    return True, ""


@functools.lru_cache(maxsize=1)
def versions() -> dict[str, str]:
    """First version line of the compiler, binutils and QEMU, for reports."""
    out = {}
    for key, argv in (
        ("gcc", [tool("gcc"), "--version"]),
        ("binutils", [tool("objdump"), "--version"]),
        ("qemu", [tool("qemu"), "--version"]),
    ):
        out[key] = run_tool(argv).stdout.splitlines()[0].strip()
    return out


def baremetal_dir() -> Path:
    """Folder of the hand-written bare-metal image sources (``templates/baremetal``).

    Installed, it is the package data folder ``codegen/templates/baremetal``; in a
    source checkout, ``templates/baremetal`` at the top of the repository.
    """
    try:
        from importlib.resources import files

        path = Path(str(files("codegen.templates") / "baremetal"))
        if path.is_dir():
            return path
    except (ModuleNotFoundError, TypeError):
        pass
    path = Path(__file__).resolve().parents[2] / "templates" / "baremetal"
    if not path.is_dir():
        raise ToolchainError(f"bare-metal image sources not found (looked in {path})")
    return path
