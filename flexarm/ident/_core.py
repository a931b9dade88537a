"""The identification kernel the estimators share: checks, scaling, the parallel form.

Private to :mod:`flexarm.ident` (its modules import these names; the package does not
re-export them, except :func:`to_state_space`). The output-error estimator
(:func:`flexarm.ident.oe`) and its uncertainty (:func:`flexarm.ident.oe_uncertainty`) both
work on a model as ``D + sum`` of first- and second-order sections (:class:`Sections`),
parameterised by :func:`pack` / :func:`unpack`, run by :func:`run_sections`, differentiated
by :func:`oe_jacobian`; order selection and the model files check a model with
:func:`check_ss` and the data with :func:`data`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy import signal

from .._checks import (
    as_signal,
    check_finite_positive,
    check_finite_system,
    check_instance,
    same_length,
)
from ..arx import ARXModel

__all__ = [
    "Sections",
    "check_ss",
    "data",
    "delay",
    "oe_jacobian",
    "pack",
    "run_sections",
    "scale",
    "sections",
    "to_state_space",
    "unpack",
]


def data(u, y, dt):
    """``(u, y, dt)`` checked: two finite 1-D signals of one length (at least 4 samples), neither
    constant, and a finite positive sampling period (s); ``ValueError`` naming the argument."""
    u = as_signal("u", u, min_length=4)
    y = as_signal("y", y, min_length=4)
    same_length(u=u, y=y)
    dt = check_finite_positive("dt", dt)
    for name, x in (("u", u), ("y", y)):
        if np.ptp(x) == 0.0:
            raise ValueError(f"{name} must not be constant (every sample is {float(x[0])!r})")
    return u, y, dt


def scale(x) -> float:
    """The spread of ``x`` the estimators normalise by: its standard deviation (its largest
    ``|x|`` for a constant), computed on ``x / max|x|`` where the squares of ``x`` itself under-
    or overflow (``u * 1e300`` would give inf, and a model with ``B = 0``)."""
    peak = float(np.max(np.abs(x)))
    with np.errstate(over="ignore", under="ignore"):
        s = float(np.std(x))
    if not 0.0 < s < math.inf and peak > 0.0:
        s = float(np.std(x / peak)) * peak
    return s if s > 0 else peak


def check_ss(sys, name: str = "sys"):
    """``sys`` (a SISO discrete state space, or an ARXModel) as a control.StateSpace, or
    ``ValueError`` naming ``name``, the caller's argument (``init`` for :func:`oe`), and the
    first non-finite matrix."""
    import control

    if isinstance(sys, ARXModel):
        return to_state_space(sys)
    check_instance(name, sys, control.StateSpace, "a control.StateSpace or an ARXModel")
    if not sys.isdtime(strict=True):
        raise ValueError(f"{name} must be a discrete-time model with a positive dt, got dt={sys.dt!r}")
    if sys.ninputs != 1 or sys.noutputs != 1:
        raise ValueError(f"{name} must be SISO, got {sys.ninputs} inputs and {sys.noutputs} outputs")
    return check_finite_system(name, sys)


def to_state_space(model: ARXModel):
    """An :class:`flexarm.arx.ARXModel` as a :class:`control.StateSpace` (same ``dt``)."""
    import control

    check_instance("model", model, ARXModel, "a flexarm.arx.ARXModel")
    num, den = model.tf_coefficients()  # den monic, num[0] = 0 (no feed-through)
    n = len(den) - 1
    a = np.zeros((n, n))
    a[0, :] = -den[1:]
    a[1:, :-1] = np.eye(n - 1)
    b = np.zeros((n, 1))
    b[0, 0] = 1.0
    return control.ss(a, b, num[1:][None, :], [[num[0]]], model.dt)  # controllable canonical form


@dataclass(frozen=True)
class Sections:
    """A SISO discrete model as ``D + sum`` of first- and second-order sections (parallel form)."""

    real: np.ndarray  # real poles p
    real_res: np.ndarray  # their residues r: r z^-1 / (1 - p z^-1)
    pair: np.ndarray  # complex poles with Im > 0
    pair_res: np.ndarray  # their complex residues
    d: float  # direct feed-through


def sections(sys) -> Sections | None:
    """Parallel form by eigendecomposition; None if ``A`` is (nearly) defective."""
    A, B, C = np.asarray(sys.A), np.asarray(sys.B), np.asarray(sys.C)
    d = float(np.asarray(sys.D).ravel()[0]) if np.asarray(sys.D).size else 0.0
    if A.shape[0] == 0:
        return Sections(np.zeros(0), np.zeros(0), np.zeros(0, complex), np.zeros(0, complex), d)
    lam, V = np.linalg.eig(A)
    if np.linalg.cond(V) > 1e8:
        return None
    res = (C @ V).ravel() * np.linalg.solve(V, B).ravel()
    tol = 1e-10 * np.maximum(1.0, np.abs(lam))
    is_real = np.abs(lam.imag) <= tol
    upper = lam.imag > tol
    return Sections(lam[is_real].real, res[is_real].real, lam[upper], res[upper], d)


def run_sections(sec: Sections, u: np.ndarray) -> np.ndarray:
    """The free run from rest of the parallel form ``sec`` under ``u``: ``D u`` plus one
    :func:`scipy.signal.lfilter` per section."""
    y = sec.d * u
    for p, r in zip(sec.real, sec.real_res, strict=True):
        y = y + signal.lfilter([0.0, r], [1.0, -p], u)
    for p, r in zip(sec.pair, sec.pair_res, strict=True):
        num = [0.0, 2.0 * r.real, -2.0 * (r * np.conj(p)).real]
        y = y + signal.lfilter(num, [1.0, -2.0 * p.real, abs(p) ** 2], u)
    return y


def pack(sec: Sections, dt: float, feedthrough: bool, su: float, sy: float) -> np.ndarray:
    """Parameters: real poles, their residues, (sigma, omega, Re r, Im r) per pair, [d]; the
    residues in scaled units, sigma and omega in 1/s and rad/s."""
    s = np.log(sec.pair.astype(complex)) / dt
    k = su / sy
    parts = [sec.real, sec.real_res * k, s.real, s.imag, sec.pair_res.real * k, sec.pair_res.imag * k]
    if feedthrough:
        parts.append([sec.d * k])
    return np.concatenate(parts)


def unpack(theta, n_real, n_pair, dt, feedthrough, su, sy) -> Sections:
    """The inverse of :func:`pack`: the sections in the caller's units."""
    k = sy / su
    i = 0
    real = theta[i : i + n_real]
    i += n_real
    real_res = theta[i : i + n_real] * k
    i += n_real
    sigma, omega = theta[i : i + n_pair], theta[i + n_pair : i + 2 * n_pair]
    i += 2 * n_pair
    res = (theta[i : i + n_pair] + 1j * theta[i + n_pair : i + 2 * n_pair]) * k
    i += 2 * n_pair
    d = float(theta[i]) * k if feedthrough else 0.0
    return Sections(real, real_res, np.exp((sigma + 1j * omega) * dt), res, d)


def delay(x, k=1):
    """``z^-k x``: ``x`` delayed by ``k`` samples, zeros first."""
    out = np.zeros_like(x)
    out[k:] = x[: len(x) - k]
    return out


def oe_jacobian(theta, u, n_real, n_pair, dt, feedthrough, su, sy):
    """d(free-run output / sy) / d theta, by filtering (exact, not finite differences).

    A section ``B(z^-1) / A(z^-1)`` driven by ``u`` has ``dy/db_i = z^-i (u / A)`` and
    ``dy/da_i = -z^-i (y / A)``; the chain rule maps the coefficients to the parameters of
    :func:`pack`.
    """
    sec = unpack(theta, n_real, n_pair, dt, feedthrough, su, sy)
    k = sy / su
    cols = []
    d_real_p, d_real_r = [], []
    for p, r in zip(sec.real, sec.real_res, strict=True):
        w = signal.lfilter([1.0], [1.0, -p], u)  # u / (1 - p z^-1)
        y = r * delay(w)
        d_real_p.append(delay(signal.lfilter([1.0], [1.0, -p], y)))
        d_real_r.append(k * delay(w))
    d_sigma, d_omega, d_rre, d_rim = [], [], [], []
    for p, r in zip(sec.pair, sec.pair_res, strict=True):
        pr, pi = p.real, p.imag
        a1, a2 = -2.0 * pr, pr * pr + pi * pi
        w = signal.lfilter([1.0], [1.0, a1, a2], u)
        w1, w2 = delay(w), delay(w, 2)
        b1, b2 = 2.0 * r.real, -2.0 * (r.real * pr + r.imag * pi)
        y = b1 * w1 + b2 * w2
        v = signal.lfilter([1.0], [1.0, a1, a2], y)
        dy_a1, dy_a2 = -delay(v), -delay(v, 2)
        # d/dsigma: dp_re = dt p_re, dp_im = dt p_im; d/domega: dp_re = -dt p_im, dp_im = dt p_re
        da1_s, da2_s = -2.0 * dt * pr, 2.0 * dt * a2
        da1_w = 2.0 * dt * pi
        db2_s = -2.0 * dt * (r.real * pr + r.imag * pi)
        db2_w = -2.0 * dt * (-r.real * pi + r.imag * pr)
        d_sigma.append(dy_a1 * da1_s + dy_a2 * da2_s + w2 * db2_s)
        d_omega.append(dy_a1 * da1_w + w2 * db2_w)
        d_rre.append(k * (2.0 * w1 - 2.0 * pr * w2))
        d_rim.append(k * (-2.0 * pi * w2))
    cols = d_real_p + d_real_r + d_sigma + d_omega + d_rre + d_rim
    if feedthrough:
        cols.append(k * u)
    return np.column_stack(cols) / sy
