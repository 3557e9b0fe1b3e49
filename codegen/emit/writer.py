"""Atomic, reproducible writing of generated folders that codegen owns.

A folder codegen writes (a target folder of ``codegen build``, a report folder)
holds, besides the files, a manifest :data:`MANIFEST`: one line per file,
``<sha256>  <relative path>``, sorted, no timestamps (``sha256sum -c`` reads
it). The manifest is how codegen recognizes its own output: a folder holding
anything else (a file the manifest does not list, or a listed file whose bytes
changed, i.e. edited by hand) is refused unless ``force`` is given, so that no
user file is ever deleted or overwritten.

Writing is atomic in the strong sense: the target folder is never missing and
always holds the old or the new complete set of files. The new set is written
into a temporary sibling folder (manifest last), which then trades places with
the old folder in one ``renameat2(RENAME_EXCHANGE)`` call; the old set, now in
the sibling, is removed. Where the file system cannot exchange, the complete
new set is renamed into the folder as :data:`INCOMING` (the commit point) and
moved file by file with ``os.replace``, files of the old manifest that the new
one drops are removed, and the new manifest goes last. A run killed at any
point leaves leftovers with the prefix ``.codegen-``, which the next write of
the same folder removes (before the commit point) or completes (after it).

Files and folders get the modes the umask gives (0o666 and 0o777 minus the
umask). A folder that already holds the exact bytes is left untouched
(write-if-changed), so a rebuild of an unchanged design changes nothing on disk.
"""

from __future__ import annotations

import ctypes
import errno
import hashlib
import os
import secrets
import stat
from collections.abc import Callable
from contextlib import contextmanager
from pathlib import Path

from codegen.errors import BuildError
from codegen.fileio import write_all
from codegen.fsfaults import fs_problem

__all__ = ["write_tree", "read_tree", "with_manifest", "foreign_files", "check_destination", "MANIFEST", "INCOMING"]

MANIFEST = "codegen-manifest.sha256"
INCOMING = ".codegen-incoming"
_SIBLING = ".codegen-new-"  # temporary sibling: f".{folder name}{_SIBLING}<random>"
_RENAME_EXCHANGE = 2
_AT_FDCWD = -100

_STEP_HOOK: Callable[[str], None] | None = None
"""Test hook: called with the name of each step of a write (kill tests stop the process there)."""


def _step(name: str) -> None:
    if _STEP_HOOK is not None:
        _STEP_HOOK(name)


def _refuse(path, found, expected: str, option: str | None) -> BuildError:
    return BuildError(fs_problem(path, found, expected, option).line())


# -- manifest -------------------------------------------------------------------------------------


def check_name(rel: str) -> None:
    """Refuse (ValueError) anything but a plain relative file name that a generated folder may hold."""
    parts = rel.split("/")
    if (not rel or rel.startswith("/") or any(p in ("", ".", "..") for p in parts) or "\\" in rel
            or any(c in rel for c in "\n\r\0") or parts[0] in (MANIFEST, INCOMING)):
        raise ValueError(f"not a plain relative file name for a generated folder: {rel!r}")


def manifest_bytes(files: dict[str, bytes]) -> bytes:
    """The manifest of ``files``: ``<sha256>  <name>\\n`` per file, sorted by name."""
    for rel in files:
        check_name(rel)
    return "".join(f"{hashlib.sha256(files[rel]).hexdigest()}  {rel}\n" for rel in sorted(files)).encode()


def with_manifest(files: dict[str, bytes]) -> dict[str, bytes]:
    """``files`` plus their manifest: exactly what :func:`write_tree` puts in the folder."""
    return {**files, MANIFEST: manifest_bytes(files)}


def _parse_manifest(path: Path) -> dict[str, str] | None:
    """{name: sha256} of a manifest file, or None if there is none or it is not one of ours."""
    try:
        with open(path, "rb") as fh:
            data = fh.read(1 << 22)
    except OSError:
        return None
    out = {}
    try:
        for line in data.decode("ascii").splitlines():
            digest, rel = line.split("  ", 1)
            if len(digest) != 64 or any(c not in "0123456789abcdef" for c in digest):
                return None
            check_name(rel)
            out[rel] = digest
    except ValueError:
        return None
    return out


# -- reading ----------------------------------------------------------------------------------------


def _walk(folder: Path):
    """(relative posix path, lstat result) of every entry under ``folder``, folders included."""
    def fail(exc):
        raise exc

    for root, dirs, names in os.walk(folder, onerror=fail):
        dirs.sort()
        for name in sorted(dirs) + sorted(names):
            p = Path(root) / name
            yield p.relative_to(folder).as_posix(), os.lstat(p)


def read_tree(folder: Path, option: str | None = None) -> dict[str, bytes]:
    """Every regular file under ``folder`` as {relative posix path: bytes} (symbolic links not followed).

    Raises
    ------
    BuildError
        One line naming the file that cannot be read and why.
    """
    folder = Path(folder)
    if not folder.is_dir():
        return {}
    out = {}
    path = folder
    try:
        for rel, st in _walk(folder):
            if stat.S_ISREG(st.st_mode):
                path = folder / rel
                out[rel] = path.read_bytes()
    except OSError as exc:
        raise _refuse(exc.filename or path, exc, "a readable file", option) from None
    return out


def _sha256(path: Path) -> str | None:
    try:
        with open(path, "rb") as fh:
            return hashlib.file_digest(fh, "sha256").hexdigest()
    except OSError:
        return None


def foreign_files(folder: Path, limit: int = 6) -> list[str]:
    """Entries of ``folder`` that codegen did not write, or wrote but that were changed since (at most ``limit``).

    A path that does not exist and an empty folder have none. Listed files that
    are missing are not foreign (the next write recreates them); leftovers of an
    interrupted write (:data:`INCOMING`) are codegen's own. A foreign folder is
    one entry (``name/``), not looked into.
    """
    folder = Path(os.path.abspath(folder))
    if not folder.is_dir():
        return []
    own: dict[str, set[str]] = {}
    for manifest in (folder / MANIFEST, folder / INCOMING / MANIFEST):
        for rel, digest in (_parse_manifest(manifest) or {}).items():
            own.setdefault(rel, set()).add(digest)
    dirs = {"/".join(rel.split("/")[:i]) for rel in own for i in range(1, rel.count("/") + 1)}
    foreign = []

    def fail(exc):
        raise exc

    for root, subdirs, names in os.walk(folder, onerror=fail):
        base = Path(root).relative_to(folder).as_posix()
        base = "" if base == "." else base + "/"
        keep = []
        for name in sorted(subdirs):
            rel = base + name
            if rel == INCOMING:
                continue
            if rel in dirs and not os.path.islink(Path(root) / name):
                keep.append(name)
            else:
                foreign.append(rel + "/")
        subdirs[:] = keep
        for name in sorted(names):
            rel = base + name
            if rel == MANIFEST:
                continue
            p = Path(root) / name
            if (rel not in own or not stat.S_ISREG(os.lstat(p).st_mode) or _sha256(p) not in own[rel]):
                foreign.append(rel)
        if len(foreign) >= limit:
            break
    return foreign[:limit]


def _holds_exactly(folder: Path, files: dict[str, bytes]) -> bool:
    """True if ``folder`` holds exactly ``files`` (names, bytes) and nothing else."""
    if not folder.is_dir():
        return False
    seen = 0
    for rel, st in _walk(folder):
        if stat.S_ISDIR(st.st_mode):
            continue
        if rel not in files or not stat.S_ISREG(st.st_mode) or st.st_size != len(files[rel]):
            return False
        if (folder / rel).read_bytes() != files[rel]:
            return False
        seen += 1
    return seen == len(files)


def _through_link(base: Path, rel: str) -> str | None:
    """The first entry on the way from ``base`` to ``rel``'s folder that is a symbolic link or not a folder.

    Codegen never writes, moves or removes through such an entry: a link planted
    in a generated folder (or named by a planted manifest) would otherwise let a
    write or a clean-up reach files outside it. Entries that do not exist yet
    are fine (they are created as real folders).
    """
    cur = base
    parts = rel.split("/")[:-1]
    for i, part in enumerate(parts):
        cur = cur / part
        try:
            st = os.lstat(cur)
        except FileNotFoundError:
            return None
        if not stat.S_ISDIR(st.st_mode):
            return "/".join(parts[: i + 1])
    return None


def _refuse_links(folder: Path, shown: str, rels, option: str | None) -> None:
    for rel in sorted(rels):
        bad = _through_link(folder, rel)
        if bad is not None:
            force = "--force" if option else "force=True"
            raise _refuse(f"{shown}/{bad}", "a symbolic link or a file",
                          "a real folder (codegen never writes or removes through a symbolic link, "
                          f"not even with {force})", option)


def check_destination(folder: str | Path, *, force: bool = False, option: str | None = None) -> None:
    """Raise :class:`BuildError` unless ``folder`` can receive a write by codegen; nothing is written.

    It must be a new path under folders (not files), an empty folder, or a
    folder codegen wrote whose files are unchanged; with ``force`` also a folder
    holding other files (a write then overwrites the files of the names it
    writes and leaves the others alone).
    """
    shown = str(folder)
    folder = Path(os.path.abspath(folder))
    try:
        probe = folder
        while True:
            try:
                st = os.stat(probe)
                break
            except (FileNotFoundError, NotADirectoryError):
                if probe.parent == probe:
                    raise
                probe = probe.parent
        if probe == folder and os.path.islink(folder):
            raise _refuse(shown, "a symbolic link", "a folder", option)
        if not stat.S_ISDIR(st.st_mode):
            if probe == folder:
                raise _refuse(shown, "a file", "a folder", option)
            raise _refuse(shown, "a path under a file", f"a path under folders only ({probe} is a file)", option)
        if not os.access(probe, os.W_OK | os.X_OK):
            code = errno.EROFS if os.statvfs(probe).f_flag & os.ST_RDONLY else errno.EACCES
            raise _refuse(shown, OSError(code, os.strerror(code)), f"a path in a writable folder ({probe} is not "
                                                                   f"writable)", option)
        if probe == folder:
            # Every path a manifest of the folder names (its own, or a killed write's) is one the
            # next write may replace or remove: none may pass through a link, --force or not.
            for manifest in (folder / MANIFEST, folder / INCOMING / MANIFEST):
                _refuse_links(folder, shown, _parse_manifest(manifest) or {}, option)
            if os.path.islink(folder / INCOMING):
                raise _refuse(f"{shown}/{INCOMING}", "a symbolic link", "a folder of codegen's", option)
        if probe == folder and not force:
            foreign = foreign_files(folder)
            if foreign:
                names = ", ".join(foreign[:5]) + (" and more" if len(foreign) > 5 else "")
                hint = "--force" if option else "force=True"
                raise _refuse(shown, names, "a new path, an empty folder or a folder of files codegen wrote and "
                                            f"nobody edited since ({hint} writes beside the others)", option)
    except OSError as exc:
        raise _refuse(shown, exc, "a folder path codegen can write", option) from None


# -- writing ----------------------------------------------------------------------------------------


@contextmanager
def _locked(folder: Path):
    """Hold an exclusive lock on ``folder`` (a directory) so two writers of one target do not interleave."""
    try:
        import fcntl

        fd = os.open(folder, os.O_RDONLY)
    except (ImportError, OSError):
        yield
        return
    try:
        try:
            fcntl.flock(fd, fcntl.LOCK_EX)
        except OSError:
            pass
        yield
    finally:
        os.close(fd)


def _write_file(path: Path, data: bytes) -> None:
    fd = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_EXCL | getattr(os, "O_CLOEXEC", 0), 0o666)
    try:
        write_all(fd, data)
    finally:
        os.close(fd)


def _fsync_dir(folder: Path) -> None:
    try:
        fd = os.open(folder, os.O_RDONLY)
    except OSError:
        return
    try:
        os.fsync(fd)
    except OSError:
        pass
    finally:
        os.close(fd)


def _remove_tree(folder: Path) -> None:
    """Remove a folder of codegen's (a leftover or an old set), deepest entries first."""
    if not os.path.lexists(folder):
        return
    if not os.path.isdir(folder) or os.path.islink(folder):
        os.unlink(folder)
        return
    for root, dirs, names in os.walk(folder, topdown=False):
        for name in names:
            os.unlink(os.path.join(root, name))
            _step("remove-file")
        for name in dirs:
            p = os.path.join(root, name)
            os.unlink(p) if os.path.islink(p) else os.rmdir(p)
    os.rmdir(folder)


def _exchange(a: Path, b: Path) -> bool:
    """Swap two folders in one system call; False if this system or file system cannot."""
    try:
        libc = ctypes.CDLL(None, use_errno=True)
        renameat2 = libc.renameat2
    except (OSError, AttributeError):
        return False
    renameat2.argtypes = (ctypes.c_int, ctypes.c_char_p, ctypes.c_int, ctypes.c_char_p, ctypes.c_uint)
    if renameat2(_AT_FDCWD, os.fsencode(a), _AT_FDCWD, os.fsencode(b), _RENAME_EXCHANGE) == 0:
        return True
    err = ctypes.get_errno()
    if err in (errno.EINVAL, errno.ENOSYS, errno.EOPNOTSUPP, errno.ENOTSUP, errno.EBUSY):
        return False
    raise OSError(err, os.strerror(err), str(b))


def _roll_forward(folder: Path) -> None:
    """Complete a committed in-place write: move :data:`INCOMING`'s files into ``folder``, manifest last.

    Files the old manifest lists and the new one does not are removed if their
    bytes are still the ones codegen wrote; any other file is left alone.
    """
    incoming = folder / INCOMING
    new = _parse_manifest(incoming / MANIFEST)
    if new is None:  # the manifest was moved last: everything else was already done
        _remove_tree(incoming)
        return
    for rel in sorted(new):
        src = incoming / rel
        if _through_link(incoming, rel) is not None or _through_link(folder, rel) is not None:
            continue  # refused up front by check_destination; never followed here
        if os.path.lexists(src):
            (folder / rel).parent.mkdir(parents=True, exist_ok=True)
            os.replace(src, folder / rel)
            _step("move-file")
    old = _parse_manifest(folder / MANIFEST) or {}
    for rel in sorted(set(old) - set(new)):
        p = folder / rel
        if _through_link(folder, rel) is not None:
            continue
        if os.path.isfile(p) and not os.path.islink(p) and _sha256(p) == old[rel]:
            os.unlink(p)
            _step("remove-file")
        parent = p.parent
        while parent != folder and parent.is_dir() and not any(parent.iterdir()):
            parent.rmdir()
            parent = parent.parent
    os.replace(incoming / MANIFEST, folder / MANIFEST)
    _step("manifest-moved")
    _remove_tree(incoming)


def recover(folder: Path) -> None:
    """Clean up after a write of ``folder`` that was killed: remove or complete its leftovers."""
    folder = Path(folder)
    parent = folder.parent
    prefix = f".{folder.name}{_SIBLING}"
    if parent.is_dir():
        for entry in sorted(os.listdir(parent)):
            if entry.startswith(prefix):
                _remove_tree(parent / entry)
    if os.path.isdir(folder / INCOMING) and not os.path.islink(folder / INCOMING):
        _roll_forward(folder)


def _new_sibling(folder: Path) -> Path:
    while True:
        tmp = folder.parent / f".{folder.name}{_SIBLING}{secrets.token_hex(4)}"
        try:
            os.mkdir(tmp, 0o777)
            return tmp
        except FileExistsError:
            continue


def write_tree(folder: Path, files: dict[str, bytes], *, force: bool = False, option: str | None = None) -> bool:
    """Make ``folder`` hold ``files`` and their manifest; returns False if it already did.

    Parameters
    ----------
    folder : Path
        The target folder; its parents are created as needed.
    files : dict
        ``{relative posix path: bytes}``; the manifest is added.
    force : bool
        Also write into a folder holding files codegen did not write: the files
        of the names in ``files`` are overwritten, the others left alone.
    option : str, optional
        The CLI option that gave the folder (``--out``), named in problems.

    Raises
    ------
    BuildError
        One line if the folder is refused (see :func:`check_destination`) or the
        file system fails (read-only, permission, name too long, ...); the
        folder then holds what it held before.
    """
    shown = str(folder)
    full = with_manifest(files)
    check_destination(folder, force=force, option=option)
    folder = Path(os.path.abspath(folder))
    if folder.is_dir():
        _refuse_links(folder, shown, files, option)
    created = []
    tmp = None
    try:
        missing = []
        p = folder.parent
        while not os.path.lexists(p):
            missing.append(p)
            p = p.parent
        for p in reversed(missing):
            os.mkdir(p, 0o777)
            created.append(p)
        with _locked(folder.parent):
            recover(folder)
            if _holds_exactly(folder, full):
                return False
            foreign = foreign_files(folder, limit=1)
            if foreign and not force:
                check_destination(shown, force=force, option=option)
            tmp = _new_sibling(folder)
            _step("sibling-created")
            for rel in sorted(files):
                (tmp / rel).parent.mkdir(parents=True, exist_ok=True)
                _write_file(tmp / rel, files[rel])
                _step("file-written")
            _write_file(tmp / MANIFEST, full[MANIFEST])
            _fsync_dir(tmp)
            _step("manifest-written")
            if not folder.exists():
                os.rename(tmp, folder)
                tmp = None
                _step("renamed")
            elif not foreign and _exchange(tmp, folder):
                _step("exchanged")
                _remove_tree(tmp)
                tmp = None
            else:  # foreign files to keep, or no exchange here: replace file by file
                os.rename(tmp, folder / INCOMING)
                tmp = None
                _step("committed")
                _roll_forward(folder)
            _fsync_dir(folder.parent)
            created = []
            _step("done")
    except OSError as exc:
        if tmp is not None:
            try:
                _remove_tree(tmp)
            except OSError:
                pass
        for p in reversed(created):
            try:
                os.rmdir(p)
            except OSError:
                pass
        raise _refuse(shown, exc, "a folder codegen can write", option) from None
    return True
