"""Order selection of the linear estimators: free-run fit on validation data, AIC beside it."""

from __future__ import annotations

import math

import numpy as np

from .._checks import as_signal, check_choice, check_finite_positive, check_int, check_int_list, same_length
from .._order_selection import OrderSelection, Scored, select_orders, selection
from ..arx import SELECT_ORDER_BOUND_FACTOR, ARXModel
from ..errors import DivergenceError
from ..validation import fit_percent
from ._compare import INITIAL_STATES, compare
from ._core import check_ss, data
from ._estimators import ESTIMATORS, arx_lstsq, n4sid, n4sid_orders, oe, poles
from ._hybrid import HybridModel, compare_hybrid, hybrid

__all__ = ["OrderSelection", "aic", "n_parameters", "select_order"]


def n_parameters(sys) -> int:
    """Free parameters of a SISO model: ``na + nb`` for ARX, ``2 n (+1 with D)`` for a
    state-space model of order ``n`` (its poles and residues)."""
    if isinstance(sys, ARXModel):
        return sys.na + sys.nb
    if isinstance(sys, HybridModel):
        return sys.n_parameters
    sys = check_ss(sys)
    return 2 * sys.nstates + int(np.any(np.asarray(sys.D) != 0))


def aic(residuals, n_params: int) -> float:
    """Akaike's information criterion ``N ln(mean(e^2)) + 2 p`` of a residual sequence.

    Residuals whose squares under- or overflow are rescaled (``ln(mean(e^2)) = ln(mean((e /
    m)^2)) + 2 ln m``, ``m = max|e|``); all-zero residuals, an exact fit, have no AIC
    (``ln 0``): ``ValueError``.
    """
    e = as_signal("residuals", residuals)
    p = check_int("n_params", n_params, low=0)
    with np.errstate(over="ignore", under="ignore"):
        mse = float(np.mean(e * e))
    if 0.0 < mse < math.inf:
        return float(len(e) * math.log(mse) + 2 * p)
    peak = float(np.max(np.abs(e)))
    if peak == 0.0:
        raise ValueError(
            f"residuals must not all be zero (an exact fit): ln(mean(e^2)) is -inf, got {len(e)} zeros"
        )
    return float(len(e) * (math.log(float(np.mean((e / peak) ** 2))) + 2.0 * math.log(peak)) + 2 * p)


#: What an estimator may raise for one order of a record: the order is then a row of the
#: table with the reason, never the end of the selection.
_ORDER_FAILURES = (ValueError, np.linalg.LinAlgError, DivergenceError, OverflowError)


def _estimate(method, u, y, dt, n, options):
    if method == "arx":
        return arx_lstsq(u, y, dt, n, **options)
    if method == "n4sid":
        return n4sid(u, y, dt, n, **options)
    if method == "hybrid":
        return hybrid(u, y, dt, n, **options)
    return oe(u, y, dt, n, **options)


def _compare(model, u, y, **kw):
    """:func:`compare`, or :func:`compare_hybrid` for a hybrid model."""
    return compare_hybrid(model, u, y, **kw) if isinstance(model, HybridModel) else compare(model, u, y, **kw)


def select_order(
    u_est,
    y_est,
    u_val,
    y_val,
    dt: float,
    orders=range(2, 9, 2),
    *,
    method: str = "n4sid",
    initial_state: str = "estimate",
    tolerance: float = 0.0,
    **options,
) -> OrderSelection:
    """Choose a model order by the free-run fit on validation data, with AIC beside it.

    Parameters
    ----------
    u_est, y_est : array_like
        Estimation record.
    u_val, y_val : array_like
        Validation record (another experiment, or a later part of the same one).
    dt : float
        Sampling period (s) of both.
    orders : iterable of int
        State dimensions (``n4sid``, ``oe``) or ``na = nb`` (``arx``) to try.
    method : {"arx", "n4sid", "oe", "hybrid"}
    initial_state : {"estimate", "zero"}
        Where each free run starts (:func:`compare`): ``"estimate"`` (default, as MATLAB's
        ``compare``), the least-squares initial state of the record, since a record cut from
        an experiment does not start at rest; ``"zero"``, at rest. The table gives the
        zero-start fit beside it either way.
    tolerance : float
        Points of fit (>= 0) within which orders tie on ``fit_free_run``; the lowest of the
        tied orders is chosen. Default 0: the best fit alone. Past the noise ceiling higher
        orders gain thousandths of a point; a tolerance of a few hundredths keeps the order
        that reaches it.
    **options
        Passed to the estimator: :func:`arx_lstsq` (``nb``), :func:`n4sid` (``block_rows``,
        ``decimation``), :func:`oe` (``init``, ``feedthrough``, ``max_nfev``) or
        :func:`flexarm.ident.hybrid` (``hidden``, ``chunk``, ``rounds``, ``max_iter``,
        ``validation_fraction``, ``seed``, ``oe_max_nfev``, ``train_linear``).

    Returns
    -------
    OrderSelection
        ``table`` has one row per order: ``n_params``, ``fit_free_run`` (validation, %, from
        the initial state chosen), ``fit_zero_start`` (the same from rest), ``fit_one_step``
        (validation, %; ARX only, NaN otherwise), ``aic`` (free-run residual on the estimation
        data, from the same initial state), ``max_pole_modulus`` and ``free_run`` (see
        :class:`OrderSelection`). ``best_order`` is the best
        ``fit_free_run`` among the stable models whose free run stays bounded (``free_run``
        ``"ok"``): an unstable model that fits the validation record best is passed over, and
        ``notes`` says so; only when no order gives a stable model does the best unstable one
        win, with a note. ``best_by["aic"]`` (least AIC) and, for ARX,
        ``best_by["fit_one_step"]`` rank the same way.

    Raises
    ------
    ValueError
        For bad records, an unknown ``method`` or ``initial_state``, an empty ``orders``, an
        option the estimator does not take, or when no order gives a model (each one's reason
        is quoted).
    """

    check_choice("method", method, ESTIMATORS)
    check_choice("initial_state", initial_state, INITIAL_STATES)
    allowed = {
        "arx": {"nb"},
        "n4sid": {"block_rows", "decimation"},
        "oe": {"init", "feedthrough", "max_nfev"},
        "hybrid": {"hidden", "chunk", "rounds", "max_iter", "validation_fraction", "seed", "oe_max_nfev",
                   "train_linear"},
    }
    unknown = sorted(set(options) - allowed[method])
    if unknown:
        raise ValueError(
            f"options {unknown} are not options of {method} (it takes {sorted(allowed[method])})"
        )
    u_est, y_est, dt = data(u_est, y_est, dt)
    u_val = as_signal("u_val", u_val, min_length=4)
    y_val = as_signal("y_val", y_val, min_length=4)
    same_length(u_val=u_val, y_val=y_val)
    if np.ptp(y_val) == 0.0:
        raise ValueError(
            f"y_val must not be constant (every sample is {float(y_val[0])!r}): the free-run fit "
            "compares a model with its spread"
        )
    orders = check_int_list("orders", orders, low=1)
    tolerance = check_finite_positive("tolerance", tolerance, allow_zero=True)
    shared = {}
    if method == "n4sid":  # one decomposition for all orders, the same models as one by one
        try:
            shared = n4sid_orders(u_est, y_est, dt, orders, **options)
        except _ORDER_FAILURES:
            shared = {}  # an order the batch refuses: each order on its own, failures as rows
    # a free run is a divergence once it leaves 100 times the record's largest |y| (as arx's)
    bound_val = SELECT_ORDER_BOUND_FACTOR * float(np.max(np.abs(y_val))) or math.inf
    bound_est = SELECT_ORDER_BOUND_FACTOR * float(np.max(np.abs(y_est))) or math.inf

    def estimate(n):
        return shared[n] if n in shared else _estimate(method, u_est, y_est, dt, n, options)

    def score(model):
        p = n_parameters(model)
        one_step = (
            fit_percent(y_val, model.predict(u_val, y_val)) if isinstance(model, ARXModel) else math.nan
        )
        try:
            fit = _compare(model, u_val, y_val, initial_state=initial_state, bound=bound_val).fit
            zero = (
                fit
                if initial_state == "zero"
                else _compare(model, u_val, y_val, initial_state="zero", bound=bound_val).fit
            )
            est = _compare(model, u_est, y_est, initial_state=initial_state, bound=bound_est)
            crit = aic(y_est - est.y_sim, p)
            at = None
        except DivergenceError as exc:
            fit, zero, crit, at = -math.inf, -math.inf, math.inf, exc.sample
        return Scored(dict(n_params=p, fit_free_run=fit, fit_zero_start=zero, fit_one_step=one_step,
                           aic=crit), diverged_at=at)

    def model_poles(model):
        return model.poles() if isinstance(model, HybridModel) else poles(model)

    table, models = select_orders(
        orders, estimate, score, model_poles,
        columns=("n_params", "fit_free_run", "fit_zero_start", "fit_one_step", "aic"),
        failures=_ORDER_FAILURES,
    )
    if not models:
        reasons = "; ".join(f"order {n}: {r}" for n, r in table["free_run"].items())
        raise ValueError(f"no order gave a {method} model of this record ({reasons})")
    also = {"aic": False, **({"fit_one_step": True} if method == "arx" else {})}
    return selection(table, models, criterion="fit_free_run", largest=True, stable_only=True,
                     method=method, n_train=len(y_est), initial_state=initial_state, also=also,
                     tolerance=tolerance)
