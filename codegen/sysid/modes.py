"""Lightly damped modes from a recorded trace: Markov parameters by least squares, then ERA.

The method (python-control's implementations; Juang and Pappa's eigensystem realization
algorithm on observer-free Markov parameters):

1. the trace is low-pass filtered and decimated (zero-phase FIR, :func:`scipy.signal.decimate`)
   to a sample period whose Nyquist frequency is just above ``max_frequency_rad_s``, so that
   the least-squares problem has few unknowns and the modes sit well inside the unit circle;
2. the first samples of the impulse response from the excitation to every output (the Markov
   parameters, :func:`control.markov`) are fitted by least squares over the whole record
   (``memory_s`` of response: it must have decayed by then), after the first sample's values
   are subtracted (the record starts at rest);
3. :func:`control.eigensys_realization` realizes state-space models of several orders from
   their Hankel matrix; the discrete poles map to continuous ones (s = ln z / dt);
4. the poles of the highest order are refined by a prediction-error fit: the output-error of a
   modal model (each pole a first-order discrete mode of the zero-order-held input, the residues
   and the direct term solved by linear least squares for given poles: a separable least-squares
   problem) is minimized over the poles (:func:`scipy.optimize.least_squares`), the outputs each
   scaled by their RMS. The standard errors of each pair's ``wn`` and ``zeta`` come from the fit's
   Jacobian and residual (``sigma^2 (J^T J)^-1``: valid for white measurement noise, an
   underestimate where the residual is coloured);
5. a mode is a refined pair that is lightly damped (``ZETA_FLOOR < zeta < max_zeta``), at most
   ``max_frequency_rad_s`` (and 0.95 of the decimated Nyquist frequency), determined by the fit
   (standard error of ``wn`` under 5 %), significant (dropping it grows the residual sum of
   squares by :data:`MIN_EXPLAINED` of itself or more), and carries at least :data:`MIN_SHARE` of
   the vibration; nothing is reported when the fit leaves more than :data:`MAX_RESIDUAL` of the
   scaled outputs unexplained (noise the excitation does not drive). Its ``energy`` is its share
   of the vibration: its modal contribution to the fitted impulse response, squared and summed
   over outputs and time, over the same sum for every lightly damped pair of the fit (the reported
   modes' shares add up to 1 or less); ``fit.modes_share_of_response`` is what the reported modes
   carry of the whole response, rigid-body and well-damped poles included. ``orders_found`` counts
   the ERA orders that found the pair again (within 2 % in wn, 30 % in zeta): a stabilization
   check reported beside the fit. Before the refinement, pairs within 15 % in wn of a pair carrying
   more energy are merged into it (a high ERA order splits a mode into near-duplicates, which makes
   the fit ill-conditioned).

Assumptions: the excitation is measured, the record starts at rest, the system is linear
about its operating point and time-invariant over the record, and the noise is independent of
the excitation. Limits: a mode needs several of its periods in the record and excitation at its
frequency (a chirp that stops below a mode leaves it unexcited); modes closer together than
the record's frequency resolution (2 pi / duration) merge; heavily damped poles are not modes.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from codegen.errors import DesignError, Problem

__all__ = ["IdentifiedMode", "Identification", "identify_modes", "MAX_ZETA"]

MAX_ZETA = 0.6
"""Poles more damped than this are not reported as vibration modes (-)."""
MIN_SHARE = 0.01
"""A lightly damped pole carrying less of the vibration than this (-) is not reported."""
MAX_RESIDUAL = 0.7
"""A fit leaving more than this RMS of the (RMS-scaled) outputs unexplained (-) reports no mode: it explains
less than half of their variance (pure noise leaves 1)."""
MIN_EXPLAINED = 0.05
"""A pair whose removal from the fitted model grows its residual sum of squares by less than this fraction (-)
explains nothing the rest does not, and is not a mode (spare poles fitted to noise on a static gain)."""
ZETA_FLOOR = 1e-4
"""Pairs refined onto the zeta bound of the fit (-) are not modes: their standard error means nothing there."""
MAX_MARKOV = 2000
"""Most impulse-response samples fitted (a bound on the least-squares problem's size)."""
_MATCH_WN = 0.02
_MATCH_ZETA = 0.30
_DUPLICATE_SPREAD = 0.15


@dataclass(frozen=True)
class IdentifiedMode:
    """One identified mode: wn (rad/s), zeta (-), their spread over model orders, and its share of the response."""

    wn_rad_s: float
    zeta: float
    wn_std: float
    zeta_std: float
    energy: float
    orders_found: int

    def to_dict(self) -> dict:
        return {"wn_rad_s": self.wn_rad_s, "zeta": self.zeta, "wn_std": self.wn_std, "zeta_std": self.zeta_std,
                "energy": self.energy, "orders_found": self.orders_found}


@dataclass
class Identification:
    """The identified modes and how they were fitted."""

    modes: list
    fit: dict = field(default_factory=dict)
    model_poles: tuple = ()
    """The refined model's continuous poles (rad/s; each complex pair once, upper half-plane), every one the fit
    kept, the lightly damped modes among them: what :mod:`codegen.sysid.spectrum` draws the fitted model from."""

    def to_dict(self) -> dict:
        return {"modes": [m.to_dict() for m in self.modes], "fit": self.fit}


def _poles_and_energy(sysd, dt: float, steps: int):
    """Continuous poles of the realized model with each pole's share of its impulse response energy."""
    a, b, c = np.asarray(sysd.A), np.asarray(sysd.B), np.asarray(sysd.C)
    z, v = np.linalg.eig(a)
    w = np.linalg.solve(v, b)                     # modal input gains
    cv = c @ v                                    # modal output gains
    k = np.arange(steps)
    energy = np.empty(z.size)
    for i in range(z.size):
        resp = np.outer(cv[:, i] * w[i, 0], z[i] ** k)      # outputs x time
        energy[i] = float(np.sum(np.abs(resp) ** 2))
    s = np.log(z.astype(complex)) / dt
    return s, energy


def _basis(u: np.ndarray, poles: np.ndarray, dt: float) -> np.ndarray:
    """Responses of first-order discrete modes to the (zero-order-held) input: for each complex pole two real
    columns (real and imaginary part), for a real pole one, then the input itself (the direct term)."""
    import scipy.signal

    cols = []
    for p in poles:
        z = np.exp(p * dt)
        x = scipy.signal.lfilter([0.0, 1.0], [1.0, -z], u.astype(complex))
        if abs(p.imag) > 0:
            cols += [x.real, x.imag]
        else:
            cols.append(x.real)
    cols.append(u)
    return np.column_stack(cols)


def _poles_of(theta: np.ndarray, kinds: list[str]) -> np.ndarray:
    out, k = [], 0
    for kind in kinds:
        if kind == "pair":
            wn, zeta = theta[k], theta[k + 1]
            out.append(complex(-zeta * wn, wn * math.sqrt(max(1.0 - zeta * zeta, 0.0))))
            k += 2
        else:
            out.append(complex(-theta[k], 0.0))
            k += 1
    return np.array(out)


def _refine(u: np.ndarray, y: np.ndarray, dt: float, poles: np.ndarray):
    """Prediction-error refinement of the poles (a separable least-squares output-error fit, the residues solved
    linearly for given poles): the refined poles, the standard errors of each pair's (wn, zeta) from the fit's
    Jacobian, each pole's impulse response energy, the fit's normalized residual, and how much the residual
    sum of squares grows, relative to itself, without each pole."""
    import scipy.optimize

    scale = np.sqrt(np.mean(y ** 2, axis=0))
    scale[scale == 0] = 1.0
    ys = y / scale
    kinds: list[str] = []
    start: list[float] = []
    for p in poles:
        if p.imag > 0:
            wn = abs(p)
            kinds.append("pair")
            start += [wn, -p.real / wn]
        elif p.imag == 0:
            kinds.append("real")
            start.append(-p.real)
    theta0 = np.array(start)

    def residual(theta):
        phi = _basis(u, _poles_of(theta, kinds), dt)
        coef, *_ = np.linalg.lstsq(phi, ys, rcond=None)
        return (ys - phi @ coef).reshape(-1)

    lo = np.full(theta0.size, 1e-6)
    hi = np.array([v for k in kinds for v in ((math.pi / dt, 0.999) if k == "pair" else (10 * math.pi / dt,))])
    theta0 = np.clip(theta0, lo * 1.0001, hi * 0.9999)
    fit = scipy.optimize.least_squares(residual, theta0, bounds=(lo, hi), x_scale="jac", max_nfev=200)
    r = fit.fun
    linear = (sum(2 if k == "pair" else 1 for k in kinds) + 1) * ys.shape[1]     # the residues and direct terms
    dof = max(r.size - theta0.size - linear, 1)
    sigma2 = float(r @ r) / dof
    try:
        cov = sigma2 * np.linalg.pinv(fit.jac.T @ fit.jac)
        std = np.sqrt(np.maximum(np.diag(cov), 0.0))
    except np.linalg.LinAlgError:
        std = np.full(theta0.size, np.nan)
    refined = _poles_of(fit.x, kinds)
    phi = _basis(u, refined, dt)
    coef, *_ = np.linalg.lstsq(phi, ys, rcond=None)
    rss = float(np.sum((ys - phi @ coef) ** 2))
    total_ss = float(np.sum(ys ** 2)) or 1.0
    # Each pole's significance: how much the residual grows (relative to itself) when its columns are dropped.
    explained = []
    col = 0
    for kind in kinds:
        width = 2 if kind == "pair" else 1
        rest = np.delete(phi, np.s_[col:col + width], axis=1)
        c2, *_ = np.linalg.lstsq(rest, ys, rcond=None)
        explained.append((float(np.sum((ys - rest @ c2) ** 2)) - rss) / max(rss, 1e-300 * total_ss))
        col += width
    k = np.arange(u.size)
    energy, col, errors, j = [], 0, [], 0
    for kind, p in zip(kinds, refined):
        z = np.exp(p * dt)
        if kind == "pair":
            c = coef[col] - 1j * coef[col + 1]        # Re(c x) = a Re x - b Im x ... as columns (Re x, Im x)
            energy.append(float(np.sum(np.abs(np.outer(z ** k, c).real) ** 2)))
            errors.append((float(std[j]), float(std[j + 1])))
            col += 2
            j += 2
        else:
            energy.append(float(np.sum(np.outer(z ** k, coef[col]).real ** 2)))
            errors.append((float(std[j]), 0.0))
            col += 1
            j += 1
    return refined, errors, np.array(energy), float(math.sqrt(sigma2)), np.array(explained)


def prepared(trace, q: int) -> tuple[np.ndarray, np.ndarray]:
    """The trace's input and outputs as the fit sees them: less their first sample (the rest the record starts
    from), decimated by ``q`` with zero-phase FIR filters in stages of at most 10 (scipy's advice for its design)."""
    import scipy.signal

    u = trace.u - trace.u[0]
    y = trace.y - trace.y[0]
    if q > 1:
        factors, left = [], q
        for f in range(10, 1, -1):
            while left % f == 0 and left > 1:
                factors.append(f)
                left //= f
        if left > 1:
            factors.append(left)
        for f in factors:
            u = scipy.signal.decimate(u, f, ftype="fir", zero_phase=True)
            y = scipy.signal.decimate(y, f, ftype="fir", zero_phase=True, axis=0)
    return u, y


def identify_modes(trace, *, max_frequency_rad_s: float, memory_s: float | None = None,
                   orders: tuple[int, ...] | None = None, max_zeta: float = MAX_ZETA) -> Identification:
    """The lightly damped modes of the response of ``trace.y`` to ``trace.u`` (see the module docstring).

    Parameters
    ----------
    trace : Trace
    max_frequency_rad_s : float
        Highest frequency of interest (rad/s); below the trace's Nyquist frequency.
    memory_s : float, optional
        Length of impulse response fitted (s); default a third of the record, at most 20 s.
    orders : tuple of int, optional
        Model orders realized (even); default 8 to 24 by 2.
    """
    import control

    nyquist = math.pi / trace.dt
    if not (math.isfinite(max_frequency_rad_s) and 0 < max_frequency_rad_s < nyquist):
        raise DesignError([Problem("max_frequency_rad_s", max_frequency_rad_s,
                                   f"a frequency > 0 and below the trace's Nyquist frequency {nyquist:.6g} rad/s "
                                   f"(sampled every {trace.dt:.6g} s)", argument=True)])
    q = max(1, int(nyquist / (1.25 * max_frequency_rad_s)))    # Nyquist of the decimated record >= 1.25 x
    orders = tuple(orders) if orders is not None else tuple(range(8, 26, 2))
    need = 2 * max(orders) + 2
    dt = trace.dt * q
    n = -(-trace.t.size // q)
    # Checked before any array is built: the decimated record must hold the impulse response fitted three times,
    # and the least-squares problem (n x m) must stay small.
    if n < 3 * need:
        raise DesignError([Problem("trace", f"{trace.duration_s:.4g} s sampled every {trace.dt:.4g} s",
                                   f"a record of at least {3 * need * dt:.4g} s ({3 * need} samples once decimated "
                                   f"to {dt:.4g} s for max_frequency_rad_s = {max_frequency_rad_s:g}), or a higher "
                                   f"max_frequency_rad_s", argument=True)])
    memory = min(n * dt / 3.0, 20.0) if memory_s is None else float(memory_s)
    m = int(round(memory / dt))
    if m < need:
        raise DesignError([Problem("memory_s", memory, f"at least {need * dt:.4g} s ({need} samples of the "
                                                       f"impulse response at {dt:.4g} s)", argument=True)])
    if m > MAX_MARKOV:
        raise DesignError([Problem("memory_s", memory, f"at most {MAX_MARKOV * dt:.4g} s ({MAX_MARKOV} samples at "
                                                       f"{dt:.4g} s; or a lower max_frequency_rad_s)",
                                   argument=True)])
    if n < 3 * m:
        raise DesignError([Problem("trace", f"{trace.duration_s:.4g} s sampled every {trace.dt:.4g} s",
                                   f"a record at least three times the impulse response fitted ({3 * m * dt:.3g} s "
                                   f"or more for memory_s = {m * dt:.3g} s); the lowest mode needs several of its "
                                   f"periods", argument=True)])
    u, y = prepared(trace, q)
    n = u.size
    h = np.asarray(control.markov(y.T, u.reshape(1, -1), m))        # outputs x inputs x time
    h = h.reshape(y.shape[1], 1, m) if h.ndim != 3 else h
    rows = m // 2
    found = []              # per order: (wn, zeta) of its lightly damped pairs, for the stabilization count
    for r in orders:
        sysd, _ = control.eigensys_realization(h, r, m=rows, n=m - rows - 1, dt=dt)
        s_ref, e_ref = _poles_and_energy(sysd, dt, m)
        wn = np.abs(s_ref)
        zeta = -s_ref.real / np.where(wn > 0, wn, 1.0)
        keep = (s_ref.imag > 0) & (zeta < max_zeta) & (zeta > 0) & (wn < 0.95 * math.pi / dt)
        found.append([(float(wn[i]), float(zeta[i])) for i in np.flatnonzero(keep)])
    stable: list[tuple[float, float, float, float, float, int]] = []
    # The prediction-error refinement starts from the highest order's poles (the loop's last realization).
    # A high order splits a mode into near-duplicate pairs (the fit is then ill-conditioned): keep the pair
    # carrying the most energy of any within DUPLICATE_SPREAD of each other in wn.
    kept: list[complex] = []
    for i in np.argsort(-e_ref):
        p = complex(s_ref[i])
        if not (p.real < 0 and p.imag >= 0 and abs(p) < 0.95 * math.pi / dt):
            continue
        if p.imag > 0 and any(q.imag > 0 and abs(abs(q) - abs(p)) < _DUPLICATE_SPREAD * abs(p) for q in kept):
            continue
        kept.append(p)
    start = np.array(kept)
    refined, errors, energy, rms, significance = _refine(u, y, dt, start)
    # The modes are the refined model's lightly damped pairs below the Nyquist frequency whose frequency the
    # fit determines (standard error under 5 % of wn) and that carry at least MIN_SHARE of its vibration;
    # how many of the ERA orders found the pair again is reported beside each.
    top = min(0.95 * math.pi / dt, float(max_frequency_rad_s))
    pair_energy = {i: energy[i] for i, p in enumerate(refined) if p.imag > 0}
    vib = sum(e for i, e in pair_energy.items()
              if -refined[i].real / abs(refined[i]) < max_zeta) or 1.0
    # A model that explains little of the output (pure noise, a static gain) has no modes to report.
    explains = rms < MAX_RESIDUAL
    for i, e in pair_energy.items():
        p = refined[i]
        wn0, z0 = float(abs(p)), float(-p.real / abs(p))
        if not (explains and ZETA_FLOOR < z0 < max_zeta and wn0 <= top and e / vib >= MIN_SHARE
                and errors[i][0] < 0.05 * wn0 and significance[i] >= MIN_EXPLAINED):
            continue
        hits = sum(1 for poles in found
                   if any(abs(q[0] - wn0) <= _MATCH_WN * wn0 and abs(q[1] - z0) <= _MATCH_ZETA * z0 for q in poles))
        stable.append((wn0, z0, errors[i][0], errors[i][1], float(e), hits))
    explained = sum(md[4] for md in stable)
    total_energy = float(sum(energy)) or 1.0
    modes = sorted((IdentifiedMode(w, z, ws, zs, e / vib, k) for w, z, ws, zs, e, k in stable),
                   key=lambda md: md.wn_rad_s)
    fit = {"method": "least-squares Markov parameters (control.markov) + ERA (control.eigensys_realization)",
           "sample_period_s": dt, "decimation": q, "memory_s": m * dt, "markov_parameters": m,
           "orders": list(orders), "outputs": list(trace.output_names), "input": trace.input_name,
           "record_s": trace.duration_s, "max_frequency_rad_s": float(max_frequency_rad_s),
           "trace_sha256": trace.sha256,
           "modes_share_of_response": float(explained / total_energy),
           "refinement": "separable least-squares output-error fit of the poles (scipy.optimize.least_squares)",
           "residual_rms": rms, "poles_refined": int(refined.size)}
    return Identification(modes, fit, model_poles=tuple(complex(p) for p in refined))
