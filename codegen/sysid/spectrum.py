"""The calibration spectra of an identification: the measured output's spectrum, the fitted model's and the
shaped response's predicted one (Klipper's calibration graph, for any plant).

The fitted model is the identification's refined poles (:attr:`Identification.model_poles`) with residues and a
direct term solved by linear least squares against the record (the fit's own separable form), driven by the
recorded excitation; the shaped prediction drives the same model with the excitation passed through the
shaper. The three are amplitude spectral densities (Welch's method, :func:`scipy.signal.welch`, Hann windows
of a quarter of the record, at most 2^14 samples) of the decimated record the fit used.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from codegen.sysid.modes import Identification, _basis, prepared
from codegen.sysid.trace import Trace

__all__ = ["CalibrationSpectra", "calibration_spectra", "shaped_input"]


@dataclass(frozen=True)
class CalibrationSpectra:
    """Spectra of one output (amplitude spectral densities, the output's unit per sqrt(rad/s)).

    Attributes
    ----------
    w_rad_s : ndarray
        Frequencies (rad/s).
    measured, model : ndarray
        The recorded output's and the fitted model's.
    shaped : ndarray or None
        The model's under the shaped excitation (None without a shaper).
    output : str
        The output's name.
    fit_share : float
        1 - (residual energy / output energy) of the model over the record (-).
    """

    w_rad_s: np.ndarray
    measured: np.ndarray
    model: np.ndarray
    shaped: np.ndarray | None
    output: str
    fit_share: float


def shaped_input(u: np.ndarray, dt: float, amplitudes, times) -> np.ndarray:
    """``u`` through an impulse sequence (amplitudes -, times s), each impulse on the nearest sample of ``dt``,
    the signal held at its first value before the record."""
    out = np.zeros_like(u, dtype=float)
    for a, t in zip(amplitudes, times):
        k = int(round(float(t) / dt))
        if k == 0:
            out += a * u
        elif k < u.size:
            out[k:] += a * u[:-k]
            out[:k] += a * u[0]
        else:
            out += a * u[0]
    return out


def calibration_spectra(trace: Trace, ident: Identification, *, output: int = 0,
                        shaper: tuple | None = None) -> CalibrationSpectra:
    """The spectra of ``trace``'s output ``output`` (an index), the model ``ident`` fitted and, with ``shaper``
    ``(amplitudes, times)``, the model's shaped response."""
    import scipy.signal

    q = int(ident.fit["decimation"])
    dt = float(ident.fit["sample_period_s"])
    u, y = prepared(trace, q)
    y = y[:, output]
    poles = np.asarray(ident.model_poles, dtype=complex)
    basis = _basis(u, poles, dt)
    coef, *_ = np.linalg.lstsq(basis, y, rcond=None)
    y_model = basis @ coef
    energy = float(np.sum(y ** 2)) or 1.0
    share = 1.0 - float(np.sum((y - y_model) ** 2)) / energy
    nper = int(min(2 ** 14, max(64, 2 ** int(np.log2(max(u.size // 4, 64))))))
    fs = 2 * np.pi / dt                                   # samples per rad: spectra per rad/s

    def asd(x):
        w, p = scipy.signal.welch(x, fs=fs, nperseg=nper, detrend="linear")
        return w, np.sqrt(p)

    w, measured = asd(y)
    _, model = asd(y_model)
    shaped = None
    if shaper is not None:
        us = shaped_input(u, dt, *shaper)
        _, shaped = asd(_basis(us, poles, dt) @ coef)
    return CalibrationSpectra(w, measured, model, shaped, trace.output_names[output], share)
