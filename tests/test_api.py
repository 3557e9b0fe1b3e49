"""The Python API (``import codegen``): the whole flow, python-control objects in and out, field-named errors.

Issue 12, item 2. Run on every shipped design where the step applies.
"""

from __future__ import annotations

import ast
import json
import re
import subprocess
import sys
from pathlib import Path

import control
import numpy as np
import pytest

import codegen
from codegen.design import builtin_design_names
from codegen.errors import BuildError, DesignError

ROOT = Path(__file__).resolve().parents[1]
DESIGNS = [f"builtin:{n}" for n in builtin_design_names()]


def _lines(exc) -> list[str]:
    return exc.value.lines()


def test_every_api_name_resolves():
    for name in codegen.__all__:
        assert getattr(codegen, name) is not None, name
    with pytest.raises(AttributeError):
        codegen.no_such_thing  # noqa: B018


def test_api_names_are_not_shadowed_by_submodules():
    """A sub-module of the same name would replace the function once imported (``import codegen.x``)."""
    import pkgutil

    subs = {m.name for m in pkgutil.iter_modules(codegen.__path__)}
    assert not subs & set(codegen.__all__), subs & set(codegen.__all__)


def test_import_codegen_is_light():
    code = ("import sys, codegen; heavy = [m for m in ('scipy', 'sympy', 'matplotlib', 'control', 'cffi', 'jinja2', "
            "'numpy') if m in sys.modules]; print(heavy)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.strip() == "[]"


@pytest.mark.parametrize("source", DESIGNS)
def test_design_text_round_trips(source):
    d = codegen.load_design(source)
    again = codegen.design_from_text(codegen.design_text(d))
    assert again.document == d.document
    assert (again.controller, again.prefilter, again.plant, again.qft is None) == \
           (d.controller, d.prefilter, d.plant, d.qft is None)


@pytest.mark.parametrize("source", DESIGNS)
def test_make_design_from_keywords_is_the_same_design(source):
    d = codegen.load_design(source)
    sections = {k: v for k, v in d.document.items() if k != "design"}
    made = codegen.make_design(d.name, description=d.document["design"].get("description"), **sections)
    assert made.document == d.document and made.source == "<python>"
    assert made.controller == d.controller and made.prefilter == d.prefilter
    if d.plant is not None:
        # the C differs only in the provenance: the source label and the hash of the design's text
        for target in codegen.NUMERIC_TARGETS:
            try:
                a = codegen.generate(d, target)
            except BuildError as exc:       # a target that cannot hold this design refuses both the same way
                with pytest.raises(BuildError) as again:
                    codegen.generate(made, target)
                assert again.value.lines() == exc.lines()
                continue
            b = codegen.generate(made, target)
            assert set(a) == set(b)
            name = f"{d.name}_{codegen.numeric_target(target).suffix}.c"
            strip = re.compile(rb"^.*(sha256|design file|source).*$", re.M | re.I)
            assert strip.sub(b"", a[name]) == strip.sub(b"", b[name])


def test_make_design_validates_like_a_file():
    base = codegen.load_design()
    with pytest.raises(DesignError) as exc:
        codegen.make_design(base=base, sampling={"control_period_s": -1.0})
    assert any(line.startswith("sampling.control_period_s: got -1.0, expected") for line in _lines(exc))
    with pytest.raises(DesignError) as exc:
        codegen.make_design(base=base, limits=[1, 2])
    assert _lines(exc)[0].startswith("limits: got [1, 2], expected a table")


def test_python_control_objects_in_and_out():
    base = codegen.load_design()
    G = control.tf([1955.8085, 1955.8085 * 1.616], np.polymul([1, 17.46], [1, 29.17]))
    F = control.ss(control.tf([6.0688], [1, 6.069]))           # a StateSpace where a TF is expected
    d = codegen.with_controller(base, G, F)
    np.testing.assert_allclose(d.controller.num, base.controller.num, rtol=1e-12)
    np.testing.assert_allclose(d.prefilter.den, base.prefilter.den, rtol=1e-12)
    back = d.controller.to_control()
    assert isinstance(back, control.TransferFunction)
    np.testing.assert_allclose(control.evalfr(back, 2j), control.evalfr(G, 2j), rtol=1e-12)
    # the QFT check takes python-control objects and gives what it gives for TF
    a = codegen.check_qft(base, G, F)
    b = codegen.check_qft(base)
    assert a.meets() == b.meets()
    # ... and checks the G it is given, not the design's: a plain lag fails where the paper's G meets
    worse = codegen.check_qft(base, control.tf([1000.0], [1.0, 10.0]), F)
    assert b.meets_all and not worse.meets_all
    np.testing.assert_allclose(worse.G.num, [1000.0])
    assert a.worst_case_db() == pytest.approx(b.worst_case_db(), rel=1e-9, abs=1e-9)


@pytest.mark.parametrize("bad,why", [
    (control.tf([[[1]], [[1]]], [[[1, 1]], [[1, 2]]]), "a 2x1 system"),
    (control.tf([1], [1, 0.5], 0.01), "a discrete-time system"),
    ("1/(s+1)", "'1/(s+1)'"),
    (([1], [0, 0]), "a nonzero denominator"),
])
def test_bad_transfer_functions_are_one_field_line(bad, why):
    with pytest.raises(DesignError) as exc:
        codegen.with_controller(codegen.load_design(), controller=bad)
    (line,) = _lines(exc)
    assert line.startswith("controller: got ") and why in line, line


def test_errors_name_arguments_not_flags():
    d = codegen.load_design()
    cases = [
        (lambda: codegen.verify(d, "float32", duration_s=-1.0), "duration_s: got -1.0"),
        (lambda: codegen.verify(d, "float32", on="board"), "on: got 'board'"),
        (lambda: codegen.simulate(d, amplitude_m=99.0), "amplitude_m: got 99.0"),
        (lambda: codegen.simulate(d, "ramp"), "scenario: got 'ramp'"),
        (lambda: codegen.generate(d, "q7"), "target: got 'q7'"),
        (lambda: codegen.design_report(d, loop_shape="magic"), "loop_shape: got 'magic'"),
        (lambda: codegen.design_shaper(codegen.load_design("builtin:qft_example")), "shaper: missing"),
    ]
    for call, start in cases:
        with pytest.raises((DesignError, BuildError)) as exc:
            call()
        assert _lines(exc)[0].startswith(start), (_lines(exc), start)
        assert not any("--" in line.split(":")[0] for line in _lines(exc))


FLAG = re.compile(r"(?<![\w-])--(target|design|out|force|duration|amplitude|samples|workers|seed|plot|loop-shape|on"
                  r"|opt|json|baremetal|verify-duration|scenario|shaper|controller|variant)\b")
SHOWN_COMMAND = re.compile(r"codegen (design|simulate|build|verify|check|report)\b")


def _flag_strings(source: str) -> list[tuple[int, str]]:
    """String constants (docstrings aside) that name a command-line flag, except a command line shown whole."""
    tree = ast.parse(source)
    docs = {id(n.body[0].value) for n in ast.walk(tree)
            if isinstance(n, (ast.Module, ast.FunctionDef, ast.AsyncFunctionDef, ast.ClassDef)) and n.body
            and isinstance(n.body[0], ast.Expr) and isinstance(n.body[0].value, ast.Constant)}
    out = []
    for node in ast.walk(tree):
        if isinstance(node, ast.JoinedStr) and SHOWN_COMMAND.search(ast.unparse(node)):
            docs.update(id(v) for v in ast.walk(node))      # an f-string that shows a whole command line
    for node in ast.walk(tree):
        if (isinstance(node, ast.Constant) and isinstance(node.value, str) and id(node) not in docs
                and FLAG.search(node.value) and not SHOWN_COMMAND.search(node.value)):
            out.append((node.lineno, node.value))
    return out


def test_flag_finder_finds_flags_anywhere_in_a_message():
    code = ('def f(x):\n    """Docs may say --target."""\n    raise ValueError(f"{x}: use --target instead")\n'
            'p = Problem("--samples", 1, "x")\nq = DesignError.single("a", 1, "see --out")\n'
            'ok = "run `codegen build --target q31`"\n')
    assert sorted(line for line, _ in _flag_strings(code)) == [3, 4, 5]


def test_no_library_message_names_a_flag():
    """Outside the CLI (cli.py, commands/) no string names a ``--flag``: library errors name arguments.

    What is let through: the writer's ``option`` hint (the caller names its own flag) and text that
    shows a whole command line (the report page's "reproduce with `codegen report ...`")."""
    allowed = {("codegen/emit/writer.py", "--force"),                 # the option hint: hint = "--force" if option
               ("codegen/report/html_sections.py", " --design "),      # the report page's regenerate command
               ("codegen/emit/ctext.py", "--design ")}                 # the header's rebuild command
    hits = []
    for path in sorted((ROOT / "codegen").rglob("*.py")):
        rel = path.relative_to(ROOT).as_posix()
        if rel == "codegen/cli.py" or rel.startswith("codegen/commands/"):
            continue
        for line, text in _flag_strings(path.read_text()):
            if (rel, text) not in allowed:
                hits.append(f"{rel}:{line}: {text!r}")
    assert not hits, "\n".join(hits)


def test_generate_write_and_build(tmp_path):
    d = codegen.load_design()
    files = codegen.generate(d, "float64")
    assert "codegen-manifest.sha256" in files
    folder = codegen.build(d, "float64", tmp_path)
    assert folder == tmp_path / "pendulum" / "float64"
    assert {p.name: p.read_bytes() for p in folder.iterdir()} == files
    assert codegen.write_files(files, folder) is False          # already holds them
    committed = ROOT / "generated" / "pendulum" / "float64"
    # the committed folder carries its compliance sheet (codegen build --measure): the same files with it
    sheet = json.loads((committed / "manifest.json").read_text()).get("compliance")
    assert {p.name: p.read_bytes() for p in committed.iterdir()} == codegen.generate(d, "float64", compliance=sheet)
    assert files["pendulum_f64.c"] == (committed / "pendulum_f64.c").read_bytes()   # the sheet changes no code


def test_verify_and_simulate_return_results():
    d = codegen.load_design()
    v = codegen.verify(d, "q15", duration_s=2.0)
    assert v.identical and v.steps_compared > 0 and v.to_dict()["mismatches"] == 0
    run = codegen.simulate(d, "step", shaper=True, duration_s=4.0, controller="c", target="float32")
    steps = round(4.0 / d.sampling.control_period_s)
    assert run.t.shape == run.payload_m.shape == (steps,)
    assert run.summary()["max_abs_u"] > 0


def test_state_space_where_a_plant_is_expected():
    """A python-control plant (here a StateSpace) stands for [qft.plant], a TF for a spec's weight."""
    base = codegen.load_design("builtin:qft_example")
    P = control.ss(control.tf([10.0], [0.02, 1.02, 1.0]))
    qft = dict(base.document["qft"])
    qft["plant"] = P
    qft["specs"] = {**qft["specs"], "output_disturbance": {"weight": control.tf([2.0, 0.0], [1.0, 4.0])}}
    d = codegen.make_design("fixed_motor", base=base, qft=qft)
    assert d.qft.plant.names == []
    w = np.logspace(-1, 2, 7)
    np.testing.assert_allclose(d.qft.plant.nominal().freqresp(w), [control.evalfr(P, 1j * x) for x in w], rtol=1e-10)
    report = codegen.check_qft(d)
    assert set(report.meets()) == {"stability", "output_disturbance", "tracking", "control_effort"}


def test_engine_entries_take_python_control_objects():
    """Every public engine function that takes a transfer function takes python-control's too."""
    from codegen.discrete import discretize
    from codegen.models import closed_loop_poles, linear_model
    from codegen.qft import high_frequency_gain_db, loop_margins
    from codegen.qft.specs import closed_loop_tf

    d = codegen.load_design()
    G_tf, G_ct = d.controller, d.controller.to_control()
    P_ss = control.ss(control.tf([1.0], [0.6, 1.0, 0.0]))
    P_tf = codegen.as_tf(P_ss)
    assert discretize(G_ct, 1e-3).sections == discretize(G_tf, 1e-3).sections
    lm = linear_model(d.plant.parameters, d.plant.variant)
    np.testing.assert_allclose(np.sort_complex(closed_loop_poles(lm, G_ct)),
                               np.sort_complex(closed_loop_poles(lm, G_tf)), rtol=1e-12)
    assert high_frequency_gain_db(G_ct) == high_frequency_gain_db(G_tf)
    assert loop_margins(control.series(P_ss, G_ct)).to_dict() == pytest.approx(
        loop_margins(P_tf * G_tf).to_dict(), rel=1e-9)
    a = closed_loop_tf("tracking", P_ss, G_ct, 1.0, d.prefilter.to_control())
    b = closed_loop_tf("tracking", P_tf, G_tf, codegen.TF.gain(1.0), d.prefilter)
    np.testing.assert_allclose(a.freqresp([0.5, 5.0]), b.freqresp([0.5, 5.0]), rtol=1e-9)
