"""NARX neural network of Section 3.2: one tanh hidden layer, Levenberg-Marquardt as trainlm.

The network is MATLAB's ``narxnet(1:d, 1:d, n)``: the regressors at time ``t`` are

    x(t) = [y(t-1) .. y(t-d), u(t-1) .. u(t-d)]

(the paper's list, "y(t-1) .. y(t-na), u(t), u(t-1) .. u(t-nb-1)", is garbled: ``narxnet``
has no ``u(t)`` term and uses the same delays ``1:d`` on input and output). One hidden layer of
``n`` tanh neurons and a linear output neuron give

    y_hat(t) = W2 . tanh(W1 x_n(t) + b1) + b2,

where ``x_n`` and ``y`` pass through MATLAB's default ``mapminmax`` (each signal mapped from
its range in the training data to [-1, 1]); the weights live in those normalised
coordinates, as MATLAB's do, and :meth:`NARXModel.numpy_weights` folds the scaling back in.

Two ways to run a trained network (the paper's Figs. 9 and 10):

* :meth:`NARXModel.predict`, **one-step-ahead** (series-parallel, open loop): the regressors
  hold the *measured* past outputs. This is what LM minimises and what Table 1 reports.
* :meth:`NARXModel.simulate`, **free run** (parallel, closed loop): the network's *own* past
  outputs are fed back through the delay line. This is the paper's "MSE for entire data".

The training (:mod:`flexarm.narx._training`), Table 1's grid search and the cached network
(:mod:`flexarm.narx._grid`) build on this module; the record of a training, :class:`LMHistory`,
lives here, with the network's file format. The inference-time arithmetic (free run, PID loop,
Jacobian w.r.t. the regressors) is torch-free, in :mod:`flexarm.narx_kernel`.
"""

from __future__ import annotations

import contextlib
import dataclasses
import hashlib
import json
import pickle
import threading
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import torch

from .. import narx_kernel
from .._checks import as_signal, check_finite_positive, check_int, check_memory, same_length
from ..errors import DivergenceError
from ..files import atomic_path
from ..narx_kernel import regressors
from ._torch import jacobian_n, scaling, unpack

__all__ = [
    "CODE_VERSION",
    "PAPER_BEST",
    "PAPER_TABLE1",
    "TRAINED_SEED",
    "DivergenceError",
    "LMHistory",
    "NARXModel",
    "deterministic_torch",
    "regressors",
    "torch_threads",
    "weights_sha256",
]

#: The version of the network's definition written in every saved file's header
#: (:meth:`NARXModel.save`). The disk cache of :func:`trained_model` needs no bump: it is keyed
#: by the source of the modules the training runs through (:mod:`flexarm.cache`).
CODE_VERSION = "narx-2"

#: The paper's Table 1: training MSE by number of neurons (rows) and delay (columns).
PAPER_TABLE1 = {
    2: {2: 2.0486e-8, 4: 1.0249e-9, 6: 9.867e-9, 8: 8.554e-11, 10: 4.14e-9},
    4: {2: 1.15e-8, 4: 2.189e-7, 6: 3.215e-7, 8: 1.132e-9, 10: 1.22e-5},
    6: {2: 2.023e-11, 4: 1.17e-9, 6: 8.296e-6, 8: 5.426e-9, 10: 6.76e-8},
    8: {2: 2.058e-11, 4: 1.37e-7, 6: 8.770e-12, 8: 6.24e-9, 10: 1.036e-5},
    10: {2: 2.055e-11, 4: 4.75e-6, 6: 2.667e-11, 8: 9.33e-7, 10: 2.23e-6},
}

#: The paper's chosen network (Section 3.2.1): training MSE and free-run MSE on the whole record.
PAPER_BEST = {"neurons": 8, "delays": 6, "train_mse": 8.770e-12, "free_run_mse": 3.4e-5}

#: Seed of the 8 x 6 network that :func:`trained_model` returns by default: the best of the
#: restarts of notebook 03's grid search for that configuration (see its Table 1 cell).
TRAINED_SEED = 0

_F64 = torch.float64


# --- data ----------------------------------------------------------------------------------


def _minmax(x):
    """mapminmax settings (min, max) of a signal; a constant signal gets a unit span."""
    lo, hi = float(np.min(x)), float(np.max(x))
    if hi == lo:
        lo, hi = lo - 1.0, lo + 1.0
    return lo, hi


_THREADS_LOCK = threading.Lock()
_THREADS = {"depth": 0, "saved": 0}  # blocks inside torch_threads, torch's count before them


@contextlib.contextmanager
def torch_threads(n: int | None):
    """Run the block with ``n`` torch threads (``None``: leave torch alone).

    torch's thread count is process-wide: blocks running at once in several threads (a
    threaded joblib or dask worker) share it, and the count before the first of them is
    restored when the last one ends.

    Examples
    --------
    >>> before = torch.get_num_threads()
    >>> with torch_threads(1):
    ...     torch.get_num_threads()
    1
    >>> torch.get_num_threads() == before
    True
    """
    if n is None:
        yield
        return
    n = check_int("n", n, low=1)
    with _THREADS_LOCK:
        if _THREADS["depth"] == 0:
            _THREADS["saved"] = torch.get_num_threads()
        _THREADS["depth"] += 1
        torch.set_num_threads(n)
    try:
        yield
    finally:
        with _THREADS_LOCK:
            _THREADS["depth"] -= 1
            if _THREADS["depth"] == 0:
                torch.set_num_threads(_THREADS["saved"])


_DETERMINISTIC = {"depth": 0, "saved": (False, False)}  # blocks inside, the caller's flags


@contextlib.contextmanager
def deterministic_torch(threads: int | None = 1):
    """Run the block with torch's deterministic algorithms and ``threads`` torch threads
    (:func:`torch_threads`); the caller's settings are restored afterwards, also on an error.

    Both settings are process-wide; as :func:`torch_threads`, blocks running at once in
    several threads share them, and the flags before the first block (deterministic, warn
    only) are restored when the last one ends. :func:`trained_model` trains inside one, so a
    committed network does not depend on the caller's torch settings.

    Examples
    --------
    >>> before = torch.are_deterministic_algorithms_enabled(), torch.get_num_threads()
    >>> with deterministic_torch(1):
    ...     torch.are_deterministic_algorithms_enabled(), torch.get_num_threads()
    (True, 1)
    >>> (torch.are_deterministic_algorithms_enabled(), torch.get_num_threads()) == before
    True
    """
    if threads is not None:
        threads = check_int("threads", threads, low=1)
    with torch_threads(threads):
        with _THREADS_LOCK:
            if _DETERMINISTIC["depth"] == 0:
                _DETERMINISTIC["saved"] = (torch.are_deterministic_algorithms_enabled(),
                                           torch.is_deterministic_algorithms_warn_only_enabled())
            _DETERMINISTIC["depth"] += 1
            torch.use_deterministic_algorithms(True)
        try:
            yield
        finally:
            with _THREADS_LOCK:
                _DETERMINISTIC["depth"] -= 1
                if _DETERMINISTIC["depth"] == 0:
                    mode, warn_only = _DETERMINISTIC["saved"]
                    torch.use_deterministic_algorithms(mode, warn_only=warn_only)


# --- the network ---------------------------------------------------------------------------


def weights_sha256(state_dict) -> str:
    """The sha256 of a network's state dict: every tensor's name, dtype, shape and bytes.

    Parameters
    ----------
    state_dict : dict of str to torch.Tensor

    Returns
    -------
    str
        64 hex digits; any change of a weight (one flipped bit) or of a shape changes it.

    Raises
    ------
    ValueError
        Unless ``state_dict`` is a mapping of str to torch.Tensor (``model.state_dict()``).
    """
    if not isinstance(state_dict, Mapping):
        raise ValueError(
            f"state_dict must be a dict of str to torch.Tensor (model.state_dict()), got "
            f"{type(state_dict).__name__}"
        )
    for name, v in state_dict.items():
        if not isinstance(name, str) or not isinstance(v, torch.Tensor):
            raise ValueError(f"state_dict must map str to torch.Tensor, got {name!r}: {type(v).__name__}")
    h = hashlib.sha256()
    for name in sorted(state_dict):
        v = state_dict[name].detach().cpu().contiguous()
        h.update(json.dumps([name, str(v.dtype), list(v.shape)]).encode())
        h.update(v.numpy().tobytes() if v.dtype != torch.bool else v.to(torch.uint8).numpy().tobytes())
    return h.hexdigest()


class NARXModel(torch.nn.Module):
    """A NARX network: ``2 d`` tapped-delay inputs, ``n`` tanh neurons, one linear output.

    Parameters
    ----------
    neurons : int
        ``n``, hidden tanh neurons, >= 1.
    delays : int
        ``d``, delays on each of ``y`` and ``u`` (MATLAB's ``narxnet(1:d, 1:d, n)``), >= 1.
    seed : int
        Seed of the Nguyen-Widrow initialisation (:meth:`initialize`), >= 0.
    dt : float, optional
        Sampling period (s) of the record the network models (the paper's: 4e-5); stored
        with :meth:`save`. The closed loops and :func:`flexarm.pid.linearize_narx` check a
        controller's ``dt`` against it. ``None``: unknown (nothing is checked).

    Attributes
    ----------
    W1, b1, W2, b2 : torch.nn.Parameter
        Hidden weights (n, 2d) and biases (n,), output weights (n,) and bias (), float64,
        in the normalised coordinates of ``y_range`` and ``u_range``.
    y_range, u_range : torch.Tensor
        The ``mapminmax`` settings ``[min, max]`` of ``y`` and ``u`` (buffers; set by
        :meth:`configure`, which :func:`train_lm` calls on a network not configured yet, as
        MATLAB's ``train`` does; default ``[-1, 1]``, the identity).
    configured : torch.Tensor
        A boolean buffer: whether :meth:`configure` has set the ranges.
    history : LMHistory or None
        The training record, when the network was trained (not part of the state dict).

    Notes
    -----
    The parameter vector used by the Jacobian and by LM is ``[W1.ravel(), b1, W2, b2]``,
    ``P = 2 d n + 2 n + 1`` values.
    """

    def __init__(self, neurons: int, delays: int, seed: int = 0, *, dt: float | None = None):
        super().__init__()
        self.neurons = check_int("neurons", neurons, low=1)
        self.delays = check_int("delays", delays, low=1)
        self.seed = check_int("seed", seed, low=0)
        self.dt = None if dt is None else check_finite_positive("dt", dt)
        n, r = self.neurons, 2 * self.delays
        # the weights, and what training builds from them: the Jacobian of a record is
        # N x P, checked by train_lm against the record
        check_memory("neurons", self.neurons, 8.0 * 4 * n * (r + 2), f"the weights with delays={self.delays}")
        self.W1 = torch.nn.Parameter(torch.zeros(n, r, dtype=_F64))
        self.b1 = torch.nn.Parameter(torch.zeros(n, dtype=_F64))
        self.W2 = torch.nn.Parameter(torch.zeros(n, dtype=_F64))
        self.b2 = torch.nn.Parameter(torch.zeros((), dtype=_F64))
        self.register_buffer("y_range", torch.tensor([-1.0, 1.0], dtype=_F64))
        self.register_buffer("u_range", torch.tensor([-1.0, 1.0], dtype=_F64))
        self.register_buffer("configured", torch.tensor(False))
        self.history: LMHistory | None = None
        self.initialize(self.seed)

    # -- structure --------------------------------------------------------------------------

    @property
    def n_parameters(self) -> int:
        """``P = 2 d n + 2 n + 1``, the number of weights and biases."""
        return 2 * self.delays * self.neurons + 2 * self.neurons + 1

    def initialize(self, seed: int) -> None:
        """Nguyen-Widrow initialisation, as MATLAB's ``initnw`` does it for a tansig layer.

        Hidden rows get random directions (uniform in [-1, 1], normalised) of magnitude
        ``0.7 n^(1/r)`` (``r = 2 d`` inputs), biases spread evenly over ``[-mag, mag]``, both
        scaled by 2 for tanh's active input range [-2, 2]; the linear output layer gets
        ``rands`` (uniform in [-1, 1]), as ``initnw`` falls back to for ``purelin``. Inputs are
        taken in [-1, 1], which ``mapminmax`` guarantees. Deterministic for a given seed.
        """
        seed = check_int("seed", seed, low=0)
        rng = np.random.default_rng(seed)
        n, r = self.neurons, 2 * self.delays
        mag = 0.7 * n ** (1.0 / r)
        w = rng.uniform(-1.0, 1.0, (n, r))
        w /= np.linalg.norm(w, axis=1, keepdims=True)
        w *= mag
        b = mag * np.linspace(-1.0, 1.0, n) * np.sign(w[:, 0]) if n > 1 else np.zeros(1)
        w2 = rng.uniform(-1.0, 1.0, n)
        b2 = rng.uniform(-1.0, 1.0)
        with torch.no_grad():
            self.W1.copy_(torch.from_numpy(2.0 * w))
            self.b1.copy_(torch.from_numpy(2.0 * b))
            self.W2.copy_(torch.from_numpy(w2))
            self.b2.fill_(b2)
        self.seed = seed

    def configure(self, u, y) -> None:
        """Set the ``mapminmax`` settings from a record (MATLAB's ``configure``): each of
        ``u`` and ``y`` is mapped from its [min, max] to [-1, 1]."""
        u = as_signal("u", u)
        y = as_signal("y", y)
        with torch.no_grad():
            self.u_range.copy_(torch.tensor(_minmax(u), dtype=_F64))
            self.y_range.copy_(torch.tensor(_minmax(y), dtype=_F64))
            self.configured.fill_(True)

    def set_ranges(self, u_range, y_range) -> None:
        """Set the ``mapminmax`` settings directly, as ``(min, max)`` of ``u`` and of ``y``
        (what :meth:`configure` takes from a record; read back as ``u_range``, ``y_range``).

        Raises
        ------
        ValueError
            Unless each range is two finite floats with ``min < max``.
        """
        ranges = {}
        for name, r in (("u_range", u_range), ("y_range", y_range)):
            try:
                lo, hi = (float(v) for v in np.asarray(r, dtype=np.float64).reshape(-1))
            except (TypeError, ValueError):
                raise ValueError(f"{name} must be two floats (min, max), got {r!r}") from None
            if not (np.isfinite(lo) and np.isfinite(hi) and lo < hi):
                raise ValueError(f"{name} must be two finite floats with min < max, got {r!r}")
            ranges[name] = (lo, hi)
        with torch.no_grad():
            self.u_range.copy_(torch.tensor(ranges["u_range"], dtype=_F64))
            self.y_range.copy_(torch.tensor(ranges["y_range"], dtype=_F64))
            self.configured.fill_(True)

    def rescaled(self, u_scale: float, y_scale: float) -> NARXModel:
        """A copy of the network that takes ``u_scale`` times its input and returns
        ``y_scale`` times its output, with the same weights.

        A network trained on a record normalised for trainlm's stopping rules (``u / u_scale``,
        ``y / y_scale``, as the paper's record is) becomes one in the record's own units: its
        ``mapminmax`` ranges are multiplied by the scales, so the normalised coordinates in
        which the weights live are unchanged. The weights, the seed and ``dt`` are kept, the
        training history (in the normalised units) is not.

        Parameters
        ----------
        u_scale, y_scale : float
            Finite and > 0.

        Returns
        -------
        NARXModel

        Raises
        ------
        ValueError
            Naming the scale that is not finite and positive.

        Examples
        --------
        >>> m = NARXModel(3, 2, seed=0)
        >>> u = np.linspace(-1.0, 1.0, 50)
        >>> m.configure(u, np.sin(3.0 * u))
        >>> r = m.rescaled(0.3, 2e-3)
        >>> bool(np.allclose(r.simulate(0.3 * u), 2e-3 * m.simulate(u), rtol=1e-12, atol=1e-17))
        True
        """
        u_scale = check_finite_positive("u_scale", u_scale)
        y_scale = check_finite_positive("y_scale", y_scale)
        twin = NARXModel(self.neurons, self.delays, self.seed, dt=self.dt)
        twin.load_state_dict(self.state_dict())
        with torch.no_grad():
            twin.u_range.mul_(u_scale)
            twin.y_range.mul_(y_scale)
        return twin

    def _scaling(self):
        """(gx, cx, gy, cy): x_n = gx * x + cx for the regressors, y_n = gy * y + cy."""
        return scaling(self.y_range, self.u_range, self.delays)

    def get_flat(self) -> torch.Tensor:
        """The parameter vector ``[W1.ravel(), b1, W2, b2]`` (a copy)."""
        return torch.cat([p.detach().reshape(-1) for p in (self.W1, self.b1, self.W2, self.b2)])

    def set_flat(self, theta) -> None:
        """Load the parameter vector of :meth:`get_flat`."""
        theta = torch.as_tensor(theta, dtype=_F64).reshape(-1)
        if theta.numel() != self.n_parameters:
            raise ValueError(
                f"theta must hold {self.n_parameters} values for {self.neurons} neurons and "
                f"{self.delays} delays, got {theta.numel()}"
            )
        W1, b1, W2, b2 = unpack(theta, self.neurons, 2 * self.delays)
        with torch.no_grad():
            self.W1.copy_(W1)
            self.b1.copy_(b1)
            self.W2.copy_(W2)
            self.b2.copy_(b2)

    # -- evaluation -------------------------------------------------------------------------

    def forward(self, X: torch.Tensor) -> torch.Tensor:
        """Network output for regressor rows ``X`` (shape (N, 2d), raw units) -> (N,)."""
        gx, cx, gy, cy = self._scaling()
        Xn = X * torch.from_numpy(gx) + torch.from_numpy(cx)
        h = torch.tanh(Xn @ self.W1.T + self.b1)
        return (h @ self.W2 + self.b2 - cy) / gy

    def jacobian(self, X) -> np.ndarray:
        """Analytic Jacobian ``d y_hat / d theta`` (shape (N, P)) at regressor rows ``X``.

        With ``z = W1 x_n + b1``, ``h = tanh z`` and ``g = (1 - h^2) W2``: the columns are
        ``g_j x_n,k`` (W1), ``g_j`` (b1), ``h_j`` (W2) and 1 (b2), all divided by the output
        gain of ``mapminmax``. No loop over samples.
        """
        gx, cx, gy, _ = self._scaling()
        Xn = torch.as_tensor(np.asarray(X, dtype=np.float64)) * torch.from_numpy(gx)
        Xn = Xn + torch.from_numpy(cx)
        JT, _ = jacobian_n(self.get_flat(), Xn, self.neurons)
        return (JT.T / gy).numpy()

    def numpy_weights(self) -> dict:
        """Weights in raw units, for a sample-by-sample loop in pure numpy.

        Returns
        -------
        dict
            ``W1`` (n, 2d), ``b1`` (n,), ``W2`` (n,), ``b2`` (float) such that
            ``y(t) = W2 @ tanh(W1 @ x(t) + b1) + b2`` with
            ``x(t) = [y(t-1) .. y(t-d), u(t-1) .. u(t-d)]`` in the record's own units (the
            ``mapminmax`` scaling folded into the weights).
        """
        gx, cx, gy, cy = self._scaling()
        W1 = self.W1.detach().numpy()
        b1 = self.b1.detach().numpy()
        return {
            "W1": W1 * gx[None, :],
            "b1": b1 + W1 @ cx,
            "W2": self.W2.detach().numpy() / gy,
            "b2": float((self.b2.item() - cy) / gy),
        }

    def permute_neurons(self, order) -> NARXModel:
        """A copy of the network with its hidden neurons in the order ``order``.

        Neuron ``k`` of the copy is neuron ``order[k]`` of this network (its row of ``W1``,
        its ``b1`` and ``W2`` entries); ``b2``, the ``mapminmax`` settings and the seed are
        kept, the training history is not. In exact arithmetic the copy is the same
        function; in floating point its sums over the neurons round differently (the
        kernel sums in the neurons' order), which shows how far a result depends on rounding.

        Parameters
        ----------
        order : sequence of int
            A permutation of ``0 .. neurons - 1``.

        Returns
        -------
        NARXModel

        Raises
        ------
        ValueError
            If ``order`` is not a permutation of ``range(neurons)``.

        Examples
        --------
        >>> m = NARXModel(3, 2, seed=0)
        >>> r = m.permute_neurons([2, 1, 0])
        >>> u = np.linspace(-1.0, 1.0, 50)
        >>> y = np.sin(3.0 * u)
        >>> bool(np.allclose(r.predict(u, y), m.predict(u, y), rtol=1e-12, atol=1e-15))
        True
        """
        idx = np.asarray(order)
        n = self.neurons
        if (idx.shape != (n,) or not np.issubdtype(idx.dtype, np.integer)
                or not np.array_equal(np.sort(idx), np.arange(n))):
            raise ValueError(f"order must be a permutation of range({n}), got {order!r}")
        twin = NARXModel(n, self.delays, self.seed, dt=self.dt)
        twin.load_state_dict(self.state_dict())
        idx = torch.from_numpy(idx.astype(np.int64))
        with torch.no_grad():
            for p in (twin.W1, twin.b1, twin.W2):
                p.copy_(p[idx])
        return twin

    def predict(self, u, y) -> np.ndarray:
        """One-step-ahead (series-parallel) prediction from the measured past outputs.

        Samples before the record are taken as zero (the arm at rest before ``t = 0``, as in
        the paper's record), so the result is the same length as ``u`` and ``y``.

        Raises
        ------
        ValueError
            For bad records (as :func:`regressors`).
        """
        u = as_signal("u", u)
        y = as_signal("y", y)
        same_length(u=u, y=y)
        d = self.delays
        z = np.zeros(d)
        X, _ = regressors(np.r_[z, u], np.r_[z, y], d)
        with torch.no_grad():
            return self(torch.from_numpy(X)).numpy().copy()

    def simulate(self, u, y0=None, *, bound: float | None = None) -> np.ndarray:
        """Free run (parallel, closed loop, Fig. 10): the network's own outputs fed back.

        Parameters
        ----------
        u : array_like
            Input record, 1-D, finite.
        y0 : array_like, optional
            The first ``d`` output samples (initial conditions), default zeros; inputs
            before the record are taken as zero.
        bound : float, optional
            The free run counts as diverged once ``|y| > bound``; default 10 times the
            largest ``|y|`` of the training range (10 for a record normalised to [-1, 1]).
            A tanh network's output is bounded by ``sum |W2| + |b2|``, so it can never
            overflow: it can only wander off, which is what the bound catches.

        Returns
        -------
        numpy.ndarray
            The simulated output, the same length as ``u`` (its first ``d`` samples are
            ``y0``), computed by :func:`flexarm.narx_kernel.free_run`.

        Raises
        ------
        DivergenceError
            (an ``OverflowError``) naming the first sample that left the bound; its
            ``partial`` attribute holds the output up to there.
        """
        if bound is None:
            bound = 10.0 * float(self.y_range.abs().max())
        return narx_kernel.free_run(narx_kernel.NARXWeights.of(self), u, y0, bound)

    def poles(self, y_past, u_past) -> np.ndarray:
        """Poles of the free run linearised about a state: the eigenvalues of the companion
        matrix of ``d f / d [y(t-1) .. y(t-d)]``, inputs held.

        Parameters
        ----------
        y_past, u_past : array_like
            ``[y(t-1) .. y(t-d)]`` and ``[u(t-1) .. u(t-d)]``, ``d`` values each (raw units).

        Returns
        -------
        numpy.ndarray
            ``d`` complex poles, largest modulus first; a modulus above 1 means the free run
            moves away from that state (locally unstable).
        """
        d = self.delays
        a = narx_kernel.jacobian(narx_kernel.NARXWeights.of(self), y_past, u_past)[:d]
        C = np.zeros((d, d))
        C[0] = a
        C[1:, :-1] = np.eye(d - 1)
        p = np.linalg.eigvals(C)
        return p[np.argsort(-np.abs(p), kind="stable")]

    # -- files ------------------------------------------------------------------------------

    def save(self, path, *, config: dict | None = None) -> Path:
        """Write the network to ``path`` atomically: its state dict and a small JSON header.

        The file loads with ``torch.load(path, weights_only=True)`` (tensors, strings and
        numbers only); the training history, when present, goes with it. The header holds
        the architecture, the seed, :data:`CODE_VERSION`, the sha256 of the weights
        (:func:`weights_sha256`) and ``config``: whatever else the writer wants checked on
        load.

        Parameters
        ----------
        path : str or pathlib.Path
        config : dict, optional
            JSON-serialisable configuration stored in the header as ``"config"``.
        """
        header = {"format": "flexarm.narx/1", "neurons": self.neurons, "delays": self.delays,
                  "seed": self.seed, "code_version": CODE_VERSION, "dt": self.dt,
                  "config": dict(config or {})}
        state = {k: v.detach().clone() for k, v in self.state_dict().items()}
        header["weights_sha256"] = weights_sha256(state)
        payload = {"header": json.dumps(header, sort_keys=True), "state_dict": state}
        if self.history is not None:
            payload["history"] = self.history._to_payload()
        path = Path(path)
        with atomic_path(path) as tmp:
            torch.save(payload, tmp)
        return path

    @classmethod
    def load(cls, path, *, expect: dict | None = None) -> NARXModel:
        """Read a network written by :meth:`save` (``torch.load(..., weights_only=True)``).

        Parameters
        ----------
        path : str or pathlib.Path
        expect : dict, optional
            Header fields the file must hold with these values, e.g. ``{"neurons": 8,
            "delays": 6, "config": {...}}`` (the cache passes its whole configuration).

        Raises
        ------
        ValueError
            Naming the file and the reason, for a file that is not a complete flexarm NARX
            file (unreadable or truncated, not a dict, a header that is not a JSON object,
            another format), weights whose sha256 differs from the header's (a flipped bit,
            edited weights), weights of another architecture than the header's, non-finite
            or all-zero weights, or a header field that differs from ``expect``.
        """
        path = Path(path)

        def bad(reason):
            return ValueError(f"path {path} is not a valid flexarm NARX file: {reason}")

        try:
            payload = torch.load(path, weights_only=True, map_location="cpu")
        except (RuntimeError, EOFError, ValueError, TypeError, AttributeError, IndexError,
                KeyError, pickle.UnpicklingError) as exc:  # truncated, not a torch file, ...
            raise bad(f"torch cannot read it ({type(exc).__name__})") from None
        if not isinstance(payload, dict) or not isinstance(payload.get("header"), str):
            raise bad(f"expected a dict with a JSON header, got {type(payload).__name__}")
        try:
            header = json.loads(payload["header"])
        except ValueError as exc:
            raise bad(f"the header is not JSON ({exc})") from exc
        if not isinstance(header, dict):
            raise bad(f"the header is not a JSON object, got {type(header).__name__}")
        if header.get("format") != "flexarm.narx/1":
            raise bad(f"format {header.get('format')!r}, expected 'flexarm.narx/1'")
        for name in ("neurons", "delays", "seed"):
            v = header.get(name)
            if not isinstance(v, int) or isinstance(v, bool) or v < (0 if name == "seed" else 1):
                raise bad(f"header field {name!r} = {v!r} is not a valid integer")
        for name, want in (expect or {}).items():
            if header.get(name) != want:
                raise bad(f"header field {name!r} is {header.get(name)!r}, expected {want!r}")
        state = payload.get("state_dict")
        if not isinstance(state, dict) or not all(isinstance(v, torch.Tensor) for v in state.values()):
            raise bad("the state dict is missing or holds something other than tensors")
        if "weights_sha256" not in header:
            raise bad("the header holds no weights_sha256 (written by an older version)")
        if weights_sha256(state) != header["weights_sha256"]:
            raise bad("the weights' sha256 differs from the header's (the weights were changed)")
        try:
            model = cls(header["neurons"], header["delays"], header["seed"], dt=header.get("dt"))
        except (TypeError, ValueError) as exc:
            raise bad(f"header field 'dt' = {header.get('dt')!r} is not valid ({exc})") from None
        want = {k: (tuple(v.shape), v.dtype) for k, v in model.state_dict().items()}
        got = {k: (tuple(v.shape), v.dtype) for k, v in state.items()}
        if got != want:
            raise bad(f"the weights are not those of a {header['neurons']} x {header['delays']} "
                      f"network: got {got}, expected {want}")
        params = [state[k] for k in ("W1", "b1", "W2", "b2")]
        if not all(bool(torch.isfinite(v).all()) for v in params + [state["y_range"], state["u_range"]]):
            raise bad("the weights or ranges are not all finite")
        if all(not bool(v.any()) for v in params):
            raise bad("every weight is zero (not a trained or initialised network)")
        model.load_state_dict(state)
        if "history" in payload:
            try:
                model.history = LMHistory._from_payload(payload["history"])
            except (KeyError, TypeError, AttributeError, ValueError) as exc:
                raise bad(f"the training history is damaged ({type(exc).__name__}: {exc})") from exc
        return model

    def extra_repr(self) -> str:
        dt = "" if self.dt is None else f", dt={self.dt!r}"
        return f"neurons={self.neurons}, delays={self.delays}, seed={self.seed}{dt}"


# --- the training record ---------------------------------------------------------------


@dataclass(frozen=True)
class LMHistory:
    """The training record of :func:`train_lm` (MATLAB's ``tr``), one entry per epoch.

    Entry ``k`` of each array is the state after epoch ``k`` (entry 0: the initial weights).

    Attributes
    ----------
    epoch : numpy.ndarray of int
        0, 1, .., the epochs run.
    perf : numpy.ndarray
        One-step-ahead MSE on the training block.
    vperf : numpy.ndarray
        The same on the validation block (NaN without one).
    mu : numpy.ndarray
        The damping the next epoch starts from.
    gradient : numpy.ndarray
        ``2 ||J^T e|| / N``.
    val_fail : numpy.ndarray of int
        Successive epochs without a better validation MSE.
    stop : str
        Why training stopped (MATLAB's ``tr.stop``).
    best_epoch : int
        The epoch whose weights were kept (best validation MSE).
    best_perf, best_vperf : float
        Training- and validation-block MSE at ``best_epoch``.
    n_train, n_val : int
        Rows in the training block and in the validation block (the last rows).
    seconds : float
        Wall time of the training.
    mode : str
        The criterion trained on: ``"series-parallel"`` (the one-step error; ``perf`` and
        ``vperf`` are one-step MSEs) or ``"parallel"`` (the free-run error; ``perf`` and
        ``vperf`` are the MSEs of the free runs over chunks of ``chunk`` samples, each started
        from the measured outputs, on the training and the validation block).
    free_run_perf : numpy.ndarray or None
        Parallel mode: the MSE of one free run over the whole training block (started from
        its first ``d`` measured outputs, no chunks), after each epoch; equal to ``perf``
        without chunks. None in series-parallel mode (not computed).
    chunk : int or None
        Parallel mode: samples per chunk of the criterion (None: one free run per block).
    """

    epoch: np.ndarray
    perf: np.ndarray
    vperf: np.ndarray
    mu: np.ndarray
    gradient: np.ndarray
    val_fail: np.ndarray
    stop: str
    best_epoch: int
    best_perf: float
    best_vperf: float
    n_train: int
    n_val: int
    seconds: float
    mode: str = "series-parallel"
    free_run_perf: np.ndarray | None = None
    chunk: int | None = None

    @property
    def epochs(self) -> int:
        """Epochs run."""
        return int(self.epoch[-1])

    def _to_payload(self) -> dict:
        out = {}
        for f in dataclasses.fields(self):
            v = getattr(self, f.name)
            out[f.name] = torch.from_numpy(np.asarray(v, dtype=np.float64)) if isinstance(
                v, np.ndarray) else v
        return out

    @classmethod
    def _from_payload(cls, p) -> LMHistory:
        kw = {}
        for f in dataclasses.fields(cls):
            if f.name not in p:  # a file from before the field existed: its default
                continue
            v = p[f.name]
            kw[f.name] = v.numpy() if isinstance(v, torch.Tensor) else v
        kw["epoch"] = kw["epoch"].astype(int)
        kw["val_fail"] = kw["val_fail"].astype(int)
        return cls(**kw)
