"""The user's cache of QFT synthesis results: one small JSON file per design hash.

``$CODEGEN_CACHE_DIR/synthesis/<key>.json`` (the same root as the C build cache,
:func:`codegen.cbuild.cache_dir`: ``$CODEGEN_CACHE_DIR``, else
``$XDG_CACHE_HOME/codegen``, else ``~/.cache/codegen``). The cache only saves
time: a folder that cannot be made or used, or an entry that cannot be read
or written, means "no cache", never an error. Its content is untrusted input
like a design file, parsed and validated by
:func:`codegen.design.synthesized.parse_record`; this module only moves
bounded bytes in and out without following symbolic links:

* the ``synthesis`` folder is opened with ``O_NOFOLLOW`` and used only when it
  is a directory owned by this user and not writable by group or others
  (someone else's folder could plant a controller);
* an entry is opened with ``O_NOFOLLOW`` relative to that folder, must be a
  regular file owned by this user of at most :data:`MAX_ENTRY_BYTES`;
* an entry is written into a new temporary file (``O_EXCL``, mode 0600) in the
  folder and renamed over the old one, so a reader sees the old or the new
  bytes, never part of them.
"""

from __future__ import annotations

import os
import re
import secrets
import stat
from pathlib import Path

from codegen.cbuild import cache_dir
from codegen.fileio import read_at_most, write_all

__all__ = ["cache_folder", "read_entry", "write_entry", "MAX_ENTRY_BYTES"]

MAX_ENTRY_BYTES = 1 << 16
"""Largest cache entry read (bytes): a record is about 2 KiB (two filters of order <= 20 and the settings)."""

_KEY = re.compile(r"[0-9a-f]{64}")
_CLOEXEC = getattr(os, "O_CLOEXEC", 0)
_NOFOLLOW = getattr(os, "O_NOFOLLOW", 0)


def cache_folder() -> Path:
    """Where the synthesis results are kept (the folder need not exist)."""
    return cache_dir() / "synthesis"


def _entry_name(key: str) -> str:
    if not _KEY.fullmatch(key):
        raise ValueError(f"a cache key is 64 lower-case hex digits, got {key!r}")
    return f"{key}.json"


def _ours(st: os.stat_result) -> bool:
    return not hasattr(os, "geteuid") or st.st_uid == os.geteuid()


def _open_folder(create: bool) -> int | None:
    """A descriptor of the cache folder, or None when there is none usable."""
    folder = cache_folder()
    try:
        if create:
            os.makedirs(folder, mode=0o700, exist_ok=True)
        fd = os.open(folder, os.O_RDONLY | getattr(os, "O_DIRECTORY", 0) | _NOFOLLOW | _CLOEXEC)
    except OSError:
        return None
    try:
        st = os.fstat(fd)
    except OSError:
        os.close(fd)
        return None
    if not stat.S_ISDIR(st.st_mode) or not _ours(st) or st.st_mode & 0o022:
        os.close(fd)
        return None
    return fd


def read_entry(key: str) -> bytes | None:
    """The cached bytes for ``key``, or None (no entry, or one that is not a small regular file of ours)."""
    name = _entry_name(key)
    dfd = _open_folder(create=False)
    if dfd is None:
        return None
    try:
        fd = os.open(name, os.O_RDONLY | _NOFOLLOW | getattr(os, "O_NONBLOCK", 0) | _CLOEXEC, dir_fd=dfd)
    except OSError:
        os.close(dfd)
        return None
    try:
        st = os.fstat(fd)
        if not stat.S_ISREG(st.st_mode) or not _ours(st) or st.st_size > MAX_ENTRY_BYTES:
            return None
        return read_at_most(fd, MAX_ENTRY_BYTES)
    except OSError:
        return None
    finally:
        os.close(fd)
        os.close(dfd)


def write_entry(key: str, data: bytes) -> bool:
    """Store ``data`` for ``key`` atomically (temporary file, then rename); False when the cache is unusable."""
    if len(data) > MAX_ENTRY_BYTES:
        raise ValueError(f"a cache entry is at most {MAX_ENTRY_BYTES} bytes, got {len(data)}")
    name = _entry_name(key)
    dfd = _open_folder(create=True)
    if dfd is None:
        return False
    tmp = f".{name}.{os.getpid()}.{secrets.token_hex(6)}.tmp"
    try:
        fd = os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_EXCL | _NOFOLLOW | _CLOEXEC, 0o600, dir_fd=dfd)
    except OSError:
        os.close(dfd)
        return False
    try:
        try:
            write_all(fd, data)
        finally:
            os.close(fd)
        # rename replaces whatever has the name, a symbolic link included, without following it
        os.replace(tmp, name, src_dir_fd=dfd, dst_dir_fd=dfd)
        return True
    except OSError:
        try:
            os.unlink(tmp, dir_fd=dfd)
        except OSError:
            pass
        return False
    finally:
        os.close(dfd)
