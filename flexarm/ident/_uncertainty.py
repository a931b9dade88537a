"""Error bars on an output-error model: parameter covariance, modes and frequency response.

The OE estimate minimises the free-run error ``e(theta)`` over the poles and residues of the
model in modal form (:func:`flexarm.ident.oe`). With white output noise of variance
``sigma^2`` and the Jacobian ``J = de/dtheta`` at the optimum, the parameter covariance is
``sigma^2 (J^T J)^-1`` (Ljung, *System Identification*, 2nd ed., Eq. 9.18), ``sigma^2``
estimated by ``|e|^2 / (N - p)``. It is propagated to the natural frequencies, damping
ratios and frequency response by the delta method (first-order Taylor), and can be checked
against Monte Carlo draws from the same Gaussian.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy import stats

from .._checks import as_signal, check_int, check_real, same_length
from ._core import check_ss, oe_jacobian, pack, run_sections, scale, sections

__all__ = ["ModelUncertainty", "oe_uncertainty"]


@dataclass(frozen=True)
class ModelUncertainty:
    """The parameter covariance of an OE model and what follows from it.

    Attributes
    ----------
    model : control.StateSpace
        The model (real modal form), the caller's units.
    theta : numpy.ndarray
        Its parameters: real poles, their residues, then ``sigma``, ``omega`` (1/s, rad/s)
        and the residues' real and imaginary parts of each complex pair, then ``D`` when
        estimated; residues in the record's scaled units.
    covariance : numpy.ndarray
        ``sigma^2 (J^T J)^-1`` of ``theta``.
    sigma : float
        Estimated standard deviation of the output noise (output units).
    n_samples : int
        Samples of the record it was computed on.
    """

    model: object
    theta: np.ndarray
    covariance: np.ndarray
    sigma: float
    n_samples: int
    _layout: tuple  # (n_real, n_pair, dt, feedthrough, su, sy)

    @property
    def std(self) -> np.ndarray:
        """Standard deviations of ``theta``."""
        return np.sqrt(np.diag(self.covariance))

    def _pair_index(self):
        n_real, n_pair = self._layout[:2]
        i_sigma = 2 * n_real + np.arange(n_pair)
        return i_sigma, i_sigma + n_pair

    def _modes_of(self, theta):
        """Natural frequencies (Hz) and damping ratios of the pairs, for parameter rows ``theta``."""
        i_s, i_w = self._pair_index()
        sig, om = theta[..., i_s], np.abs(theta[..., i_w])
        mag = np.hypot(sig, om)
        return mag / (2 * np.pi), -sig / mag

    def modes(self, level: float = 0.95):
        """Natural frequency and damping ratio of each complex pole pair with delta-method
        intervals.

        Parameters
        ----------
        level : float
            Confidence level of the intervals, in (0, 1).

        Returns
        -------
        pandas.DataFrame
            One row per pair, ascending in frequency: ``f_n`` (Hz), ``f_n_std``, ``f_n_low``,
            ``f_n_high``, ``zeta``, ``zeta_std``, ``zeta_low``, ``zeta_high``.
        """
        import pandas as pd

        z = _z(level)
        i_s, i_w = self._pair_index()
        fn, zeta = self._modes_of(self.theta)
        sig, om = self.theta[i_s], np.abs(self.theta[i_w])
        mag = np.hypot(sig, om)
        rows = []
        for j in range(len(i_s)):
            # gradients of f = |s| / 2 pi and zeta = -sigma / |s| in (sigma, omega)
            g_f = np.array([sig[j], om[j]]) / (2 * np.pi * mag[j])
            g_z = np.array([-(om[j] ** 2), sig[j] * om[j]]) / mag[j] ** 3
            idx = [i_s[j], i_w[j]]
            cov = self.covariance[np.ix_(idx, idx)]
            sf, sz = math.sqrt(g_f @ cov @ g_f), math.sqrt(g_z @ cov @ g_z)
            rows.append(
                dict(
                    f_n=fn[j],
                    f_n_std=sf,
                    f_n_low=fn[j] - z * sf,
                    f_n_high=fn[j] + z * sf,
                    zeta=zeta[j],
                    zeta_std=sz,
                    zeta_low=zeta[j] - z * sz,
                    zeta_high=zeta[j] + z * sz,
                )
            )
        table = pd.DataFrame(rows)
        return table.sort_values("f_n").reset_index(drop=True) if len(table) else table

    def _frf_of(self, theta, f_hz):
        """Frequency response (caller's units) at ``f_hz`` for parameter rows ``theta``."""
        n_real, n_pair, dt, feedthrough, su, sy = self._layout
        k = sy / su
        z = np.exp(2j * np.pi * np.asarray(f_hz) * dt)
        theta = np.atleast_2d(theta)
        g = np.zeros((theta.shape[0], len(z)), dtype=complex)
        i = 0
        p, r = theta[:, i : i + n_real], theta[:, i + n_real : i + 2 * n_real] * k
        i += 2 * n_real
        g += np.sum(r[:, :, None] / (z[None, None, :] - p[:, :, None]), axis=1)
        s = theta[:, i : i + n_pair] + 1j * theta[:, i + n_pair : i + 2 * n_pair]
        i += 2 * n_pair
        res = (theta[:, i : i + n_pair] + 1j * theta[:, i + n_pair : i + 2 * n_pair]) * k
        i += 2 * n_pair
        pole = np.exp(s * dt)[:, :, None]
        zz = z[None, None, :]
        g += np.sum(res[:, :, None] / (zz - pole) + np.conj(res)[:, :, None] / (zz - np.conj(pole)), axis=1)
        if feedthrough:
            g += theta[:, i : i + 1] * k
        return g

    def frf(self, f_hz, level: float = 0.95):
        """The model's frequency response with delta-method intervals on its magnitude and phase.

        Parameters
        ----------
        f_hz : array_like
            Frequencies (Hz), 1-D, finite.
        level : float
            Confidence level, in (0, 1).

        Returns
        -------
        dict
            ``f`` (Hz), ``G`` (complex), ``mag`` (``|G|``), ``mag_std``, ``mag_low``,
            ``mag_high``, ``phase`` (rad, unwrapped), ``phase_std``.
        """
        f = as_signal("f_hz", f_hz)
        z = _z(level)
        g0 = self._frf_of(self.theta, f)[0]
        jac = np.empty((len(f), len(self.theta)), dtype=complex)
        std = self.std
        for i in range(len(self.theta)):  # central differences at a tenth of each std
            h = 0.1 * std[i] if std[i] > 0 else 1e-8 * max(1.0, abs(self.theta[i]))
            up, down = self.theta.copy(), self.theta.copy()
            up[i] += h
            down[i] -= h
            jac[:, i] = (self._frf_of(up, f)[0] - self._frf_of(down, f)[0]) / (2 * h)
        mag = np.abs(g0)
        d_mag = (np.conj(g0)[:, None] * jac).real / mag[:, None]
        d_phase = (jac / g0[:, None]).imag
        mag_std = np.sqrt(np.einsum("fi,ij,fj->f", d_mag, self.covariance, d_mag))
        phase_std = np.sqrt(np.einsum("fi,ij,fj->f", d_phase, self.covariance, d_phase))
        return dict(
            f=f,
            G=g0,
            mag=mag,
            mag_std=mag_std,
            mag_low=mag - z * mag_std,
            mag_high=mag + z * mag_std,
            phase=np.unwrap(np.angle(g0)),
            phase_std=phase_std,
        )

    def draws(self, n_draws: int, seed: int = 0) -> np.ndarray:
        """``n_draws`` parameter vectors from ``N(theta, covariance)`` (seeded)."""
        n_draws = check_int("n_draws", n_draws, low=2)
        rng = np.random.default_rng(check_int("seed", seed, low=0))
        return rng.multivariate_normal(self.theta, self.covariance, size=n_draws, method="eigh")

    def monte_carlo(self, n_draws: int = 2000, f_hz=None, seed: int = 0) -> dict:
        """Standard deviations of the modes (and of ``|G|`` at ``f_hz``) over Monte Carlo draws,
        to check the delta method: ``f_n_std``, ``zeta_std`` (ascending frequency), ``mag_std``."""
        th = self.draws(n_draws, seed)
        fn, zeta = self._modes_of(th)
        order = np.argsort(self._modes_of(self.theta)[0])
        out = dict(
            f_n_std=np.std(fn[:, order], axis=0, ddof=1), zeta_std=np.std(zeta[:, order], axis=0, ddof=1)
        )
        if f_hz is not None:
            out["mag_std"] = np.std(np.abs(self._frf_of(th, as_signal("f_hz", f_hz))), axis=0, ddof=1)
        return out


def _z(level):
    level = check_real("level", level, low=0.0, high=1.0, low_open=True, high_open=True)
    return float(stats.norm.ppf(0.5 + level / 2))


def oe_uncertainty(sys, u, y, *, feedthrough: bool | None = None) -> ModelUncertainty:
    """The parameter covariance ``sigma^2 (J^T J)^-1`` of an OE model on its estimation record.

    Parameters
    ----------
    sys : control.StateSpace
        The model :func:`flexarm.ident.oe` returned for ``(u, y)`` (any diagonalisable model
        works; the covariance is only meaningful at the least-squares optimum).
    u, y : array_like
        The estimation record (the system at rest before it, as :func:`flexarm.ident.oe`).
    feedthrough : bool, optional
        Whether ``D`` was estimated; default: whether the model's ``D`` is nonzero.

    Returns
    -------
    ModelUncertainty

    Raises
    ------
    ValueError
        For a bad record, a model with a defective ``A``, or a singular ``J^T J`` (a parameter
        the record does not determine).
    """
    sys = check_ss(sys)
    u = as_signal("u", u, min_length=4)
    y = as_signal("y", y, min_length=4)
    same_length(u=u, y=y)
    dt = float(sys.dt)
    sec = sections(sys)
    if sec is None:
        raise ValueError("sys must have a diagonalisable A (its eigenvectors are nearly dependent)")
    if feedthrough is None:
        feedthrough = bool(sec.d != 0.0)
    su, sy = scale(u), scale(y)
    theta = pack(sec, dt, feedthrough, su, sy)
    n_real, n_pair = len(sec.real), len(sec.pair)
    e = (run_sections(sec, u) - y) / sy
    jac = oe_jacobian(theta, u, n_real, n_pair, dt, feedthrough, su, sy)
    n, p = jac.shape
    if n <= p:
        raise ValueError(f"u and y must hold more samples than the {p} parameters, got {n}")
    sigma2 = float(e @ e) / (n - p)
    _, r = np.linalg.qr(jac)
    if np.linalg.cond(r) > 1e12:
        raise ValueError("the record does not determine every parameter of sys (J^T J is singular)")
    r_inv = np.linalg.inv(r)
    cov = sigma2 * (r_inv @ r_inv.T)
    return ModelUncertainty(
        model=sys,
        theta=theta,
        covariance=cov,
        sigma=math.sqrt(sigma2) * sy,
        n_samples=n,
        _layout=(n_real, n_pair, dt, feedthrough, su, sy),
    )
