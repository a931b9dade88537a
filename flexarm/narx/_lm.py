"""Levenberg-Marquardt with the semantics of MATLAB's ``trainlm``: the one loop both training
modes of :func:`flexarm.narx_training.train_lm` run, each with its own residual and Jacobian.

The loop knows nothing of networks: a mode hands it the starting weights, the criterion at
them (:class:`Point`) and two functions of the weights, ``point`` (the criterion, its normal
equations and the validation MSE: one residual-and-Jacobian evaluation) and ``trial_perf``
(the training MSE alone, to test a step).
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass, field

import numpy as np
from scipy.linalg import lapack

__all__ = ["LMResult", "Point", "levenberg_marquardt", "lm_step"]

_EPS = np.finfo(np.float64).eps
_MU_MIN = 1e-20  # trainlm never lets mu fall below it


def lm_step(JJ: np.ndarray, JE: np.ndarray, mu: float):
    """Solve (JJ + mu I) dx = JE by Cholesky; None where MATLAB's backslash would warn.

    MATLAB rejects a step whose matrix is singular to working precision (its ``\\`` warns,
    trainlm treats the warning as a failed step); here: Cholesky fails or the LAPACK
    reciprocal condition estimate is below machine epsilon.
    """
    A = JJ + mu * np.eye(len(JJ))
    c, info = lapack.dpotrf(A, lower=False)
    if info != 0:
        return None
    rcond, info = lapack.dpocon(c, np.abs(A).sum(axis=0).max())
    if info != 0 or not rcond >= _EPS:
        return None
    dx, info = lapack.dpotrs(c, JE[:, None], lower=False)
    if info != 0 or not np.all(np.isfinite(dx)):
        return None
    return dx[:, 0]


@dataclass(frozen=True)
class Point:
    """The criterion at one set of weights: what an epoch needs and what it records.

    Attributes
    ----------
    perf : float
        Training-block MSE.
    vperf : float
        Validation-block MSE (NaN without a validation block).
    JJ, JE : numpy.ndarray
        ``J^T J / N`` and ``J^T e / N`` of the training block (MATLAB's normalised ``mse``).
    record : Mapping of str to float
        Further values recorded each epoch under these names (the parallel mode's free-run
        MSE); the same names at every point.
    """

    perf: float
    vperf: float
    JJ: np.ndarray
    JE: np.ndarray
    record: Mapping[str, float] = field(default_factory=dict)


@dataclass(frozen=True)
class LMResult:
    """The outcome of :func:`levenberg_marquardt`.

    Attributes
    ----------
    theta : numpy.ndarray
        The weights kept: those of ``best_epoch``.
    history : dict of str to numpy.ndarray
        ``epoch``, ``perf``, ``vperf``, ``mu``, ``gradient``, ``val_fail`` and the names of
        :attr:`Point.record`, one entry per epoch (entry 0: the starting weights).
    stop : str
        Why training stopped (MATLAB's ``tr.stop``).
    best_epoch : int
    best_perf, best_vperf : float
    """

    theta: np.ndarray
    history: dict
    stop: str
    best_epoch: int
    best_perf: float
    best_vperf: float


def levenberg_marquardt(theta: np.ndarray, first: Point,
                        point: Callable[[np.ndarray], Point | None],
                        trial_perf: Callable[[np.ndarray], float], options, *,
                        has_val: bool, on_epoch: Callable[[], object] | None = None) -> LMResult:
    """trainlm's loop from ``theta`` (whose criterion is ``first``).

    Each epoch: stop at ``goal``, ``epochs``, ``min_grad`` (on ``2 ||JE||``), ``mu >= mu_max``
    or after ``max_fail`` successive epochs without a better validation MSE (the count is
    reset only by a new best); otherwise solve ``(JJ + mu I) dx = JE`` (:func:`lm_step`) and
    take ``theta + dx`` when ``trial_perf`` of it is below the training MSE and ``point`` of
    it is not None (``mu *= mu_dec``, not below 1e-20), else ``mu *= mu_inc`` and retry, while
    ``mu <= mu_max``. The weights kept are those of the best validation MSE (the best training
    MSE without validation), as MATLAB's ``trackBestNetwork``.

    ``options`` is a :class:`flexarm.narx_training.LMOptions` (its ``epochs``, ``goal``,
    ``min_grad``, ``max_fail``, ``mu``, ``mu_dec``, ``mu_inc``, ``mu_max``). ``on_epoch``, when
    given, is called after every epoch (a progress bar's ``update``).
    """
    opts = options
    st = first
    mu = float(opts.mu)
    best = (theta.copy(), st.perf, st.vperf, 0)
    val_fail = 0
    names = ("epoch", "perf", "vperf", "mu", "gradient", "val_fail", *st.record)
    hist = {k: [] for k in names}
    epoch = 0
    while True:
        grad = 2.0 * float(np.linalg.norm(st.JE))
        for k, v in zip(names, (epoch, st.perf, st.vperf, mu, grad, val_fail,
                                *st.record.values()), strict=True):
            hist[k].append(v)
        if st.perf <= opts.goal:
            stop = "performance goal met"
        elif epoch >= opts.epochs:
            stop = "maximum epoch reached"
        elif grad <= opts.min_grad:
            stop = "minimum gradient reached"
        elif mu >= opts.mu_max:
            stop = "maximum mu reached"
        elif has_val and val_fail >= opts.max_fail:
            stop = "validation stop"
        else:
            stop = None
        if stop:
            break
        # retry with a larger mu until a step lowers the training MSE
        while mu <= opts.mu_max:
            dx = lm_step(st.JJ, st.JE, mu)
            if dx is not None:
                theta2 = theta + dx
                if trial_perf(theta2) < st.perf:
                    st2 = point(theta2)
                    if st2 is not None:
                        theta, st = theta2, st2
                        mu = max(mu * opts.mu_dec, _MU_MIN)
                        break
            mu *= opts.mu_inc
        epoch += 1
        if on_epoch is not None:
            on_epoch()
        if has_val:
            if st.vperf < best[2]:
                best, val_fail = (theta.copy(), st.perf, st.vperf, epoch), 0
            elif st.vperf > best[2]:
                val_fail += 1
        elif st.perf < best[1]:
            best = (theta.copy(), st.perf, st.vperf, epoch)
    ints = ("epoch", "val_fail")
    history = {k: np.asarray(v, dtype=int if k in ints else float) for k, v in hist.items()}
    return LMResult(theta=best[0], history=history, stop=stop, best_epoch=int(best[3]),
                    best_perf=float(best[1]), best_vperf=float(best[2]))
