"""ARX models (Eqs. 3-10) estimated by recursive least squares (Eqs. 11-13), as in Section 3.1.

The model is ``A(z^-1) y(t) = B(z^-1) u(t)`` with ``A = 1 + a1 z^-1 + ... + a_na z^-na`` and
``B = b1 z^-1 + ... + b_nb z^-nb`` (``b0 = 0``: no direct feed-through), written as the linear
regression ``y(t) = phi(t)^T theta`` with ``phi(t) = [-y(t-1) .. -y(t-na), u(t-1) .. u(t-nb)]``
and ``theta = [a1 .. a_na, b1 .. b_nb]`` (Eq. 10).

:func:`rls` is the standard exponentially weighted RLS. It is evaluated in its exact
"information" form in vectorised blocks, which gives the recursion's estimate at every sample
at numpy speed; :func:`rls_reference` is the plain per-sample loop it is tested against.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from scipy import signal

from ._checks import (
    as_signal,
    check_bool,
    check_choice,
    check_finite_positive,
    check_int,
    check_int_list,
    check_memory,
    check_real,
    read_only,
    same_length,
)
from ._order_selection import OrderSelection, Scored, select_orders, selection
from .errors import DivergenceError

__all__ = [
    "PAPER_EQ16",
    "PAPER_MSE",
    "ARXModel",
    "DivergenceError",
    "OrderSelection",
    "RLSResult",
    "SELECT_ORDER_BOUND_FACTOR",
    "SIMULATE_BOUND_FACTOR",
    "least_squares",
    "regressors",
    "rls",
    "rls_reference",
    "select_order",
]

#: MSE the paper reports for its order-2 model (Section 3.1.2).
PAPER_MSE = 2.8546e-8
#: :meth:`ARXModel.simulate`'s default bound is this factor times ``len(u)`` times the most one
#: sample can add to the output (see its Notes).
SIMULATE_BOUND_FACTOR = 1e6
#: :func:`select_order` counts a free run as diverged once ``|y|`` exceeds this multiple of the
#: record's ``max|y|``.
SELECT_ORDER_BOUND_FACTOR = 100.0


# --- argument checks ---------------------------------------------------------------------


def _check_data(u, y, na, nb):
    """Validate ``u, y, na, nb``; return the arrays and the number of usable rows."""
    u = as_signal("u", u)
    y = as_signal("y", y)
    same_length(u=u, y=y)
    na = check_int("na", na, low=1)
    nb = check_int("nb", nb, low=1)
    k = max(na, nb)
    n_theta = na + nb
    # the regressor matrix, its copy in the difference basis and its weighted copy
    check_memory("na + nb", n_theta, 3 * 8.0 * len(y) * n_theta, f"the regressors of {len(y)} samples")
    # at least as many equations as parameters
    if len(y) - k < n_theta:
        raise ValueError(
            f"na={na}, nb={nb} is too large for {len(y)} samples: "
            f"need at least max(na, nb) + na + nb = {k + n_theta} samples"
        )
    return u, y, na, nb


def _check_forgetting(forgetting) -> float:
    return check_real("forgetting", forgetting, low=0.0, high=1.0, low_open=True)


def _check_p0(p0) -> float:
    return check_finite_positive("p0", p0)


def _check_theta0(theta0, n_theta):
    if theta0 is None:
        return np.zeros(n_theta)
    theta0 = as_signal("theta0", theta0)
    if len(theta0) != n_theta:
        raise ValueError(f"theta0 must hold na + nb = {n_theta} values, got {len(theta0)}")
    return theta0


# --- regression ---------------------------------------------------------------------------


def regressors(u, y, na: int, nb: int):
    """The regressor matrix of Eq. (10) and its target.

    Parameters
    ----------
    u, y : array_like
        Input and output records, 1-D, the same length ``N``, finite.
    na, nb : int
        Orders of ``A`` (``n`` in the paper) and ``B`` (``m``), each at least 1.

    Returns
    -------
    Phi : numpy.ndarray, shape (N - k, na + nb)
        Row ``i`` is ``phi(t)^T = [-y(t-1) .. -y(t-na), u(t-1) .. u(t-nb)]`` for
        ``t = k + i``, with ``k = max(na, nb)``: only rows whose lags lie inside the record.
    target : numpy.ndarray, shape (N - k,)
        ``y(t)`` for the same ``t``.

    Raises
    ------
    ValueError
        If ``u`` or ``y`` is not 1-D or not finite, their lengths differ, ``na`` or ``nb`` is
        below 1, or the record holds fewer than ``max(na, nb) + na + nb`` samples.
    """
    u, y, na, nb = _check_data(u, y, na, nb)
    return _regressors(u, y, na, nb)


def _regressors(u, y, na, nb):
    k = max(na, nb)
    n = len(y)
    cols = [-y[k - i : n - i] for i in range(1, na + 1)]
    cols += [u[k - j : n - j] for j in range(1, nb + 1)]
    return np.column_stack(cols), y[k:].copy()


def least_squares(u, y, na: int, nb: int) -> np.ndarray:
    """Batch least-squares estimate of ``theta = [a1 .. a_na, b1 .. b_nb]`` (the reference).

    Minimises ``sum (y(t) - phi(t)^T theta)^2`` over the rows of :func:`regressors` with
    :func:`numpy.linalg.lstsq` (SVD; the minimum-norm solution if the regressors are rank
    deficient).

    Raises
    ------
    ValueError
        As :func:`regressors`.
    """
    Phi, target = regressors(u, y, na, nb)
    theta, *_ = np.linalg.lstsq(Phi, target, rcond=None)
    return theta


# --- recursive least squares -------------------------------------------------------------


@dataclass(frozen=True)
class RLSResult:
    """What :func:`rls` returns. Row ``i`` of the histories belongs to sample ``start + i``.

    Attributes
    ----------
    theta : numpy.ndarray
        Final estimate ``[a1 .. a_na, b1 .. b_nb]``, shape ``(na + nb,)``.
    history : numpy.ndarray or None
        The estimate after each sample, shape ``(N - start, na + nb)``; None when
        :func:`rls` ran with ``history=False``.
    errors : numpy.ndarray or None
        The a-priori errors ``e(t)`` of Eq. (13), shape ``(N - start,)``; None as ``history``.
    P : numpy.ndarray
        Final covariance matrix ``p(t)`` of Eq. (12), shape ``(na + nb, na + nb)``.
    na, nb : int
        Orders of ``A`` and ``B``.
    forgetting : float
        Forgetting factor ``gamma``, in (0, 1].
    p0 : float
        Initial covariance scale: ``p(0) = p0 * I``.
    start : int
        First sample with a full regressor, ``max(na, nb)``.
    """

    theta: np.ndarray
    history: np.ndarray | None
    errors: np.ndarray | None
    P: np.ndarray
    na: int
    nb: int
    forgetting: float
    p0: float
    start: int = field(default=0)

    @property
    def a(self) -> np.ndarray:
        """Final ``[a1 .. a_na]``."""
        return self.theta[: self.na]

    @property
    def b(self) -> np.ndarray:
        """Final ``[b1 .. b_nb]``."""
        return self.theta[self.na :]


def rls(
    u,
    y,
    na: int,
    nb: int,
    forgetting: float = 1.0,
    p0: float = 1e6,
    theta0=None,
    *,
    history: bool = True,
    block: int = 2048,
) -> RLSResult:
    """Recursive least-squares estimate of an ARX model, Eqs. (11)-(13).

    Parameters
    ----------
    u, y : array_like
        Input and output records, 1-D, the same length, finite.
    na, nb : int
        Orders of ``A`` and ``B`` (at least 1 each).
    forgetting : float
        Forgetting factor ``gamma`` in (0, 1]; 1 weighs all samples equally.
    p0 : float
        Initial covariance ``p(0) = p0 * I`` (> 0); large means a vague prior.
    theta0 : array_like, optional
        Initial estimate (default zeros), ``na + nb`` values.
    history : bool
        Form the estimate and the a-priori error at every sample (``RLSResult.history`` and
        ``errors``); with ``False`` only the final estimate is formed (both are ``None``),
        which is what :meth:`ARXModel.fit` and :func:`select_order` need.
    block : int
        Samples per vectorised block (memory ``~ block * (na + nb)^2`` floats).

    Returns
    -------
    RLSResult

    Raises
    ------
    ValueError
        As :func:`regressors`; also for ``forgetting`` outside (0, 1], ``p0`` not finite and
        positive, or ``theta0`` of the wrong length.

    Notes
    -----
    The recursion is the standard exponentially weighted RLS:

    * ``e(t) = y(t) - phi(t)^T theta(t-1)`` (Eq. 13, the a-priori error),
    * ``k(t) = P(t-1) phi(t) / (gamma + phi(t)^T P(t-1) phi(t))``,
    * ``theta(t) = theta(t-1) + k(t) e(t)`` (Eq. 11, with ``P(t) phi(t) = k(t)``),
    * ``P(t) = (P(t-1) - k(t) phi(t)^T P(t-1)) / gamma`` (Eq. 12).

    The paper's Eq. (12) omits the division by ``gamma``; without it ``P`` does not
    correspond to any weighted least-squares problem (and for ``gamma < 1`` the effective
    forgetting is lost), so the standard form is used here.

    By the matrix-inversion lemma the recursion is exactly
    ``R(t) = gamma R(t-1) + phi(t) phi(t)^T`` and ``r(t) = gamma r(t-1) + phi(t) y(t)`` with
    ``R(0) = I / p0``, ``r(0) = theta0 / p0``, and ``theta(t) = R(t)^-1 r(t)``, ``P = R^-1``:
    the exponentially weighted, regularised least-squares solution at every ``t``
    (weights ``gamma^(t-i)``). This function evaluates that form: the two first-order
    recursions run in compiled code (:func:`numpy.cumsum` for ``gamma = 1``, otherwise
    :func:`scipy.signal.lfilter`) over blocks of samples, and the ``theta(t)`` of a block come
    from one batched solve. It agrees with :func:`rls_reference`, the per-sample loop, to
    rounding (see ``tests/test_arx.py``); ``benchmarks/bench_rls.py`` times the two.

    Finely sampled records make the regressors nearly collinear (``y(t-1) ~ y(t-2)``), and
    forming ``R`` naively would lose digits to cancellation. Two exact rewritings avoid that:
    the sums are formed in the basis of successive differences of the lags
    (``y(t-1), y(t-1) - y(t-2), ...``, an integer change of variables), and each block solves
    for the change of the estimate from the block's start, driven by that estimate's
    residuals. On the paper's record this is closer to the estimate computed in exact
    rational arithmetic (relative error ~4e-11 at order 2) than the per-sample loop (~5e-7).
    If ``R`` becomes numerically singular (a direction not excited within the forgetting
    memory, ``gamma < 1``), the minimum-norm step leaves the estimate unchanged along it.

    Examples
    --------
    >>> import numpy as np
    >>> rng = np.random.default_rng(0)
    >>> u = rng.standard_normal(500)
    >>> y = ARXModel([-1.5, 0.7], [1.0, 0.5], dt=1.0).simulate(u)
    >>> np.round(rls(u, y, 2, 2).theta, 6)
    array([-1.5,  0.7,  1. ,  0.5])
    """
    history = check_bool("history", history)
    u, y, na, nb = _check_data(u, y, na, nb)
    lam = _check_forgetting(forgetting)
    p0 = _check_p0(p0)
    theta0 = _check_theta0(theta0, na + nb)
    block = check_int("block", block, low=1)
    if history:  # the estimate after every sample, and a block's d x d information matrices
        d, rows = na + nb, min(block, len(y))
        check_memory("na + nb", d, 8.0 * (3 * len(y) * d + 3 * rows * d * d),
                     f"history=True with block={block} (history=False, or a smaller block, needs less)")
    Phi, target = _regressors(u, y, na, nb)
    theta, hist, errors, R = _rls_blocked(
        Phi, target, lam, p0, theta0, history, block, na, nb
    )
    return RLSResult(
        theta=theta, history=hist, errors=errors, P=_inv_sym(R), na=na, nb=nb,
        forgetting=lam, p0=p0, start=max(na, nb),
    )


def _difference_basis(n: int) -> np.ndarray:
    """``D`` with ``(D @ lags)[k]`` the k-th backward difference of lags 1..n (integers)."""
    D = np.zeros((n, n))
    for k in range(n):
        for j in range(k + 1):
            D[k, j] = (-1) ** j * math.comb(k, j)
    return D


def _to_difference_basis(Phi, na, nb):
    """``Phi @ T.T`` by repeated differencing (no cancellation), and ``T``."""
    cols = []
    for lo, n in ((0, na), (na, nb)):
        level = Phi[:, lo : lo + n]
        for _ in range(n):
            cols.append(level[:, 0])
            level = level[:, :-1] - level[:, 1:]
    T = np.zeros((na + nb, na + nb))
    T[:na, :na] = _difference_basis(na)
    T[na:, na:] = _difference_basis(nb)
    return np.column_stack(cols), T


def _from_difference_basis(R, T):
    """The information matrix in the original regressors: ``T^-1 R T^-T``."""
    Ti = np.linalg.inv(T)
    return Ti @ R @ Ti.T


def _solve_sym(R, rhs):
    """Solve ``R x = rhs`` (batched) after scaling ``R`` to a unit diagonal."""
    dg = np.sqrt(np.abs(np.diagonal(R, axis1=-2, axis2=-1)))
    dg = np.where(dg > 0, dg, 1.0)
    Rs = R / dg[..., :, None] / dg[..., None, :]
    b = (rhs / dg)[..., None]
    try:
        x = np.linalg.solve(Rs, b)
    except np.linalg.LinAlgError:
        # numerically singular: a direction unexcited over the forgetting memory. The
        # minimum-norm step leaves the estimate unchanged along it, as exact RLS does.
        x = np.linalg.pinv(Rs, rcond=1e-13, hermitian=True) @ b
    return x[..., 0] / dg


def _inv_sym(R):
    """``R^-1``, or the pseudo-inverse if ``R`` is numerically singular (see _solve_sym)."""
    try:
        return np.linalg.inv(R)
    except np.linalg.LinAlgError:
        return np.linalg.pinv(R, rcond=1e-13, hermitian=True)


def _rls_blocked(Phi, target, lam, p0, theta0, keep_history, block, na, nb):
    """Information-form RLS over the rows of ``Phi``: see the Notes of :func:`rls`.

    Two exact rewritings keep rounding small on nearly collinear regressors (finely sampled
    records): the regressors are taken in the basis of successive differences of the lags
    (``phi' = T phi``, ``theta = T^T theta'``, prior ``T T^T / p0``), and each block solves
    for the change of the estimate from the block's start, driven by the residuals of that
    start estimate, rather than for the estimate itself.
    """
    n, d = Phi.shape
    Phi_d, T = _to_difference_basis(Phi, na, nb)
    R = T @ T.T / p0
    # theta' with T^T theta' = theta0
    theta_s = np.linalg.solve(T.T, theta0)
    if not keep_history:
        # the end point alone, weights gamma^(N-1-i); one step of iterative refinement
        w = lam ** np.arange(n - 1, -1, -1.0) if lam != 1.0 else np.ones(n)
        Fw = Phi_d * w[:, None]
        R0 = lam**n * R
        R = R0 + Fw.T @ Phi_d
        th = theta_s
        for _ in range(2):
            rhs = Fw.T @ (target - Phi_d @ th) + R0 @ (theta_s - th)
            th = th + _solve_sym(R, rhs)
        return T.T @ th, None, None, _from_difference_basis(R, T)
    hist = np.empty((n, d))
    errors = np.empty(n)
    theta_prev = theta0.copy()
    for s in range(0, n, block):
        F = Phi_d[s : s + block]
        res = target[s : s + block] - F @ theta_s
        outer = F[:, :, None] * F[:, None, :]
        cross = F * res[:, None]
        if lam == 1.0:
            Rb = np.cumsum(outer, axis=0)
            Rb += R
            rb = np.cumsum(cross, axis=0)
        else:
            Rb = signal.lfilter([1.0], [1.0, -lam], outer, axis=0, zi=lam * R[None])[0]
            rb = signal.lfilter([1.0], [1.0, -lam], cross, axis=0)
        th_d = theta_s + _solve_sym(Rb, rb)
        th = th_d @ T
        hist[s : s + len(F)] = th
        prev = np.vstack([theta_prev[None], th[:-1]])
        errors[s : s + len(F)] = target[s : s + block] - np.einsum(
            "ij,ij->i", Phi[s : s + block], prev
        )
        theta_prev = th[-1]
        theta_s = th_d[-1]
        R = Rb[-1]
    return theta_prev.copy(), hist, errors, _from_difference_basis(R, T)


def rls_reference(
    u, y, na: int, nb: int, forgetting: float = 1.0, p0: float = 1e6, theta0=None
) -> RLSResult:
    """The textbook per-sample RLS loop, Eqs. (11)-(13): the reference :func:`rls` is tested on.

    Same arguments, result and errors as :func:`rls`, with one Python iteration per sample.
    Kept deliberately plain so that it can be read against the equations.

    Notes
    -----
    ``P`` is re-symmetrised after each update. The unsymmetrised textbook form (as in
    ``padasip.filters.FilterRLS``) is numerically unstable for ``gamma < 1``: its
    antisymmetric rounding error is amplified by ``1 / gamma`` at every step (Verhaegen,
    1989), and after a few thousand samples it departs from the exact estimate. On
    nearly collinear regressors (the paper's record) and ``gamma < 1`` even the symmetrised
    covariance form loses positive definiteness; :func:`rls` does not, since it never forms
    ``P`` during the recursion.
    """
    u, y, na, nb = _check_data(u, y, na, nb)
    lam = _check_forgetting(forgetting)
    p0 = _check_p0(p0)
    theta = _check_theta0(theta0, na + nb).copy()
    Phi, target = _regressors(u, y, na, nb)
    n, d = Phi.shape
    P = p0 * np.eye(d)
    hist = np.empty((n, d))
    errors = np.empty(n)
    for t in range(n):
        phi = Phi[t]
        e = target[t] - phi @ theta  # Eq. (13)
        Pphi = P @ phi
        k = Pphi / (lam + phi @ Pphi)
        theta = theta + k * e  # Eq. (11)
        P = (P - np.outer(k, Pphi)) / lam  # Eq. (12), with the division by gamma
        P = 0.5 * (P + P.T)  # keep P symmetric: without this, rounding grows as gamma^-t
        hist[t] = theta
        errors[t] = e
    return RLSResult(
        theta=theta, history=hist, errors=errors, P=P, na=na, nb=nb, forgetting=lam, p0=p0,
        start=max(na, nb),
    )


# --- the model ----------------------------------------------------------------------------


def _poly_str(coefs, leading_one: bool) -> str:
    """``1 - 0.5 z^-1 - 0.5 z^-2`` style text for a polynomial in ``z^-1`` (6 digits)."""
    terms = ["1"] if leading_one else []
    for i, c in enumerate(coefs, start=1):
        term = f"{abs(c):.6g} z^-{i}"
        sign = "-" if c < 0 else "+"
        terms.append(f"{sign} {term}" if terms else ("-" if c < 0 else "") + term)
    return " ".join(terms)


class ARXModel:
    """An ARX model ``A(z^-1) y(t) = B(z^-1) u(t)``, Eqs. (3)-(8) without the noise term.

    Parameters
    ----------
    a : array_like
        ``[a1 .. a_na]`` (the leading 1 of ``A`` is implied), at least one value.
    b : array_like
        ``[b1 .. b_nb]`` (``b0 = 0``), at least one value.
    dt : float
        Sampling period (s), > 0.

    Attributes
    ----------
    a, b : numpy.ndarray
        The coefficients as given (read-only copies).
    dt : float
        Sampling period (s).

    Examples
    --------
    >>> m = ARXModel([-0.5, -0.5], [-2.0733e-6, -2.091e-6], dt=4e-5)
    >>> print(m)
    G(z) = (-2.0733e-06 z^-1 - 2.091e-06 z^-2) / (1 - 0.5 z^-1 - 0.5 z^-2),  dt = 4e-05 s
    >>> np.round(m.poles(), 6)
    array([ 1. , -0.5])
    """

    def __init__(self, a, b, dt: float):
        self.a = as_signal("a", a).copy()
        self.b = as_signal("b", b).copy()
        self.dt = check_finite_positive("dt", dt)
        read_only(self.a, self.b)

    @property
    def na(self) -> int:
        """Order of ``A``."""
        return len(self.a)

    @property
    def nb(self) -> int:
        """Order of ``B``."""
        return len(self.b)

    @property
    def theta(self) -> np.ndarray:
        """``[a1 .. a_na, b1 .. b_nb]``, the parameter vector of Eq. (10)."""
        return np.concatenate([self.a, self.b])

    @classmethod
    def fit(cls, u, y, na: int, nb: int, method: str = "rls", *, dt: float, **options):
        """Estimate the model from a record.

        Parameters
        ----------
        u, y : array_like
            Input and output records.
        na, nb : int
            Orders of ``A`` and ``B``.
        method : {"rls", "lstsq"}
            :func:`rls` (``options`` go to it: ``forgetting``, ``p0``, ``theta0``) or
            :func:`least_squares` (no options).
        dt : float
            Sampling period (s) of the record, required (the paper's record: ``rec.dt``).

        Returns
        -------
        ARXModel
        """
        dt = check_finite_positive("dt", dt)
        method = check_choice("method", method, ("rls", "lstsq"))
        if method == "rls":
            theta = rls(u, y, na, nb, history=False, **options).theta
        elif method == "lstsq":
            if options:
                raise ValueError(f"method='lstsq' takes no options, got {sorted(options)}")
            theta = least_squares(u, y, na, nb)
        return cls(theta[:na], theta[na:], dt)

    def _signals(self, u, y=None):
        u = as_signal("u", u)
        if y is not None:
            y = as_signal("y", y)
            same_length(u=u, y=y)
        return u, y

    def predict(self, u, y) -> np.ndarray:
        """One-step-ahead prediction, Eq. (14): ``y_hat(t) = phi(t)^T theta``.

        ``phi(t)`` holds the measured past outputs and inputs; samples before the record are
        taken as zero (the system at rest before ``t = 0``, as in the paper's record).

        Returns
        -------
        numpy.ndarray
            ``y_hat``, the same length as ``u`` and ``y``.
        """
        u, y = self._signals(u, y)
        # y_hat = -sum a_i y(t-i) + sum b_j u(t-j): two FIR filters with zero initial state
        return signal.lfilter(np.r_[0.0, self.b], [1.0], u) - signal.lfilter(
            np.r_[0.0, self.a], [1.0], y
        )

    def simulate(self, u, y0=None, *, bound: float | None = None) -> np.ndarray:
        """Free-run (simulated) output from the input alone.

        Parameters
        ----------
        u : array_like
            Input record, 1-D, finite.
        y0 : array_like, optional
            The first ``na`` output samples (initial conditions); default zeros. The
            input before the record is taken as zero.
        bound : float, optional
            The free run counts as diverged once ``|y| > bound`` (> 0). Default
            ``SIMULATE_BOUND_FACTOR * n * s`` with ``n = len(u)`` and
            ``s = max|u| sum|b| + max|y0| (1 + sum|a|)``, the most one sample can add to the
            output (see Notes). Pass a bound tied to the measured output when there is one
            (:func:`select_order` uses ``100 max|y|``).

        Returns
        -------
        numpy.ndarray
            The simulated output, the same length as ``u``.

        Raises
        ------
        DivergenceError
            (an ``OverflowError``) if the output leaves ``bound`` (an unstable model, or
            one far off the data), never a silent inf, NaN or 1e150. Its ``sample``,
            ``value``, ``bound`` and ``partial`` attributes and its message give the first
            sample that left the bound; the message also gives the largest pole modulus.

        Notes
        -----
        A model whose poles lie in the closed unit disc can only grow polynomially: its
        output after ``n`` samples is at most about ``n s`` times the gain of its slowest
        resonance (``1 / sin(theta)`` for a pole pair at angle ``theta``; ``n`` for a double
        integrator), so the default factor 1e6 lets through every such model with
        resonances above 1e-6 rad per sample, while an unstable pole ``p`` leaves it after
        about ``ln(1e6 n) / ln|p|`` samples (30 samples for ``p = 2`` at ``n = 500``).
        """
        u, _ = self._signals(u)
        den = np.r_[1.0, self.a]
        num = np.r_[0.0, self.b]
        if y0 is not None:
            y0 = as_signal("y0", y0)
            if len(y0) != self.na:
                raise ValueError(f"y0 must hold na = {self.na} samples, got {len(y0)}")
        if bound is None:
            scale = float(np.max(np.abs(u)) * np.sum(np.abs(self.b)))
            if y0 is not None:
                scale += float(np.max(np.abs(y0)) * (1.0 + np.sum(np.abs(self.a))))
            bound = SIMULATE_BOUND_FACTOR * len(u) * scale if scale > 0 else math.inf
        else:
            bound = check_real("bound", bound, low=0.0, low_open=True)
        with np.errstate(over="ignore", invalid="ignore"):
            if y0 is None:
                ys = signal.lfilter(num, den, u)
            else:
                n0 = min(self.na, len(u))
                # state after the first na samples, given those outputs and the inputs so far
                zi = signal.lfiltic(num, den, y0[:n0][::-1], u[:n0][::-1])
                ys = np.empty(len(u))
                ys[:n0] = y0[:n0]
                if len(u) > n0:
                    ys[n0:] = signal.lfilter(num, den, u[n0:], zi=zi)[0]
        bad = ~(np.abs(ys) <= bound)
        if bad.any():
            i = int(np.argmax(bad))
            raise DivergenceError(
                f"free-run simulation left the bound |y| <= {bound:.3g} at sample {i} of {len(u)} "
                f"(y = {float(ys[i]):.3g}; largest pole modulus {np.max(np.abs(self.poles())):.6g})",
                sample=i, value=float(ys[i]), bound=float(bound), partial=ys[:i].copy(),
            )
        return ys

    def to_tf(self):
        """The discrete transfer function of Eq. (16) as a :class:`control.TransferFunction`.

        ``G(z) = B(z^-1) / A(z^-1)`` with numerator and denominator multiplied by ``z^n``,
        ``n = max(na, nb)``, so that both are polynomials in ``z``; ``dt`` is the sampling
        period. ``str(model)`` prints the same function in ``z^-1``, as the paper does.
        """
        import control

        num, den = self.tf_coefficients()
        return control.TransferFunction(num, den, self.dt)

    def tf_coefficients(self):
        """Numerator and denominator of :meth:`to_tf` in descending powers of ``z``."""
        n = max(self.na, self.nb)
        num = np.zeros(n + 1)
        num[1 : self.nb + 1] = self.b
        den = np.zeros(n + 1)
        den[0] = 1.0
        den[1 : self.na + 1] = self.a
        return num, den

    def frequency_response(self, f) -> np.ndarray:
        """``G(e^{j 2 pi f dt})`` at the frequencies ``f`` (Hz), complex.

        Raises
        ------
        ValueError
            If ``f`` is not 1-D and finite, or if a frequency falls on a pole on the unit
            circle (``G`` is infinite there: e.g. ``f = 0`` for a model with an integrator).
        """
        f = as_signal("f", f)
        num, den = self.tf_coefficients()
        z = np.exp(2j * np.pi * f * self.dt)
        d = np.polyval(den, z)
        if np.any(d == 0) or np.any(np.abs(d) < 1e-14 * np.abs(np.polyval(num, z))):
            i = int(np.argmin(np.abs(d)))
            raise ValueError(f"f must avoid the poles on the unit circle, got f[{i}] = {float(f[i])!r} Hz")
        return np.polyval(num, z) / d

    def poles(self) -> np.ndarray:
        """Poles in the z-plane (roots of ``z^n A(z^-1)``), largest modulus first."""
        _, den = self.tf_coefficients()
        p = np.roots(den)
        p = np.where(np.abs(p.imag) < 1e-12 * np.maximum(1.0, np.abs(p)), p.real, p)
        order = np.lexsort((-p.imag, -p.real, -np.abs(p)))
        p = p[order]
        return p.real if np.all(np.isreal(p)) else p

    def is_stable(self) -> bool:
        """True if every pole lies strictly inside the unit circle."""
        return bool(np.all(np.abs(self.poles()) < 1.0))

    def __str__(self) -> str:
        num = _poly_str(self.b, leading_one=False)
        den = _poly_str(self.a, leading_one=True)
        return f"G(z) = ({num}) / ({den}),  dt = {self.dt:g} s"

    def __repr__(self) -> str:
        return f"ARXModel(a={self.a.tolist()!r}, b={self.b.tolist()!r}, dt={self.dt!r})"


#: The paper's Eq. (16): a1 = a2 = -0.5, b1 = -2.0733e-6, b2 = -2.091e-6, dt = 0.04 ms.
PAPER_EQ16 = ARXModel([-0.5, -0.5], [-2.0733e-6, -2.091e-6], dt=4e-5)


# --- order selection (Section 3.1.2) ------------------------------------------------------


def select_order(
    u,
    y,
    orders=range(1, 11),
    train_fraction: float = 0.5,
    *,
    dt: float,
    criterion: str = "one_step",
    **rls_options,
) -> OrderSelection:
    """Order selection as in Section 3.1.2: estimate on the first part, score on the whole.

    For each order ``n`` an ARX model with ``na = nb = n`` is estimated by :func:`rls` on the
    first ``train_fraction`` of the record, and its MSE (Eq. 15) is evaluated on the whole
    record, both one-step-ahead (:meth:`ARXModel.predict`) and free-run
    (:meth:`ARXModel.simulate`).

    Parameters
    ----------
    u, y : array_like
        The record.
    orders : iterable of int
        Orders to try (each >= 1).
    train_fraction : float
        Fraction of the record used for estimation, in (0, 1].
    dt : float
        Sampling period (s) of the record, required (the paper's record: ``rec.dt``).
    criterion : {"one_step", "free_run"}
        Which MSE picks ``best_order`` (the paper does not say; default one-step).
    **rls_options
        Passed to :func:`rls` (``forgetting``, ``p0``).

    Returns
    -------
    OrderSelection
        ``table`` is indexed by ``order`` and has the columns ``n_params, mse_one_step, mse_free_run,
        max_pole_modulus, free_run`` where ``free_run`` is ``"ok"`` (a stable model
        whose free run stays within the bound), ``"unstable model"`` (a pole on or outside
        the unit circle, ``max_pole_modulus >= 1``, but the free run stayed within the
        bound: it drifts, it did not explode) or ``"diverged at sample k"`` (the free run
        left ``|y| <= SELECT_ORDER_BOUND_FACTOR * max|y|``, 100 times the record's largest
        output; ``mse_free_run = inf``, never a silent NaN or 1e130). ``best_order`` ranks every
        order, unstable models too, as the paper's criterion does (:func:`flexarm.ident.select_order`
        prefers a stable model); ``notes`` says when the best one is unstable.
        ``method`` is ``"rls"``, ``initial_state`` ``"zero"`` (every free run starts at rest) and
        ``best_by`` gives the orders of both MSEs.

    Raises
    ------
    ValueError
        For bad records or options (as :func:`rls`), an empty ``orders``, or
        ``train_fraction`` outside (0, 1].
    """
    u = as_signal("u", u)
    y = as_signal("y", y)
    same_length(u=u, y=y)
    frac = check_real("train_fraction", train_fraction, low=0.0, high=1.0, low_open=True)
    dt = check_finite_positive("dt", dt)
    check_choice("criterion", criterion, ("one_step", "free_run"))
    orders = check_int_list("orders", orders, low=1)
    n_train = max(1, int(math.floor(frac * len(y))))
    need = 3 * max(orders) + 1  # max(na, nb) + na + nb samples for na = nb = max(orders)
    if n_train < need:
        raise ValueError(
            f"train_fraction={frac!r} leaves {n_train} of {len(y)} samples for estimation; "
            f"orders up to {max(orders)} need at least {need}: train_fraction must be in "
            f"[{need / len(y):.3g}, 1]"
        )
    y_max = float(np.max(np.abs(y)))
    bound = SELECT_ORDER_BOUND_FACTOR * y_max if y_max > 0 else math.inf

    def estimate(n):
        res = rls(u[:n_train], y[:n_train], n, n, history=False, **rls_options)
        return ARXModel(res.a, res.b, dt)

    def score(model):
        e1 = float(np.mean((y - model.predict(u, y)) ** 2))
        try:
            y_free = model.simulate(u, bound=bound)
        except DivergenceError as exc:
            return Scored(dict(n_params=model.na + model.nb, mse_one_step=e1, mse_free_run=math.inf),
                          diverged_at=exc.sample)
        e2 = float(np.mean((y - y_free) ** 2))  # |y - y_free| <= 101 max|y|: no overflow
        return Scored(dict(n_params=model.na + model.nb, mse_one_step=e1, mse_free_run=e2))

    table, models = select_orders(orders, estimate, score, ARXModel.poles,
                                  columns=("n_params", "mse_one_step", "mse_free_run"))
    col = "mse_one_step" if criterion == "one_step" else "mse_free_run"
    return selection(table, models, criterion=col, largest=False, stable_only=False, method="rls",
                     n_train=n_train, initial_state="zero",
                     also={"mse_one_step": False, "mse_free_run": False})
