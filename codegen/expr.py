"""Arithmetic expressions from design files: parsed against a whitelist, never run.

A design file writes some numbers as expressions of named quantities, for
example the coefficients of an uncertain plant (``"Tm*Te"``, ``"2*zeta*wn"``).
Design files are shared and pulled into CI, so their text must never execute:
:func:`parse` reads it with :func:`ast.parse` (``mode="eval"``, which only
builds a syntax tree) and accepts nothing but

- numeric literals: ``int`` or ``float`` (not ``bool``, ``complex`` or strings),
  zero or of magnitude in [1e-100, 1e100];
- names from the caller's set (parameters; later states and inputs) and the
  constants ``pi`` and ``e`` (a caller's name of the same spelling wins);
- binary ``+ - * / **``, unary ``-`` and ``+``, parentheses;
- calls of :data:`FUNCTIONS` (one positional argument each).

Anything else (attribute access, subscripts, lambdas, comprehensions, keyword
arguments, strings, comparisons, boolean operators, other callables, unknown
names, non-ASCII text) raises ``ValueError`` naming the construct. The sympy
expression is then built node by node from that tree, with sympy's operators on
sympy atoms and sympy's automatic evaluation off (the expression stays as written):
no ``parse_expr``, no ``sympify`` of text, no ``eval``/``exec``.

Bounded time and memory for any text (limits generous for plant models):

- at most :data:`MAX_CHARS` characters, :data:`MAX_NODES` syntax nodes and
  :data:`MAX_DEPTH` levels of nesting (whatever :func:`ast.parse` itself raises on
  hostile text, RecursionError and MemoryError included, becomes ``ValueError``);
- an exponent must be a constant (no names) of magnitude <= :data:`MAX_EXPONENT`;
- every constant sub-expression must evaluate to a finite float of magnitude
  <= :data:`MAX_CONSTANT` (so ``9**9**9**9`` is refused at once instead of being
  computed, and no integer arithmetic of the compiled expression can grow);
- sympy builds the expression unevaluated, so none of its simplification runs.

:func:`interval_bounds` bounds an expression over a box of its names by interval
arithmetic rounded outward, and :func:`check_over_box` proves (with bisection of
the box) that an expression is finite, or keeps one strict sign, over a box.
"""

from __future__ import annotations

import ast
import math
import operator
from collections import deque
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import Any

__all__ = ["CONSTANTS", "FUNCTIONS", "MAX_CHARS", "MAX_CONSTANT", "MAX_DEPTH", "MAX_EXPONENT", "MAX_LITERAL",
           "MAX_NODES", "BoxCheck", "Expression", "check_over_box", "evaluate",
           "interval_bounds", "parse"]

MAX_CHARS = 2000
MAX_NODES = 400
MAX_DEPTH = 64
MAX_EXPONENT = 64
MAX_LITERAL = 1e100
MAX_CONSTANT = 1e300

#: The callable names, each taking one argument (``log`` is the natural logarithm).
FUNCTIONS = ("sqrt", "exp", "log", "sin", "cos", "tan", "sinh", "cosh", "tanh", "atan", "abs")
#: Named constants: name -> float value (the exact value lies within one ulp of it).
CONSTANTS = {"pi": math.pi, "e": math.e}

_CHAINS = {ast.Add: ("sum", "+"), ast.Sub: ("sum", "-"), ast.Mult: ("prod", "*"), ast.Div: ("prod", "/")}
_OPS = {"+": operator.add, "-": operator.sub, "*": operator.mul, "/": operator.truediv}
_BINOP_TEXT = {ast.FloorDiv: "//", ast.Mod: "%", ast.MatMult: "@", ast.LShift: "<<", ast.RShift: ">>",
               ast.BitOr: "|", ast.BitXor: "^", ast.BitAnd: "&"}
_UNARY_TEXT = {ast.Not: "not", ast.Invert: "~"}
_CONSTRUCTS = {
    ast.Lambda: "lambda", ast.IfExp: "conditional expression (`if ... else`)", ast.Dict: "dict display",
    ast.Set: "set display", ast.List: "list display", ast.Tuple: "tuple", ast.ListComp: "comprehension",
    ast.SetComp: "comprehension", ast.DictComp: "comprehension", ast.GeneratorExp: "generator expression",
    ast.Await: "`await`", ast.Yield: "`yield`", ast.YieldFrom: "`yield`", ast.NamedExpr: "assignment `:=`",
    ast.JoinedStr: "f-string", ast.FormattedValue: "f-string", ast.Starred: "starred argument `*`",
    ast.Slice: "slice",
}


@dataclass(frozen=True)
class Node:
    """One node of a validated expression tree.

    ``kind`` is ``"num"`` (``value`` an int or float), ``"name"`` or ``"const"``
    (``value`` the name), ``"sum"`` or ``"prod"`` (a left-to-right chain: ``args``
    the operands, ``value`` the operators ``"+" "-"`` or ``"*" "/"`` between
    them), ``"pow"`` (base and exponent), ``"neg" "pos"`` (one arg) or ``"call"``
    (``value`` the function name, one arg). Chains keep ``a + b + ... + z`` shallow.
    """

    kind: str
    args: tuple[Node, ...] = ()
    # int | float | str | tuple[str, ...] | None depending on ``kind`` (see above); the
    # evaluators dispatch on ``kind``, so a union would need a cast at every use.
    value: Any = None

    def names(self) -> frozenset[str]:
        if self.kind == "name":
            return frozenset((self.value,))
        out: frozenset[str] = frozenset()
        for a in self.args:
            out |= a.names()
        return out


@dataclass(frozen=True)
class Expression:
    """A parsed expression: its text, its validated tree and the sympy expression.

    Attributes
    ----------
    text : str
    tree : Node
    sympy : sympy.Expr
        Built from ``tree``; names are ``sympy.Symbol(name, real=True)``.
    names : frozenset of str
        The caller's names the expression uses.
    """

    text: str
    tree: Node
    sympy: object = field(compare=False)
    names: frozenset[str] = frozenset()

    @property
    def size(self) -> int:
        """Number of tree nodes (the cost of one interval or float evaluation)."""
        return sum(1 for _ in _iter_nodes(self.tree))


# ------------------------------------------------------------------ parsing
def parse(text: str, names) -> Expression:
    """Parse ``text`` into an :class:`Expression` of ``names``.

    Parameters
    ----------
    text : str
        For example ``"M"``, ``"2*zeta*wn"``, ``"Tm + Te"`` or ``"0"``.
    names : iterable of str
        The names the expression may use.

    Raises
    ------
    ValueError
        When the text is not an expression of the whitelist above or breaks a
        limit; the message names the construct, for example
        ``attribute access `.__new__` is not allowed``.
    """
    names = frozenset(names)
    if not isinstance(text, str):
        raise ValueError(f"is a {type(text).__name__}, not a string")
    if len(text) > MAX_CHARS:
        raise ValueError(f"is {len(text)} characters long (at most {MAX_CHARS})")
    bad = next((c for c in text if not (32 <= ord(c) < 127 or c in "\t\n\r")), None)
    if bad is not None:
        raise ValueError(f"holds the character U+{ord(bad):04X} (only printable ASCII)")
    if not text.strip():
        raise ValueError("is empty")
    try:
        body = ast.parse(text, mode="eval").body
    except SyntaxError as exc:
        where = f" at column {exc.offset}" if exc.offset else ""
        raise ValueError(f"does not parse: {exc.msg}{where}") from None
    except (RecursionError, MemoryError, ValueError, OverflowError):
        raise ValueError(f"is too complex to parse (at most {MAX_DEPTH} levels of nesting)") from None
    count = sum(1 for n in ast.walk(body) if isinstance(n, ast.expr))
    if count > MAX_NODES:
        raise ValueError(f"has {count} syntax nodes (at most {MAX_NODES})")
    tree = _Converter(text, names).convert(body, 0)
    import sympy

    try:
        # Unevaluated: sympy's automatic simplification has slow paths (seconds, or no end, for a 100-character
        # mix of floats, radicals and logarithms), and the expression stays the one interval arithmetic bounds.
        with sympy.evaluate(False):
            expr = _Builder(tree).build()
    except (ArithmeticError, RecursionError, MemoryError, TypeError) as exc:  # sympy on a valid but odd tree
        raise ValueError(f"could not be built ({type(exc).__name__})") from None

    # sympy's own simplification can still reach a pole, e.g. log(0*k) -> zoo.
    if expr.has(sympy.zoo, sympy.oo, sympy.nan, sympy.I):
        raise ValueError(f"is not a finite real expression (sympy reduces it to {_short(str(expr))})")
    return Expression(text, tree, expr, tree.names())


def _short(text: str) -> str:
    return text if len(text) <= 40 else text[:37] + "..."


def _snippet(text: str, node: ast.AST) -> str:
    seg = ast.get_source_segment(text, node) or type(node).__name__
    seg = " ".join(seg.split())
    return seg if len(seg) <= 40 else seg[:37] + "..."


class _Converter:
    """Checks the syntax tree against the whitelist and turns it into :class:`Node`."""

    def __init__(self, text: str, names: frozenset[str]):
        self.text = text
        self.names = names

    def allowed(self) -> str:
        return ", ".join([*sorted(self.names), *(c for c in CONSTANTS if c not in self.names)])

    def convert(self, node: ast.AST, depth: int) -> Node:
        if depth > MAX_DEPTH:
            raise ValueError(f"nests more than {MAX_DEPTH} levels deep")
        d = depth + 1
        if isinstance(node, ast.Constant):
            return self.constant(node)
        if isinstance(node, ast.Name):
            if node.id in self.names:
                return Node("name", value=node.id)
            if node.id in CONSTANTS:
                return Node("const", value=node.id)
            if node.id in FUNCTIONS:
                raise ValueError(f"function `{node.id}` is not called (write `{node.id}(...)`)")
            raise ValueError(f"unknown name `{node.id}`; allowed: {self.allowed()}")
        if isinstance(node, ast.BinOp):
            if isinstance(node.op, ast.Pow):
                return Node("pow", (self.convert(node.left, d), self.convert(node.right, d)))
            if type(node.op) not in _CHAINS:
                op = _BINOP_TEXT.get(type(node.op), type(node.op).__name__)
                raise ValueError(f"operator `{op}` is not allowed; operators: + - * / **")
            # Walk the left spine of a + b - c ... (or a * b / c ...) iteratively: one level, not one per term.
            kind = _CHAINS[type(node.op)][0]
            right, ops = [], []
            while isinstance(node, ast.BinOp) and _CHAINS.get(type(node.op), (None,))[0] == kind:
                right.append(node.right)
                ops.append(_CHAINS[type(node.op)][1])
                node = node.left
            args = [self.convert(node, d), *(self.convert(x, d) for x in reversed(right))]
            return Node(kind, tuple(args), tuple(reversed(ops)))
        if isinstance(node, ast.UnaryOp):
            if isinstance(node.op, ast.USub):
                return Node("neg", (self.convert(node.operand, d),))
            if isinstance(node.op, ast.UAdd):
                return Node("pos", (self.convert(node.operand, d),))
            raise ValueError(f"operator `{_UNARY_TEXT.get(type(node.op), '?')}` is not allowed; "
                             "operators: + - * / **")
        if isinstance(node, ast.Call):
            return self.call(node, d)
        if isinstance(node, ast.Attribute):
            raise ValueError(f"attribute access `.{node.attr}` is not allowed")
        if isinstance(node, ast.Subscript):
            raise ValueError(f"subscript `{_snippet(self.text, node)}` is not allowed")
        if isinstance(node, ast.Compare):
            cmp_ops = {ast.Eq: "==", ast.NotEq: "!=", ast.Lt: "<", ast.LtE: "<=", ast.Gt: ">", ast.GtE: ">=",
                       ast.Is: "is", ast.IsNot: "is not", ast.In: "in", ast.NotIn: "not in"}
            raise ValueError(f"comparison `{cmp_ops.get(type(node.ops[0]), '?')}` is not allowed")
        if isinstance(node, ast.BoolOp):
            op = "and" if isinstance(node.op, ast.And) else "or"
            raise ValueError(f"boolean operator `{op}` is not allowed")
        what = _CONSTRUCTS.get(type(node), f"`{type(node).__name__}`")
        raise ValueError(f"{what} `{_snippet(self.text, node)}` is not allowed")

    def constant(self, node: ast.Constant) -> Node:
        v = node.value
        if isinstance(v, bool) or v is None or v is Ellipsis:
            raise ValueError(f"literal `{v!r}` is not allowed (numbers only)")
        if isinstance(v, (str, bytes)):
            raise ValueError(f"string literal `{_snippet(self.text, node)}` is not allowed")
        if isinstance(v, complex):
            raise ValueError(f"complex literal `{_snippet(self.text, node)}` is not allowed")
        if not isinstance(v, (int, float)):
            raise ValueError(f"literal `{_snippet(self.text, node)}` is not allowed")
        if isinstance(v, int):
            if v.bit_length() > 400 or v > MAX_LITERAL:
                raise ValueError(f"number `{_snippet(self.text, node)}` is out of range (magnitude <= {MAX_LITERAL:g})")
            return Node("num", value=v)
        src = (ast.get_source_segment(self.text, node) or "").lower()
        mantissa = src.split("e")[0]
        underflow = v == 0.0 and any(c in "123456789" for c in mantissa)
        if not math.isfinite(v) or underflow or (v != 0.0 and not 1 / MAX_LITERAL <= abs(v) <= MAX_LITERAL):
            raise ValueError(f"number `{_snippet(self.text, node)}` is out of range "
                             f"(zero or magnitude within [{1 / MAX_LITERAL:g}, {MAX_LITERAL:g}])")
        return Node("num", value=v)

    def call(self, node: ast.Call, depth: int) -> Node:
        if not isinstance(node.func, ast.Name):
            self.convert(node.func, depth)  # names the construct when it is one (lambda, attribute, ...)
            raise ValueError(f"call of `{_snippet(self.text, node.func)}` is not allowed; "
                             f"functions: {', '.join(FUNCTIONS)}")
        fn = node.func.id
        if fn not in FUNCTIONS:
            raise ValueError(f"call of `{fn}` is not allowed; functions: {', '.join(FUNCTIONS)}")
        if node.keywords:
            kw = node.keywords[0].arg
            raise ValueError(f"keyword argument `{kw}=` is not allowed" if kw else
                             "keyword unpacking `**` is not allowed")
        for a in node.args:
            if isinstance(a, ast.Starred):
                raise ValueError("starred argument `*` is not allowed")
        if len(node.args) != 1:
            raise ValueError(f"`{fn}` takes 1 argument, got {len(node.args)}")
        return Node("call", (self.convert(node.args[0], depth),), fn)


class _Builder:
    """Builds the sympy expression from a checked tree, refusing runaway constants."""

    def __init__(self, tree: Node):
        import sympy

        self.sp = sympy
        self.tree = tree
        self.funcs = {"sqrt": sympy.sqrt, "exp": sympy.exp, "log": sympy.log, "sin": sympy.sin,
                      "cos": sympy.cos, "tan": sympy.tan, "sinh": sympy.sinh, "cosh": sympy.cosh,
                      "tanh": sympy.tanh, "atan": sympy.atan, "abs": sympy.Abs}

    def build(self):
        expr, _ = self.node(self.tree)
        return expr

    def node(self, n: Node):
        """(sympy expression, float value if ``n`` is a constant else None)."""
        sp = self.sp
        if n.kind == "num":
            e = sp.Integer(n.value) if isinstance(n.value, int) else sp.Float(n.value)
            return e, float(n.value)
        if n.kind == "name":
            return sp.Symbol(n.value, real=True), None
        if n.kind == "const":
            return (sp.pi if n.value == "pi" else sp.E), CONSTANTS[n.value]
        parts = [self.node(a) for a in n.args]
        const = all(v is not None for _, v in parts)
        if n.kind == "pow":
            (base, _), (expo, pv) = parts
            if pv is None:
                raise ValueError(f"exponent of `**` uses {', '.join(sorted(n.args[1].names()))}; "
                                 "expected a constant exponent")
            if abs(pv) > MAX_EXPONENT:
                raise ValueError(f"exponent {pv:g} of `**` is too large (magnitude <= {MAX_EXPONENT})")
            e = base ** expo
        elif n.kind in ("sum", "prod"):
            e = parts[0][0]
            for op, (b, _) in zip(n.value, parts[1:]):
                if op == "/" and b == 0:
                    raise ValueError("division by zero")
                e = _OPS[op](e, b)
        elif n.kind == "neg":
            e = -parts[0][0]
        elif n.kind == "pos":
            e = parts[0][0]
        else:
            e = self.funcs[n.value](parts[0][0])
        if not const:
            return e, None
        value = evaluate(n, {})
        if not (math.isfinite(value) and abs(value) <= MAX_CONSTANT):
            raise ValueError(f"constant `{_render(n)}` is not a finite real number of magnitude <= {MAX_CONSTANT:g}")
        return e, value


def _render(n: Node) -> str:
    """Short text of a tree, for messages."""
    if n.kind in ("num", "name", "const"):
        text = repr(n.value) if n.kind == "num" else str(n.value)
    elif n.kind in ("neg", "pos"):
        text = ("-" if n.kind == "neg" else "+") + _render(n.args[0])
    elif n.kind == "call":
        text = f"{n.value}({_render(n.args[0])})"
    elif n.kind == "pow":
        text = f"({_render(n.args[0])}**{_render(n.args[1])})"
    else:
        sep = {"+": " + ", "-": " - ", "*": "*", "/": "/"}
        text = "(" + _render(n.args[0]) + "".join(sep[o] + _render(a) for o, a in zip(n.value, n.args[1:])) + ")"
    return text if len(text) <= 40 else text[:37] + "..."


# --------------------------------------------------------- float evaluation
_FLOAT_FUNCS: dict[str, Callable[[float], float]] = {
    "sqrt": math.sqrt, "exp": math.exp, "log": math.log, "sin": math.sin, "cos": math.cos, "tan": math.tan,
    "sinh": math.sinh, "cosh": math.cosh, "tanh": math.tanh, "atan": math.atan, "abs": abs}


def _tree(expr) -> Node:
    return expr.tree if isinstance(expr, Expression) else expr


def evaluate(expr, values: Mapping[str, float]) -> float:
    """The float value of an expression at one point, in the tree's order of operations.

    Returns ``nan`` outside a function's real domain or on division by zero and
    ``+-inf`` on overflow, never raising for a parsed expression.
    """
    try:
        return _eval(_tree(expr), values)
    except (ZeroDivisionError, ValueError):
        return math.nan
    except OverflowError:
        return math.inf


def _eval(n: Node, values) -> float:
    k = n.kind
    if k == "num":
        return float(n.value)
    if k == "name":
        return float(values[n.value])
    if k == "const":
        return CONSTANTS[n.value]
    if k == "neg":
        return -_eval(n.args[0], values)
    if k == "pos":
        return _eval(n.args[0], values)
    if k == "call":
        x = _eval(n.args[0], values)
        if math.isnan(x):
            return x
        return _FLOAT_FUNCS[n.value](x)
    if k in ("sum", "prod"):
        acc = _eval(n.args[0], values)
        for op, arg in zip(n.value, n.args[1:]):
            b = _eval(arg, values)
            if op == "+":
                acc = acc + b
            elif op == "-":
                acc = acc - b
            elif op == "*":
                acc = acc * b
            else:
                acc = acc / b
        return acc
    a, b = _eval(n.args[0], values), _eval(n.args[1], values)
    if a < 0 and b != int(b):
        raise ValueError("negative base of a fractional power")
    r = a ** b
    if isinstance(r, complex):
        raise ValueError("complex power")
    return r


# ------------------------------------------------------ interval arithmetic
_INF = math.inf
_FULL = (-_INF, _INF, False)


def _dn(x: float, k: int = 1) -> float:
    for _ in range(k):
        x = math.nextafter(x, -_INF)
    return x


def _up(x: float, k: int = 1) -> float:
    for _ in range(k):
        x = math.nextafter(x, _INF)
    return x


def _two_sum_dir(s: float, a: float, b: float) -> int:
    """Sign of the rounding error (a + b) - s, exact (Knuth's TwoSum)."""
    bb = s - a
    err = (a - (s - bb)) + (b - bb)
    return (err > 0) - (err < 0)


def _add(a: float, b: float) -> tuple[float, float]:
    s = a + b
    if not math.isfinite(s):
        return (-_INF, _INF) if math.isnan(s) else (s, s)
    d = _two_sum_dir(s, a, b)
    return (s if d >= 0 else _dn(s), s if d <= 0 else _up(s))


def _mul(a: float, b: float) -> tuple[float, float]:
    if a == 0.0 or b == 0.0:
        return (0.0, 0.0)
    p = a * b
    return (_dn(p), _up(p))


def _div(a: float, b: float) -> tuple[float, float]:
    if a == 0.0:
        return (0.0, 0.0)
    q = a / b
    return (_dn(q), _up(q))


def _fin(lo: float, hi: float, ok: bool = True):
    """Normalize: any non-finite bound widens to the whole line (sound, never nan)."""
    if math.isfinite(lo) and math.isfinite(hi):
        return (lo, hi, ok)
    return (-_INF, _INF, ok)


def _contains_phase(lo: float, hi: float, phase: float, period: float) -> bool:
    """Whether [lo, hi] may hold a point phase + k period (errs towards yes)."""
    k_lo = math.floor((lo - phase) / period - 1e-9)
    k_hi = math.ceil((hi - phase) / period + 1e-9)
    for k in range(k_lo, k_hi + 1):
        x = phase + k * period
        tol = 1e-12 * (1.0 + abs(x))
        if lo - tol <= x <= hi + tol:
            return True
    return False


def _monotone(f, lo: float, hi: float, increasing: bool = True, ulps: int = 4):
    try:
        a, b = f(lo), f(hi)
    except OverflowError:
        return (-_INF, _INF, True)
    if not increasing:
        a, b = b, a
    # f(0) == 0 is exact (sqrt, sin, tan, sinh, tanh, atan): keep it, so that a zero is not smeared across signs.
    x_a, x_b = (lo, hi) if increasing else (hi, lo)
    lo_out = a if (x_a == 0.0 and a == 0.0) else _dn(a, ulps)
    hi_out = b if (x_b == 0.0 and b == 0.0) else _up(b, ulps)
    return (lo_out, hi_out, True)


def _periodic(f, lo: float, hi: float, max_phase: float):
    """sin or cos over [lo, hi]: maxima at max_phase + 2 pi k, minima half a period later."""
    if not (abs(lo) < 1e6 and abs(hi) < 1e6) or hi - lo >= 2 * math.pi:
        return (-1.0, 1.0, True)
    vals = [f(lo), f(hi)]
    top = 1.0 if _contains_phase(lo, hi, max_phase, 2 * math.pi) else _up(max(vals), 4)
    bottom = -1.0 if _contains_phase(lo, hi, max_phase + math.pi, 2 * math.pi) else _dn(min(vals), 4)
    return (max(bottom, -1.0), min(top, 1.0), True)


def _ipow_int(lo: float, hi: float, n: int):
    """x**n for integer n over [lo, hi]."""
    if n == 0:
        return (1.0, 1.0, True)

    def p(x):
        if x == 0.0:
            return 0.0
        try:
            return x ** abs(n)
        except OverflowError:
            return math.copysign(_INF, x) if abs(n) % 2 else _INF

    # (value, the x it came from): only x == 0 gives an exact 0 (a nonzero x may underflow to 0).
    if abs(n) % 2 == 1 or lo >= 0:
        (a, xa), (b, xb) = (p(lo), lo), (p(hi), hi)
    elif hi <= 0:
        (a, xa), (b, xb) = (p(hi), hi), (p(lo), lo)
    else:
        (a, xa), (b, xb) = (0.0, 0.0), max((p(lo), lo), (p(hi), hi))
    a = a if xa == 0.0 else _dn(a, 4)
    b = b if xb == 0.0 else _up(b, 4)
    if abs(n) % 2 == 0:
        a = max(a, 0.0)
    if n > 0:
        return _fin(a, b)
    if a <= 0.0 <= b:
        return _FULL
    return _fin(*_idiv((1.0, 1.0, True), (a, b, True))[:2])


def _ibin(op: str, x, y):
    (al, ah, _), (bl, bh, _) = x, y
    if op == "+":
        return _fin(_add(al, bl)[0], _add(ah, bh)[1])
    if op == "-":
        return _fin(_add(al, -bh)[0], _add(ah, -bl)[1])
    if op == "*":
        cands = [_mul(a, b) for a in (al, ah) for b in (bl, bh)]
        return _fin(min(c[0] for c in cands), max(c[1] for c in cands))
    return _idiv(x, y)


def _idiv(x, y):
    if y[0] <= 0.0 <= y[1]:
        return _FULL
    cands = [_div(a, b) for a in x[:2] for b in y[:2]]
    return _fin(min(c[0] for c in cands), max(c[1] for c in cands))


def _interval(n: Node, box: Mapping[str, tuple[float, float]]):
    """(lo, hi, ok): every value on the box lies in [lo, hi]; ok False: maybe undefined there."""
    k = n.kind
    if k == "num":
        v = n.value
        if isinstance(v, int) and float(v) != v:
            f = float(v)
            return (_dn(f), _up(f), True)
        return (float(v), float(v), True)
    if k == "name":
        lo, hi = box[n.value]
        return (float(lo), float(hi), True)
    if k == "const":
        v = CONSTANTS[n.value]
        return (_dn(v), _up(v), True)
    args = [_interval(a, box) for a in n.args]
    if not all(a[2] for a in args):
        return _FULL
    if any(not (math.isfinite(a[0]) and math.isfinite(a[1])) for a in args):
        return _FULL  # unbounded operands: nothing can be proved
    if k == "neg":
        (lo, hi, _), = args
        return (-hi, -lo, True)
    if k == "pos":
        return args[0]
    if k == "call":
        return _call_interval(n.value, *args[0][:2])
    if k in ("sum", "prod"):
        acc = args[0]
        for op, b in zip(n.value, args[1:]):
            acc = _ibin(op, acc, b)
            if not (math.isfinite(acc[0]) and math.isfinite(acc[1])):
                return _FULL
        return acc
    (al, ah, _), (bl, bh, _) = args
    # pow: the exponent is a constant (the parser ensures it)
    if bl == bh and float(bl).is_integer():  # a point interval: the exponent is exactly this integer
        return _ipow_int(al, ah, int(bl))
    # x**p = exp(p ln x) is monotone in x and in p: its extremes are at the corners.
    if al < 0.0 or (bl < 0.0 and al <= 0.0):
        return _FULL
    cands = []
    for x in (al, ah):
        for p in (bl, bh):
            if x == 0.0:
                cands.append(0.0 if p > 0 else _INF)
                continue
            try:
                cands.append(x ** p)
            except OverflowError:
                cands.append(_INF)
    lo, hi = min(cands), max(cands)
    return _fin(0.0 if lo == 0.0 else _dn(lo, 8), _up(hi, 8))


def _call_interval(fn: str, lo: float, hi: float):
    if fn == "sqrt":
        return _FULL if lo < 0.0 else _monotone(math.sqrt, lo, hi)
    if fn == "log":
        return _FULL if lo <= 0.0 else _fin(*_monotone(math.log, lo, hi))
    if fn == "exp":
        a, b, ok = _monotone(math.exp, lo, hi)
        return _fin(max(a, 0.0), b, ok)
    if fn in ("sinh", "tanh", "atan"):
        a, b, ok = _monotone(_FLOAT_FUNCS[fn], lo, hi)
        if fn == "tanh":
            a, b = max(a, -1.0), min(b, 1.0)
        if fn == "atan":
            a, b = max(a, -_up(math.pi / 2)), min(b, _up(math.pi / 2))
        return _fin(a, b, ok)
    if fn == "cosh":
        lo_abs = 0.0 if lo <= 0.0 <= hi else min(abs(lo), abs(hi))
        a, b, ok = _monotone(math.cosh, lo_abs, max(abs(lo), abs(hi)))
        return _fin(max(a, 1.0), b, ok)
    if fn == "abs":
        if lo >= 0.0:
            return (lo, hi, True)
        if hi <= 0.0:
            return (-hi, -lo, True)
        return (0.0, max(-lo, hi), True)
    if fn == "sin":
        return _periodic(math.sin, lo, hi, math.pi / 2)
    if fn == "cos":
        return _periodic(math.cos, lo, hi, 0.0)
    if fn == "tan":
        if hi - lo >= math.pi or _contains_phase(lo, hi, math.pi / 2, math.pi) or max(abs(lo), abs(hi)) >= 1e6:
            return _FULL
        return _fin(*_monotone(math.tan, lo, hi))
    raise AssertionError(fn)


def interval_bounds(expr, box: Mapping[str, tuple[float, float]]) -> tuple[float, float]:
    """Bounds of an expression over a box of its names, by interval arithmetic.

    Parameters
    ----------
    expr : Expression or Node
    box : mapping of name -> (lo, hi)
        The range of every name the expression uses (lo <= hi, finite).

    Returns
    -------
    (lo, hi) : tuple of float
        Every value the expression takes on the box (as a real number, and as
        the float :func:`evaluate` computes) lies in [lo, hi]; rounding is
        outward. Finite bounds prove the expression defined and finite on the
        whole box; ``(-inf, inf)`` means no such proof (it may divide by zero,
        leave a function's domain or overflow somewhere on the box, or interval
        arithmetic may just be too coarse there).
    """
    lo, hi, ok = _interval(_tree(expr), box)
    return (lo, hi) if ok else (-_INF, _INF)


@dataclass(frozen=True)
class BoxCheck:
    """The outcome of :func:`check_over_box`.

    Attributes
    ----------
    proved : bool
    sign : int
        For ``require="sign"``: the sign (+1 or -1) proved or assumed (the sign
        at the box's centre); 0 otherwise.
    witness : dict or None
        A point of the box that violates the property (``value`` is there).
    value : float or None
        The expression's value at ``witness``.
    undecided : dict or None
        A sub-box (name -> (lo, hi)) on which the proof ran out of subdivisions.
    boxes : int
        Interval evaluations spent.
    """

    proved: bool
    sign: int = 0
    witness: dict | None = None
    value: float | None = None
    undecided: dict | None = None
    boxes: int = 0


def check_over_box(expr, box: Mapping[str, tuple[float, float]], *, require: str = "finite",
                   max_boxes: int | None = None, samples=()) -> BoxCheck:
    """Prove that an expression is finite (``require="finite"``) or finite with one
    strict sign (``require="sign"``) over a whole box.

    Interval arithmetic over the box; where it is inconclusive the box is sampled
    at its centre (a violation there ends the check) and bisected along the name
    whose range is widest relative to the whole box, breadth first, until every
    piece is proved or ``max_boxes`` interval evaluations are spent.

    Parameters
    ----------
    expr : Expression or Node
    box : mapping of name -> (lo, hi)
    require : {"finite", "sign"}
    max_boxes : int, optional
        Budget of interval evaluations; default scales with the expression's size
        (about 10^5 node visits at most).
    samples : iterable of dict
        Points tried first (for example the box's corners); the sign of the first
        one sets the sign to prove.
    """
    tree = _tree(expr)
    if require not in ("finite", "sign"):
        raise ValueError(f"require must be 'finite' or 'sign', got {require!r}")
    if max_boxes is None:
        size = sum(1 for _ in _iter_nodes(tree))
        max_boxes = max(64, min(2048, 100_000 // max(size, 1)))
    names = sorted(tree.names())
    full = {k: (float(box[k][0]), float(box[k][1])) for k in names}
    centre = {k: 0.5 * (lo + hi) for k, (lo, hi) in full.items()}
    sign = 0
    for point in [*samples, centre]:
        v = evaluate(tree, point)
        if not math.isfinite(v) or (require == "sign" and v == 0.0):
            return BoxCheck(False, sign, dict(point), v)
        if require == "sign":
            s = 1 if v > 0 else -1
            if sign and s != sign:
                return BoxCheck(False, sign, dict(point), v)
            sign = sign or s
    width = {k: hi - lo for k, (lo, hi) in full.items()}
    queue = deque([full])
    spent = 0
    while queue:
        b = queue.popleft()
        lo, hi, ok = _interval(tree, b)
        spent += 1
        if ok and math.isfinite(lo) and math.isfinite(hi) and (
                require == "finite" or (sign > 0 and lo > 0.0) or (sign < 0 and hi < 0.0)):
            continue
        mid = {k: 0.5 * (a + c) for k, (a, c) in b.items()}
        v = evaluate(tree, mid)
        if not math.isfinite(v) or (require == "sign" and (v == 0.0 or (v > 0) != (sign > 0))):
            return BoxCheck(False, sign, mid, v, boxes=spent)
        splittable = [k for k in names if b[k][1] > b[k][0] and mid[k] not in b[k]]
        if not splittable or spent + len(queue) + 2 > max_boxes:
            return BoxCheck(False, sign, undecided=dict(b), boxes=spent)
        k = max(splittable, key=lambda n: (b[n][1] - b[n][0]) / width[n])
        m = mid[k]
        queue.append({**b, k: (b[k][0], m)})
        queue.append({**b, k: (m, b[k][1])})
    return BoxCheck(True, sign, boxes=spent)


def _iter_nodes(n: Node):
    stack = [n]
    while stack:
        x = stack.pop()
        yield x
        stack.extend(x.args)
