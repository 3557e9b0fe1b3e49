"""A study's table on disk: finished chunks kept as they arrive, the table written once at the end.

``OUT`` (``.csv`` or ``.parquet``) is written only when every chunk has finished, to a
temporary file of a fresh name (``mkstemp``) then renamed: a reader never sees half a table.
Until then the finished chunks live in ``OUT.parts/`` beside it (``manifest.json`` naming the
study and its chunk size, one ``.npy`` per chunk, each written whole then renamed), so a study
killed midway loses no finished chunk and ``resume`` runs only the missing ones; the folder is
removed once the table is written. Nothing is touched that this tool did not write: an ``OUT``
is overwritten only when it is a table of this tool's (the CSV's provenance line, the Parquet
file's metadata); a parts folder is used or removed only when its manifest is a study's and it
holds nothing but the study's files; the parts of an unfinished study are never removed without
being asked (``resume`` finishes them).
"""

from __future__ import annotations

import json
import math
import os
import re
import shutil
import tempfile
from pathlib import Path

import numpy as np

from codegen.errors import DesignError, Problem
from codegen.fsfaults import fs_problem

__all__ = ["StudyStore", "PROVENANCE_PREFIX", "format_value", "TOOL"]

PROVENANCE_PREFIX = "# codegen study"
TOOL = "codegen study"
MANIFEST = "manifest.json"
_PARQUET_KEY = b"codegen_study"
_PART = re.compile(r"^\d{2}-\d{9}\.npy$")


def format_value(v: float) -> str:
    """A float as the shortest text that reads back to the same bits (``nan`` for NaN)."""
    return "nan" if math.isnan(v) else repr(float(v))


def _ours(path: Path) -> bool:
    """Whether the file at ``path`` is a table this tool wrote."""
    try:
        if path.suffix == ".parquet":
            import pyarrow.parquet as pq

            meta = pq.read_schema(path).metadata or {}
            return _PARQUET_KEY in meta
        with open(path, "rb") as f:
            return f.read(len(PROVENANCE_PREFIX)) == PROVENANCE_PREFIX.encode()
    except Exception:     # unreadable or not a table: not ours
        return False


def _write_new(folder: Path, name: str, data: bytes) -> None:
    """``folder/name`` holds ``data``, written to a fresh temporary file and renamed over it."""
    fd, tmp = tempfile.mkstemp(dir=folder, prefix=f".{name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "wb") as f:
            f.write(data)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, folder / name)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise


class StudyStore:
    """The table at ``out`` and its parts folder.

    Parameters
    ----------
    out : str or Path
        ``.csv`` or ``.parquet``.
    manifest : dict
        What identifies the study (design digest, seed, samples, axes and distributions, cases, scenario).
    resume : bool
        Keep the finished chunks of the same study (its manifest equal to ``manifest``).

    Every check runs in the constructor and writes nothing; :meth:`begin` creates the parts folder.
    """

    def __init__(self, out, manifest: dict, resume: bool):
        text = str(out)
        path = Path(text)
        problems = []
        if not text or path.name in ("", ".", "..") or path.suffix not in (".csv", ".parquet") or \
                path.name in (".csv", ".parquet"):
            problems.append(Problem("out", text, "a file name ending in .csv or .parquet", argument=True))
        elif path.suffix == ".parquet":
            try:
                import pyarrow.parquet  # noqa: F401
            except ImportError:
                problems.append(Problem("out", text, "a .csv file name (writing Parquet needs pyarrow: pip "
                                                     "install pyarrow)", argument=True))
        if problems:
            raise DesignError(problems)
        self.out = path
        self.parent = path.parent
        self.parts = path.with_name(path.name + ".parts")
        self.manifest = dict(manifest)
        self.resume = resume
        self.held: dict | None = None
        try:
            if path.is_symlink() or (path.exists() and not path.is_file()):
                raise DesignError([fs_problem(path, "not a regular file", "a table file path (given as out)")])
            if path.exists() and not _ours(path):
                raise DesignError([fs_problem(path, "a file codegen study did not write",
                                              "a new file or a table codegen study wrote (given as out)")])
            if not self.parent.is_dir():
                raise DesignError([fs_problem(self.parent, "not a folder", "an existing folder for the table "
                                                                           "(given as out)")])
            if not os.access(self.parent, os.W_OK | os.X_OK):
                raise DesignError([fs_problem(self.parent, "a folder that is not writable",
                                              "a writable folder for the table (given as out)")])
            self._check_parts()
        except OSError as exc:
            raise DesignError([fs_problem(path, exc, "a table file path codegen can write (given as out)")]) \
                from None

    def _check_parts(self) -> None:
        if not (self.parts.exists() or self.parts.is_symlink()):
            return
        foreign = DesignError([fs_problem(self.parts, "a folder codegen study did not write",
                                          "no folder there, or the parts folder of a study")])
        if self.parts.is_symlink() or not self.parts.is_dir():
            raise foreign
        names = [p.name for p in self.parts.iterdir()]
        try:
            held = json.loads((self.parts / MANIFEST).read_text())
        except (OSError, ValueError):
            raise foreign from None
        if not (isinstance(held, dict) and str(held.get("tool", "")).startswith(TOOL)
                and all(n == MANIFEST or _PART.match(n) or n.endswith(".tmp") for n in names)):
            raise foreign
        if not self.resume:
            raise DesignError([Problem("out", str(self.out), f"a table whose parts folder {self.parts} holds no "
                                                             f"unfinished study (it does: add resume to finish it, "
                                                             f"or remove the folder)", argument=True)])
        mine = {k: v for k, v in self.manifest.items() if k != "chunk_runs"}
        theirs = {k: v for k, v in held.items() if k != "chunk_runs"}
        if mine != theirs:
            differ = sorted(k for k in set(mine) | set(theirs) if mine.get(k) != theirs.get(k))
            raise DesignError([Problem("resume", True, f"the same study as the one in {self.parts} (it differs in "
                                                       f"{', '.join(differ)})", argument=True)])
        k = held.get("chunk_runs")
        self.held = held if isinstance(k, int) and not isinstance(k, bool) and k >= 1 else None

    @property
    def chunk_runs(self) -> int | None:
        """The chunk size of the study being resumed (its chunks must line up), else None."""
        return None if self.held is None else int(self.held["chunk_runs"])

    def begin(self, chunk_runs: int) -> None:
        """Create the parts folder (or keep the resumed one) and record the study with its chunk size."""
        self.manifest = {**self.manifest, "chunk_runs": int(chunk_runs)}
        if not self.parts.exists():
            self.parts.mkdir()
        _write_new(self.parts, MANIFEST, json.dumps(self.manifest, indent=1, sort_keys=True).encode())

    def finished(self) -> dict[str, np.ndarray]:
        """Chunk key -> its metrics, for every chunk already on disk (none unless resuming)."""
        out: dict[str, np.ndarray] = {}
        if self.held is None:
            return out
        for p in sorted(self.parts.glob("*.npy")):
            try:
                out[p.stem] = np.load(p, allow_pickle=False)
            except (OSError, ValueError):
                continue        # a chunk cut short is run again
        return out

    def keep(self, key: str, metrics: np.ndarray) -> None:
        import io

        buf = io.BytesIO()
        np.save(buf, np.asarray(metrics, dtype=float), allow_pickle=False)
        _write_new(self.parts, f"{key}.npy", buf.getvalue())

    def write_table(self, provenance: str, result) -> None:
        """Write ``result``'s table (a :class:`~codegen.studies.study.StudyResult`) whole, then remove the parts
        folder. The CSV is streamed block by block: a table of millions of rows never sits in memory as text."""
        fd, tmp = tempfile.mkstemp(dir=self.parent, prefix=f".{self.out.name}.", suffix=".tmp")
        try:
            if self.out.suffix == ".parquet":
                import pyarrow as pa
                import pyarrow.parquet as pq

                os.close(fd)
                arrays = result.column_arrays()
                cols = {}
                for c, a in zip(result.columns, arrays):
                    if a.dtype == object:      # the shaper case: a dictionary column, not millions of strings
                        names = list(result.cases)
                        a = pa.DictionaryArray.from_arrays(pa.array(np.repeat(np.arange(len(names), dtype=np.int32),
                                                                              result.plan.runs)), pa.array(names))
                    cols[c] = a
                table = pa.table(cols).replace_schema_metadata({_PARQUET_KEY: provenance.encode()})
                pq.write_table(table, tmp)
            else:
                with os.fdopen(fd, "wb") as f:
                    f.write(f"{PROVENANCE_PREFIX} {provenance}\n{','.join(result.columns)}\n".encode())
                    block: list[str] = []
                    for r in result.iter_rows():
                        block.append(",".join(v if isinstance(v, str) else format_value(v) for v in r))
                        if len(block) == 10_000:
                            f.write(("\n".join(block) + "\n").encode())
                            block = []
                    if block:
                        f.write(("\n".join(block) + "\n").encode())
                    f.flush()
                    os.fsync(f.fileno())
            os.replace(tmp, self.out)
        finally:
            if os.path.exists(tmp):
                os.unlink(tmp)
        if self.parts.exists():
            shutil.rmtree(self.parts)
