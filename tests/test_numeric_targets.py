"""The numeric-target registry (codegen.numeric) is the one source of what a target is (issue 12, item 5)."""

from __future__ import annotations

import ast
import re
from pathlib import Path

import pytest

from codegen import targets
from codegen.errors import DesignError
from codegen.numeric import FIXED_TARGET_NAMES, FLOAT_TARGET_NAMES, NUMERIC_TARGETS, TARGET_NAMES, numeric_target
from codegen.resources import templates_dir

ROOT = Path(__file__).resolve().parents[1]


def test_every_entry_is_consistent():
    assert set(FLOAT_TARGET_NAMES) | set(FIXED_TARGET_NAMES) == set(TARGET_NAMES)
    for t in NUMERIC_TARGETS.values():
        assert (templates_dir() / "runtime" / t.runtime).is_file(), t
        assert t.family in ("float", "fixed")
        assert (t.acc_bits is not None) == t.fixed and (t.ieee is None) == t.fixed
        for name in t.parts:
            # every part that runs a target says so in the part table, and has the FPU it needs
            part = targets.get_part(name)
            assert t.name in part.numeric, (t.name, name)
            assert (part.fpu is not None) == (not t.fixed), (t.name, name)


def test_generated_files_follow_the_registry():
    from codegen.design import load_design
    from codegen.emit.render import generate

    design = load_design(None)
    for t in NUMERIC_TARGETS.values():
        files = generate(design, t.name)
        assert f"{design.name}_{t.suffix}.h" in files and t.runtime in files
        header = files[f"{design.name}_{t.suffix}.h"].decode()
        assert re.search(rf"\b{re.escape(t.c_type)}\b", header), t.name


@pytest.mark.parametrize("bad", ["q7", "", None, 31, "FLOAT32"])
def test_unknown_names_are_one_field_line(bad):
    with pytest.raises(DesignError) as exc:
        numeric_target(bad, "target")
    assert exc.value.lines() == [f"target: got {bad!r}, expected one of {', '.join(TARGET_NAMES)}"]


def test_family_filter():
    assert numeric_target("q15", family="fixed").word_bits == 16
    with pytest.raises(DesignError, match="expected one of q31, q15"):
        numeric_target("float32", "target", family="fixed")


NAMES = set(TARGET_NAMES)


def _dispatches(tree: ast.AST) -> list[tuple[int, str]]:
    """Target names spelled as data to dispatch on: a set, list, tuple or dict of two or more of them,
    or a comparison with one (``target == "float32"``, ``t in ("q31", "q15")``)."""
    def names(nodes) -> list[str]:
        return [n.value for n in nodes if isinstance(n, ast.Constant) and n.value in NAMES]

    out = []
    for node in ast.walk(tree):
        if isinstance(node, (ast.Set, ast.List, ast.Tuple)) and len(names(node.elts)) >= 2:
            out.append((node.lineno, "a collection of target names"))
        elif isinstance(node, ast.Dict) and len(names([k for k in node.keys if k is not None])) >= 2:
            out.append((node.lineno, "a table keyed by target names"))
        elif isinstance(node, ast.Compare) and names([node.left, *node.comparators]):
            out.append((node.lineno, "a comparison with a target name"))
    return out


def test_dispatch_finder_finds_the_forms():
    code = ('a = t in ("q31", "q15")\nb = t in {"q31", "q15"}\nc = ["float32", "float64"]\nd = t == "float32"\n'
            'e = {"float32": 1, "float64": 2}\nf = "q31", "q15"\ng = t == other\nh = ("q31",)\n')
    assert sorted(line for line, _ in _dispatches(ast.parse(code))) == [1, 2, 3, 4, 5, 6]


def test_no_scattered_target_dispatch():
    """No module outside the registry spells target names as data to dispatch on."""
    hits = []
    for path in sorted((ROOT / "codegen").rglob("*.py")):
        # the registry itself, and the part table's data column of what each core can run
        if path.relative_to(ROOT).as_posix() in ("codegen/numeric.py", "codegen/targets/machines.py"):
            continue
        for line, what in _dispatches(ast.parse(path.read_text())):
            hits.append(f"{path.relative_to(ROOT)}:{line}: {what}")
    assert not hits, "\n".join(hits)
