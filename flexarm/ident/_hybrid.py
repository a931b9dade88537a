"""The hybrid model: the output-error model plus a small network on its states and input.

Beyond the paper. The linear output-error model (:func:`flexarm.ident.oe`) is the best linear
simulator of a record; a nonlinear plant (hub friction, backlash, a dead zone) leaves a part
of the output that no linear model explains. :func:`hybrid` keeps the OE model and adds a
one-hidden-layer tanh network ``N`` of its (scaled) states and input,

    x(k+1) = A x(k) + B (u(k) + s_u tau(k)),    y(k) = C x(k) + D u(k) + s_y eps(k),
    [tau(k), eps(k)] = N(x(k) / s_x, u(k) / s_u),

a torque ``tau`` that enters where the input does (friction and a dead zone act on the hub as
torques do) and a correction ``eps`` of the output. The network's output layer starts at
zero, so the model starts as the OE model, and training is on the *free-run* (simulation)
error: the model is run from the input alone, as it is judged.

Training (:func:`hybrid`): the estimation record is cut into chunks simulated side by side,
each started from the hybrid's own free-run state at its first sample (so the forward pass is
the free run), and the chunks' squared output error is minimised by
:class:`torch.optim.LBFGS` with gradients through each chunk (truncated at the chunk's
start). After each round the full record is simulated again from rest, the chunks restart
from its states, and the round's network is kept only if it improves the free-run fit of the
record's last part (``validation_fraction``, never trained on). The model returned is thus
never worse than OE on that held-out tail: on a linear plant the network has nothing to win
and stays (near) zero.

Everything runs in float64 with one torch thread (restored after) and deterministic
algorithms, from a seeded generator: the same call gives the same model, bit for bit.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np

from .._checks import as_signal, check_bool, check_int, check_real, read_only, same_length
from ..errors import DivergenceError
from ..validation import fit_percent
from ._compare import INITIAL_STATES, Comparison, initial_state_estimate
from ._core import check_ss, data, scale
from ._estimators import free_run, oe, poles

__all__ = ["HybridModel", "compare_hybrid", "hybrid"]


@dataclass(frozen=True, eq=False)
class HybridModel:
    """What :func:`hybrid` returns: the OE model and the network that corrects it (its arrays
    are read-only copies).

    Attributes
    ----------
    linear : control.StateSpace
        The OE model the network corrects (caller's units, ``dt`` set).
    w1 : numpy.ndarray
        Hidden-layer weights, ``(hidden, n_states + 1)``, on ``[x / s_x, u / s_u]``.
    b1 : numpy.ndarray
        Hidden-layer biases, ``(hidden,)``.
    w2 : numpy.ndarray
        Output-layer weights, ``(2, hidden)``: row 0 the torque ``tau``, row 1 the output
        correction ``eps``.
    b2 : numpy.ndarray
        Output-layer biases, ``(2,)``.
    state_scale : numpy.ndarray
        ``s_x``, the standard deviation of each OE state on the estimation record.
    input_scale, output_scale : float
        ``s_u`` (N m, the input's) and ``s_y`` (the output's units) spreads.
    seed : int
        Seed of the hidden layer's initial weights.
    rounds_kept : int
        Training rounds whose network was kept (0: the network is zero, the model is OE).
    validation_fit : tuple of float
        Free-run fit (%) of the held-out tail of the estimation record: OE's, then the model's.
    seconds : float
        Wall time of the network's training (s), as measured; not a stable number.
    linear_trained : bool
        Whether the training also adjusted the linear part's ``A``, ``B`` and ``C``
        (:func:`hybrid`'s ``train_linear``); it changes :attr:`n_parameters`.
    """

    linear: object
    w1: np.ndarray
    b1: np.ndarray
    w2: np.ndarray
    b2: np.ndarray
    state_scale: np.ndarray
    input_scale: float
    output_scale: float
    seed: int
    rounds_kept: int
    validation_fit: tuple
    seconds: float
    linear_trained: bool = False

    def __post_init__(self) -> None:
        for name in ("w1", "b1", "w2", "b2", "state_scale"):
            object.__setattr__(self, name, np.array(getattr(self, name), dtype=float))
        read_only(self.w1, self.b1, self.w2, self.b2, self.state_scale)

    @property
    def dt(self) -> float:
        """Sampling period (s)."""
        return float(self.linear.dt)

    @property
    def nstates(self) -> int:
        """State dimension (the OE model's)."""
        return int(np.asarray(self.linear.A).shape[0])

    @property
    def hidden(self) -> int:
        """Hidden tanh neurons."""
        return int(self.w1.shape[0])

    @property
    def n_parameters(self) -> int:
        """Free parameters: the linear part's (the OE model's poles and residues, ``2 n``, or,
        trained with the network, all of ``A``, ``B`` and ``C``: ``n^2 + 2 n``; ``+1`` with
        ``D``) and the network's weights and biases."""
        n = self.nstates
        d = int(np.any(np.asarray(self.linear.D) != 0))
        linear = n * n + 2 * n if self.linear_trained else 2 * n
        return linear + d + self.w1.size + self.b1.size + self.w2.size + self.b2.size

    def poles(self) -> np.ndarray:
        """The poles of the linear part."""
        return poles(self.linear)

    def simulate(self, u, x0=None, *, bound: float | None = None) -> np.ndarray:
        """The free run ``y`` under the input ``u`` (N m) from the state ``x0`` (default rest).

        Raises
        ------
        ValueError
            For a bad ``u`` or an ``x0`` not of length :attr:`nstates`.
        DivergenceError
            If the output leaves ``bound`` (> 0; default the float range), with its sample.
        """
        u = as_signal("u", u)
        x0 = self._x0(x0)
        if bound is not None:
            bound = check_real("bound", bound, low=0.0, low_open=True)
        y = _simulate_numpy(self, u, x0)
        bad = ~np.isfinite(y) if bound is None else ~(np.abs(y) <= bound)
        if bad.any():
            i = int(np.argmax(bad))
            raise DivergenceError(
                f"hybrid free run diverged at sample {i} of {len(u)} (y = {float(y[i]):.3g})",
                sample=i, value=float(y[i]), bound=math.inf if bound is None else bound,
                partial=y[:i].copy(),
            )
        return y

    def correction(self, u) -> np.ndarray:
        """The hybrid's free run minus the OE model's, from rest: what the network adds."""
        return self.simulate(u) - free_run(self.linear, as_signal("u", u))

    def _x0(self, x0):
        if x0 is None:
            return np.zeros(self.nstates)
        x0 = as_signal("x0", x0)
        if len(x0) != self.nstates:
            raise ValueError(f"x0 must hold the model's {self.nstates} states, got {len(x0)}")
        return x0


def _simulate_numpy(model: HybridModel, u: np.ndarray, x0: np.ndarray, states: bool = False):
    """The free run ``y``, sample by sample in numpy (the recursion of :func:`_run_torch`);
    with ``states``, also the states ``x(k)``, ``(len(u), n)``."""
    A, B = np.asarray(model.linear.A, float), np.asarray(model.linear.B, float).ravel()
    C, D = np.asarray(model.linear.C, float).ravel(), float(np.asarray(model.linear.D).ravel()[0])
    w1x, w1u = model.w1[:, :-1] / model.state_scale, model.w1[:, -1] / model.input_scale
    su, sy = model.input_scale, model.output_scale
    y = np.empty(len(u))
    xs = np.empty((len(u), len(x0))) if states else None
    x = x0.astype(float).copy()
    with np.errstate(over="ignore", invalid="ignore"):
        for k, uk in enumerate(u):
            if states:
                xs[k] = x
            h = np.tanh(w1x @ x + w1u * uk + model.b1)
            tau, eps = model.w2 @ h + model.b2
            y[k] = C @ x + D * uk + sy * eps
            x = A @ x + B * (uk + su * tau)
            if not np.isfinite(y[k]):
                y[k:] = np.nan
                if states:
                    xs[k:] = np.nan
                break
    return (y, xs) if states else y


def _run_torch(theta, lin, U, X0):
    """Output ``(batch, L)`` and the state after the last sample of a batch of free runs.

    ``theta = (w1, b1, w2, b2)`` (torch), ``lin = (A, B, C, D, s_x, s_u, s_y)``.
    """
    import torch

    w1, b1, w2, b2 = theta
    A, B, C, D, sx, su, sy = lin
    x, ys = X0, []
    for k in range(U.shape[1]):
        uk = U[:, k : k + 1]
        h = torch.tanh(torch.cat([x / sx, uk / su], 1) @ w1.T + b1) @ w2.T + b2
        ys.append(x @ C + D * uk[:, 0] + sy * h[:, 1])
        x = x @ A.T + (uk + su * h[:, :1]) * B
    return torch.stack(ys, 1), x


def hybrid(
    u,
    y,
    dt: float,
    order: int | None = None,
    *,
    init=None,
    hidden: int = 8,
    chunk: int = 250,
    rounds: int = 4,
    max_iter: int = 25,
    validation_fraction: float = 0.2,
    seed: int = 0,
    oe_max_nfev: int = 30,
    train_linear: bool = False,
) -> HybridModel:
    """The OE model of ``order`` plus a network on its states and input, trained in free run.

    Parameters
    ----------
    u, y : array_like
        Estimation record (input N m, output any unit), 1-D, the same length, from rest.
    dt : float
        Sampling period (s), > 0.
    order : int, optional
        State dimension of the OE model (:func:`flexarm.ident.oe` from N4SID); with ``init``,
        it must be ``init``'s (or None).
    init : control.StateSpace, optional
        The linear model to start from (e.g. an OE model already estimated); used as it is.
    hidden : int
        Hidden tanh neurons, in [1, 256].
    chunk : int
        Samples of each chunk simulated in a batch, >= 10 (the gradient's horizon).
    rounds : int
        Training rounds (each restarts the chunks from the model's own free run), >= 1.
    max_iter : int
        L-BFGS iterations a round, >= 1.
    validation_fraction : float
        Part of the record at its end never trained on, in (0, 0.5]: a round's network is
        kept only if it improves the free-run fit there.
    seed : int
        Seed of the hidden layer's initial weights, >= 0.
    oe_max_nfev : int
        ``max_nfev`` of the OE fit (when ``init`` is not given), >= 1.
    train_linear : bool
        Also adjust the linear part's ``A``, ``B`` and ``C`` with the network (default: keep
        the OE model as it is).

    Returns
    -------
    HybridModel

    Raises
    ------
    ValueError
        Naming the argument, the value and the valid range: bad records, neither ``order``
        nor ``init``, an ``order`` other than ``init``'s, an ``init`` at another ``dt``, an
        estimation part shorter than one ``chunk``.
    """
    import control
    import torch

    from ..narx import deterministic_torch  # narx imports torch: only when a hybrid is trained

    u, y, dt = data(u, y, dt)
    hidden = check_int("hidden", hidden, low=1, high=256)
    chunk = check_int("chunk", chunk, low=10)
    rounds = check_int("rounds", rounds, low=1)
    max_iter = check_int("max_iter", max_iter, low=1)
    vf = check_real("validation_fraction", validation_fraction, low=0.0, high=0.5, low_open=True)
    seed = check_int("seed", seed, low=0)
    oe_max_nfev = check_int("oe_max_nfev", oe_max_nfev, low=1)
    train_linear = check_bool("train_linear", train_linear)
    n_val = max(1, int(round(vf * len(u))))
    n_train = (len(u) - n_val) // chunk * chunk
    if n_train < chunk:
        raise ValueError(
            f"chunk={chunk} must fit at least once in the {len(u) - n_val} samples before the "
            f"validation tail ({n_val} samples of {len(u)}): give a shorter chunk or a longer record"
        )
    if init is None:
        if order is None:
            raise ValueError("order must be given when init is not (the OE start needs it)")
        order = check_int("order", order, low=1)
        init = oe(u, y, dt, order, max_nfev=oe_max_nfev)
    lin = check_ss(init, "init")
    if not math.isclose(float(lin.dt), dt, rel_tol=1e-9):
        raise ValueError(f"init's dt must be the record's dt = {dt!r} s, got {lin.dt!r}")
    nx = int(np.asarray(lin.A).shape[0])
    if order is not None and check_int("order", order, low=1) != nx:
        raise ValueError(f"order must be init's state dimension {nx} (or None), got {order!r}")
    su, sy = scale(u), scale(y)
    _, x_lin = _simulate_numpy(_zero_network(lin, hidden, np.ones(nx), su, sy, seed), u, np.zeros(nx), True)
    sx = np.std(x_lin, axis=0)
    sx = np.where(sx > 0, sx, 1.0)

    start = time.perf_counter()
    with deterministic_torch(1):
        gen = torch.Generator().manual_seed(seed)
        f64 = torch.float64
        w1 = torch.randn(hidden, nx + 1, generator=gen, dtype=f64) / math.sqrt(nx + 1)
        b1 = 0.1 * torch.randn(hidden, generator=gen, dtype=f64)
        theta = [w1, b1, torch.zeros(2, hidden, dtype=f64), torch.zeros(2, dtype=f64)]
        abc = [torch.tensor(np.asarray(m, float)) for m in (lin.A, np.ravel(lin.B), np.ravel(lin.C))]
        for p in theta + (abc if train_linear else []):
            p.requires_grad_(True)
        consts = (*abc, float(np.asarray(lin.D).ravel()[0]), torch.tensor(sx), su, sy)
        params = theta + (abc if train_linear else [])
        U = torch.tensor(u[:n_train]).reshape(-1, chunk)
        Y = torch.tensor(y[:n_train]).reshape(-1, chunk)

        def as_model(kept):
            w1_, b1_, w2_, b2_ = (p.detach().numpy().copy() for p in theta)
            a, b, c = (p.detach().numpy().copy() for p in abc)
            sys = control.ss(a, b[:, None], c[None, :], np.asarray(lin.D, float), dt) if train_linear else lin
            return HybridModel(sys, w1_, b1_, w2_, b2_, sx, su, sy, seed, kept, (), 0.0, train_linear)

        def tail_fit(model):
            y_sim = _simulate_numpy(model, u, np.zeros(nx))
            if not np.all(np.isfinite(y_sim)):
                return -math.inf
            return fit_percent(y[-n_val:], y_sim[-n_val:])

        best = as_model(0)
        fit_oe = best_fit = tail_fit(best)
        kept = 0
        for _ in range(rounds):
            X0 = torch.tensor(_simulate_numpy(best, u, np.zeros(nx), True)[1][:n_train:chunk])
            opt = torch.optim.LBFGS(params, lr=1.0, max_iter=max_iter, history_size=20,
                                    line_search_fn="strong_wolfe", tolerance_grad=1e-12,
                                    tolerance_change=1e-15)

            def closure(opt=opt, X0=X0):
                opt.zero_grad()
                out, _ = _run_torch(theta, consts, U, X0)
                loss = torch.mean(((out - Y) / sy) ** 2)
                if not torch.isfinite(loss):
                    raise FloatingPointError("the chunks' free run overflowed")
                loss.backward()
                return loss

            try:
                opt.step(closure)
            except FloatingPointError:
                break  # the chunks' free run overflowed: the best network so far stands
            candidate = as_model(kept + 1)
            fit = tail_fit(candidate)
            if fit > best_fit:
                best, best_fit, kept = candidate, fit, kept + 1
            else:  # the round did not help: a new round from the best network would repeat it
                break
    seconds = time.perf_counter() - start
    return HybridModel(best.linear, best.w1, best.b1, best.w2, best.b2, sx, su, sy, seed, kept,
                       (float(fit_oe), float(best_fit)), float(seconds), train_linear and kept > 0)


def _zero_network(lin, hidden, sx, su, sy, seed):
    """The hybrid whose network is zero: the linear model itself."""
    nx = int(np.asarray(lin.A).shape[0])
    z = np.zeros
    return HybridModel(lin, z((hidden, nx + 1)), z(hidden), z((2, hidden)), z(2), sx, su, sy, seed, 0,
                       (), 0.0)


def compare_hybrid(model: HybridModel, u, y, *, initial_state="estimate",
                   bound: float | None = None) -> Comparison:
    """The free-run fit of a :class:`HybridModel` on a record, as :func:`flexarm.ident.compare`.

    ``initial_state="estimate"`` takes the least-squares initial state of the *linear* part
    (the network's effect on the start is not estimated), ``"zero"`` starts at rest, a vector
    is the state itself.

    Raises
    ------
    ValueError
        For a bad record or ``initial_state``.
    DivergenceError
        If the free run leaves ``bound``.
    """
    if not isinstance(model, HybridModel):
        raise ValueError(f"model must be a HybridModel, got {type(model).__name__}")
    u = as_signal("u", u)
    y = as_signal("y", y)
    same_length(u=u, y=y)
    if isinstance(initial_state, str):
        if initial_state not in INITIAL_STATES:
            raise ValueError(
                f"initial_state must be one of {INITIAL_STATES} or a state vector, got {initial_state!r}"
            )
        kind = initial_state
        if kind == "zero":
            x0 = np.zeros(model.nstates)
        else:
            residual = y - free_run(model.linear, u, bound=bound)
            x0, _ = initial_state_estimate(model.linear.A, model.linear.C, residual)
    else:
        kind, x0 = "given", model._x0(initial_state)
    y_sim = model.simulate(u, x0, bound=bound)
    return Comparison(fit_percent(y, y_sim), y_sim, x0, kind)
