"""codegen.detnum and the Tustin path: accurate, and the same bits whatever BLAS kernel runs.

The numbers printed into the generated C used to go through LAPACK (roots, eigenvalues, least
squares) and BLAS (matmul, convolve); OpenBLAS picks its kernels by CPU, so a committed float64
literal differed in its last digits from one machine to the next. These tests hold the
replacement to LAPACK's accuracy and check, in subprocesses with different OpenBLAS kernels and
with numpy's SIMD transcendental functions switched off, that ``codegen check`` still finds the
committed generated/ folder (every shipped design and target) current.
"""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import scipy.signal

from codegen import detnum
from codegen.discrete import discretize
from codegen.lti import TF


def _random_system(rng, n_max=5):
    n = int(rng.integers(1, n_max + 1))
    roots = []
    while len(roots) < n:
        if n - len(roots) >= 2 and rng.random() < 0.5:
            wn, z = 10 ** rng.uniform(-1, 2), rng.uniform(0.05, 0.9)
            roots += [complex(-z * wn, wn * np.sqrt(1 - z * z)), complex(-z * wn, -wn * np.sqrt(1 - z * z))]
        else:
            roots.append(complex(-10 ** rng.uniform(-1, 2), 0.0))
    return roots


def test_eigenvalues_match_lapack_and_pairs_are_exact_conjugates():
    rng = np.random.default_rng(7)
    for n in (1, 2, 3, 6, 9):
        for _ in range(15):
            A = rng.normal(size=(n, n)) * np.exp(rng.normal(size=(n, 1)))
            ours = detnum.eigvals(A)
            ref = np.linalg.eigvals(A)
            assert len(ours) == n
            for lam in ref:
                assert np.min(np.abs(ours - lam)) <= 1e-10 * max(1.0, abs(lam))
            upper = sorted((v for v in ours if v.imag > 0), key=lambda v: v.real)
            lower = sorted((v.conjugate() for v in ours if v.imag < 0), key=lambda v: v.real)
            assert upper == lower            # exact conjugates, bit for bit


def test_roots_solve_and_products_match_numpy():
    rng = np.random.default_rng(8)
    for deg in (1, 2, 3, 5, 8):
        c = rng.normal(size=deg + 1)
        ours = np.sort_complex(detnum.poly_roots(c))
        assert np.allclose(ours, np.sort_complex(np.roots(c)), rtol=1e-9, atol=1e-12)
    assert list(detnum.poly_roots([2.0, 0.0, 0.0])) == [0j, 0j]
    A = rng.normal(size=(6, 6)) + 6 * np.eye(6)
    b = rng.normal(size=6)
    assert np.allclose(detnum.solve(A, b), np.linalg.solve(A, b), rtol=1e-12, atol=1e-14)
    assert np.allclose(detnum.inv(A) @ A, np.eye(6), atol=1e-12)
    B = rng.normal(size=(6, 3))
    assert np.allclose(detnum.matmul(A, B), A @ B, rtol=1e-13, atol=1e-13)
    assert np.allclose(detnum.matmul(b, A), b @ A, rtol=1e-13, atol=1e-13)
    assert np.allclose(detnum.charpoly(A), np.poly(A), rtol=1e-9, atol=1e-9)
    with pytest.raises(np.linalg.LinAlgError):
        detnum.solve(np.zeros((2, 2)), [1.0, 1.0])


def test_tustin_sections_are_exact_tustin_and_pair_as_zpk2sos():
    """Each section cascade's response equals G(s) at s = (2/T)(z - 1)/(z + 1) on the unit circle,
    and the sections are scipy's zpk2sos(pairing="nearest") of the mapped roots."""
    rng = np.random.default_rng(9)
    T = 1e-3
    c = 2.0 / T
    w = np.logspace(-1, np.log10(3000.0), 40)
    zz = np.exp(1j * w * T)
    s = c * (zz - 1) / (zz + 1)
    for _ in range(200):
        poles = _random_system(rng)
        zeros = _random_system(rng, len(poles))[: int(rng.integers(0, len(poles) + 1))]
        if any(z.imag != 0 for z in zeros) and sum(1 for z in zeros if z.imag > 0) * 2 != sum(
                1 for z in zeros if z.imag != 0):
            continue
        k = rng.uniform(0.1, 100.0)
        num = np.real(np.poly(zeros)) * k if zeros else np.array([k])
        d = discretize(TF(tuple(num), tuple(np.real(np.poly(poles)))), T, "tustin")
        sos = np.array([[x.b0, x.b1, x.b2, 1.0, -x.a1, -x.a2] for x in d.sections])
        exact = k * np.prod([s - z for z in zeros], axis=0) / np.prod([s - p for p in poles], axis=0)
        h = scipy.signal.sosfreqz(sos, worN=w * T)[1]
        assert np.max(np.abs(h - exact) / np.abs(exact)) < 1e-6
        zd = [(c + r) / (c - r) for r in zeros] + [-1.0] * (len(poles) - len(zeros))
        pd = [(c + r) / (c - r) for r in poles]
        kd = float(np.real(k * np.prod([c - r for r in zeros]) / np.prod([c - r for r in poles])))
        ref = scipy.signal.zpk2sos(zd, pd, kd, pairing="nearest")
        assert ref.shape == sos.shape
        assert np.allclose(sos, ref, rtol=1e-9, atol=1e-12)


def _blas_is_dynamic_openblas() -> bool:
    cfg = np.show_config(mode="dicts") if "mode" in np.show_config.__code__.co_varnames else None
    blas = (cfg or {}).get("Build Dependencies", {}).get("blas", {})
    return "openblas" in str(blas.get("name", "")).lower()


def _numpy_simd_found() -> list[str]:
    """The SIMD levels above its baseline that numpy dispatches to on this CPU (X86_V3, X86_V4, ...)."""
    cfg = np.show_config(mode="dicts")
    return list(cfg.get("SIMD Extensions", {}).get("found", []))


ROOT = Path(__file__).resolve().parents[1]


def _check_under(env_extra: dict, cache) -> subprocess.CompletedProcess:
    """``codegen check`` of the committed generated/ (every shipped design and target) in a fresh process."""
    env = dict(os.environ, CODEGEN_CACHE_DIR=str(cache), **env_extra)
    return subprocess.run([sys.executable, "-m", "codegen", "check", "--out", str(ROOT / "generated")],
                          env=env, capture_output=True, text=True, timeout=600)


@pytest.mark.slow
def test_generated_c_is_the_same_with_every_openblas_kernel(tmp_path):
    """The committed generated/ must not depend on which BLAS kernels the CPU selects."""
    if not (ROOT / "generated").is_dir():
        pytest.skip("not run from a source checkout")
    if not _blas_is_dynamic_openblas():
        pytest.fail("numpy is not linked to OpenBLAS here: this check needs OPENBLAS_CORETYPE to mean something")
    ran = []
    for core in ("Prescott", "Haswell", "SkylakeX"):
        run = _check_under({"OPENBLAS_CORETYPE": core}, tmp_path / core)
        if run.returncode == -4 or (run.returncode != 0 and "Illegal instruction" in run.stderr):
            continue                     # this CPU cannot run that kernel (no AVX-512)
        assert run.returncode == 0, f"OPENBLAS_CORETYPE={core}: " + (run.stdout + run.stderr)[-3000:]
        assert "generated/ is up to date" in run.stdout
        ran.append(core)
    assert len(ran) >= 2, ran


def test_generated_c_is_the_same_with_numpy_simd_off(tmp_path):
    """numpy's transcendental ufuncs have SIMD versions picked by CPU (AVX-512's exp differs from the C
    library's in the last bit): generated/ must be what this machine makes with them switched off too.

    On a CPU where numpy finds no SIMD level above its baseline the two runs are the same run."""
    if not (ROOT / "generated").is_dir():
        pytest.skip("not run from a source checkout")
    found = _numpy_simd_found()
    for off in [found[i:] for i in range(len(found))] or [[]]:
        run = _check_under({"NPY_DISABLE_CPU_FEATURES": " ".join(off)}, tmp_path / ("off-" + "-".join(off)))
        assert run.returncode == 0, f"NPY_DISABLE_CPU_FEATURES={' '.join(off)!r}: " + (run.stdout + run.stderr)[-3000:]
        assert "generated/ is up to date" in run.stdout
