"""Parallel-mode (free-run, output-error) Levenberg-Marquardt for the NARX network.

:func:`flexarm.narx.train_lm` with ``mode="parallel"`` minimises the error of the network's
*free run* (its own past outputs fed back, :meth:`flexarm.narx.NARXModel.simulate`) instead of
the one-step error of the paper's series-parallel training. The residual of sample ``t`` then
depends on the weights also through the fed-back outputs, and its Jacobian obeys the
forward-sensitivity recurrence

    s(t) = d y_hat(t) / d theta = d f / d theta |phi(t) + sum_i a_i(t) s(t - i),
    a_i(t) = d f / d y(t - i) |phi(t) = sum_j W2_j (1 - h_j(t)^2) W1[j, i]      (i = 1 .. d),

with ``phi(t) = [y_hat(t-1) .. y_hat(t-d), u(t-1) .. u(t-d)]`` and ``s = 0`` for the measured
outputs a run starts from. :func:`chunked_free_run` runs the network and this recurrence
together, sample by sample, in one loop compiled by numba (``compiled=True``) or in a plain
numpy loop kept as the reference; :func:`train` is the LM loop on top of it.

Forward sensitivities, not back-propagation through time: LM needs the whole Jacobian
(``N x P``, ``P`` = 113 weights for the paper's 8 x 6 network), which forward mode gives in
one pass at ``O(N d P)`` operations, while reverse mode (torch autograd through the unrolled
recurrence) would need one backward pass per sample, or ``P`` vector-Jacobian products of a
graph with ``N`` Python-level steps.

Chunks. The record can be cut into consecutive chunks of ``chunk`` samples, each free run
started from the *measured* outputs before it (a multiple-shooting scheme whose initial
states are the data rather than extra unknowns). A short chunk bounds how far a network that
is unstable along the trajectory can take the sensitivities (they grow geometrically with
the local gain of the loop) and how far one bad step can drift; a long one weighs the slow,
long-horizon errors a free run accumulates. ``chunk=None`` is one free run over the block:
the pure output-error criterion, and the default: on a noisy synthetic two-mode record (the
test and ``benchmarks/bench_narx.py``) it reaches a better validation fit than chunks of 500
samples, started from series-parallel weights whose free run is stable. Chunks are the remedy
when the starting network's sensitivities overflow over the whole block (:func:`train`
then says so).
"""

from __future__ import annotations

import functools
import math
import threading
from dataclasses import dataclass

import numpy as np
import torch

from ._checks import as_signal, check_int, same_length
from ._lm import lm_step

__all__ = ["LMRun", "chunked_free_run", "n_parameters", "train"]


def n_parameters(neurons: int, delays: int) -> int:
    """``P = 2 d n + 2 n + 1``: the length of the flat parameter vector
    ``[W1.ravel(), b1, W2, b2]`` of :meth:`flexarm.narx.NARXModel.get_flat`."""
    return 2 * delays * neurons + 2 * neurons + 1


def _theta(theta, neurons, delays):
    theta = np.ascontiguousarray(np.asarray(theta, dtype=np.float64).reshape(-1))
    P = n_parameters(neurons, delays)
    if theta.shape != (P,):
        raise ValueError(
            f"theta must hold {P} values for {neurons} neurons and {delays} delays, "
            f"got {theta.size}"
        )
    if not np.all(np.isfinite(theta)):
        raise ValueError("theta must be finite")
    return theta


def chunked_free_run(theta, u, y, neurons: int, delays: int, *, start: int | None = None,
                     stop: int | None = None, chunk: int | None = None, jacobian: bool = True,
                     compiled: bool = True):
    """The free run of a NARX network over samples ``start .. stop-1``, restarted from the
    measured outputs every ``chunk`` samples, and its Jacobian w.r.t. the weights.

    Parameters
    ----------
    theta : array_like
        The flat parameters ``[W1.ravel(), b1, W2, b2]`` (:meth:`NARXModel.get_flat`) of the
        network ``y(t) = W2 . tanh(W1 phi(t) + b1) + b2`` acting on ``u`` and ``y`` as given
        (:func:`flexarm.narx.train_lm` passes the ``mapminmax``-normalised signals).
    u, y : array_like
        Input and measured output, 1-D, the same length ``N``, finite. ``u`` is read at every
        lag; ``y`` only where a chunk starts (its ``d`` samples before the chunk).
    neurons, delays : int
        ``n`` and ``d``.
    start, stop : int, optional
        The samples simulated: ``d <= start < stop <= N`` (default ``d`` and ``N``).
    chunk : int, optional
        Samples per chunk, >= 1 (default: one chunk, ``stop - start``). Chunk ``k`` covers
        ``start + k chunk ..``; the last one may be shorter.
    jacobian : bool
        Also propagate the forward sensitivities (default True).
    compiled : bool
        The numba loop (default) or the plain numpy loop (the reference).

    Returns
    -------
    y_hat : numpy.ndarray, shape (stop - start,)
        The simulated outputs.
    J : numpy.ndarray, shape (stop - start, P), or None
        ``d y_hat / d theta`` (None when ``jacobian`` is False).

    Raises
    ------
    ValueError
        For a bad ``theta``, records, ``start``, ``stop`` or ``chunk``.

    Examples
    --------
    A one-neuron network with ``d = 1`` (``P = 5``), simulated over the whole record:

    >>> theta = [0.5, 0.2, 0.1, 0.8, 0.0]
    >>> u = np.linspace(-1.0, 1.0, 6)
    >>> y_hat, J = chunked_free_run(theta, u, np.zeros(6), 1, 1)
    >>> y_hat.shape, J.shape
    ((5,), (5, 5))
    """
    n = check_int("neurons", neurons, low=1)
    d = check_int("delays", delays, low=1)
    theta = _theta(theta, n, d)
    u = as_signal("u", u)
    y = as_signal("y", y)
    same_length(u=u, y=y)
    N = len(y)
    start = d if start is None else check_int("start", start, low=d, high=max(N - 1, d))
    stop = N if stop is None else check_int("stop", stop, low=start + 1, high=N)
    if start >= stop:
        raise ValueError(f"start must be below stop = {stop} (and N = {N} > delays = {d}), "
                         f"got {start}")
    chunk = stop - start if chunk is None else check_int("chunk", chunk, low=1)
    if compiled:
        return _numba()(theta, u, y, n, d, start, stop, chunk, bool(jacobian))
    return _numpy_loop(theta, u, y, n, d, start, stop, chunk, bool(jacobian))


def _numpy_loop(theta, u, y, n, d, start, stop, chunk, want_jac):
    r = 2 * d
    P = n_parameters(n, d)
    W1 = theta[: n * r].reshape(n, r)
    b1, W2, b2 = theta[n * r : n * r + n], theta[n * r + n : n * r + 2 * n], theta[-1]
    m = stop - start
    y_hat = np.empty(m)
    J = np.empty((m, P)) if want_jac else None
    ylag = np.zeros(d)  # y(t-1) .. y(t-d)
    slag = np.zeros((d, P))  # their sensitivities
    for k in range(m):
        t = start + k
        if k % chunk == 0:  # a chunk starts from the measured outputs
            ylag = y[t - d : t][::-1].copy()
            slag = np.zeros((d, P))
        phi = np.r_[ylag, u[t - d : t][::-1]]
        h = np.tanh(W1 @ phi + b1)
        yt = float(W2 @ h) + b2
        y_hat[k] = yt
        ylag = np.r_[yt, ylag[:-1]]
        if want_jac:
            g = W2 * (1.0 - h * h)
            s = np.r_[np.outer(g, phi).ravel(), g, h, 1.0] + (g @ W1[:, :d]) @ slag
            J[k] = s
            slag = np.vstack([s, slag[:-1]])
    return y_hat, J


_COMPILE_LOCK = threading.Lock()


def _numba():
    """The compiled loop (numba is imported and it is compiled on first use, once)."""
    with _COMPILE_LOCK:
        return _compile()


@functools.cache
def _compile():
    import numba

    @numba.njit(cache=False, nogil=True)
    def loop(theta, u, y, n, d, start, stop, chunk, want_jac):
        r = 2 * d
        P = 2 * d * n + 2 * n + 1
        ib1, iw2 = n * r, n * r + n
        b2 = theta[P - 1]
        m = stop - start
        y_hat = np.empty(m)
        J = np.empty((m if want_jac else 0, P))
        ring_y = np.zeros(d)  # ring buffers of the fed-back outputs and their sensitivities
        ring_s = np.zeros((d, P))
        phi = np.empty(r)
        h = np.empty(n)
        g = np.empty(n)
        a = np.empty(d)
        pos = 0  # the slot of the next output; lag i (1-based) sits at (pos - i) mod d
        for k in range(m):
            t = start + k
            if k % chunk == 0:
                for i in range(d):
                    ring_y[(pos - 1 - i) % d] = y[t - 1 - i]
                if want_jac:
                    ring_s[:, :] = 0.0
            for i in range(d):
                phi[i] = ring_y[(pos - 1 - i) % d]
                phi[d + i] = u[t - 1 - i]
            acc = b2
            for j in range(n):
                z = theta[ib1 + j]
                for i in range(r):
                    z += theta[j * r + i] * phi[i]
                h[j] = math.tanh(z)
                acc += theta[iw2 + j] * h[j]
            y_hat[k] = acc
            if want_jac:
                row = J[k]
                for j in range(n):
                    g[j] = theta[iw2 + j] * (1.0 - h[j] * h[j])
                    for i in range(r):
                        row[j * r + i] = g[j] * phi[i]
                    row[ib1 + j] = g[j]
                    row[iw2 + j] = h[j]
                row[P - 1] = 1.0
                for i in range(d):
                    s = 0.0
                    for j in range(n):
                        s += g[j] * theta[j * r + i]
                    a[i] = s
                for i in range(d):
                    ai = a[i]
                    src = ring_s[(pos - 1 - i) % d]
                    for p in range(P):
                        row[p] += ai * src[p]
                ring_s[pos, :] = row
            ring_y[pos] = acc
            pos = (pos + 1) % d
        return y_hat, (J if want_jac else None)

    return loop


# --- Levenberg-Marquardt on the free-run error ------------------------------------------------


@dataclass(frozen=True)
class LMRun:
    """The outcome of :func:`train`: the kept weights and the per-epoch record.

    Attributes
    ----------
    theta : numpy.ndarray
        The weights of ``best_epoch``.
    epoch, perf, vperf, mu, gradient, val_fail : numpy.ndarray
        As :class:`flexarm.narx.LMHistory` (``perf`` and ``vperf``: the chunked free-run
        MSE on the training and the validation block, in the units of ``y`` divided by
        ``output_gain``).
    free_run_perf : numpy.ndarray
        The MSE of one free run over the whole training block (no chunks) after each epoch.
    stop : str
        Why training stopped.
    best_epoch : int
    best_perf, best_vperf : float
    """

    theta: np.ndarray
    epoch: np.ndarray
    perf: np.ndarray
    vperf: np.ndarray
    mu: np.ndarray
    gradient: np.ndarray
    val_fail: np.ndarray
    free_run_perf: np.ndarray
    stop: str
    best_epoch: int
    best_perf: float
    best_vperf: float


def train(theta0, u, y, neurons: int, delays: int, options, *, n_train: int,
          chunk: int | None = None, output_gain: float = 1.0, compiled: bool = True) -> LMRun:
    """Levenberg-Marquardt on the chunked free-run error, with ``trainlm``'s schedule.

    Parameters
    ----------
    theta0 : array_like
        Starting weights (flat, as :func:`chunked_free_run`).
    u, y : array_like
        The record, in the network's coordinates.
    neurons, delays : int
    options : flexarm.narx.LMOptions
        ``epochs``, ``goal``, ``min_grad``, ``max_fail``, ``mu``, ``mu_dec``, ``mu_inc`` and
        ``mu_max`` as for the series-parallel training (``val_fraction`` and ``threads`` are
        the caller's).
    n_train : int
        Target samples ``d .. d + n_train - 1`` form the training block, the rest (to ``N``)
        the validation block (empty when ``d + n_train = N``).
    chunk : int, optional
        Chunk length of the criterion on both blocks (:func:`chunked_free_run`); default one
        free run per block.
    output_gain : float
        The MSEs are divided by ``output_gain**2`` (the ``mapminmax`` gain of ``y``: errors
        in the record's own units).
    compiled : bool
        The numba loop (default) or the numpy reference.

    Returns
    -------
    LMRun

    Raises
    ------
    ValueError
        If the free-run Jacobian at ``theta0`` is not finite (a network so unstable along
        the record that its sensitivities overflow: use a shorter ``chunk``).

    Notes
    -----
    As in the series-parallel mode: ``JJ = J^T J / N``, ``JE = J^T e / N``, the step
    ``(JJ + mu I) dx = JE``; a step is taken when it lowers the training-block criterion
    *and* leaves a finite Jacobian, otherwise ``mu *= mu_inc`` and it is retried.
    """
    n = check_int("neurons", neurons, low=1)
    d = check_int("delays", delays, low=1)
    u = as_signal("u", u)
    y = as_signal("y", y)
    same_length(u=u, y=y)
    N = len(y)
    n_tr = check_int("n_train", n_train, low=1, high=N - d)
    tr = (d, d + n_tr)
    va = (d + n_tr, N)
    has_val = va[1] > va[0]
    g2 = float(output_gain) ** 2
    opts = options
    theta = _theta(theta0, n, d)

    def run(th, block, jac, length=chunk):
        return chunked_free_run(th, u, y, n, d, start=block[0], stop=block[1], chunk=length,
                                jacobian=jac, compiled=compiled)

    def mse(th, block, length=chunk):
        if block[1] <= block[0]:
            return math.nan
        y_hat, _ = run(th, block, False, length)
        e = y[block[0] : block[1]] - y_hat
        return float(e @ e) / (len(e) * g2)

    def state(th):
        y_hat, J = run(th, tr, True)
        e = y[tr[0] : tr[1]] - y_hat
        Jt = torch.from_numpy(J)  # torch's BLAS, in the caller's torch_threads (numpy's
        JJ = (Jt.T @ Jt).numpy() / (n_tr * g2)  # OpenBLAS stalls on a busy machine)
        JE = (Jt.T @ torch.from_numpy(e)).numpy() / (n_tr * g2)
        if not (np.all(np.isfinite(JJ)) and np.all(np.isfinite(JE))):
            return None
        perf = float(e @ e) / (n_tr * g2)
        fr = perf if chunk is None or chunk >= n_tr else mse(th, tr, None)
        return perf, mse(th, va), JJ, JE, 2.0 * float(np.linalg.norm(JE)), fr

    st = state(theta)
    if st is None:
        raise ValueError(
            f"the free-run Jacobian of the starting weights is not finite over chunks of "
            f"{chunk if chunk is not None else n_tr} samples: the network is unstable along "
            "the record; use a shorter chunk"
        )
    perf, vperf, JJ, JE, grad, fr = st
    mu = float(opts.mu)
    best = (theta.copy(), perf, vperf, 0)
    val_fail = 0
    names = ("epoch", "perf", "vperf", "mu", "gradient", "val_fail", "free_run_perf")
    hist = {k: [] for k in names}
    epoch = 0
    while True:
        for k, v in zip(names, (epoch, perf, vperf, mu, grad, val_fail, fr), strict=True):
            hist[k].append(v)
        if perf <= opts.goal:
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
        while mu <= opts.mu_max:
            dx = lm_step(JJ, JE, mu)
            if dx is not None:
                theta2 = theta + dx
                if mse(theta2, tr) < perf:
                    st2 = state(theta2)
                    if st2 is not None:
                        theta, st = theta2, st2
                        mu = max(mu * opts.mu_dec, 1e-20)
                        break
            mu *= opts.mu_inc
        epoch += 1
        perf, vperf, JJ, JE, grad, fr = st
        if has_val:
            if vperf < best[2]:
                best, val_fail = (theta.copy(), perf, vperf, epoch), 0
            elif vperf > best[2]:
                val_fail += 1
        elif perf < best[1]:
            best = (theta.copy(), perf, vperf, epoch)
    return LMRun(
        theta=best[0],
        epoch=np.asarray(hist["epoch"], dtype=int),
        perf=np.asarray(hist["perf"], dtype=float),
        vperf=np.asarray(hist["vperf"], dtype=float),
        mu=np.asarray(hist["mu"], dtype=float),
        gradient=np.asarray(hist["gradient"], dtype=float),
        val_fail=np.asarray(hist["val_fail"], dtype=int),
        free_run_perf=np.asarray(hist["free_run_perf"], dtype=float),
        stop=stop, best_epoch=int(best[3]), best_perf=float(best[1]),
        best_vperf=float(best[2]),
    )
