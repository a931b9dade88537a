"""The identified models the controllers are designed on (notebook 09's experiment)."""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from .. import ident
from .._checks import check_choice, check_finite_positive, check_int, check_memory, check_real
from ..params import ArmParameters
from ..validation import fit_percent
from ._common import MODEL_OUTPUTS, unit_slew

__all__ = [
    "IdentifiedModels", "IdentifiedNARX", "as_identified_models", "identified_models", "identified_narx",
]


# --- identification ------------------------------------------------------------------------


@dataclass(frozen=True)
class IdentifiedModels:
    """The models the controllers are designed on (:func:`identified_models`).

    Attributes
    ----------
    hub_angle : control.StateSpace
        Torque (N m) -> hub angle (rad), OE started from N4SID, at the models' ``dt``.
    tip_deflection : control.StateSpace
        Torque -> tip deflection ``w(L) - L theta`` (m), likewise.
    tip_displacement : control.StateSpace
        Torque -> tip displacement ``w(L) = deflection + L theta`` (m) on the states of the hub
        model (see ``plant``): the sensors' definition. A direct N4SID of the tip
        displacement, whose rigid-body drift dominates the record, fits its validation record
        by under 10 %.
    plant : control.StateSpace
        Torque -> ``(hub_angle, tip_deflection)`` on the hub model's states: the tip
        deflection is regressed (least squares) on the hub model's simulated states over the
        estimation record, a minimal model with common poles (``fit_percent`` gives its fit as
        ``"tip_deflection_common"``).
    resonances_hz : numpy.ndarray
        The first three resonances of the tip-deflection model (Hz).
    damping : numpy.ndarray
        Their damping ratios.
    inertia : float
        The rigid-body inertia the identified hub model implies (kg m^2), from its response to
        a bang-bang torque (see :func:`rigid_trajectory`).
    fit_percent : dict
        Output -> free-run fit (%) on the chirp and the bang-bang validation records.
    dt, damping_ratio, snr_db, payload : float
        The experiment: sampling period (s), the arm's modal damping, SNR (dB), payload (kg).
    order : int
        State dimension of each SISO model.
    length : float or None
        The arm's length (m), which turns the deflection into the tip displacement; None for a
        model of another arm given none (:func:`as_identified_models`): it has no
        ``tip_displacement`` then.
    """

    hub_angle: object
    tip_deflection: object
    tip_displacement: object
    plant: object
    resonances_hz: np.ndarray
    damping: np.ndarray
    inertia: float
    fit_percent: dict
    dt: float
    damping_ratio: float
    snr_db: float
    payload: float
    order: int
    length: float | None = None


def _siso(name, sys, dt):
    """A SISO discrete ``control.StateSpace`` of ``sys`` (StateSpace or ARX model)."""
    import control

    sys = ident.to_state_space(sys) if not isinstance(sys, control.StateSpace) else sys
    if sys.ninputs != 1 or sys.noutputs != 1:
        raise ValueError(f"models[{name!r}] must be SISO (torque -> {name}), got {sys.ninputs} inputs and "
                         f"{sys.noutputs} outputs")
    if not sys.dt or (dt is not None and not np.isclose(sys.dt, dt, rtol=1e-9)):
        raise ValueError(f"models[{name!r}] must be discrete with dt = {dt!r} s, got dt = {sys.dt!r}")
    return sys


def as_identified_models(model, *, length: float | None = None, payload: float = 0.0) -> IdentifiedModels:
    """Any identified model of a flexible arm with a hub angle and a tip deflection, as the
    :class:`IdentifiedModels` that :mod:`flexarm.vibration`'s designs take.

    Parameters
    ----------
    model : IdentifiedModels, control.StateSpace or mapping
        An :class:`IdentifiedModels` (returned as it is); a discrete ``control.StateSpace``
        from the torque whose outputs are named ``"hub_angle"`` and ``"tip_deflection"``
        (others are ignored); or a mapping from those two names to one SISO model each
        (``control.StateSpace`` or :class:`flexarm.arx.ARXModel`, the same ``dt``), whose states
        are then stacked side by side (a non-minimal model whose two outputs share the input).
    length : float, optional
        The arm's length (m), > 0: with it, the model also gives the tip displacement
        ``deflection + length * angle``.
    payload : float
        The tip mass (kg), >= 0, for the record.

    Returns
    -------
    IdentifiedModels
        ``plant`` (outputs ``hub_angle``, ``tip_deflection``, no feed-through), the two SISO
        models, the first three resonances and damping ratios of the tip deflection and the
        rigid-body inertia the hub model implies; ``fit_percent`` empty, ``damping_ratio`` and
        ``snr_db`` NaN (unknown).

    Raises
    ------
    ValueError
        Naming the missing output (and those the model has), a model that is not discrete,
        SISO where it must be, with a feed-through from the torque, or with non-finite
        matrices; a bad ``length`` or ``payload``.
    """
    import control

    if isinstance(model, IdentifiedModels):
        return model
    if length is not None:
        length = check_finite_positive("length", length)
    payload = check_finite_positive("payload", payload, allow_zero=True)
    need = MODEL_OUTPUTS
    if isinstance(model, control.StateSpace):
        names = list(model.output_labels)
        missing = [n for n in need if n not in names]
        if missing:
            raise ValueError(f"model must have the outputs {list(need)} (a flexible arm's hub angle and tip "
                             f"deflection); it has no {missing[0]!r} (its outputs: {names})")
        if model.ninputs != 1 or not model.dt:
            raise ValueError(f"model must be discrete with one input (the torque), got {model.ninputs} "
                             "inputs, "
                             f"dt = {model.dt!r}")
        dt = float(model.dt)
        rows = [names.index(n) for n in need]
        A, B = np.asarray(model.A, dtype=float), np.asarray(model.B, dtype=float)
        C, D = np.asarray(model.C, dtype=float)[rows], np.asarray(model.D, dtype=float)[rows]
        g_modes = None  # the tip deflection on the model's own states
    elif hasattr(model, "keys"):
        missing = [n for n in need if n not in model]
        if missing:
            raise ValueError(f"model must hold a model of each of {list(need)} (a flexible arm's hub angle "
                             "and "
                             f"tip deflection); it has no {missing[0]!r} (it has: {sorted(model)})")
        g_h = _siso(need[0], model[need[0]], None)
        dt = float(g_h.dt)
        g_t = _siso(need[1], model[need[1]], dt)
        A = np.zeros((g_h.nstates + g_t.nstates,) * 2)
        A[: g_h.nstates, : g_h.nstates], A[g_h.nstates :, g_h.nstates :] = g_h.A, g_t.A
        B = np.vstack([g_h.B, g_t.B])
        C = np.zeros((2, A.shape[0]))
        C[0, : g_h.nstates], C[1, g_h.nstates :] = np.ravel(g_h.C), np.ravel(g_t.C)
        D = np.array([[float(np.ravel(g_h.D)[0])], [float(np.ravel(g_t.D)[0])]])
        g_modes = g_t  # its modes, not the hub model's copies beside them
    else:
        raise ValueError(f"model must be an IdentifiedModels, a control.StateSpace with outputs {list(need)} "
                         f"or a mapping of those names to models, got {type(model).__name__}")
    if np.any(D != 0):
        raise ValueError(f"model must have no feed-through from the torque (a sampled arm's outputs lag it), "
                         f"got D = {D.ravel().tolist()}: estimate it without one "
                         "(flexarm.ident.oe's default)")
    for name, m in (("A", A), ("B", B), ("C", C)):
        if not np.all(np.isfinite(m)):
            raise ValueError(f"model's {name} matrix must be finite")
    plant = control.ss(A, B, C, np.zeros((2, 1)), dt, inputs=["torque"], outputs=list(need))
    g_th = control.ss(A, B, C[:1], [[0.0]], dt)
    g_d = control.ss(A, B, C[1:], [[0.0]], dt)
    g_w = None if length is None else control.ss(A, B, C[1:] + length * C[:1], [[0.0]], dt)
    fn, zn = ident.resonances(g_d if g_modes is None else g_modes, max_hz=0.4 / dt)
    _, inertia = unit_slew(g_th, dt)
    return IdentifiedModels(
        hub_angle=g_th, tip_deflection=g_d, tip_displacement=g_w, plant=plant,
        resonances_hz=np.asarray(fn[:3], dtype=float).copy(), damping=np.asarray(zn[:3], dtype=float).copy(),
        inertia=float(inertia), fit_percent={}, dt=dt, damping_ratio=float("nan"),
        snr_db=float("nan"), payload=payload, order=A.shape[0], length=length,
    )


def identified_models(
    *,
    dt: float = 1e-3,
    payload: float = 0.0,
    damping_ratio: float = 0.01,
    snr_db: float = 40.0,
    order: int = 8,
    block_rows: int = 50,
) -> IdentifiedModels:
    """Identify the arm from lab records, as notebook 09 does (cached, deterministic).

    Estimation on a 20 s PRBS (seed 0), validation on a 10 s chirp (seed 1) and a 10 s
    bang-bang (seed 2), each from :func:`flexarm.ident.identification_record` (the arm
    under a weak stabilising hub PD, the applied torque as input). Hub angle and tip
    deflection are each identified by :func:`flexarm.ident.n4sid` of ``order`` and refined by
    :func:`flexarm.ident.oe` (kept when its free-run fit on the chirp is the better). The
    models and fits are cached on disk (:func:`flexarm.cache.load_or_compute`), keyed by the
    arguments and the source of every flexarm module they are computed by.

    Parameters
    ----------
    dt : float
        Sampling period (s).
    payload : float
        Tip mass of the arm in the experiment (kg), >= 0.
    damping_ratio : float
        Modal damping of the arm, in [0, 1).
    snr_db : float
        Output SNR of the records (dB).
    order : int
        State dimension of each SISO model, >= 4.
    block_rows : int
        N4SID's Hankel horizon (samples): the arm needs about 50 at 1 ms.

    Returns
    -------
    IdentifiedModels

    Raises
    ------
    ValueError
        Naming the argument, the value received and the valid range.
    """
    ts = check_finite_positive("dt", dt)
    payload = check_finite_positive("payload", payload, allow_zero=True)
    zeta = check_real("damping_ratio", damping_ratio, low=0.0, high=1.0, high_open=True)
    snr = check_real("snr_db", snr_db)
    order = check_int("order", order, low=4)
    n_est = round(_ESTIMATION_S / ts)  # samples of the estimation record
    check_memory("dt", ts, 64.0 * n_est, f"the {_ESTIMATION_S:g} s estimation record")
    block_rows = check_int("block_rows", block_rows, low=order)
    # N4SID needs (4 block_rows + 2) samples at least (ident.n4sid): refused before any record
    if 4 * block_rows + 2 > n_est:
        raise ValueError(
            f"block_rows must be at most (n - 2) // 4 = {(n_est - 2) // 4} for N4SID on the "
            f"{_ESTIMATION_S:g} s estimation record of n = {n_est} samples at dt = {ts!r} s, "
            f"got {block_rows}"
        )
    return _identified(ts, payload, zeta, snr, order, block_rows)


#: Length of the PRBS estimation record (s).
_ESTIMATION_S = 20.0

def _estimate(ts, payload, zeta, snr, order, block_rows):
    """The SISO models and their validation fits, from the disk cache when it holds them
    (:func:`flexarm.cache.load_or_compute`, keyed by the arguments and the source of this
    module and every flexarm module it imports: the FD arm, the records, the estimators)."""
    import json

    from .. import cache

    key = {"dt": ts, "payload": payload, "damping_ratio": zeta, "snr_db": snr,
           "order": order, "block_rows": block_rows}
    data, _ = cache.load_or_compute(
        "vibration_models", key, lambda: _compute(ts, payload, zeta, snr, order, block_rows),
        depends_on=(__name__,), libraries=("numpy", "scipy", "control"))
    mats = {k: v for k, v in data.items() if k != "fits"}
    return mats, json.loads(str(data["fits"]))


def _compute(ts, payload, zeta, snr, order, block_rows):
    """The SISO models and their validation fits (the arrays of the cache file)."""
    import json

    kw = dict(dt=ts, payload=payload, damping_ratio=zeta, snr_db=snr)
    mats, fits = {}, {}
    recs = {}
    for out in MODEL_OUTPUTS:
        est = ident.identification_record("prbs", _ESTIMATION_S, seed=0, output=out, **kw)
        recs[out] = est
        vals = [
            ident.identification_record(e, 10.0, seed=s, output=out, **kw)
            for e, s in (("chirp", 1), ("bang_bang", 2))
        ]
        n4 = ident.n4sid(est.u, est.y, ts, order, block_rows=block_rows)
        refined = ident.oe(est.u, est.y, ts, init=n4)
        chirp = vals[0]
        fit_n4, fit_oe = (fit_percent(chirp.y, ident.free_run(m, chirp.u)) for m in (n4, refined))
        model = refined if fit_oe >= fit_n4 else n4  # by the validation free-run fit, as notebook 09
        for k in "ABCD":
            mats[f"{out}_{k}"] = np.asarray(getattr(model, k), dtype=float)
        fits[out] = {v.excitation: float(fit_percent(v.y, ident.free_run(model, v.u))) for v in vals}
    # the tip deflection on the hub model's states (a common-pole, minimal MIMO model)
    A, B = mats["hub_angle_A"], mats["hub_angle_B"][:, 0]
    est = recs["tip_deflection"]
    c, *_ = np.linalg.lstsq(_states(A, B, est.u), est.y, rcond=None)
    mats["common_C"] = c
    vals = [
        ident.identification_record(e, 10.0, seed=s, output="tip_deflection", **kw)
        for e, s in (("chirp", 1), ("bang_bang", 2))
    ]
    fits["tip_deflection_common"] = {
        v.excitation: float(fit_percent(v.y, _states(A, B, v.u) @ c)) for v in vals
    }
    return {"fits": np.array(json.dumps(fits)), **mats}


def _states(A, B, u):
    """The state sequence ``x_k`` of ``x+ = A x + B u`` from rest (one row per sample)."""
    from scipy import signal

    n = A.shape[0]
    sys_ = signal.dlti(A, B[:, None], np.eye(n), np.zeros((n, 1)), dt=1.0)
    return signal.dlsim(sys_, np.asarray(u, dtype=float))[1]


@lru_cache(maxsize=8)
def _identified(ts, payload, zeta, snr, order, block_rows):
    import control

    mats, fits = _estimate(ts, payload, zeta, snr, order, block_rows)
    ss = {out: control.ss(*(mats[f"{out}_{k}"] for k in "ABCD"), ts) for out in MODEL_OUTPUTS}
    g_th, g_d = ss["hub_angle"], ss["tip_deflection"]
    length = ArmParameters(payload=payload).length
    A, B, c_th = mats["hub_angle_A"], mats["hub_angle_B"], mats["hub_angle_C"]
    c_d = mats["common_C"][None, :]
    plant = control.ss(
        A, B, np.vstack([c_th, c_d]), np.zeros((2, 1)), ts, inputs=["torque"], outputs=list(MODEL_OUTPUTS)
    )
    g_w = control.ss(A, B, c_d + length * c_th, [[0.0]], ts)
    fn, zn = ident.resonances(g_d, max_hz=0.4 / ts)
    _, inertia = unit_slew(g_th, ts)
    return IdentifiedModels(
        hub_angle=g_th,
        tip_deflection=g_d,
        tip_displacement=g_w,
        plant=plant,
        resonances_hz=fn[:3].copy(),
        damping=zn[:3].copy(),
        inertia=inertia,
        fit_percent=fits,
        dt=ts,
        damping_ratio=zeta,
        snr_db=snr,
        payload=payload,
        order=order,
        length=length,
    )


# --- the NARX network of the PID's plant ---------------------------------------------------


@dataclass(frozen=True)
class IdentifiedNARX:
    """What :func:`identified_narx` returns.

    Attributes
    ----------
    network : flexarm.narx.NARXModel
        Torque (N m) -> ``output`` (SI units), trained series-parallel and then in parallel
        mode; ``network.dt`` is the sample time.
    output : str
        The record's output (:data:`flexarm.ident.RECORD_OUTPUTS`).
    fit_percent : dict
        ``"series_parallel"`` and ``"parallel"`` -> record name (``"estimation"``,
        ``"chirp"``, ``"bang_bang"``) -> free-run fit (%), ``-inf`` for a free run that
        diverged.
    output_range : float
        The largest ``|y|`` of the estimation record (output units): the network was fitted
        on ``[-output_range, output_range]`` and a tanh network extrapolates poorly beyond it.
    stop : str
        Why the parallel-mode training stopped (:attr:`flexarm.narx.LMHistory.stop`).
    """

    network: object
    output: str
    fit_percent: dict
    output_range: float
    stop: str


def identified_narx(
    *,
    output: str = "tip_displacement",
    dt: float = 1e-3,
    payload: float = 0.0,
    damping_ratio: float = 0.01,
    snr_db: float = 40.0,
    neurons: int = 6,
    delays: int = 4,
    epochs: int = 30,
    parallel_epochs: int = 30,
    chunk: int | None = 200,
    seed: int = 0,
) -> IdentifiedNARX:
    """A NARX network of torque -> ``output``, trained as notebook 09 trains its own (cached).

    Notebook 09's records (:func:`flexarm.ident.identification_record` under the weak
    hub PD, the applied torque as input): a 10 s PRBS (seed 0) to train on, a 5 s chirp (seed
    1) and a 5 s bang-bang (seed 2) to validate on. The network is trained as
    :func:`flexarm.studies.identification.payload_study` trains its: series-parallel for ``epochs`` on
    the record normalised to [-1, 1], then on in parallel mode (:func:`flexarm.narx.train_lm`,
    ``mode="parallel"``) for at most ``parallel_epochs``, then scaled back to SI units. Torque
    -> tip displacement (or hub angle) holds the rigid-body double integrator, whose free run
    drifts over a whole record: ``chunk`` restarts it from the measured outputs every
    ``chunk`` samples. Cached on disk by :func:`flexarm.cache.load_or_compute`, keyed by every
    argument and the source of this module and every flexarm module it imports.

    Parameters
    ----------
    output : str
        One of :data:`flexarm.ident.RECORD_OUTPUTS`.
    dt, payload, damping_ratio, snr_db : float
        The experiment, as :func:`identified_models` (payload in kg).
    neurons, delays, epochs, parallel_epochs : int
        The network and its training (>= 1).
    chunk : int or None
        Parallel mode's free-run length (samples, >= 1); None: one run per block.
    seed : int
        Nguyen-Widrow seed of the network (>= 0).

    Returns
    -------
    IdentifiedNARX

    Raises
    ------
    ValueError
        Naming the argument, the value received and the valid range.
    """
    import math

    from .. import cache
    from ..narx import NARXModel, train_lm

    check_choice("output", output, tuple(ident.RECORD_OUTPUTS))
    ts = check_finite_positive("dt", dt)
    payload = check_finite_positive("payload", payload, allow_zero=True)
    zeta = check_real("damping_ratio", damping_ratio, low=0.0, high=1.0, high_open=True)
    snr = check_real("snr_db", snr_db)
    args = {"output": output, "dt": ts, "payload": payload, "damping_ratio": zeta, "snr_db": snr,
            "chunk": None if chunk is None else check_int("chunk", chunk, low=1)}
    for name, value in (("neurons", neurons), ("delays", delays), ("epochs", epochs),
                        ("parallel_epochs", parallel_epochs)):
        args[name] = check_int(name, value, low=1)
    args["seed"] = check_int("seed", seed, low=0)
    kw = dict(dt=ts, payload=payload, damping_ratio=zeta, snr_db=snr, output=output)
    recs = {"estimation": ident.identification_record("prbs", 10.0, seed=0, **kw),
            "chirp": ident.identification_record("chirp", 5.0, seed=1, **kw),
            "bang_bang": ident.identification_record("bang_bang", 5.0, seed=2, **kw)}
    est = recs["estimation"]
    su, sy = float(np.max(np.abs(est.u))), float(np.max(np.abs(est.y)))

    def network(theta):
        net = NARXModel(args["neurons"], args["delays"], seed=args["seed"], dt=ts)
        net.set_flat(theta)
        net.configure(est.u / su, est.y / sy)  # mapminmax of the normalised record, scaled
        return net.rescaled(su, sy)  # back: the same weights take N m and return SI units

    def train():
        net = NARXModel(args["neurons"], args["delays"], seed=args["seed"])
        train_lm(net, est.u / su, est.y / sy, epochs=args["epochs"], threads=1)
        out = {"series_parallel": net.get_flat().numpy().copy()}
        hist = train_lm(net, est.u / su, est.y / sy, epochs=args["parallel_epochs"], threads=1,
                        mode="parallel", chunk=args["chunk"])
        return {**out, "parallel": net.get_flat().numpy().copy(), "stop": np.array(str(hist.stop))}

    data, _ = cache.load_or_compute("vibration_narx", args, train, depends_on=(__name__,),
                                    libraries=("numpy", "torch"))
    thetas, stop = {k: data[k] for k in ("series_parallel", "parallel")}, str(data["stop"])
    nets = {k: network(v) for k, v in thetas.items()}
    fits = {}
    for k, net in nets.items():
        fits[k] = {}
        for name, rec in recs.items():
            try:
                fits[k][name] = float(fit_percent(rec.y, net.simulate(rec.u)))
            except (ValueError, OverflowError, ArithmeticError):
                fits[k][name] = -math.inf
    return IdentifiedNARX(network=nets["parallel"], output=output, fit_percent=fits,
                          output_range=sy, stop=stop)
