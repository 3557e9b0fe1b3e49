"""Small dense numerics in plain IEEE double arithmetic, the same bits on every machine.

LAPACK and BLAS pick their kernels by CPU (OpenBLAS's ``DYNAMIC_ARCH``: Haswell, SkylakeX,
Zen ...), and different kernels round differently: the eigenvalues of the same matrix differ
in their last bits from one machine to the next. Every number printed into the generated C
(a float64 literal shows all 17 digits) must not, or ``codegen check`` would call a
committed folder stale on another machine. The few linear-algebra steps between the design
file and those literals therefore run here, in Python floats, in a fixed order: a linear
solve, the characteristic polynomial, polynomial roots and eigenvalues of matrices of a few
dozen rows at most. Where numpy is still used it is for elementwise arithmetic, which IEEE 754
rounds the same everywhere; not for its transcendental functions: numpy's ``exp``, ``cos``, ``sin``
have SIMD versions chosen by CPU (AVX-512 on some machines) that differ from the C library's in the
last bit (the flexible joint's shaper taps moved by one unit in the 17th digit between an AVX-512
machine and one without), so :func:`exp`, :func:`cos` and :func:`expj` call Python's ``math`` per
element (the C library's scalar functions).

Accuracy: the solve is Gaussian elimination with partial pivoting; eigenvalues and roots
are found by Aberth's iteration and then refined by Newton's method on the exact quantity
(``det(A - lambda I)`` through an LU factorization, or the polynomial itself), so they are
as accurate as LAPACK's on the well-conditioned problems of this tool (relative error a few
units of 1e-16 for simple eigenvalues).
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

__all__ = ["exp", "cos", "expj", "solve", "inv", "charpoly", "poly_roots", "eigvals", "matmul", "polymul",
           "bilinear", "zpk_sections"]

_ABERTH_ITERATIONS = 200
_NEWTON_STEPS = 3


def _elementwise(f, x) -> np.ndarray:
    a = np.asarray(x, dtype=float)
    return np.array([f(float(v)) for v in a.ravel()], dtype=float).reshape(a.shape)


def exp(x) -> np.ndarray:
    """e**x elementwise (``math.exp``), an array of the shape of ``x``."""
    return _elementwise(math.exp, x)


def cos(x) -> np.ndarray:
    """cos(x) elementwise (``math.cos``, x in rad), an array of the shape of ``x``."""
    return _elementwise(math.cos, x)


def expj(x) -> np.ndarray:
    """e**(j x) = cos x + j sin x elementwise (``math.cos``, ``math.sin``, x in rad), complex."""
    a = np.asarray(x, dtype=float)
    return np.array([complex(math.cos(v), math.sin(v)) for v in map(float, a.ravel())],
                    dtype=complex).reshape(a.shape)


def _matrix(A) -> list[list[float]]:
    a = np.asarray(A, dtype=float)
    if a.ndim != 2 or a.shape[0] != a.shape[1]:
        raise ValueError(f"expected a square matrix, got shape {a.shape}")
    return [[float(v) for v in row] for row in a]


def _lu(a: list[list], n: int) -> tuple[list[list], list[int], int] | None:
    """In-place LU with partial pivoting of a copy of ``a``; None when a pivot is exactly 0."""
    m = [row[:] for row in a]
    perm = list(range(n))
    sign = 1
    for k in range(n):
        p = max(range(k, n), key=lambda i: abs(m[i][k]))
        if m[p][k] == 0:
            return None
        if p != k:
            m[k], m[p] = m[p], m[k]
            perm[k], perm[p] = perm[p], perm[k]
            sign = -sign
        pivot = m[k][k]
        for i in range(k + 1, n):
            f = m[i][k] / pivot
            m[i][k] = f
            if f != 0:
                row_i, row_k = m[i], m[k]
                for j in range(k + 1, n):
                    row_i[j] = row_i[j] - f * row_k[j]
    return m, perm, sign


def _lu_solve(lu: list[list], perm: list[int], b: list) -> list:
    n = len(lu)
    y = [b[perm[i]] for i in range(n)]
    for i in range(n):
        s = y[i]
        for j in range(i):
            s = s - lu[i][j] * y[j]
        y[i] = s
    for i in range(n - 1, -1, -1):
        s = y[i]
        for j in range(i + 1, n):
            s = s - lu[i][j] * y[j]
        y[i] = s / lu[i][i]
    return y


def solve(A, B) -> np.ndarray:
    """x with A x = B for a square, non-singular A (B a vector or a matrix of columns)."""
    a = _matrix(A)
    n = len(a)
    fact = _lu(a, n)
    if fact is None:
        raise np.linalg.LinAlgError("singular matrix")
    lu, perm, _ = fact
    b = np.asarray(B, dtype=float)
    if b.ndim == 1:
        return np.array(_lu_solve(lu, perm, [float(v) for v in b]))
    cols = [_lu_solve(lu, perm, [float(v) for v in b[:, j]]) for j in range(b.shape[1])]
    return np.array(cols).T


def inv(A) -> np.ndarray:
    """The inverse of a square, non-singular matrix."""
    n = np.asarray(A).shape[0]
    return solve(A, np.eye(n))


def charpoly(A) -> list[float]:
    """Coefficients of det(s I - A), descending powers of s, leading 1.

    A is reduced to upper Hessenberg form by Gaussian similarity transformations with partial
    pivoting, whose characteristic polynomial follows from the recurrence over its leading
    principal submatrices (Wilkinson, The Algebraic Eigenvalue Problem, ch. 6).
    """
    h = _matrix(A)
    n = len(h)
    for k in range(1, n - 1):
        p = max(range(k, n), key=lambda i: abs(h[i][k - 1]))
        if h[p][k - 1] == 0:
            continue
        if p != k:
            h[k], h[p] = h[p], h[k]
            for row in h:
                row[k], row[p] = row[p], row[k]
        for i in range(k + 1, n):
            f = h[i][k - 1] / h[k][k - 1]
            if f == 0:
                continue
            for j in range(n):
                h[i][j] = h[i][j] - f * h[k][j]
            for row in h:
                row[k] = row[k] + f * row[i]
    # p_j(s) = det(s I - H[:j, :j]), ascending coefficient lists.
    polys: list[list[float]] = [[1.0]]
    for j in range(1, n + 1):
        prev = polys[j - 1]
        cur = [0.0] + prev                                  # s * p_{j-1}
        for i in range(len(prev)):
            cur[i] = cur[i] - h[j - 1][j - 1] * prev[i]
        prod = 1.0
        for m in range(j - 1, 0, -1):
            prod = prod * h[m][m - 1]
            q = polys[m - 1]
            c = h[m - 1][j - 1] * prod
            for i in range(len(q)):
                cur[i] = cur[i] - c * q[i]
        polys.append(cur)
    return list(reversed(polys[n]))


def _horner(coeffs: Sequence[complex], z: complex) -> tuple[complex, complex]:
    """p(z) and p'(z) of a polynomial with descending coefficients."""
    p = complex(coeffs[0])
    d = 0j
    for c in coeffs[1:]:
        d = d * z + p
        p = p * z + c
    return p, d


def _start_points(coeffs: Sequence[float], n: int) -> list[complex]:
    """n points on a circle of the roots' geometric mean radius, without libm (same bits everywhere)."""
    radius = abs(coeffs[-1] / coeffs[0]) ** (1.0 / n) if coeffs[-1] != 0 else 1.0
    radius = radius if radius > 0 else 1.0
    step = complex(0.6, 0.8)            # |step| = 1 up to rounding; its angle (53.13 deg) is not a rational turn
    z = complex(radius * 0.8, radius * 0.6) * complex(1.0, 0.0)
    out = []
    for _ in range(n):
        out.append(z)
        z = z * step
    return out


def poly_roots(coeffs: Sequence[float]) -> np.ndarray:
    """Roots of a real polynomial (descending coefficients), complex, conjugate pairs exact.

    Leading zero coefficients are dropped; trailing zeros give roots at exactly 0. Aberth's
    simultaneous iteration from fixed start points, then Newton steps on each root.
    """
    c = [float(v) for v in coeffs]
    while c and c[0] == 0:
        c = c[1:]
    zeros_at_origin = 0
    while len(c) > 1 and c[-1] == 0:
        c = c[:-1]
        zeros_at_origin += 1
    n = len(c) - 1
    roots: list[complex] = []
    if n == 1:
        roots = [complex(-c[1] / c[0])]
    elif n >= 2:
        z = _start_points(c, n)
        for _ in range(_ABERTH_ITERATIONS):
            moved = False
            for i in range(n):
                p, d = _horner(c, z[i])
                if p == 0:
                    continue
                ratio = p / d if d != 0 else complex(1e-3, 0)
                rep = 0j
                for j in range(n):
                    if j != i and z[j] != z[i]:
                        rep += 1.0 / (z[i] - z[j])
                denom = 1.0 - ratio * rep
                w = ratio / denom if denom != 0 else ratio
                if w != 0:
                    znew = z[i] - w
                    if znew != z[i]:
                        moved = True
                    z[i] = znew
            if not moved:
                break
        for i in range(n):
            for _ in range(_NEWTON_STEPS):
                p, d = _horner(c, z[i])
                if p == 0 or d == 0:
                    break
                z[i] = z[i] - p / d
        roots = _pair_conjugates(z)
    roots += [0j] * zeros_at_origin
    return np.array(roots, dtype=complex)


def _pair_conjugates(z: list[complex]) -> list[complex]:
    """Real roots made real and complex ones paired as exact conjugates (averaged pairs)."""
    scale = max(1.0, max(abs(v) for v in z))
    tol = 1e-9 * scale
    reals = [complex(v.real, 0.0) for v in z if abs(v.imag) <= tol]
    upper = sorted((v for v in z if v.imag > tol), key=lambda v: (v.real, v.imag))
    lower = [v for v in z if v.imag < -tol]
    out = list(reals)
    for u in upper:
        if not lower:
            out += [u, u.conjugate()]
            continue
        k = min(range(len(lower)), key=lambda i: abs(lower[i].conjugate() - u))
        v = lower.pop(k)
        m = complex((u.real + v.real) / 2.0, (u.imag - v.imag) / 2.0)
        out += [m, m.conjugate()]
    for v in lower:                      # unmatched (cannot happen for a real polynomial's roots)
        out += [v.conjugate(), v]
    return out


def _det_newton(a: list[list[float]], lam: complex) -> complex:
    """One Newton step on det(A - lam I): lam + 1 / trace((A - lam I)^-1)."""
    n = len(a)
    m = [[complex(a[i][j]) - (lam if i == j else 0) for j in range(n)] for i in range(n)]
    fact = _lu(m, n)
    if fact is None:
        return lam
    lu, perm, _ = fact
    tr = 0j
    for k in range(n):
        e = [0j] * n
        e[k] = 1 + 0j
        # column k of the inverse, its k-th entry: solve with the permuted unit vector
        x = _lu_solve(lu, perm, e)
        tr += x[k]
    return lam + 1.0 / tr if tr != 0 else lam


def eigvals(A) -> np.ndarray:
    """Eigenvalues of a real square matrix: roots of its characteristic polynomial refined by
    Newton's method on det(A - lambda I); conjugate pairs exact."""
    a = _matrix(A)
    if not a:
        return np.zeros(0, dtype=complex)
    lam = list(poly_roots(charpoly(a)))
    reals: list[complex] = []
    upper: list[complex] = []
    for v in lam:
        if v.imag < 0:
            continue                     # the conjugate of an upper root
        real = v.imag == 0
        for _ in range(_NEWTON_STEPS):
            nxt = _det_newton(a, v)
            if not (np.isfinite(nxt.real) and np.isfinite(nxt.imag)):
                break
            v = complex(nxt.real, 0.0) if real else nxt
        (reals if real else upper).append(v)
    out = reals + upper + [u.conjugate() for u in upper]
    return np.array(out, dtype=complex)


def matmul(A, B) -> np.ndarray:
    """A @ B summed left to right in plain floats (numpy's matmul goes through BLAS)."""
    a = np.asarray(A, dtype=float)
    b = np.asarray(B, dtype=float)
    if a.ndim == 1:                          # vector @ matrix (or vector @ vector)
        res = matmul(a[None, :], b)
        return res[0]
    vec = b.ndim == 1
    b2 = b[:, None] if vec else b
    rows = [[float(v) for v in r] for r in a]
    cols = [[float(v) for v in b2[:, j]] for j in range(b2.shape[1])]
    out = []
    for r in rows:
        line = []
        for c in cols:
            s = 0.0
            for x, y in zip(r, c):
                s = s + x * y
            line.append(s)
        out.append(line)
    res = np.array(out, dtype=float).reshape(a.shape[0], b2.shape[1])
    return res[:, 0] if vec else res


def polymul(p: Sequence[float], q: Sequence[float]) -> list[float]:
    """Product of two polynomials (descending coefficients), each coefficient summed in index order."""
    out = [0.0] * (len(p) + len(q) - 1)
    for i, a in enumerate(p):
        for j, b in enumerate(q):
            out[i + j] = out[i + j] + float(a) * float(b)
    return out


def bilinear(num: Sequence[float], den: Sequence[float], period_s: float) -> tuple[list[float], list[float]]:
    """Tustin's map s = (2/T)(z - 1)/(z + 1) of num(s)/den(s): coefficients in descending powers of z
    (the same as powers of z^-1 once divided by z^n), normalized to a leading 1 in the denominator."""
    n = max(len(num), len(den)) - 1
    c = 2.0 / period_s

    def mapped(coeffs: Sequence[float]) -> list[float]:
        deg = len(coeffs) - 1
        total = [0.0] * (n + 1)
        for k, a in enumerate(coeffs):
            i = deg - k                      # power of s of this coefficient
            term = [float(a) * c ** i]
            for _ in range(i):
                term = polymul(term, [1.0, -1.0])
            for _ in range(n - i):
                term = polymul(term, [1.0, 1.0])
            for m in range(n + 1):
                total[m] = total[m] + term[m]
        return total

    b = mapped(num)
    a = mapped(den)
    a0 = a[0]
    return [v / a0 for v in b], [v / a0 for v in a]


def zpk_sections(zeros: Sequence[complex], poles: Sequence[complex], gain: float) -> list[tuple[float, ...]]:
    """Second-order sections (b0, b1, b2, 1, a1, a2) of a real discrete zpk system, by the rule of
    ``scipy.signal.zpk2sos(pairing="nearest")`` in plain arithmetic: an odd count is padded with a
    pole and a zero at z = 0; the sections are filled from the last one with the pole closest to
    the unit circle, a real pole taking the next such real pole; each pole pair takes the zero
    nearest to it (and its conjugate, or the next nearest real zero); the gain goes to the first.

    Needs as many zeros as poles (what Tustin's map gives).
    """
    if len(zeros) != len(poles):
        raise ValueError("zpk_sections needs as many zeros as poles")
    zl = [complex(v) for v in zeros]
    pl = [complex(v) for v in poles]
    if len(pl) % 2 == 1:
        zl.append(0j)
        pl.append(0j)
    n_sections = len(pl) // 2

    def halves(v: list[complex]) -> list[complex]:
        # one element per conjugate pair (the upper one), then the real roots: _cplxreal's order
        scale = max([1.0] + [abs(x) for x in v])
        tol = 1e-9 * scale
        upper = sorted((x for x in v if x.imag > tol), key=lambda x: (x.real, x.imag))
        reals = [complex(r, 0.0) for r in sorted(x.real for x in v if abs(x.imag) <= tol)]
        return upper + [x for x in reals]

    p = halves(pl)
    z = halves(zl)

    def worst(pool: list[complex], allowed: list[int]) -> int:
        return min(allowed, key=lambda i: (abs(1.0 - abs(pool[i])), i))

    def nearest(pool: list[complex], target: complex, kind: str) -> int:
        allowed = [i for i, v in enumerate(pool)
                   if kind == "any" or (v.imag == 0) == (kind == "real")]
        if not allowed:                           # scipy falls back to every candidate
            allowed = list(range(len(pool)))
        return min(allowed, key=lambda i: (abs(pool[i] - target), i))

    def poly(r1: complex, r2: complex | None) -> list[float]:
        if r2 is None:                            # r1 with its conjugate
            return [1.0, -2.0 * r1.real, r1.real * r1.real + r1.imag * r1.imag]
        return [1.0, -(r1.real + r2.real), r1.real * r2.real]

    sections: list[tuple[float, ...]] = [(0.0,) * 6] * n_sections
    for si in range(n_sections - 1, -1, -1):
        p1 = p.pop(worst(p, list(range(len(p)))))
        real_left = [i for i, v in enumerate(p) if v.imag == 0]
        if p1.imag == 0 and not real_left:
            z1 = z.pop(nearest(z, p1, "real"))
            a, b = poly(p1, 0j), poly(z1, 0j)
        elif (len(p) + 1 == len(z) and p1.imag != 0 and len(real_left) == 1
              and sum(1 for v in z if v.imag == 0) == 1):
            z1 = z.pop(nearest(z, p1, "complex"))
            a, b = poly(p1, None), poly(z1, None)
        else:
            if p1.imag == 0:
                p2: complex | None = p.pop(worst(p, real_left))
                a = poly(p1, p2)
            else:
                a = poly(p1, None)
            if not z:
                b = [0.0, 0.0, 1.0]
            else:
                z1 = z.pop(nearest(z, p1, "any"))
                if z1.imag != 0:
                    b = poly(z1, None)
                elif z:
                    z2 = z.pop(nearest(z, p1, "real"))
                    b = poly(z1, z2)
                else:
                    b = [0.0, 1.0, -z1.real]
        sections[si] = (b[0], b[1], b[2], 1.0, a[1], a[2])
    b0, b1, b2, a0, a1, a2 = sections[0]
    sections[0] = (gain * b0, gain * b1, gain * b2, a0, a1, a2)
    # + 0.0 turns a -0.0 (a zero or pole at z = 0 times a negative root) into +0.0
    return [tuple(v + 0.0 for v in sec) for sec in sections]
