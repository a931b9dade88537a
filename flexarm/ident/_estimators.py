"""Linear models that simulate: N4SID, output-error by prediction-error minimisation, ARX.

Beyond the paper. The paper scores its ARX model one step ahead, which at 25 kHz
measures the sampling rate rather than the model. The estimators here are judged by their
*free run* (simulation from the input alone) on held-out data, with
:func:`flexarm.validation.fit_percent`:

* :func:`n4sid`: subspace identification with the pinned ``nfoursid`` package (PO-MOESP),
  returning a :class:`control.StateSpace` with its ``dt``;
* :func:`oe`: the output-error model, the state-space model whose free-run error is least
  (:func:`scipy.optimize.least_squares`), started from N4SID (or ARX, or any model);
* :func:`arx_lstsq`: the least-squares ARX model of :mod:`flexarm.arx`, kept for comparison;
* :func:`select_order`: order by free-run fit on validation data, with AIC and the one-step
  verdict beside it.

Every function takes ``(u, y, dt)`` of any length, scale and sampling period: inputs and
outputs are scaled to unit spread inside, and models are returned in the caller's units.
"""

from __future__ import annotations

import math

import numpy as np
from scipy import optimize, signal

from .._checks import (
    as_signal,
    check_bool,
    check_finite_positive,
    check_int,
    check_int_list,
    check_real,
)
from ..arx import SIMULATE_BOUND_FACTOR, ARXModel
from ..errors import DivergenceError
from ._core import (
    Sections,
    check_ss,
    data,
    oe_jacobian,
    pack,
    run_sections,
    scale,
    sections,
    to_state_space,
    unpack,
)

__all__ = [
    "ESTIMATORS",
    "arx_lstsq",
    "n4sid",
    "n4sid_orders",
    "oe",
    "poles",
    "resonances",
    "free_run",
    "to_state_space",
]

#: Estimators :func:`select_order` knows.
ESTIMATORS = ("arx", "n4sid", "oe", "hybrid")


def poles(sys) -> np.ndarray:
    """The z-plane poles of a discrete model (``StateSpace`` or ``ARXModel``)."""
    return np.linalg.eigvals(check_ss(sys).A)


def resonances(sys, *, max_hz: float | None = None):
    """Natural frequencies (Hz) and damping ratios of the oscillatory poles of a discrete model.

    Each pole pair ``z = exp(s dt)`` gives ``s = ln(z) / dt``; its natural frequency is
    ``|s| / (2 pi)`` and its damping ratio ``-Re(s) / |s|``. Real poles (no oscillation) are
    left out.

    Parameters
    ----------
    sys : control.StateSpace or ARXModel
        Discrete-time SISO model.
    max_hz : float, optional
        Keep only resonances below this frequency (Hz).

    Returns
    -------
    f_n : numpy.ndarray
        Natural frequencies, ascending (Hz).
    zeta : numpy.ndarray
        Their damping ratios.
    """
    sys = check_ss(sys)
    z = poles(sys)
    z = z[z.imag > 1e-12 * np.maximum(1.0, np.abs(z))]
    s = np.log(z.astype(complex)) / sys.dt
    fn = np.abs(s) / (2 * np.pi)
    zeta = -s.real / np.abs(s)
    order = np.argsort(fn)
    fn, zeta = fn[order], zeta[order]
    if max_hz is not None:
        keep = fn < check_finite_positive("max_hz", max_hz)
        fn, zeta = fn[keep], zeta[keep]
    return fn, zeta


# --- simulation -----------------------------------------------------------------------------








def free_run(sys, u, *, bound: float | None = None) -> np.ndarray:
    """Free-run output of a discrete SISO model from rest (zero state) under the input ``u``.

    Parameters
    ----------
    sys : control.StateSpace or ARXModel
    u : array_like
        Input samples, 1-D, finite.
    bound : float, optional
        Largest ``|y|`` (output units) taken as a simulation rather than a divergence, > 0;
        tie it to the data (:func:`select_order` uses 100 times the record's largest
        ``|y|``). Default, as :meth:`flexarm.arx.ARXModel.simulate`'s:
        ``SIMULATE_BOUND_FACTOR * n * s`` (1e6 n s) with ``n = len(u)`` and ``s = max|u| (|D|
        + sum |r|)``, the residues ``r`` of the parallel form (each pole pair counted twice):
        ``n s`` bounds the output of every model with its poles in the closed unit disc (see
        Notes).

    Returns
    -------
    numpy.ndarray

    Raises
    ------
    DivergenceError
        If the output leaves ``bound`` (or the float range), with the first such sample.

    Notes
    -----
    The model is split by its eigenvectors into first- and second-order sections run by
    :func:`scipy.signal.lfilter`, which is fast and, unlike a high-order polynomial transfer
    function, well conditioned when the poles crowd near ``z = 1`` (fast sampling). A
    defective ``A`` (e.g. a double integrator) falls back to the plain state recursion.

    The impulse response of the parallel form is ``h_0 = D``, ``h_k = sum r p^(k-1)``: with
    every ``|p| <= 1``, ``|h_k| <= sum |r|``, so ``n`` samples of an input bounded by
    ``max|u|`` give at most ``n s``; the default bound is a million times that, and an
    unstable pole ``p`` passes it after about ``ln(1e6 n) / ln|p|`` samples. For a defective
    ``A``, ``s`` takes ``|D| + ||C|| ||B||`` instead (a double integrator's output grows as ``n^2
    s / 2``: within the bound for records up to two million samples).
    """
    if bound is not None:
        bound = check_real("bound", bound, low=0.0, low_open=True)
    if isinstance(sys, ARXModel):
        return sys.simulate(u, bound=bound)
    sys = check_ss(sys)
    u = as_signal("u", u)
    sec = sections(sys)
    if bound is None:
        bound = _default_bound(sys, sec, u)
    with np.errstate(over="ignore", invalid="ignore"):
        if sec is not None:
            y = run_sections(sec, u)
        else:
            A, B = np.asarray(sys.A), np.asarray(sys.B).ravel()
            C, D = np.asarray(sys.C).ravel(), float(np.asarray(sys.D).ravel()[0])
            x = np.zeros(A.shape[0])
            y = np.empty(len(u))
            for k, uk in enumerate(u):
                y[k] = C @ x + D * uk
                x = A @ x + B * uk
    bad = ~(np.abs(y) <= bound)
    if bad.any():
        i = int(np.argmax(bad))
        raise DivergenceError(
            f"free-run simulation diverged at sample {i} of {len(u)} "
            f"(largest pole modulus {np.max(np.abs(poles(sys))):.6g}, y = {float(y[i]):.3g}"
            + (f", |y| above the bound {bound:.6g})" if math.isfinite(bound) else ")"),
            sample=i, value=float(y[i]), bound=bound, partial=y[:i].copy(),
        )
    return y


def _default_bound(sys, sec: Sections | None, u: np.ndarray) -> float:
    """:func:`free_run`'s default bound, ``SIMULATE_BOUND_FACTOR * n * s`` (see its Notes)."""
    if sec is not None:
        gain = abs(sec.d) + float(np.sum(np.abs(sec.real_res))) + 2.0 * float(np.sum(np.abs(sec.pair_res)))
    else:
        B, C, D = (np.asarray(m, dtype=float) for m in (sys.B, sys.C, sys.D))
        gain = float(np.abs(D).sum()) + float(np.linalg.norm(C)) * float(np.linalg.norm(B))
    scale = float(np.max(np.abs(u))) * gain
    return SIMULATE_BOUND_FACTOR * len(u) * scale if scale > 0 else math.inf


# --- estimators -----------------------------------------------------------------------------


def _auto_decimation(y, dt, min_samples):
    """The largest ``q`` that keeps 10 samples per period at the frequency below which 99 %
    of the output's power lies (Welch), and ``min_samples`` samples."""
    n = len(y)
    f, p = signal.welch(y - y.mean(), fs=1.0 / dt, nperseg=min(n, 4096))
    cum = np.cumsum(p)
    if cum[-1] <= 0:
        return 1
    f99 = max(float(f[np.searchsorted(cum, 0.99 * cum[-1])]), f[1])
    q = int(1.0 / (10.0 * f99 * dt))
    return max(1, min(q, n // min_samples))


def _auto_block_rows(y, dt, order):
    """Half the period of the output's spectral peak, in samples, within [max(2 order, 10), 100]."""
    f, p = signal.welch(y - y.mean(), fs=1.0 / dt, nperseg=min(len(y), 4096))
    f_peak = float(f[1 + int(np.argmax(p[1:]))])
    return int(np.clip(round(0.5 / (f_peak * dt)), max(2 * order, 10), 100))


def _decimated(x, q):
    """``x`` low-passed without phase (Butterworth, 0.8 of the new Nyquist) and kept every
    ``q``-th sample; the same filter on ``u`` and ``y`` keeps their relation."""
    sos = signal.butter(8, 0.8 / q, output="sos")
    return signal.sosfiltfilt(sos, x)[::q]


def _resample_model(a, b, c, d, q):
    """A ZOH model at ``q dt`` as a ZOH model at ``dt``: ``[A B; 0 I]^(1/q)``, by the matrix
    logarithm (what ``d2c`` then ``c2d`` does, integrators included)."""
    from scipy import linalg

    n, m = b.shape
    big = np.zeros((n + m, n + m))
    big[:n, :n], big[:n, n:], big[n:, n:] = a, b, np.eye(m)
    log = linalg.logm(big)
    if np.iscomplexobj(log):
        if np.max(np.abs(log.imag)) > 1e-8 * max(1.0, np.max(np.abs(log.real))):
            raise ValueError(
                "decimation must keep the model's poles off the negative real axis "
                "(use decimation=1 for this record)"
            )
        log = log.real
    fine = linalg.expm(log / q)
    return fine[:n, :n], fine[:n, n:], c, d


def n4sid(
    u, y, dt: float, order: int, *, block_rows: int | None = None, decimation: int | None = None
):
    """Subspace identification (N4SID family, PO-MOESP) with the pinned ``nfoursid`` package.

    Parameters
    ----------
    u, y : array_like
        Input and output records, 1-D, the same length, finite, not constant.
    dt : float
        Sampling period (s), > 0.
    order : int
        State dimension, at least 1 and at most ``block_rows``.
    block_rows : int, optional
        Block rows of the Hankel matrices (the horizon, in samples). Default: half the period
        of the output's spectral peak (after decimation), clipped to
        ``[max(2 order, 10), 100]``: a horizon much shorter than the slowest lightly damped
        mode loses it (on the FD arm at 1 ms, 20 rows give fits below 30 %, 40 rows 95 %).
    decimation : int, optional
        Identify on every ``decimation``-th sample of ``u`` and ``y``, both low-passed by the
        same zero-phase filter, and convert the model back to ``dt``. The Hankel horizon
        must span a fair part of the slowest period: at 10 kHz, ten block rows see 1 ms of
        a 5 Hz mode, and the subspace is lost in rounding and noise. Default: the largest
        factor that keeps ten samples per period of the frequency below which 99 % of the
        output power lies (1, no decimation, for a record not oversampled), halved for an
        order whose model at that factor has a pole on the negative real axis (no ZOH model
        at ``dt`` has one): the automatic factor never gives a model it must refuse.

    Returns
    -------
    control.StateSpace
        ``x(k+1) = A x(k) + B u(k)``, ``y(k) = C x(k) + D u(k)`` in the caller's units, ``dt``
        set.

    Raises
    ------
    ValueError
        For bad records, ``order`` or ``block_rows`` out of range.

    Notes
    -----
    ``u`` and ``y`` are scaled to unit standard deviation before the decomposition (the
    arm's torque is 0.3 N m and its deflection millimetres) and the model is scaled back.
    With decimation, the model identified at ``q dt`` is turned into the ZOH model at ``dt``
    with the same continuous-time dynamics (``A_dt = A_qdt^(1/q)``); its zeros are then only
    approximate, which :func:`oe` started from it corrects.
    """
    order = check_int("order", order, low=1)  # named as the caller's argument
    models = n4sid_orders(u, y, dt, [order], block_rows=block_rows, decimation=decimation)
    return next(iter(models.values()))


def n4sid_orders(u, y, dt: float, orders, *, block_rows: int | None = None, decimation: int | None = None):
    """:func:`n4sid` for several orders, sharing one decomposition where they can.

    The QR step of PO-MOESP does not depend on the order, only on the block rows and the
    decimation; orders that resolve to the same two share it (with the defaults, all orders
    up to half the block rows do). Each model is the one :func:`n4sid` returns for its order.

    Parameters
    ----------
    u, y, dt, block_rows, decimation
        As :func:`n4sid`.
    orders : iterable of int
        State dimensions, each at least 1 (and at most ``block_rows`` when given).

    Returns
    -------
    dict
        Order -> :class:`control.StateSpace`, in the order given.

    Raises
    ------
    ValueError
        As :func:`n4sid`, or for an empty ``orders``.
    """
    import control
    import pandas as pd
    from nfoursid.nfoursid import NFourSID

    u, y, dt = data(u, y, dt)
    orders = check_int_list("orders", orders, low=1)
    if block_rows is not None:
        i = check_int("block_rows", block_rows, low=1)
        for n in orders:
            if n > i:
                raise ValueError(f"order must be at most block_rows = {i}, got {n}")
    if decimation is not None:
        decimation = check_int("decimation", decimation, low=1)
    su, sy = scale(u), scale(y)
    un, yn = u / su, y / sy
    decimated = {}

    def horizon(n, q):
        if q not in decimated:
            decimated[q] = (_decimated(un, q), _decimated(yn, q)) if q > 1 else (un, yn)
        uq = decimated[q][0]
        return block_rows if block_rows is not None else min(_auto_block_rows(decimated[q][1], q * dt, n),
                                                             (len(uq) - 2) // 4)

    def identify(q, i, group):
        """Order -> model from one decomposition; None where the automatic decimation put a pole
        on the negative real axis (the model at ``q dt`` has no ZOH model at ``dt``)."""
        uq, yq = decimated[q]
        sid = NFourSID(pd.DataFrame({"u": uq, "y": yq}), output_columns=["y"], input_columns=["u"],
                       num_block_rows=i)
        sid.subspace_identification()  # the QR step: R22, R32 of PO-MOESP
        out = {}
        for n in group:
            a, b, c, d = _state_space_step(sid, n)
            if q > 1:
                try:
                    a, b, c, d = _resample_model(a, b, c, d, q)
                except ValueError:
                    if decimation is not None:
                        raise
                    out[n] = None
                    continue
            out[n] = control.ss(a, b / su, c * sy, d * sy / su, dt)
        return out

    plans = {}
    for n in orders:
        need = 4 * max(2 * n, 10) + 2 if block_rows is None else 4 * block_rows + 2
        q = _auto_decimation(y, dt, need) if decimation is None else decimation
        if len(u) // q < need and block_rows is None:
            raise ValueError(
                f"order={n} needs u and y of at least {need * q} samples ((4 max(2 order, 10) + 2) "
                f"* decimation {q}), got {len(u)}: give a lower order or a longer record"
            )
        if len(u) // q < need:
            raise ValueError(
                f"u and y must hold at least (4 block_rows + 2) * decimation = {need * q} samples, "
                f"got {len(u)}"
            )
        plans.setdefault((q, horizon(n, q)), []).append(n)
    models, retry = {}, []
    for (q, i), group in plans.items():
        for n, model in identify(q, i, group).items():
            if model is None:
                retry.append((n, q))
            else:
                models[n] = model
    for n, q in retry:  # halve the automatic factor until the model converts (q = 1 always does)
        while n not in models:
            q //= 2
            model = identify(q, horizon(n, q), [n])[n]
            if model is not None:
                models[n] = model
    return {n: models[n] for n in orders}


def _state_space_step(sid, n):
    """nfoursid's ``system_identification`` without its full SVD.

    nfoursid 1.0.2 takes the full SVD of the ``i x N`` observability matrix, which allocates
    an ``N x N`` array (3 GB at 20,000 samples). Only its first ``n`` right singular vectors
    are used: this is the same computation (``x = sqrt(S_n) V_n'``, then ``[A B; C D]`` by
    least squares), with the singular vectors from the ``i x i`` Gram matrix.
    """
    from nfoursid.utils import Utils

    i = sid.num_block_rows
    u_and_y = np.concatenate(
        [Utils.block_hankel_matrix(sid.u_array, i), Utils.block_hankel_matrix(sid.y_array, i)]
    )
    observability = sid.R32 @ np.linalg.pinv(sid.R22) @ u_and_y
    # the top n right singular vectors from the i x i Gram matrix: numpy's thin SVD of a
    # wide i x N matrix is about 30 times slower, and only the well-separated top of the
    # spectrum is used (relative error eps (s_1 / s_n)^2)
    lam, left = np.linalg.eigh(observability @ observability.T)
    top = np.argsort(lam)[::-1][:n]
    sv = np.sqrt(np.maximum(lam[top], 0.0))
    vh = (left[:, top].T @ observability) / sv[:, None]
    x = (np.sqrt(sv)[:, None] * vh)[:, :-1]
    last_y, last_u = sid.y_array[i:, :].T, sid.u_array[i:, :].T
    x_and_y = np.concatenate([x[:, 1:], last_y[:, :-1]])
    x_and_u = np.concatenate([x[:, :-1], last_u[:, :-1]])
    abcd = np.linalg.lstsq(x_and_u.T, x_and_y.T, rcond=None)[0].T
    return abcd[:n, :n], abcd[:n, n:], abcd[n:, :n], abcd[n:, n:]


def arx_lstsq(u, y, dt: float, na: int, nb: int | None = None) -> ARXModel:
    """The least-squares ARX model of :mod:`flexarm.arx` (``nb = na`` by default).

    For comparison: it minimises the one-step-ahead error, which biases its poles under
    output noise and says little of its free run.
    """
    u, y, dt = data(u, y, dt)
    na = check_int("na", na, low=1)
    nb = na if nb is None else check_int("nb", nb, low=1)
    su, sy = scale(u), scale(y)
    m = ARXModel.fit(u / su, y / sy, na, nb, method="lstsq", dt=dt)
    return ARXModel(m.a, m.b * sy / su, dt)










def _sections_to_ss(sec: Sections, dt: float):
    """A real block-diagonal (modal) state-space realisation of the sections."""
    import control

    blocks_a, b, c = [], [], []
    for p, r in zip(sec.real, sec.real_res, strict=True):
        blocks_a.append(np.array([[p]]))
        b.append([1.0])
        c.append([r])
    for p, r in zip(sec.pair, sec.pair_res, strict=True):
        # r/(z-p) + conj: states x1 = Re, x2 = Im of the complex mode driven by u
        blocks_a.append(np.array([[p.real, -p.imag], [p.imag, p.real]]))
        b.extend([[1.0], [0.0]])
        c.extend([[2.0 * r.real], [-2.0 * r.imag]])
    from scipy.linalg import block_diag

    A = block_diag(*blocks_a) if blocks_a else np.zeros((0, 0))
    return control.ss(A, np.array(b, dtype=float), np.array(c, dtype=float).T, [[sec.d]], dt)


def oe(
    u,
    y,
    dt: float,
    order: int | None = None,
    *,
    init=None,
    feedthrough: bool = False,
    max_nfev: int = 200,
):
    """The output-error model: the state-space model of least free-run (simulation) error.

    Minimises ``sum_k (y(k) - y_sim(k))^2`` over the poles and residues of the model in
    parallel (modal) form, by :func:`scipy.optimize.least_squares` (trust-region reflective,
    with the analytic Jacobian of the free run, computed by filtering), from a starting model.

    Parameters
    ----------
    u, y : array_like
        Input and output records, 1-D, the same length; the system is at rest before them.
    dt : float
        Sampling period (s).
    order : int, optional
        State dimension of the N4SID start (ignored when ``init`` is given).
    init : control.StateSpace or ARXModel, optional
        The starting model, e.g. from :func:`n4sid` or :func:`arx_lstsq`; default ``n4sid(u, y, dt,
        order)``. Its order is kept.
    feedthrough : bool
        Estimate a direct term ``D`` (default no: a sampled, anti-alias filtered plant has
        none).
    max_nfev : int
        Most residual evaluations of the optimiser (>= 1).

    Returns
    -------
    control.StateSpace
        In real modal form, the caller's units, ``dt`` set.

    Raises
    ------
    ValueError
        For bad records, neither ``order`` nor ``init``, or an ``init`` whose ``A`` is
        defective (no parallel form).

    Notes
    -----
    Each complex pole pair is parameterised by its continuous-time equivalent
    ``s = sigma + i omega = ln(z) / dt`` and its complex residue ``r`` (``G(z) = sum r /
    (z - p) + conj``), each real pole by ``p`` and ``r``. These are well scaled at any
    sampling rate (the coefficients of a polynomial in ``z`` are not when the poles crowd at
    ``z = 1``), and the free run is a sum of second-order ``lfilter`` sections, whose
    derivatives by each pole and residue are themselves filters of the input: the exact
    Jacobian costs about one filtering per parameter.
    """
    u, y, dt = data(u, y, dt)
    feedthrough = check_bool("feedthrough", feedthrough)
    if init is None:
        if order is None:
            raise ValueError("order must be given when init is not (the N4SID start needs it)")
        init = n4sid(u, y, dt, order)
    sys0 = check_ss(init, "init")
    sec0 = sections(sys0)
    if sec0 is None:
        raise ValueError("init must have a diagonalisable A (its eigenvectors are nearly dependent)")
    max_nfev = check_int("max_nfev", max_nfev, low=1)
    # start stable: reflect poles outside the unit circle into it (same resonance, decaying)
    real0 = np.where(np.abs(sec0.real) > 1.0, 1.0 / sec0.real, sec0.real)
    pair0 = np.where(np.abs(sec0.pair) > 1.0, 1.0 / np.conj(sec0.pair), sec0.pair)
    sec0 = Sections(real0, sec0.real_res, pair0, sec0.pair_res, sec0.d if feedthrough else 0.0)
    su, sy = scale(u), scale(y)
    n_real, n_pair = len(sec0.real), len(sec0.pair)
    theta0 = pack(sec0, dt, feedthrough, su, sy)
    yn = y / sy
    big = 1e3 * np.sqrt(len(y))

    def residual(theta):
        sec = unpack(theta, n_real, n_pair, dt, feedthrough, su, sy)
        with np.errstate(over="ignore", invalid="ignore"):
            e = run_sections(sec, u) / sy - yn
            too_big = not np.all(np.isfinite(e)) or np.linalg.norm(e) > big  # a huge finite e overflows e.e
        if too_big:
            return np.full(len(y), big / np.sqrt(len(y)))
        return e

    def jacobian(theta):
        return oe_jacobian(theta, u, n_real, n_pair, dt, feedthrough, su, sy)

    sol = optimize.least_squares(residual, theta0, jac=jacobian, x_scale="jac", max_nfev=max_nfev,
                                 method="trf")
    best = sol.x if sol.cost <= 0.5 * np.sum(residual(theta0) ** 2) else theta0
    return _sections_to_ss(unpack(best, n_real, n_pair, dt, feedthrough, su, sy), dt)
