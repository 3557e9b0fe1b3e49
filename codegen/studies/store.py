"""A study's table on disk: finished chunks kept as they arrive, the table written once at the end.

``OUT`` (``.csv`` or ``.parquet``) is written only when every chunk has finished, to a
temporary name then renamed: a reader never sees half a table. Until then the finished
chunks live in ``OUT.parts/`` beside it (one ``.npy`` per chunk, each written whole then
renamed, and a ``manifest.json`` naming the study), so a study killed midway loses no
finished chunk and ``resume`` runs only the missing ones; the folder is removed once the
table is written. A file or folder there that this tool did not write is never
overwritten: the CSV starts with this tool's provenance line, the Parquet file carries it
in its metadata, the parts folder holds the manifest.
"""

from __future__ import annotations

import json
import math
import os
import shutil
from pathlib import Path

import numpy as np

from codegen.errors import DesignError, Problem
from codegen.fsfaults import fs_problem

__all__ = ["StudyStore", "PROVENANCE_PREFIX", "format_value"]

PROVENANCE_PREFIX = "# codegen study"
MANIFEST = "manifest.json"
_PARQUET_KEY = b"codegen_study"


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
    """

    def __init__(self, out, manifest: dict, resume: bool):
        self.out = Path(out)
        self.parts = self.out.with_name(self.out.name + ".parts")
        self.manifest = manifest
        problems = []
        if self.out.suffix not in (".csv", ".parquet"):
            problems.append(Problem("out", str(out), "a file name ending in .csv or .parquet", argument=True))
        elif self.out.suffix == ".parquet":
            try:
                import pyarrow.parquet  # noqa: F401
            except ImportError:
                problems.append(Problem("out", str(out), "a .csv file name (writing Parquet needs pyarrow: pip "
                                                         "install pyarrow)", argument=True))
        if problems:
            raise DesignError(problems)
        try:
            if self.out.is_symlink() or (self.out.exists() and not self.out.is_file()):
                raise DesignError([fs_problem(self.out, "not a regular file", "a table file path (given as out)")])
            if self.out.exists() and not _ours(self.out):
                raise DesignError([fs_problem(self.out, "a file codegen study did not write",
                                              "a new file or a table codegen study wrote (given as out)")])
            parent = self.out.parent if str(self.out.parent) else Path(".")
            if not parent.is_dir():
                raise DesignError([fs_problem(parent, "not a folder", "an existing folder for the table (given "
                                                                      "as out)")])
            if not os.access(parent, os.W_OK | os.X_OK):
                raise DesignError([fs_problem(parent, "a folder that is not writable",
                                              "a writable folder for the table (given as out)")])
            self._open_parts(resume)
        except OSError as exc:
            raise DesignError([fs_problem(self.out, exc, "a table file path codegen can write (given as out)")]) \
                from None

    def _open_parts(self, resume: bool) -> None:
        if self.parts.is_symlink() or (self.parts.exists() and not self.parts.is_dir()):
            raise DesignError([fs_problem(self.parts, "not a folder", "the parts folder codegen study keeps "
                                                                      "beside out")])
        if self.parts.exists():
            try:
                held = json.loads((self.parts / MANIFEST).read_text())
            except (OSError, ValueError):
                raise DesignError([fs_problem(self.parts, "a folder codegen study did not write",
                                              "no folder there, or a study's parts folder")]) from None
            if resume:
                mine = {k: v for k, v in self.manifest.items() if k != "chunk_runs"}
                theirs = {k: v for k, v in held.items() if k != "chunk_runs"}
                if mine != theirs:
                    differ = sorted(k for k in set(mine) | set(theirs) if mine.get(k) != theirs.get(k))
                    raise DesignError([Problem("resume", True, f"the same study as the one in {self.parts} (it "
                                                               f"differs in {', '.join(differ)})", argument=True)])
                self.manifest = {**self.manifest, "chunk_runs": held["chunk_runs"]}
                return
            shutil.rmtree(self.parts)     # a study of ours, not resumed: start over
        self.parts.mkdir()
        self._write_bytes(self.parts / MANIFEST, json.dumps(self.manifest, indent=1, sort_keys=True).encode())

    @property
    def chunk_runs(self) -> int | None:
        """The chunk size of a resumed study (its chunks must line up), else None."""
        return self.manifest.get("chunk_runs")

    def set_chunk_runs(self, k: int) -> None:
        self.manifest = {**self.manifest, "chunk_runs": int(k)}
        self._write_bytes(self.parts / MANIFEST, json.dumps(self.manifest, indent=1, sort_keys=True).encode())

    @staticmethod
    def _write_bytes(path: Path, data: bytes) -> None:
        tmp = path.with_name(path.name + ".tmp")
        with open(tmp, "wb") as f:
            f.write(data)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)

    def finished(self) -> dict[str, np.ndarray]:
        """Chunk key -> its metrics, for every chunk already on disk."""
        out = {}
        for p in sorted(self.parts.glob("*.npy")):
            try:
                out[p.stem] = np.load(p, allow_pickle=False)
            except (OSError, ValueError):
                continue        # a chunk cut short is run again
        return out

    def keep(self, key: str, metrics: np.ndarray) -> None:
        tmp = self.parts / f"{key}.npy.tmp"
        with open(tmp, "wb") as f:
            np.save(f, np.asarray(metrics, dtype=float), allow_pickle=False)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, self.parts / f"{key}.npy")

    def write_table(self, provenance: str, result) -> None:
        """Write ``result``'s table (a :class:`~codegen.studies.study.StudyResult`) whole, then remove the parts
        folder. The CSV is streamed block by block: a table of millions of rows never sits in memory as text."""
        tmp = self.out.with_name(f".{self.out.name}.tmp")
        try:
            if self.out.suffix == ".parquet":
                import pyarrow as pa
                import pyarrow.parquet as pq

                arrays = result.column_arrays()
                table = pa.table({c: pa.array(a.tolist() if a.dtype == object else a)
                                  for c, a in zip(result.columns, arrays)})
                pq.write_table(table.replace_schema_metadata({_PARQUET_KEY: provenance.encode()}), tmp)
            else:
                with open(tmp, "wb") as f:
                    f.write(f"{PROVENANCE_PREFIX}: {provenance}\n{','.join(result.columns)}\n".encode())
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
            if tmp.exists():
                tmp.unlink()
        shutil.rmtree(self.parts, ignore_errors=True)
