"""The digital PID controller of Section 4: MATLAB's discrete ``pid`` in parallel form."""

from __future__ import annotations

import copy
import math

import numpy as np

from .._checks import check_finite, check_finite_positive, check_real

__all__ = ["DiscretePID"]


class DiscretePID:
    """Discrete PID in parallel form, ``C(z) = Kp + Ki Ts/(z-1) + Kd / (Tf + Ts/(z-1))``.

    This is MATLAB's ``pid(Kp, Ki, Kd, Tf, Ts)`` with ``IFormula = DFormula = 'ForwardEuler'``.

    Parameters
    ----------
    kp, ki, kd : float
        Proportional, integral (1/s) and derivative (s) gains; any finite sign (a plant of
        negative gain, like Eq. 16, needs negative gains).
    dt : float
        Sampling period Ts (s), required, keyword-only (the paper's: 4e-5).
    tf : float, optional
        Derivative filter time constant Tf (s). The forward-Euler filter has its pole at
        ``z = 1 - Ts/Tf``, so ``Tf > Ts/2`` is required for stability. Default ``Ts``: the
        pole sits at ``z = 0`` and the derivative is the plain backward difference
        ``Kd (e_k - e_k-1) / Ts``. Ignored when ``kd = 0``.
    u_limits : (float, float), optional
        Saturation ``(u_min, u_max)`` of the control signal, with clamping anti-windup: the
        integrator holds while the output is saturated and the error would drive it further.

    Raises
    ------
    ValueError
        For non-finite gains, ``dt <= 0``, ``tf <= dt/2`` (with ``kd != 0``), or limits that
        are not an increasing pair.

    Examples
    --------
    >>> c = DiscretePID(2.0, 10.0, 0.0, dt=0.1)
    >>> [round(c.step(1.0), 3) for _ in range(3)]
    [2.0, 3.0, 4.0]
    """

    def __init__(self, kp, ki=0.0, kd=0.0, *, dt, tf=None, u_limits=None):
        self.kp = check_finite("kp", kp)
        self.ki = check_finite("ki", ki)
        self.kd = check_finite("kd", kd)
        self.dt = check_finite_positive("dt", dt)
        if tf is None:
            tf = self.dt
        self.tf = check_finite_positive("tf", tf)
        if self.kd != 0.0 and self.tf <= self.dt / 2:
            raise ValueError(
                f"tf must be > dt/2 = {self.dt / 2!r} s (the forward-Euler derivative filter "
                f"has its pole at 1 - dt/tf), got {self.tf!r}"
            )
        if u_limits is not None:
            if isinstance(u_limits, str | bytes) or not hasattr(u_limits, "__len__") or len(u_limits) != 2:
                raise ValueError(f"u_limits must be a pair (u_min, u_max) or None, got {u_limits!r}")
            lo, hi = (check_real(f"u_limits[{i}]", v) for i, v in enumerate(u_limits))
            if not lo < hi:
                raise ValueError(f"u_limits must be (u_min, u_max) with u_min < u_max, got {u_limits!r}")
            u_limits = (lo, hi)
        self.u_limits = u_limits
        self.reset()

    def reset(self) -> None:
        """Zero the integrator and the derivative filter state."""
        self._integral = 0.0  # output of Ki Ts/(z-1)
        self._filtered = 0.0  # s_k, low-passed error of the derivative filter

    def copy(self) -> DiscretePID:
        """An independent copy (same gains and state)."""
        return copy.copy(self)

    def step(self, error: float) -> float:
        """Advance one sample: take ``e_k`` and return ``u_k`` (saturated if limits are set).

        The derivative is ``d_k = Kd/Tf (e_k - s_k)`` with ``s_k+1 = s_k + Ts/Tf (e_k - s_k)``,
        the integral ``i_k+1 = i_k + Ki Ts e_k``: both are exactly the transfer function of
        :meth:`to_tf`.
        """
        e = check_finite("error", error)
        ts = self.dt
        u = self.kp * e + self._integral
        if self.kd != 0.0:
            u += self.kd / self.tf * (e - self._filtered)
            self._filtered += ts / self.tf * (e - self._filtered)
        if self.u_limits is not None:
            lo, hi = self.u_limits
            u_sat = min(max(u, lo), hi)
            # clamping: integrate unless saturated and the integral would push further out
            if not (u_sat != u and self.ki * e * (u - u_sat) > 0.0):
                self._integral += self.ki * ts * e
            return u_sat
        self._integral += self.ki * ts * e
        return u

    def to_tf(self):
        """``C(z)`` as a :class:`control.TransferFunction` with ``dt`` (saturation ignored)."""
        import control

        num, den = self.tf_coefficients()
        return control.TransferFunction(num, den, self.dt)

    def tf_coefficients(self):
        """Numerator and denominator of ``C(z)``, descending powers of ``z``, monic denominator.

        With ``D(z) = Tf z + Ts - Tf`` the common denominator is ``(z-1) D(z)``; terms with a
        zero gain are left out, so a PI has the single pole ``z = 1`` and a PD none there.
        """
        kp, ki, kd, ts, tf = self.kp, self.ki, self.kd, self.dt, self.tf
        zm1 = np.array([1.0, -1.0])
        dz = np.array([tf, ts - tf])
        if kd == 0.0 and ki == 0.0:
            return np.array([kp]), np.array([1.0])
        if kd == 0.0:
            return np.polyadd(kp * zm1, [ki * ts]), zm1
        if ki == 0.0:
            return np.polyadd(kp * dz, kd * zm1) / tf, dz / tf
        num = np.polyadd(np.polyadd(kp * np.polymul(zm1, dz), ki * ts * dz), kd * np.polymul(zm1, zm1))
        return num / tf, np.polymul(zm1, dz) / tf

    def frequency_response(self, omega) -> np.ndarray:
        """``C(e^{j omega Ts})`` at the angular frequencies ``omega`` (rad/s).

        At ``omega = 0`` (``z = 1``) it is ``Kp`` without an integral term, infinite with one.
        """
        try:
            w = np.asarray(omega, dtype=float)
        except (TypeError, ValueError) as exc:
            raise ValueError(f"omega must be real angular frequencies (rad/s), got {omega!r:.60}") from exc
        if not np.all(np.isfinite(w)):
            n_bad = int(np.sum(~np.isfinite(w)))
            raise ValueError(f"omega must be finite (rad/s), got {n_bad} non-finite values")
        zm1 = np.exp(1j * w * self.dt) - 1.0
        at_one = zm1 == 0
        c = self._response_at(self.dt / np.where(at_one, 1.0, zm1))
        c[at_one] = self.kp if self.ki == 0.0 else complex(math.inf)  # Kd/(Tf + q) -> 0 there
        return c

    def _response_at(self, q) -> np.ndarray:
        """``C`` in its parallel form at ``q = Ts/(z-1)``: ``Kp + Ki q + Kd/(Tf + q)``. Terms
        of zero gain are left out, as in :meth:`tf_coefficients`; the form has no cancelling
        polynomials, so it stays exact near ``z = 1``."""
        c = np.full(np.shape(q), self.kp, dtype=complex)
        if self.ki != 0.0:
            c += self.ki * q
        if self.kd != 0.0:
            c += self.kd / (self.tf + q)
        return c

    def state_space(self):
        """A state-space realisation ``(A, B, C, D)`` of ``C(z)`` (saturation ignored).

        Returns
        -------
        A, B, C, D : numpy.ndarray
            Shapes ``(n, n)``, ``(n, 1)``, ``(1, n)`` and ``(1, 1)``, with ``n`` the order of
            :meth:`tf_coefficients`' denominator (0 for a P, 1 for a PI or PD, 2 for a PID).

        Notes
        -----
        The controllable canonical form of :meth:`tf_coefficients`: element for element what
        ``scipy.signal.tf2ss`` gives (and so ``control.ss(self.to_tf())`` without slycot),
        without the conversion overhead. The closed loops and the tuner's pole check build the
        loop matrix from it.

        Examples
        --------
        >>> A, B, C, D = DiscretePID(2.0, 10.0, 0.0, dt=0.1).state_space()
        >>> A.tolist(), B.tolist(), C.tolist(), D.tolist()
        ([[1.0]], [[1.0]], [[1.0]], [[2.0]])
        """
        num, den = self.tf_coefficients()  # den monic
        n = len(den) - 1
        num = np.concatenate([np.zeros(n + 1 - len(num)), num])
        A = np.zeros((n, n))
        if n:
            A[0] = -den[1:]
            A[1:, :-1] = np.eye(n - 1)
        B = np.eye(n, 1)
        C = (num[1:] - num[0] * den[1:]).reshape(1, n)
        return A, B, C, np.array([[num[0]]])

    def __repr__(self) -> str:
        lim = "" if self.u_limits is None else f", u_limits={self.u_limits!r}"
        return (
            f"DiscretePID(kp={self.kp:.6g}, ki={self.ki:.6g}, kd={self.kd:.6g}, "
            f"dt={self.dt!r}, tf={self.tf:.6g}{lim})"
        )
