"""Levenberg-Marquardt training of the NARX network, with the semantics of MATLAB's ``trainlm``.

:func:`train_lm` trains a :class:`flexarm.narx.NARXModel` in place on the one-step error
(series-parallel, the paper's and MATLAB's) or on the free-run error (parallel, forward
sensitivities from :func:`flexarm.narx.chunked_free_run`). Both modes share one LM
loop (the mu schedule, the stopping rules and early stopping on a validation block) and
differ only in the residual and Jacobian they hand it. :mod:`flexarm.narx` re-exports
:class:`LMOptions` and :func:`train_lm` (``fa.narx.train_lm``).
"""

from __future__ import annotations

import dataclasses
import math
import time
from dataclasses import dataclass

import numpy as np
import torch

from .._checks import as_signal, check_bool, check_instance, check_int, check_memory, check_real
from .._progress import bar as progress_bar
from ..narx_kernel import regressors
from . import _parallel as narx_parallel
from ._lm import Point, levenberg_marquardt
from ._model import LMHistory, NARXModel, torch_threads
from ._torch import forward_n, jacobian_n, scaling

__all__ = ["LMOptions", "train_lm"]


@dataclass(frozen=True)
class LMOptions:
    """Training parameters of :func:`train_lm`; the defaults are MATLAB's ``trainlm``.

    Attributes
    ----------
    epochs : int
        Maximum number of epochs (LM iterations).
    goal : float
        Performance goal: stop once the training MSE is at most ``goal``.
    min_grad : float
        Stop once the gradient ``2 ||J^T e|| / N`` is at most ``min_grad``.
    max_fail : int
        Stop after this many successive epochs without a better validation MSE.
    mu : float
        Initial damping.
    mu_dec : float
        ``mu *= mu_dec`` after a successful step.
    mu_inc : float
        ``mu *= mu_inc`` after a failed step (retried within the epoch).
    mu_max : float
        Stop once ``mu >= mu_max``.
    val_fraction : float
        The validation block: this fraction of the rows, at the end; 0: none.
    threads : int or None
        torch threads while training: None keeps torch's (fastest); 1 makes a run
        bit-reproducible on any machine (:func:`grid_search` and :func:`trained_model` use 1).
    """

    epochs: int = 1000
    goal: float = 0.0
    min_grad: float = 1e-7
    max_fail: int = 6
    mu: float = 1e-3
    mu_dec: float = 0.1
    mu_inc: float = 10.0
    mu_max: float = 1e10
    val_fraction: float = 0.15
    threads: int | None = None

    def __post_init__(self):
        self.validated()

    @classmethod
    def resolve(cls, options: LMOptions | None = None, **overrides) -> LMOptions:
        """``options`` (default ``LMOptions()``) with ``overrides`` replacing single fields,
        checked (ValueError for an unknown field, a bad value, or ``options`` of another
        type)."""
        opts = options if options is not None else cls()
        check_instance("options", opts, LMOptions, "an LMOptions")
        names = {f.name for f in dataclasses.fields(LMOptions)}
        unknown = sorted(set(overrides) - names)
        if unknown:
            raise ValueError(f"unknown LM option(s) {unknown}; valid: {sorted(names)}")
        return dataclasses.replace(opts, **overrides).validated()

    def validated(self) -> LMOptions:
        """Return self after checking every field (ValueError naming the field)."""
        check_int("epochs", self.epochs, low=0)
        check_real("goal", self.goal, low=0.0)
        check_real("min_grad", self.min_grad, low=0.0)
        check_int("max_fail", self.max_fail, low=1)
        check_real("mu", self.mu, low=0.0, low_open=True)
        check_real("mu_dec", self.mu_dec, low=0.0, high=1.0, low_open=True, high_open=True)
        check_real("mu_inc", self.mu_inc, low=1.0, low_open=True)
        check_real("mu_max", self.mu_max, low=0.0, low_open=True)
        check_real("val_fraction", self.val_fraction, low=0.0, high=1.0, high_open=True)
        if self.threads is not None:
            check_int("threads", self.threads, low=1)
        return self


def train_lm(model: NARXModel, u, y, options: LMOptions | None = None, *,
             mode: str = "series-parallel", chunk: int | None = None, init: str = "weights",
             progress: bool = False, **overrides) -> LMHistory:
    """Train ``model`` in place by Levenberg-Marquardt, with the semantics of ``trainlm``.

    Parameters
    ----------
    model : NARXModel
        The network; its current weights are the starting point (seeded Nguyen-Widrow after
        construction). A network not yet configured gets its ``mapminmax`` settings from
        ``u`` and ``y`` first (:meth:`NARXModel.configure`); a configured one keeps them, so
        training can be resumed.
    u, y : array_like
        The training record (e.g. the first half of the paper's record). Its regressor rows
        (:func:`regressors`) split into a training block and, when ``val_fraction > 0``, a
        contiguous validation block at the end.
    options : LMOptions, optional
        Training parameters (default :class:`LMOptions`: MATLAB's). ``**overrides`` replace
        single fields, e.g. ``train_lm(m, u, y, epochs=200)``.
    mode : {"series-parallel", "parallel"}
        The error minimised: the one-step error of the measured past outputs (default, the
        paper's and MATLAB's), or the free-run (simulation, output) error of the network's
        own past outputs (forward sensitivities, :func:`flexarm.narx.chunked_free_run`).
    chunk : int, optional
        Parallel mode: cut each block into free runs of ``chunk`` samples, each started from
        the measured outputs before it (default: one free run per block).
    init : {"weights", "series-parallel"}
        Parallel mode: start from the model's current weights (default: train it
        series-parallel first yourself), or run the series-parallel training with the same
        options first and start from its result (its history is not kept).
    progress : bool
        Show a tqdm text bar over the epochs, up to ``epochs`` (one that stops earlier, on
        its stopping rules, ends short of 100 %). Off by default: a training is often one of
        many (:func:`grid_search` shows one bar over its runs); :func:`trained_model`, one
        long training, turns it on.

    Returns
    -------
    LMHistory
        Also stored as ``model.history``. The model is left with the weights of the epoch
        with the best validation MSE (the training MSE without validation), as MATLAB does.

    Raises
    ------
    ValueError
        For bad records (as :func:`regressors`), options, or a validation block that leaves
        no training rows.

    Notes
    -----
    Each epoch, with the residual ``e = y - y_hat`` and the Jacobian ``J = d y_hat / d theta``
    of the training block (``N`` rows): ``JJ = J^T J / N``, ``JE = J^T e / N`` (MATLAB's
    normalised ``mse``), the gradient ``2 ||JE||``, and the step
    ``(JJ + mu I) dx = JE`` by Cholesky. A step that lowers the training MSE is taken and
    ``mu *= mu_dec`` (not below 1e-20); otherwise ``mu *= mu_inc`` and the step is retried in
    the same epoch until one succeeds or ``mu > mu_max``. Training stops at ``goal``,
    ``epochs``, ``min_grad``, ``mu >= mu_max`` or after ``max_fail`` successive epochs in which
    the validation MSE did not improve on its best (MATLAB's count: it is reset only by a
    new best). The Jacobian is analytic (:meth:`NARXModel.jacobian`). Both modes run one
    Levenberg-Marquardt loop; only the residual and its Jacobian differ.

    MATLAB's ``narxnet`` divides the rows at random by default; a contiguous block at the end
    (``divideblock``) is what a time series calls for, and is used here.

    ``mode="parallel"`` keeps all of this (the same blocks, normalisation, mu schedule and
    stopping rules) with ``e`` the error of the free run and ``J`` its Jacobian, propagated
    through the recurrence by forward sensitivities (:func:`flexarm.narx.chunked_free_run`); a step
    is also rejected when it leaves a non-finite Jacobian. It raises ValueError when the
    Jacobian of the starting weights overflows (use a shorter ``chunk``). The series-parallel
    results are unchanged by the mode's existence, bit for bit.

    Examples
    --------
    A one-neuron network learns a gain and a delay, ``y(t) = 0.5 u(t-1)``:

    >>> u = np.sin(np.linspace(0.0, 20.0, 400))
    >>> y = np.r_[0.0, 0.5 * u[:-1]]
    >>> m = NARXModel(2, 1, seed=0)
    >>> h = train_lm(m, u, y, epochs=20)
    >>> h.mode, h.stop, h.n_train, h.n_val
    ('series-parallel', 'maximum epoch reached', 339, 60)
    >>> bool(h.perf[-1] < 1e-3 * h.perf[0])
    True
    >>> h = train_lm(m, u, y, epochs=5, mode="parallel")  # then on the free-run error
    >>> bool(h.free_run_perf[-1] < h.free_run_perf[0])
    True
    """
    check_instance("model", model, NARXModel)
    opts = LMOptions.resolve(options, **overrides)
    progress = check_bool("progress", progress)
    if mode not in ("series-parallel", "parallel"):
        raise ValueError(f"mode must be 'series-parallel' or 'parallel', got {mode!r}")
    if mode == "parallel":
        return _train_parallel(model, u, y, opts, chunk, init, progress)
    if chunk is not None or init != "weights":
        raise ValueError(f"chunk and init apply to mode='parallel' only, got chunk={chunk!r}, "
                         f"init={init!r} with mode={mode!r}")
    X, T = regressors(u, y, model.delays)
    n_tr, n_val = _blocks(model, len(T), opts, "LM training")
    t0 = time.perf_counter()
    if not bool(model.configured):
        model.configure(u, y)
    gx, cx, gy, cy = scaling(model.y_range, model.u_range, model.delays)
    with (torch_threads(opts.threads), torch.no_grad(),
          progress_bar(progress, opts.epochs, "LM training") as bar):
        Xn = torch.from_numpy(X * gx + cx)
        Tn = torch.from_numpy(T * gy + cy)
        Xtr, Ttr = Xn[:n_tr].contiguous(), Tn[:n_tr].contiguous()
        Xva, Tva = Xn[n_tr:].contiguous(), Tn[n_tr:].contiguous()
        XtrT = Xtr.T.contiguous()
        n = model.neurons
        g2 = gy * gy  # errors in raw units: e = e_n / gy

        def weights(theta):  # torch's own copy (its allocation, as the network's weights)
            return torch.from_numpy(theta).clone()

        def perf_of(theta, Xs, Ts):
            if len(Ts) == 0:
                return math.nan
            e = Ts - forward_n(weights(theta), Xs, n)
            return float(torch.dot(e, e)) / (len(Ts) * g2)

        def point(theta):
            JT, yn = jacobian_n(weights(theta), Xtr, n, XtrT)
            e = Ttr - yn
            JJ = (JT @ JT.T).numpy() / (n_tr * g2)
            JE = (JT @ e).numpy() / (n_tr * g2)
            return Point(float(torch.dot(e, e)) / (n_tr * g2), perf_of(theta, Xva, Tva), JJ, JE)

        theta = model.get_flat().numpy()
        run = levenberg_marquardt(theta, point(theta), point, lambda th: perf_of(th, Xtr, Ttr),
                                  opts, has_val=n_val > 0, on_epoch=bar.update)
    return _finish(model, run, n_tr, n_val, t0)


def _blocks(model, rows, opts, what):
    """(n_train, n_val): the rows of the training block and of the validation block after
    it; the Jacobian (rows x P) and LM's P x P systems checked against the memory limit."""
    P = model.n_parameters
    check_memory("neurons", model.neurons, 8.0 * (2 * rows * P + 3 * P * P),
                 f"{what} with delays={model.delays} on {rows} rows")
    n_val = int(round(opts.val_fraction * rows))
    n_tr = rows - n_val
    if n_tr < 1:
        raise ValueError(
            f"val_fraction = {opts.val_fraction!r} leaves no training rows out of {rows}"
        )
    return n_tr, n_val


def _finish(model, run, n_tr, n_val, t0, **fields):
    """Keep the best weights, build the LMHistory and store it as ``model.history``."""
    model.set_flat(run.theta)
    h = run.history
    history = LMHistory(
        epoch=h["epoch"], perf=h["perf"], vperf=h["vperf"], mu=h["mu"],
        gradient=h["gradient"], val_fail=h["val_fail"], stop=run.stop,
        best_epoch=run.best_epoch, best_perf=run.best_perf, best_vperf=run.best_vperf,
        n_train=n_tr, n_val=n_val, seconds=time.perf_counter() - t0, **fields,
    )
    model.history = history
    return history


def _train_parallel(model, u, y, opts, chunk, init, progress):
    """``train_lm(..., mode="parallel")``: LM on the chunked free-run error.

    Target samples ``d .. d + n_tr - 1`` (of the normalised record) form the training block,
    the rest the validation block; each criterion is the MSE of :func:`chunked_free_run` over
    its block, and a step is also refused when it leaves a non-finite Jacobian.
    """
    if init not in ("weights", "series-parallel"):
        raise ValueError(f"init must be 'weights' or 'series-parallel', got {init!r}")
    if chunk is not None:
        chunk = check_int("chunk", chunk, low=1)
    u = as_signal("u", u)
    y = as_signal("y", y)
    _, T = regressors(u, y, model.delays)
    n_tr, n_val = _blocks(model, len(T), opts, "parallel LM training")
    t0 = time.perf_counter()
    if init == "series-parallel":
        train_lm(model, u, y, opts, progress=progress)
    if not bool(model.configured):
        model.configure(u, y)
    gx, cx, gy, cy = scaling(model.y_range, model.u_range, model.delays)
    n, d = model.neurons, model.delays
    un, yn = u * gx[d] + cx[d], y * gy + cy
    N = len(yn)
    tr, va = (d, d + n_tr), (d + n_tr, N)
    g2 = float(gy) ** 2

    def run(th, block, jac, length=chunk):
        return narx_parallel.chunked_free_run(th, un, yn, n, d, start=block[0], stop=block[1],
                                              chunk=length, jacobian=jac)

    def mse(th, block, length=chunk):
        if block[1] <= block[0]:
            return math.nan
        y_hat, _ = run(th, block, False, length)
        e = yn[block[0] : block[1]] - y_hat
        return float(e @ e) / (len(e) * g2)

    def point(th):
        y_hat, J = run(th, tr, True)
        e = yn[tr[0] : tr[1]] - y_hat
        Jt = torch.from_numpy(J)  # torch's BLAS, in the caller's torch_threads (numpy's
        JJ = (Jt.T @ Jt).numpy() / (n_tr * g2)  # OpenBLAS stalls on a busy machine)
        JE = (Jt.T @ torch.from_numpy(e)).numpy() / (n_tr * g2)
        if not (np.all(np.isfinite(JJ)) and np.all(np.isfinite(JE))):
            return None
        perf = float(e @ e) / (n_tr * g2)
        fr = perf if chunk is None or chunk >= n_tr else mse(th, tr, None)
        return Point(perf, mse(th, va), JJ, JE, {"free_run_perf": fr})

    theta = model.get_flat().numpy().copy()
    with torch_threads(opts.threads), progress_bar(progress, opts.epochs, "LM training (parallel)") as bar:
        first = point(theta)
        if first is None:
            raise ValueError(
                f"the free-run Jacobian of the starting weights is not finite over chunks of "
                f"{chunk if chunk is not None else n_tr} samples: the network is unstable "
                "along the record; use a shorter chunk"
            )
        result = levenberg_marquardt(theta, first, point, lambda th: mse(th, tr), opts,
                                     has_val=va[1] > va[0], on_epoch=bar.update)
    return _finish(model, result, n_tr, n_val, t0, mode="parallel",
                   free_run_perf=result.history["free_run_perf"], chunk=chunk)
