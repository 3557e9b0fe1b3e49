"""MISRA C:2012 on the generated code (issue 14, item 6), every shipped design and target.

cppcheck's MISRA addon runs on each generated folder (the generated source and the runtime it
compiles); every finding of a required or mandatory rule must be covered by the shipped
deviation record (``cg_misra_deviations.toml``, copied into every folder). A negative control
shows that a required finding added to the code is caught, and that a record entry covering it
(rule, file, a piece of the line, a reason) is what it takes to accept it.
"""

from __future__ import annotations

import os

import pytest

from codegen.design import builtin_design_names
from codegen.emit.render import TARGETS, render_context
from codegen.emit.writer import write_tree
from codegen.targets.misra import DEVIATIONS_FILE, load_deviations, misra_available, misra_findings, unexplained

from shipped import generate_or_skip

OK, WHY = misra_available()
if not OK and os.environ.get("CODEGEN_REQUIRE_MISRA") == "1":   # CI installs cppcheck: it must run there
    raise RuntimeError(f"CODEGEN_REQUIRE_MISRA=1 but {WHY}")
pytestmark = pytest.mark.skipif(not OK, reason=WHY)

DESIGNS = builtin_design_names()
# The fast lane: every target on the pendulum; the full run: every shipped design.
CASES = [pytest.param(d, t, marks=() if d == "pendulum" else pytest.mark.slow) for d in DESIGNS for t in TARGETS]


def _folder(tmp_path, name, target):
    design, files = generate_or_skip(name, target)
    write_tree(tmp_path, files)
    return tmp_path, render_context(design, target), files


@pytest.mark.parametrize("name,target", CASES)
def test_no_required_misra_finding_outside_the_deviation_record(tmp_path, name, target):
    folder, ctx, files = _folder(tmp_path, name, target)
    findings = misra_findings(folder, ctx["c_files"])
    assert findings, "the addon reported nothing at all: is it running?"
    record = load_deviations(files[DEVIATIONS_FILE].decode())
    bad = unexplained(findings, record)
    assert bad == [], "\n".join(map(str, bad))


def test_a_required_finding_is_caught_until_the_record_explains_it(tmp_path):
    folder, ctx, files = _folder(tmp_path, "pendulum", "q31")
    source = folder / ctx["file_c"]
    # An else-if chain without its final else (rule 15.7, required), in a function of its own.
    injected = ("uint32_t injected_chain(uint32_t v);\n"
                "uint32_t injected_chain(uint32_t v) { uint32_t r = 0u; if (v > 1u) { r = 1u; } "
                "else if (v > 0u) { r = 2u; } return r; }\n")
    source.write_text(source.read_text() + injected)
    findings = misra_findings(folder, ctx["c_files"])
    bad = unexplained(findings, load_deviations(files[DEVIATIONS_FILE].decode()))
    caught = [f for f in bad if f.file == ctx["file_c"] and "injected_chain" in f.text]
    assert any(f.rule == "15.7" for f in caught), bad
    record = "".join(f'[[deviation]]\nrule = "{r}"\nfile = "{ctx["file_c"]}"\ncode = "injected_chain"\n'
                     'reason = "a test of the record"\n' for r in sorted({f.rule for f in caught}))
    assert not [f for f in unexplained(findings, load_deviations(record)) if "injected_chain" in f.text]
    with pytest.raises(ValueError, match=r"deviation\[0\]: got no reason"):
        load_deviations('[[deviation]]\nrule = "10.1"\nfile = "x.c"\ncode = "y"\n')


@pytest.mark.parametrize("target", TARGETS)
def test_the_mirrored_layout_adds_no_required_finding(tmp_path, target):
    """The mirrored shaper layout's code (base pointers, the second store, the _mirrored kernels)."""
    from dataclasses import replace

    from codegen.design import load_design
    from codegen.emit.render import generate

    base = load_design("builtin:pendulum")
    design = replace(base, shaper=replace(base.shaper, layout="mirrored", max_buffer_samples=1 << 16))
    files = generate(design, target)
    write_tree(tmp_path, files)
    ctx = render_context(design, target)
    assert "mirrored" in files[ctx["file_c"]].decode()
    findings = misra_findings(tmp_path, ctx["c_files"])
    bad = unexplained(findings, load_deviations(files[DEVIATIONS_FILE].decode()))
    assert bad == [], "\n".join(map(str, bad))
