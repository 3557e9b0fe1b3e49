"""Checks of the command line's path options that no file-system call makes for us."""

from __future__ import annotations

from codegen.errors import DesignError, Problem

__all__ = ["require_folder_path"]


def require_folder_path(text: str, option: str) -> None:
    """Refuse an empty or blank folder option: ``--out "$OUTDIR"`` with OUTDIR unset would mean the cwd."""
    if not text.strip():
        raise DesignError(Problem(option, text, "a folder path (an empty one would write into the current folder)"))
