"""A NARX network as a plant: its checked weights and its linearisation for the tuner."""

from __future__ import annotations

import math

import numpy as np
from scipy import optimize

from .. import narx_kernel
from .._checks import check_finite, check_finite_positive

__all__ = ["linearize_narx", "narx_weights"]


def linearize_narx(model, dt: float | None = None, u0: float | None = 0.0, y0: float = 0.0):
    """Linearise a NARX network about an equilibrium (an operating point held at rest).

    Parameters
    ----------
    model : NARXModel
        Anything with ``delays`` and ``numpy_weights()`` -> ``W1 (n, 2d), b1 (n,), W2 (n,),
        b2``: ``y(t) = W2 . tanh(W1 phi + b1) + b2`` with ``phi = [y(t-1)..y(t-d),
        u(t-1)..u(t-d)]``.
    dt : float, optional
        Sampling period (s); default the model's own ``model.dt``, required when the model
        has none (``dt=None``), and checked against it when both are given.
    u0 : float or None
        Input of the operating point (normalised torque). ``None``: the input that makes
        ``y0`` itself an equilibrium (the one nearest 0), so that the network is linearised
        where a loop holding the reference ``y0`` settles.
    y0 : float
        Output of the operating point. With a given ``u0`` a network may have several
        equilibria ``y* = f(y*, .., u0, ..)`` (the paper's has five at ``u0 = 0``): the one
        nearest ``y0`` is taken (default 0, the rest state a loop starts from).

    Returns
    -------
    control.TransferFunction
        The ARX model ``dy(t) = sum g_i dy(t-i) + sum h_i du(t-i)`` of the Jacobian at the
        equilibrium, in deviations from it: what Simulink's PID tuner does to a nonlinear
        plant before tuning. Its ``y_star`` and ``u_star`` attributes hold the operating point.

    Raises
    ------
    ValueError
        If no equilibrium lies in ``[y0 - 10, y0 + 10]`` (or, with ``u0=None``, no input in
        ``[-10, 10]`` holds ``y0``).
    """
    import control

    w = narx_weights(model)
    d = w.delays
    model_dt = getattr(model, "dt", None)
    if dt is None:
        if model_dt is None:
            raise ValueError(
                "dt is required: the model has no sampling period (model.dt is None), got dt=None"
            )
        dt = model_dt
    dt = check_finite_positive("dt", dt)
    if model_dt is not None and not math.isclose(float(model_dt), dt, rel_tol=1e-9):
        raise ValueError(f"dt must be the model's sampling period model.dt = {model_dt!r} s, got {dt!r}")
    y0 = check_finite("y0", y0)
    if u0 is None:
        us = np.linspace(-10.0, 10.0, 20_001)
        ru = narx_kernel.output(w, narx_kernel.held_activation(w, y0, us)) - y0
        cand = [float(us[i]) for i in np.nonzero(ru == 0.0)[0]]
        for i in np.nonzero(np.sign(ru[:-1]) * np.sign(ru[1:]) < 0)[0]:
            cand.append(
                optimize.brentq(
                    lambda u: float(narx_kernel.output(w, narx_kernel.held_activation(w, y0, u)) - y0),
                    us[i],
                    us[i + 1],
                    xtol=1e-15,
                )
            )
        if not cand:
            raise ValueError(f"no input in [-10, 10] holds the NARX model at the equilibrium y0={y0!r}")
        u0 = min(cand, key=abs)
    u0 = check_finite("u0", u0)

    def residual(y):
        return narx_kernel.output(w, narx_kernel.held_activation(w, y, u0)) - y

    grid = np.linspace(y0 - 10.0, y0 + 10.0, 20_001)
    res = residual(grid)
    roots = [float(grid[i]) for i in np.nonzero(res == 0.0)[0]]
    for i in np.nonzero(np.sign(res[:-1]) * np.sign(res[1:]) < 0)[0]:
        roots.append(optimize.brentq(residual, grid[i], grid[i + 1], xtol=1e-15))
    if not roots:
        raise ValueError(f"no equilibrium of the NARX model in [{y0 - 10.0!r}, {y0 + 10.0!r}] at u0={u0!r}")
    y_star = min(roots, key=lambda r: abs(r - y0))
    g = narx_kernel.jacobian_at(w, narx_kernel.held_activation(w, y_star, u0))
    den = np.r_[1.0, -g[:d]]
    num = np.r_[0.0, g[d:]]
    lin = control.TransferFunction(num, den, dt)
    lin.y_star = float(y_star)
    lin.u_star = float(u0)
    return lin


def narx_weights(model):
    """The weights of a NARX plant, checked against its ``delays``.

    Parameters
    ----------
    model : NARXModel
        Anything with ``delays`` (an integer ``d >= 1``) and ``numpy_weights()``, a mapping
        with ``W1`` (n, 2d), ``b1`` (n,), ``W2`` (n,) and the scalar ``b2``.

    Returns
    -------
    flexarm.narx_kernel.NARXWeights
        Read-only float64 copies: ``y(t) = W2 . tanh(W1 phi + b1) + b2`` with
        ``phi = [y(t-1)..y(t-d), u(t-1)..u(t-d)]``.

    Raises
    ------
    ValueError
        If ``model`` lacks ``delays`` or ``numpy_weights``, ``delays < 1``, or the weights'
        shapes do not fit ``delays``.
    """
    if not hasattr(model, "numpy_weights") or not hasattr(model, "delays"):
        raise ValueError(
            f"model must be a NARXModel (with delays and numpy_weights()), got {type(model).__name__}"
        )
    d = int(model.delays)
    if d < 1:
        raise ValueError(f"plant.delays must be an integer >= 1, got {model.delays!r}")
    w = model.numpy_weights()
    return narx_kernel.NARXWeights(w["W1"], w["b1"], w["W2"], w["b2"], d)
