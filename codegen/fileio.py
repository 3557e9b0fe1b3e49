"""Bounded reads and complete writes on open file descriptors (design files, caches, generated folders)."""

from __future__ import annotations

import os

__all__ = ["read_at_most", "write_all"]


def read_at_most(fd: int, limit: int) -> bytes | None:
    """The whole file behind ``fd``, or None when it holds more than ``limit`` bytes.

    Reads at most ``limit + 1`` bytes whatever the file claims to be (a FIFO or a file that grows
    while it is read cannot make this read more). ``OSError`` propagates.
    """
    chunks, size = [], 0
    while size <= limit:
        chunk = os.read(fd, limit + 1 - size)
        if not chunk:
            break
        chunks.append(chunk)
        size += len(chunk)
    return None if size > limit else b"".join(chunks)


def write_all(fd: int, data: bytes) -> None:
    """Write every byte of ``data`` to ``fd`` (short writes resumed) and fsync it. ``OSError`` propagates."""
    view = memoryview(data)
    while view:
        view = view[os.write(fd, view):]
    os.fsync(fd)
