"""Design-file expressions (codegen.expr): parsed against a whitelist, never run; interval bounds are sound.

The references here are independent of the module: hand-built sympy expressions, and
the test's own float and mpmath evaluators of the trees the hypothesis strategies draw.
"""

from __future__ import annotations

import io
import math
import subprocess
import sys
import time
import tokenize
from importlib import resources
from pathlib import Path

import mpmath
import pytest
import sympy
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st

from codegen.expr import (
    FUNCTIONS,
    MAX_CHARS,
    MAX_DEPTH,
    MAX_EXPONENT,
    check_over_box,
    evaluate,
    interval_bounds,
    parse,
)
from codegen.uncertain import parse_expression

NAMES = {"K", "Tm", "Te"}
PWN = "Symbol.__new__.__globals__['__builtins__']['__import__']('os').system('touch pwned') + K"


@pytest.fixture(scope="module", autouse=True)
def _warm():
    parse("K + 1", NAMES)  # sympy's import is not part of the time bound below


# ------------------------------------------------------------ the payloads
def _example_with(num0: str) -> str:
    text = (resources.files("codegen.design") / "builtin" / "qft_example.toml").read_text()
    old = 'num = ["K"]'
    assert old in text
    escaped = num0.replace("\\", "\\\\").replace('"', '\\"')
    return text.replace(old, f'num = ["{escaped}"]', 1)


@pytest.mark.parametrize("payload", [PWN, pytest.param("(lambda: 1)()", marks=pytest.mark.slow)],
                         ids=["import-os-system", "lambda-call"])
def test_payload_through_the_cli_runs_nothing(tmp_path, payload):
    design = tmp_path / "hostile.toml"
    design.write_text(_example_with(payload))
    proc = subprocess.run([sys.executable, "-m", "codegen", "design", "--design", str(design)], cwd=tmp_path,
                          capture_output=True, text=True, timeout=120, check=False)
    assert proc.returncode == 2, proc.stderr
    lines = [ln for ln in proc.stderr.splitlines() if ln.strip()]
    assert len(lines) == 1, lines
    assert "qft.plant.num[0]: got " in lines[0] and "Traceback" not in proc.stderr
    assert not (tmp_path / "pwned").exists(), "a design file ran code"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["hostile.toml"]


# ------------------------------------------------------- rejected constructs
REJECTED = [
    # (text, words the message must hold)
    (PWN, "attribute access"),
    ("K.real", "attribute access `.real`"),
    ("Symbol.__new__", "attribute access `.__new__`"),
    ("K[0]", "subscript"),
    ("(lambda: 1)()", "lambda"),
    ("lambda: K", "lambda"),
    ("__import__('os')", "call of `__import__`"),
    ("eval('1')", "call of `eval`"),
    ("exec('1')", "call of `exec`"),
    ("open('x')", "call of `open`"),
    ("sin(x=1)", "keyword argument `x=`"),
    ("sin(**K)", "keyword unpacking"),
    ("sin(*K)", "starred"),
    ("sin(K, K)", "takes 1 argument"),
    ("'abc'", "string literal"),
    ("b'abc'", "string literal"),
    ("f'{K}'", "f-string"),
    ("K < 1", "comparison `<`"),
    ("K == Tm", "comparison `==`"),
    ("K and Tm", "boolean operator `and`"),
    ("not K", "operator `not`"),
    ("~K", "operator `~`"),
    ("K // 2", "operator `//`"),
    ("K % 2", "operator `%`"),
    ("K if Tm else Te", "conditional expression"),
    ("[K for K in Tm]", "comprehension"),
    ("(K for K in Tm)", "generator expression"),
    ("[K]", "list display"),
    ("{K: 1}", "dict display"),
    ("K, Tm", "tuple"),
    ("(K := 1)", "assignment"),
    ("True", "literal `True`"),
    ("None", "literal `None`"),
    ("1j", "complex literal"),
    ("foo", "unknown name `foo`; allowed: K, Te, Tm, pi, e"),
    ("sqrt", "function `sqrt` is not called"),
    ("K ** Tm", "constant exponent"),
    ("9**9**9**9", "too large"),
    ("10**10**10", "too large"),
    ("(2**64)**64**64", "too large"),
    ("1e99**64", "constant"),
    ("exp(exp(exp(100.0)))", "constant"),
    ("1" + "0" * 5000, "characters long"),
    ("1" + "0" * 150, "out of range"),
    ("1e400", "out of range"),
    ("1e-400", "out of range"),
    ("1/0", "division by zero"),
    ("sqrt(-1)", "constant"),
    ("(" * 1000 + "1" + ")" * 1000, "characters long"),
    ("(" * 300 + "1" + ")" * 300, "does not parse"),
    ("-" * 100000 + "1", "characters long"),
    ("-" * 1999 + "1", "syntax nodes"),
    ("sin(" * 70 + "K" + ")" * 70, f"more than {MAX_DEPTH} levels"),
    ("K +" * 700 + "K", "characters long"),
    ("K + " * 450 + "K", "syntax nodes"),
    ("x y", "does not parse"),
    ("", "empty"),
    ("K\x00", "character U+0000"),
    ("\uff2b", "character U+FF2B"),  # fullwidth K: Python would normalize it to the name K
]


@pytest.mark.parametrize("text,words", REJECTED, ids=[f"{i}:{t[:20]}" for i, (t, _) in enumerate(REJECTED)])
def test_rejected_in_bounded_time_naming_the_construct(text, words):
    t0 = time.perf_counter()
    with pytest.raises(ValueError) as info:
        parse(text, NAMES)
    assert time.perf_counter() - t0 < 1.0
    assert words in str(info.value), str(info.value)
    # The public entry point of codegen.uncertain says the same.
    with pytest.raises(ValueError):
        parse_expression(text, NAMES)


def test_qft_spec_line_names_the_field_and_the_construct():
    from codegen.design import load_design_text
    from codegen.errors import DesignError

    with pytest.raises(DesignError) as info:
        load_design_text(_example_with("K.__class__").encode(), "<t>")
    lines = info.value.lines()
    assert len(lines) == 1
    assert lines[0].startswith("qft.plant.num[0]: got 'K.__class__', expected an expression of the parameters "
                               "['K', 'Te', 'Tm'] (attribute access `.__class__` is not allowed)")


# -------------------------------------------------------- accepted, checked
K, Tm, Te = (sympy.Symbol(n, real=True) for n in ("K", "Tm", "Te"))
ACCEPTED = [
    ("K", K),
    ("Tm*Te", Tm * Te),
    ("Tm + Te", Tm + Te),
    ("2*K*Tm", 2 * K * Tm),
    ("K/3", K / sympy.Integer(3)),
    ("1/3", sympy.Rational(1, 3)),
    ("-K**2", -(K**2)),
    ("(-K)**2", K**2),
    ("K**-2", K ** sympy.Integer(-2)),
    ("K**(1/2)", sympy.sqrt(K)),
    ("sqrt(K)", sympy.sqrt(K)),
    ("2**-1", sympy.Rational(1, 2)),
    ("1.5e-3*K", sympy.Float(0.0015) * K),
    ("0.02", sympy.Float(0.02)),
    ("0", sympy.Integer(0)),
    ("pi*Tm", sympy.pi * Tm),
    ("e", sympy.E),
    ("exp(-Tm/Te)", sympy.exp(-Tm / Te)),
    ("log(K) + sin(Tm) - cos(Te)*tan(K)", sympy.log(K) + sympy.sin(Tm) - sympy.cos(Te) * sympy.tan(K)),
    ("abs(K) + atan(Tm) + tanh(Te) + sinh(K) + cosh(Tm)",
     sympy.Abs(K) + sympy.atan(Tm) + sympy.tanh(Te) + sympy.sinh(K) + sympy.cosh(Tm)),
    ("+K - -Tm", K + Tm),
    ("((((K))))", K),
    ("K" + " + K" * 100, 101 * K),
    ("K**" + str(MAX_EXPONENT), K**MAX_EXPONENT),
]


@pytest.mark.parametrize("text,expected", ACCEPTED, ids=[t[:30] for t, _ in ACCEPTED])
def test_accepted_expressions_build_the_expected_sympy(text, expected):
    got = parse(text, NAMES)
    assert sympy.simplify(got.sympy - expected) == 0
    assert got.sympy.free_symbols == expected.free_symbols and all(s.is_real for s in got.sympy.free_symbols)
    point = {K: 1.7, Tm: 0.3, Te: 0.04}
    assert _close(float(got.sympy.evalf(30, subs=point)), float(expected.evalf(30, subs=point)))
    assert sympy.simplify(parse_expression(text, NAMES) - expected) == 0


def test_sympy_does_not_simplify_at_parse_time():
    # Automatic evaluation is off (its slow paths are unbounded): the expression stays as written and a
    # hostile mix of floats, radicals and logarithms that sympy needs seconds to simplify parses at once.
    t0 = time.perf_counter()
    parse("(tanh(sinh(((log((0.5-K)))**(2))**(-64)))/(log(((((1e-99+3))**(-3)-(atan(K)-(e+pi)))/1e-99)))**(-64))",
          NAMES)
    parse("cos(cos((sinh(((3)**(-3)+pi))+(sqrt(((0.5)**((2**6))*(9999999999)**((1/3))))+(((1e99+K))**((2**6)))"
          "**(-3)))))", NAMES)
    assert time.perf_counter() - t0 < 1.0
    assert parse("K - K", NAMES).sympy != 0


def test_a_parameter_named_like_a_constant_wins():
    assert sympy.simplify(parse("e*2", {"e"}).sympy - 2 * sympy.Symbol("e", real=True)) == 0


# ------------------------------------------------- the test's own evaluators
# A tree is ("num", v) | ("name", n) | ("pi",) | (op, a, b) for op in + - * / | ("pow", a, n) | ("neg", a) | (fn, a).
BOX_NAMES = ("a", "b", "c")


def render(t) -> str:
    k = t[0]
    if k == "num":
        return repr(t[1])
    if k == "name":
        return t[1]
    if k == "pi":
        return "pi"
    if k in "+-*/":
        return f"({render(t[1])} {k} {render(t[2])})"
    if k == "pow":
        return f"({render(t[1])})**({t[2]})"
    if k == "neg":
        return f"-({render(t[1])})"
    return f"{k}({render(t[1])})"


_F = {"sqrt": math.sqrt, "exp": math.exp, "log": math.log, "sin": math.sin, "cos": math.cos, "tan": math.tan,
      "sinh": math.sinh, "cosh": math.cosh, "tanh": math.tanh, "atan": math.atan, "abs": abs}
_MP = {"sqrt": mpmath.sqrt, "exp": mpmath.exp, "log": mpmath.log, "sin": mpmath.sin, "cos": mpmath.cos,
       "tan": mpmath.tan, "sinh": mpmath.sinh, "cosh": mpmath.cosh, "tanh": mpmath.tanh, "atan": mpmath.atan,
       "abs": abs}


def feval(t, p) -> float:
    """Plain float evaluation in the tree's order; nan where undefined, inf on overflow."""
    try:
        return _feval(t, p)
    except (ZeroDivisionError, ValueError):
        return math.nan
    except OverflowError:
        return math.inf


def _feval(t, p):
    k = t[0]
    if k == "num":
        return float(t[1])
    if k == "name":
        return p[t[1]]
    if k == "pi":
        return math.pi
    if k in "+-*/":
        a, b = _feval(t[1], p), _feval(t[2], p)
        return {"+": a + b, "-": a - b, "*": a * b}[k] if k != "/" else a / b
    if k == "pow":
        r = _feval(t[1], p) ** t[2]
        if isinstance(r, complex):  # Python's value of a negative base to a fractional power
            raise ValueError("not real")
        return r
    if k == "neg":
        return -_feval(t[1], p)
    x = _feval(t[1], p)
    return x if math.isnan(x) else _F[k](x)


_MP_TRIG_LIMIT = mpmath.mpf(2) ** 1024   # beyond every float: the float evaluation is inf or nan there anyway


def mpeval(t, p):
    """The value at 60 digits, or None where the real function is undefined."""
    with mpmath.workdps(60):
        try:
            v = _mpeval(t, p)
        except (ZeroDivisionError, ValueError):
            return None
        return v if isinstance(v, mpmath.mpf) and mpmath.isfinite(v) else None


def _mpeval(t, p):
    k = t[0]
    if k == "num":
        return mpmath.mpf(t[1])
    if k == "name":
        return mpmath.mpf(p[t[1]])
    if k == "pi":
        return +mpmath.pi
    if k in "+-*/":
        a, b = _mpeval(t[1], p), _mpeval(t[2], p)
        if k == "/" and b == 0:
            raise ZeroDivisionError
        return {"+": lambda: a + b, "-": lambda: a - b, "*": lambda: a * b, "/": lambda: a / b}[k]()
    if k == "pow":
        base = _mpeval(t[1], p)
        if base == 0 and t[2] < 0:
            raise ZeroDivisionError
        if base < 0 and t[2] != int(t[2]):
            raise ValueError("not real")
        return base ** mpmath.mpf(t[2])
    if k == "neg":
        return -_mpeval(t[1], p)
    x = _mpeval(t[1], p)
    if k in ("sin", "cos", "tan") and mpmath.isfinite(x) and abs(x) > _MP_TRIG_LIMIT:
        # The oracle's argument reduction needs pi to as many bits as the argument's exponent: for a
        # nested exp or power it does not finish (a CI run hung in mpmath's pi for cos of such a value).
        # Such a point has no reference value here; hypothesis draws another.
        assume(False)
    if (k == "sqrt" and x < 0) or (k == "log" and x <= 0) or (k == "tan" and mpmath.cos(x) == 0):
        raise ValueError(k)
    return _MP[k](x)


def subtrees(t):
    yield t
    for c in t[1:]:
        if isinstance(c, tuple):
            yield from subtrees(c)


literals = st.one_of(st.integers(0, 12), st.floats(0.01, 20.0).map(lambda v: float(f"{v:.4g}")))
leaves = st.one_of(literals.map(lambda v: ("num", v)), st.sampled_from(BOX_NAMES).map(lambda n: ("name", n)),
                   st.just(("pi",)))


def _extend(children):
    return st.one_of(
        st.tuples(st.sampled_from("+-*/"), children, children),
        st.tuples(st.just("pow"), children, st.one_of(st.integers(-3, 4), st.sampled_from([0.5, 1.5, -0.5, 2.0]))),
        st.tuples(st.just("neg"), children),
        st.tuples(st.sampled_from(FUNCTIONS), children),
    )


trees = st.recursive(leaves, _extend, max_leaves=12)
coords = st.floats(-4.0, 4.0, allow_nan=False).map(lambda v: float(f"{v:.3g}"))
points = st.fixed_dictionaries({n: coords for n in BOX_NAMES})


def _close(x, y) -> bool:
    return abs(x - y) <= 1e-9 * max(1.0, abs(x), abs(y))


@settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(tree=trees, point=points)
def test_random_expressions_parse_to_their_value(tree, point):
    text = render(tree)
    try:
        e = parse(text, BOX_NAMES)
    except ValueError as exc:
        # Refused only for a sub-expression that is undefined, out of range or exactly zero (sympy reduces
        # log(sin(pi)) to log(0); 60 digits see 1e-61), which then shows at this point too.
        inner = [mpeval(s, point) for s in subtrees(tree)]
        assert any(v is None or abs(v) > 1e300 or abs(v) < 1e-40 for v in inner), (text, exc)
        return
    # The module's float evaluation is the test's, operation for operation.
    f = feval(tree, point)
    g = evaluate(e, point)
    assert (math.isnan(f) and math.isnan(g)) or f == g, (text, f, g)
    # Compare where the value is well conditioned: every intermediate of moderate size (sin(pi/1e-191) is not).
    inner = [mpeval(s, point) for s in subtrees(tree)]
    assume(all(v is not None and abs(v) < 1e8 for v in inner))
    # sin(pi) is 1.2e-16 in floats, 1e-61 at 60 digits and exactly 0 to sympy, which then reduces
    # log(sin(pi)) to log(0) = zoo: an intermediate that only rounding keeps off zero is not well conditioned.
    assume(all(v == 0 or abs(v) > 1e-40 for v in inner))
    # x**0.5 has an unbounded derivative at x = 0: evalf's 30-digit (1.0 - 1.0) is a tiny signed number
    # and (-1e-80)**0.5 is imaginary, so a fractional power of a base at zero is not well conditioned;
    # sqrt(x) is the same power (evalf gave sqrt(pi - pi) = 3.3e-69 i).
    bases = [mpeval(s[1], point) for s in subtrees(tree)
             if (s[0] == "pow" and not float(s[2]).is_integer()) or s[0] == "sqrt"]
    assume(all(abs(b) > 1e-12 for b in bases))
    value = e.sympy.evalf(30, subs={sympy.Symbol(n, real=True): sympy.Float(v, 30) for n, v in point.items()})
    assert value.is_real, (text, value)
    ref = mpeval(tree, point)
    assert _close(float(value), float(ref)), (text, value, ref)


@st.composite
def boxes(draw):
    out = {}
    for n in BOX_NAMES:
        lo = draw(coords)
        hi = draw(st.one_of(st.just(lo), coords.filter(lambda v, lo=lo: v >= lo)))
        out[n] = (lo, max(lo, hi))
    return out


@settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(tree=trees, box=boxes(), ts=st.lists(st.fixed_dictionaries({n: st.floats(0, 1) for n in BOX_NAMES}),
                                           min_size=1, max_size=8))
def test_interval_bounds_hold_every_value_in_the_box(tree, box, ts):
    try:
        e = parse(render(tree), BOX_NAMES)
    except ValueError:
        assume(False)
    lo, hi = interval_bounds(e, box)
    assert not (math.isnan(lo) or math.isnan(hi)) and lo <= hi
    corners = [{n: box[n][0] for n in BOX_NAMES}, {n: box[n][1] for n in BOX_NAMES}]
    pts = corners + [{n: min(max(box[n][0] + t[n] * (box[n][1] - box[n][0]), box[n][0]), box[n][1])
                      for n in BOX_NAMES} for t in ts]
    for p in pts:
        f = feval(tree, p)
        if math.isfinite(lo) and math.isfinite(hi):
            # Finite bounds prove the expression defined and finite over the box (the float value is
            # checked before the 60-digit oracle, which may decline a point).
            assert math.isfinite(f) and lo <= f <= hi, (render(tree), box, p, f, (lo, hi))
            ref = mpeval(tree, p)
            assert ref is not None and lo <= ref <= hi, (render(tree), box, p, ref, (lo, hi))


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(tree=trees, box=boxes(), ts=st.lists(st.fixed_dictionaries({n: st.floats(0, 1) for n in BOX_NAMES}),
                                           min_size=1, max_size=8))
def test_a_proved_sign_holds_at_every_point(tree, box, ts):
    try:
        e = parse(render(tree), BOX_NAMES)
    except ValueError:
        assume(False)
    sub = {n: box[n] for n in e.names}
    res = check_over_box(e, sub, require="sign", max_boxes=200)
    if res.witness is not None:  # a refutation is real: the value there is zero, non-finite or of the other sign
        v = feval(tree, {**{n: box[n][0] for n in BOX_NAMES}, **res.witness})
        assert not math.isfinite(v) or v == 0.0 or (v > 0) != (res.sign > 0)
    if not res.proved:
        return
    for t in ts:
        p = {n: min(max(box[n][0] + t[n] * (box[n][1] - box[n][0]), box[n][0]), box[n][1]) for n in BOX_NAMES}
        f = feval(tree, p)
        assert math.isfinite(f) and f != 0.0 and (f > 0) == (res.sign > 0), (render(tree), box, p, f)


def test_interval_functions_are_tight_where_they_can_be():
    a = {"a": (0.0, 1.0)}
    assert interval_bounds(parse("sin(a)", "a"), {"a": (-10.0, 10.0)}) == (-1.0, 1.0)
    lo, hi = interval_bounds(parse("cos(a)", "a"), {"a": (0.1, 0.2)})
    assert math.cos(0.2) - 1e-15 < lo < math.cos(0.2) and math.cos(0.1) < hi < math.cos(0.1) + 1e-15
    assert interval_bounds(parse("1/a", "a"), a) == (-math.inf, math.inf)
    assert interval_bounds(parse("log(a)", "a"), a) == (-math.inf, math.inf)
    assert interval_bounds(parse("tan(a)", "a"), {"a": (1.0, 2.0)}) == (-math.inf, math.inf)
    assert interval_bounds(parse("sqrt(a - 1)", "a"), {"a": (1.0, 2.0)})[0] == 0.0  # an exact zero stays zero
    assert interval_bounds(parse("a**2", "a"), {"a": (-1.0, 2.0)})[0] == 0.0
    assert interval_bounds(parse("exp(a)", "a"), {"a": (0.0, 1000.0)}) == (-math.inf, math.inf)  # overflows


def test_box_check_finds_a_sign_change_between_grid_points():
    e = parse("(a - 0.2)*(a - 0.3)", {"a"})
    grid = [{"a": 0.0}, {"a": 0.5}, {"a": 1.0}]
    assert all(evaluate(e, p) > 0 for p in grid)  # the old 3-point grid saw nothing
    res = check_over_box(e, {"a": (0.0, 1.0)}, require="sign", samples=grid)
    assert not res.proved and res.witness is not None and 0.2 < res.witness["a"] < 0.3 and res.value < 0
    for text, box in [("M", {"M": (0.5, 0.7)}), ("1 + a**2", {"a": (-3.0, 3.0)}),
                      ("Tm*Te", {"Tm": (0.5, 1.5), "Te": (0.01, 0.03)}), ("-1 - a + a", {"a": (-2.0, 2.0)})]:
        assert check_over_box(parse(text, box), box, require="sign").proved, text


# --------------------------------------------- no evaluation of user text
# Names that turn text into code or objects. Each allowed use is listed with the reason it is safe.
_DANGEROUS = {"parse_expr", "sympify", "parsing", "lambdify", "eval", "exec", "compile", "__import__",
              "literal_eval", "S"}
_BUILTINS_ONLY = {"eval", "exec", "compile", "__import__"}  # `x.compile(`, `re.compile(` are other functions
ALLOWED = {
    # sympy.lambdify prints an already-built sympy expression to Python and runs that: the expressions come from
    # codegen.expr (whitelisted atoms only) or from model equations written in this package.
    ("codegen/uncertain.py", "lambdify"),
    ("codegen/models/linear.py", "lambdify"),
    # The ode and lti plant kinds' equations and matrices: parsed by codegen.expr (codegen.design.plant_section).
    ("codegen/models/kinds/ode.py", "lambdify"),
    ("codegen/models/kinds/lti.py", "lambdify"),
    ("firmware_sim/plant.py", "lambdify"),
}


def _package_files():
    import codegen

    roots = [Path(codegen.__file__).parent]
    try:
        import firmware_sim

        roots.append(Path(firmware_sim.__file__).parent)
    except ImportError:
        pass
    for root in roots:
        for path in sorted(root.rglob("*.py")):
            yield f"{root.name}/{path.relative_to(root).as_posix()}", path


def _hits(source: str):
    """Code tokens (not strings or comments) naming an evaluator."""
    toks = [t for t in tokenize.generate_tokens(io.StringIO(source).readline)
            if t.type not in (tokenize.COMMENT, tokenize.NL, tokenize.NEWLINE, tokenize.INDENT, tokenize.DEDENT)]
    for i, t in enumerate(toks):
        if t.type != tokenize.NAME or t.string not in _DANGEROUS:
            continue
        after_dot = i > 0 and toks[i - 1].string == "."
        called = i + 1 < len(toks) and toks[i + 1].string == "("
        if t.string in _BUILTINS_ONLY and (after_dot or not called):
            continue
        if t.string == "S" and not (after_dot and toks[i - 2].string == "sympy"):
            continue
        if t.string == "parsing" and not after_dot:
            continue
        yield t.string, t.start[0]


def test_hits_detects_what_it_should():
    src = "x = eval(t)\ny = sympy.sympify(t)\nfrom sympy.parsing.sympy_parser import parse_expr\nz = re.compile(t)\n" \
          "w = 'eval(' # exec(t)\nv = sympy.S('1')\nu = ast.parse(t, mode='eval')\n"
    assert sorted(name for name, _ in _hits(src)) == ["S", "eval", "parse_expr", "parsing", "sympify"]


def test_no_evaluator_of_text_in_the_package():
    found = []
    files = list(_package_files())
    assert any(name == "codegen/expr.py" for name, _ in files)
    for name, path in files:
        for word, line in _hits(path.read_text()):
            if (name, word) not in ALLOWED:
                found.append(f"{name}:{line}: {word}")
    assert not found, found


def test_limits_are_generous_for_plant_models():
    # A long but honest coefficient: a sum of products of every parameter, nested a few levels.
    text = " + ".join(f"{i + 1}.5*K*Tm*Te**2/(1 + Tm)" for i in range(20))
    assert len(text) < MAX_CHARS
    e = parse(text, NAMES)
    assert e.names == NAMES
