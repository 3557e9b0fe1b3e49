"""Worst-case stack depth of a function and its callees, from GCC's call-graph files.

:func:`codegen.targets.build_image` compiles with ``-fstack-usage
-fcallgraph-info=su``: next to every object GCC writes a ``.su`` (frame of each
function) and a ``.ci`` (VCG call graph: nodes with their frame, edges to
callees). :func:`stack_depth` walks that graph from one function and returns
the deepest path. Callees without a ``.ci`` (libgcc and newlib functions such
as ``__aeabi_lmul``, hand-written assembly) are listed in ``unknown``: their
frames are not counted, so the figure is a lower bound unless ``unknown`` is
empty. Recursion and unbounded dynamic frames raise ``ValueError``.
"""

from __future__ import annotations

import os
import re
from dataclasses import dataclass
from pathlib import Path
from collections.abc import Iterable

__all__ = ["StackDepth", "stack_depth", "read_call_graph"]

_NODE_RE = re.compile(r'node: \{ title: "([^"]+)" label: "([^"]*)"')
_EDGE_RE = re.compile(r'edge: \{ sourcename: "([^"]+)" targetname: "([^"]+)"')
_FRAME_RE = re.compile(r"\\n(\d+) bytes \(([^)]*)\)")


@dataclass(frozen=True)
class StackDepth:
    """Deepest stack use of a function, its own frame included (bytes).

    Attributes
    ----------
    bytes : int
        Sum of the frames along ``path``.
    path : tuple of str
        The deepest call chain, from the function down.
    unknown : tuple of str
        Functions reachable from it whose frames are not known (no call-graph
        file: library or assembly code); not counted in ``bytes``.
    """

    bytes: int
    path: tuple[str, ...]
    unknown: tuple[str, ...]


def read_call_graph(ci_files: Iterable[str | os.PathLike]) -> tuple[dict[str, int], dict[str, set[str]]]:
    """Frames (bytes) of the functions defined in the files, and every call edge."""
    frames: dict[str, int] = {}
    edges: dict[str, set[str]] = {}
    for ci in ci_files:
        text = Path(ci).read_text()
        for title, label in _NODE_RE.findall(text):
            m = _FRAME_RE.search(label)
            if m is None:
                continue  # an external callee: declared, not defined here
            size, qualifier = int(m.group(1)), m.group(2)
            if "dynamic" in qualifier and "bounded" not in qualifier:
                raise ValueError(f"{title}: stack frame is dynamic and unbounded ({qualifier})")
            frames[title] = size
        for src, dst in _EDGE_RE.findall(text):
            edges.setdefault(src, set()).add(dst)
    return frames, edges


def stack_depth(ci_files: Iterable[str | os.PathLike], function: str) -> StackDepth:
    """Worst-case stack depth of ``function`` over the call graphs in ``ci_files``.

    Parameters
    ----------
    ci_files : iterable of path
        ``.ci`` files, for example ``image.ci_files()``.
    function : str
        The function to start from, for example ``"ctl_step"``.

    Raises
    ------
    KeyError
        ``function`` is not defined in any of the files.
    ValueError
        Recursion, or an unbounded dynamic frame.
    """
    frames, edges = read_call_graph(ci_files)
    if function not in frames:
        raise KeyError(f"{function!r} is not defined in the call-graph files")
    unknown: set[str] = set()
    memo: dict[str, tuple[int, tuple[str, ...]]] = {}

    def walk(name: str, stack: tuple[str, ...]) -> tuple[int, tuple[str, ...]]:
        if name in stack:
            raise ValueError(f"recursion: {' -> '.join(stack + (name,))}")
        if name in memo:
            return memo[name]
        if name not in frames:
            unknown.add(name)
            return 0, (name,)
        best: tuple[int, tuple[str, ...]] = (0, ())
        for callee in sorted(edges.get(name, ())):
            depth = walk(callee, stack + (name,))
            if depth[0] > best[0]:
                best = depth
        result = (frames[name] + best[0], (name,) + best[1])
        memo[name] = result
        return result

    total, path = walk(function, ())
    path = tuple(p for p in path if p in frames)
    return StackDepth(bytes=total, path=path, unknown=tuple(sorted(unknown)))
