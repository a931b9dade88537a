"""The task on the FD arm, its metrics, and the export of the controllers."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .. import arm_loop
from .._checks import (
    as_signal,
    check_finite,
    check_finite_positive,
    check_increasing,
    check_instance,
    check_memory,
    check_real,
    same_length,
)
from .._progress import bar as progress_bar
from ..params import ArmParameters, payload_grams
from ._common import PAYLOADS
from ._design import ControllerDesign
from ._loops import (
    STABILITY_MARGIN,
    disturbance_attenuation,
    disturbance_response,
    floor_time,
    integrator_time_constant,
    loop_margins,
    modal_damping,
)
from ._models import IdentifiedModels
from ._run import run_task
from ._schedule import ScheduledDesign
from ._task import SlewTask

__all__ = [
    "ChirpCheck",
    "SlewMetrics",
    "chirp_check",
    "evaluate",
    "export_controllers",
    "settling_time",
    "slew_metrics",
    "spectrum",
]


# --- the task on the arm and its metrics ---------------------------------------------------


def settling_time(t, y, final: float, band: float, *, start: float = 0.0, end: float | None = None) -> float:
    """Time from ``start`` after which ``|y - final| <= band`` up to ``end`` (s); inf if never.

    Parameters
    ----------
    t, y : array_like
        Times (s) and the signal.
    final : float
        The value it settles to.
    band : float
        Half-width of the band, > 0.
    start, end : float
        The window (s); ``end`` defaults to the last sample.

    Raises
    ------
    ValueError
        For times that are not strictly increasing, signals of other lengths, a non-finite
        ``final`` or window, or a ``band`` that is not positive.
    """
    t = check_increasing("t", as_signal("t", t))
    y = as_signal("y", y)
    same_length(t=t, y=y)
    final = check_finite("final", final)
    band = check_finite_positive("band", band)
    start = check_finite("start", start)
    end = t[-1] if end is None else check_finite("end", end)
    if end < start:
        raise ValueError(f"end must be at or after start = {start!r} s, got {end!r}")
    keep = (t >= start) & (t <= end)
    tt, out = t[keep], np.abs(y[keep] - final) > band
    if not out.any():
        return 0.0
    last = int(np.nonzero(out)[0][-1])
    if last == len(tt) - 1:
        return math.inf
    return float(tt[last + 1] - start)


def spectrum(t, y, *, start: float, end: float, resolution_hz: float = 0.05):
    """The amplitude spectrum ``|FFT|`` of ``y`` on ``[start, end)``, zero-padded to ``resolution_hz``.

    Returns ``(f, amplitude)`` (Hz, units of ``y`` times s).
    """
    t = as_signal("t", t, min_length=2)
    y = as_signal("y", y, min_length=2)
    same_length(t=t, y=y)
    check_increasing("t", t)
    start = check_finite("start", start)
    end = check_real("end", end, low=start, low_open=True)
    resolution_hz = check_finite_positive("resolution_hz", resolution_hz)
    dt = t[1] - t[0]
    seg = y[(t >= start) & (t < end)]
    if len(seg) < 2:
        raise ValueError(
            f"start and end must hold at least 2 samples of t in [{float(t[0])!r}, {float(t[-1])!r}] s, "
            f"got [{start!r}, {end!r}) with {len(seg)}"
        )
    n_fft = 1.0 / (resolution_hz * dt)
    check_memory("resolution_hz", resolution_hz, 40.0 * n_fft, f"an FFT of {n_fft:.3g} points")
    n = max(len(seg), int(round(n_fft)))
    amp = np.abs(np.fft.rfft(seg - seg.mean(), n)) * dt
    return np.fft.rfftfreq(n, dt), amp


@dataclass(frozen=True)
class SlewMetrics:
    """The metrics of one run of the task (:func:`slew_metrics`).

    Attributes
    ----------
    settling_time : float
        From the slew's start until the tip displacement stays within ``settle_band`` of the
        slew (s), up to the disturbance step; inf if it never does.
    residual_rms : float
        RMS of the tip deflection over the ``window`` after the command ends (m).
    peak_torque : float
        Largest ``|torque_applied|`` during the slew, before the disturbances (N m).
    peak_commanded : float
        Largest ``|torque_commanded|`` then (N m): above the limit, the drive saturated.
    saturated_fraction : float
        Fraction of those samples at the limit.
    peak_torque_disturbance : float
        Largest ``|torque_commanded|`` after the disturbance step (N m).
    attenuation_db : numpy.ndarray
        Modes 1-3: peak of the tip-deflection spectrum near each mode, uncontrolled bang-bang
        over this run (dB; positive is less vibration).
    disturbance_peak : float
        Largest tip-displacement excursion from the slew's end point after the step (m).
    finite : bool
        The run stayed bounded.
    """

    settling_time: float
    residual_rms: float
    peak_torque: float
    peak_commanded: float
    saturated_fraction: float
    peak_torque_disturbance: float
    attenuation_db: np.ndarray
    disturbance_peak: float
    finite: bool


def slew_metrics(
    result, design: ControllerDesign, task: SlewTask, reference_spectrum=None, mode_hz=None
) -> SlewMetrics:
    """Measure one run (a :class:`flexarm.arm_loop.LoopResult`) of ``design`` on ``task``.

    ``reference_spectrum`` is ``(f, amplitude)`` of the uncontrolled bang-bang's tip
    deflection at the same payload (:func:`spectrum` over ``[0, step_time)``); ``mode_hz``
    the arm's modes 1-3 there (Hz), around which the peaks are compared (+-1 Hz). Both None:
    ``attenuation_db`` is nan. That spectral ratio compares different manoeuvres (a design
    that does not slew scores high); :func:`evaluate` reports
    :func:`disturbance_attenuation` instead, the same excitation for every design.
    """
    from ..pid import attenuation_db

    check_instance("result", result, arm_loop.LoopResult)
    check_instance("design", design, ControllerDesign)
    check_instance("task", task, SlewTask)
    if reference_spectrum is not None and (
        not isinstance(reference_spectrum, tuple | list) or len(reference_spectrum) != 2
    ):
        raise ValueError(
            "reference_spectrum must be a pair (f, amplitude) from spectrum(), "
            f"got {type(reference_spectrum).__name__}"
        )
    t = result.t
    w, d = result.clean.tip_displacement, result.clean.tip_deflection
    finite = bool(np.all(np.isfinite(w)) and np.max(np.abs(w)) < 1e3)
    final = result.params.length * task.angle
    settle = settling_time(t, w, final, task.settle_band * final, start=task.start, end=task.step_time - 1e-9)
    win = (t >= design.command_end) & (t < design.command_end + task.window)
    rms = float(np.sqrt(np.mean(d[win] ** 2)))
    if reference_spectrum is None:
        att = np.full(3, math.nan)
    else:
        f, amp = spectrum(t, d, start=0.0, end=task.step_time)
        att = attenuation_db(f, reference_spectrum[1], amp, mode_hz, half_width=1.0)
    after = t >= task.step_time
    limit = result.settings.torque_limit
    slew = ~after
    return SlewMetrics(
        settling_time=settle,
        residual_rms=rms,
        peak_torque=float(np.max(np.abs(result.torque_applied[slew]))),
        peak_commanded=float(np.max(np.abs(result.torque_commanded[slew]))),
        saturated_fraction=float(np.mean(np.abs(result.torque_applied[slew]) >= limit * (1 - 1e-12))),
        peak_torque_disturbance=float(np.max(np.abs(result.torque_commanded[after]))),
        attenuation_db=att,
        disturbance_peak=float(np.max(np.abs(w[after] - final))),
        finite=finite,
    )


def _check_designs(designs, need=()):
    """Raise ``ValueError`` unless ``designs`` maps names to :class:`ControllerDesign` (with the
    names in ``need``)."""
    check_instance("designs", designs, dict, "a dict of name -> ControllerDesign")
    for name, des in designs.items():
        check_instance(f"designs[{name!r}]", des, ControllerDesign)
    missing = [n for n in need if n not in designs]
    if missing:
        raise ValueError(
            f"designs must hold {missing!r} (as design_controllers returns), got {list(designs)!r}"
        )


def evaluate(
    designs: dict,
    models: IdentifiedModels,
    task: SlewTask | None = None,
    *,
    payloads=PAYLOADS,
    damping_ratio: float = 0.01,
    settings: arm_loop.LoopSettings | None = None,
    scheduled: dict | None = None,
    n_jobs: int = 1,
    progress: bool = True,
):
    """Every design at every payload on the FD arm: the task's metrics, vibration control, stability.

    Parameters
    ----------
    designs : dict
        Name -> :class:`ControllerDesign`, fixed designs meant for every payload; must hold
        ``"bang_bang"``.
    models : IdentifiedModels
        The model the fixed designs were designed on (the model-side margins).
    task : SlewTask, optional
        The task (default ``SlewTask()``).
    payloads : iterable of float
        Tip masses (kg).
    damping_ratio : float
        The arm's modal damping.
    settings : LoopSettings, optional
        The loop.
    scheduled : dict, optional
        Name -> :class:`ScheduledDesign`: at each payload its design comes from the payload
        estimated on a first slew (and, for a minimum-time one, so does its task).
    n_jobs : int
        Payloads evaluated in parallel through :class:`joblib.Parallel` (its backend: the
        default process pool, or dask within ``joblib.parallel_config("dask")`` where a cluster
        is given).
    progress : bool
        Show a tqdm text bar over the payloads.

    Returns
    -------
    table : pandas.DataFrame
        One row per (design, payload in g), with ``settling_time`` (s, from the slew's start,
        2 % of the slew at the tip), ``floor_time`` (:func:`floor_time` of the arm's
        inertia at that payload) and ``settling_ratio``, ``slew_duration``,
        ``shaper_length``, ``residual_rms`` (m), ``peak_torque`` and ``peak_commanded``
        during the slew and ``peak_torque_disturbance`` after the step (the tap included)
        (N m), ``load_step_error`` (rad: the hub's mean offset from the slew angle over the
        last 0.2 s of the run, after the load step and the tap), ``disturbance_peak`` (m),
        ``zeta_mode1..3`` (:func:`modal_damping`), ``att_mode1..3``
        (:func:`disturbance_attenuation`, dB), ``spectral_radius``,
        ``integrator_time_constant`` (:func:`integrator_time_constant`, s), ``stable``
        (spectral radius below ``1 - STABILITY_MARGIN`` and a bounded run),
        ``gain_margin_arm_db`` and ``phase_margin_arm_deg`` (:func:`loop_margins` on the FD
        arm at that payload), ``gain_margin_db`` and ``phase_margin_deg`` (on the identified
        model the design used), ``payload_estimate_g`` (scheduled designs; nan otherwise).
    runs : dict
        ``(name, payload) -> LoopResult``, the payload (kg) as given in ``payloads``.
    """
    import pandas as pd
    from joblib import Parallel, delayed

    from .._checks import check_bool, check_int

    _check_designs(designs, need=("bang_bang",))
    check_instance("models", models, IdentifiedModels)
    task = SlewTask() if task is None else check_instance("task", task, SlewTask)
    settings = arm_loop.LoopSettings() if settings is None else settings
    check_instance("settings", settings, arm_loop.LoopSettings)
    if isinstance(payloads, str | bytes) or not hasattr(payloads, "__iter__"):
        raise ValueError(f"payloads must be an iterable of tip masses (kg), got {payloads!r:.60}")
    payloads = [check_finite_positive(f"payloads[{i}]", p, allow_zero=True) for i, p in enumerate(payloads)]
    if not payloads:
        raise ValueError("payloads must hold at least one tip mass (kg), got none")
    damping_ratio = check_real("damping_ratio", damping_ratio, low=0.0, high=1.0, high_open=True)
    scheduled = {} if scheduled is None else scheduled
    if not isinstance(scheduled, dict):
        raise ValueError(
            f"scheduled must be a dict of name -> ScheduledDesign, got {type(scheduled).__name__}"
        )
    for name, sch in scheduled.items():
        check_instance(f"scheduled[{name!r}]", sch, ScheduledDesign)
    clash = sorted(set(scheduled) & set(designs))
    if clash:
        raise ValueError(f"scheduled and designs must not share names, got {clash!r} in both")
    n_jobs = check_int("n_jobs", n_jobs, low=-1)
    progress = check_bool("progress", progress)
    margins = {
        name: (math.nan, math.nan)
        if des.controller is None
        else loop_margins(des.controller, des.inputs, models)
        for name, des in designs.items()
    }
    work = delayed(_evaluate_payload)
    args = (designs, scheduled, margins, task, damping_ratio, settings)
    with progress_bar(progress, len(payloads), "payloads") as bar:
        if n_jobs == 1:
            done = (_evaluate_payload(*args, p) for p in payloads)
        else:
            done = Parallel(n_jobs=n_jobs, return_as="generator")(work(*args, p) for p in payloads)
        parts = []
        for part in done:  # in the order of payloads
            parts.append(part)
            bar.update()
    rows, runs = [], {}
    for r, ru in parts:
        rows += r
        runs.update(ru)
    table = pd.DataFrame(rows)
    order = {n: i for i, n in enumerate([*designs, *scheduled])}
    table = table.sort_values(
        ["controller", "payload_g"],
        key=lambda c: c.map(order) if c.name == "controller" else c,
        kind="stable",
    ).reset_index(drop=True)
    return table, runs


def _evaluate_payload(designs, scheduled, margins, task, damping_ratio, settings, payload):
    """The rows and runs of one payload (see :func:`evaluate`)."""
    params = ArmParameters(payload=payload, damping_ratio=damping_ratio)
    grams = payload_grams(payload)
    floor = floor_time(task.angle, params.total_inertia, settings.torque_limit)
    rows, runs = [], {}
    entries = [(name, des, task, math.nan, margins[name]) for name, des in designs.items()]
    for name, sch in scheduled.items():
        des, tsk = sch.for_payload(payload, task, damping_ratio=damping_ratio, settings=settings)
        model = sch.family.models[
            int(np.argmin(np.abs(sch.family.inertias - des.parameters["inertia_estimate"])))
        ]
        entries.append(
            (
                name,
                des,
                tsk,
                des.parameters["payload_estimate"],
                loop_margins(des.controller, des.inputs, model),
            )
        )
    for name, des, tsk, estimate, model_margins in entries:
        res = run_task(des, tsk, payload=payload, damping_ratio=damping_ratio, settings=settings)
        runs[(name, payload)] = res
        m = slew_metrics(res, des, tsk, None, None)
        if des.controller is None:
            zeta, rho, poles = modal_damping(None, (), params, settings)
            att = disturbance_attenuation(None, (), params, settings)
            gm, pm = math.nan, math.nan
            rho = 1.0  # the free rigid body
        else:
            zeta, rho, poles = modal_damping(des.controller, des.inputs, params, settings)
            att = disturbance_attenuation(des.controller, des.inputs, params, settings)
            gm, pm = loop_margins(des.controller, des.inputs, params=params, settings=settings)
        t = res.t
        hold = t >= t[-1] - 0.2
        rows.append(
            {
                "controller": name,
                "kind": des.kind,
                "payload_g": grams,
                "settling_time": m.settling_time,
                "floor_time": floor,
                "settling_ratio": m.settling_time / floor,
                "slew_duration": tsk.duration,
                "shaper_length": float(des.parameters.get("shaper_length", 0.0)),
                "residual_rms": m.residual_rms,
                "peak_torque": m.peak_torque,
                "peak_commanded": m.peak_commanded,
                "saturated_fraction": m.saturated_fraction,
                "peak_torque_disturbance": m.peak_torque_disturbance,
                "load_step_error": float(abs(np.mean(res.clean.hub_angle[hold]) - tsk.angle)),
                "disturbance_peak": m.disturbance_peak,
                "zeta_mode1": zeta[0],
                "zeta_mode2": zeta[1],
                "zeta_mode3": zeta[2],
                "att_mode1": att[0],
                "att_mode2": att[1],
                "att_mode3": att[2],
                "spectral_radius": rho,
                "integrator_time_constant": integrator_time_constant(poles, settings.dt),
                "stable": bool(rho < 1.0 - STABILITY_MARGIN and m.finite),
                "gain_margin_arm_db": gm,
                "phase_margin_arm_deg": pm,
                "gain_margin_db": model_margins[0],
                "phase_margin_deg": model_margins[1],
                "payload_estimate_g": estimate * 1000,
            }
        )
    return rows, runs


def _linear(controller, inputs, ts) -> dict:
    lin = arm_loop.linear_controller(controller, inputs, ts)
    return {
        "A": np.asarray(lin.A).tolist(),
        "B": np.asarray(lin.B).tolist(),
        "C": np.asarray(lin.C).tolist(),
        "D": np.asarray(lin.D).tolist(),
        "dt": float(lin.dt),
        "inputs": list(inputs),
        "output": "torque",
    }


def export_controllers(
    designs: dict,
    settings: arm_loop.LoopSettings | None = None,
    damping_ratio: float = 0.01,
    scheduled: dict | None = None,
) -> dict:
    """The results file of notebook 10: every controller as the linear system the loop runs.

    Returns
    -------
    dict
        ``dt``, ``torque_limit``, ``damping_ratio``, ``controllers``: name ->
        ``A``, ``B``, ``C``, ``D`` (lists), ``dt``, ``inputs`` (ordered names) and ``output``
        (``"torque"``), from :func:`flexarm.arm_loop.linear_controller` (saturation aside), the
        fixed designs, each meant for every payload (open-loop designs have no controller and
        are left out); and ``scheduled``: name -> one such entry per grid payload of the
        :class:`ScheduledDesign`'s family, with ``payload`` (kg, the design payload), the
        controller it runs at that payload's identified inertia.
    """
    _check_designs(designs)
    settings = arm_loop.LoopSettings() if settings is None else settings
    check_instance("settings", settings, arm_loop.LoopSettings)
    damping_ratio = check_real("damping_ratio", damping_ratio, low=0.0, high=1.0, high_open=True)
    scheduled = {} if scheduled is None else scheduled
    ts = settings.dt
    out = {
        name: _linear(des.controller, des.inputs, ts)
        for name, des in designs.items()
        if des.controller is not None
    }
    sched = {}
    for name, sch in scheduled.items():
        check_instance(f"scheduled[{name!r}]", sch, ScheduledDesign)
        entries = []
        for payload, j in zip(sch.family.payloads, sch.family.inertias, strict=True):
            des = sch.family.design(float(j), settings=settings, shaper=sch.shaper, name=name)
            entries.append({"payload": float(payload), **_linear(des.controller, des.inputs, ts)})
        sched[name] = entries
    return {
        "dt": ts,
        "torque_limit": settings.torque_limit,
        "damping_ratio": damping_ratio,
        "controllers": out,
        "scheduled": sched,
    }


@dataclass(frozen=True)
class ChirpCheck:
    """The linear disturbance response against one measured on the saturating loop (:func:`chirp_check`).

    Attributes
    ----------
    f : numpy.ndarray
        Frequencies (Hz) within the chirp's band.
    measured : numpy.ndarray
        ``|tip deflection / hub load torque|`` estimated from the run (m per N m): Welch's
        cross- over auto-spectrum (H1, :func:`scipy.signal.csd`).
    predicted : numpy.ndarray
        The same from :func:`disturbance_response` (the linear loop around
        :func:`flexarm.arm_loop.arm_state_space`).
    peak_torque : float
        Largest applied torque of the run (N m): below the limit, the drive never saturated.
    """

    f: np.ndarray
    measured: np.ndarray
    predicted: np.ndarray
    peak_torque: float


def chirp_check(
    design: ControllerDesign,
    params: ArmParameters,
    *,
    settings: arm_loop.LoopSettings | None = None,
    amplitude: float = 0.02,
    band_hz=(2.0, 80.0),
    duration: float = 40.0,
    segment: float = 4.0,
) -> ChirpCheck:
    """Measure the hub-torque -> tip-deflection response on the nonlinear loop with a small chirp.

    The design's controller runs at rest (reference 0) on :func:`flexarm.arm_loop.simulate`,
    with its noisy sensors and the saturating drive, and a linear chirp of ``amplitude`` N m
    sweeping ``band_hz`` over ``duration`` s is added at the hub torque (through the
    feed-forward input, which enters where a hub load does, before the saturation: the run
    reports the peak torque, so a saturated run would show). The response is estimated by
    Welch's method on ``segment``-s windows and compared with the linear prediction.
    """
    from scipy import signal

    check_instance("design", design, ControllerDesign)
    settings = arm_loop.LoopSettings() if settings is None else settings
    amplitude = check_finite_positive("amplitude", amplitude)
    duration = check_finite_positive("duration", duration)
    segment = check_real("segment", segment, low=0.0, high=duration, low_open=True)
    f0, f1 = (check_finite_positive(f"band_hz[{i}]", b) for i, b in enumerate(band_hz))
    if not f0 < f1 < 0.5 / settings.dt:
        raise ValueError(
            f"band_hz must rise within (0, Nyquist = {0.5 / settings.dt:g}) Hz, got {band_hz!r}"
        )
    ts = settings.dt
    n = round(duration / ts)
    t = np.arange(n) * ts
    chirp = amplitude * signal.chirp(t, f0, duration, f1)
    res = arm_loop.simulate(
        design.controller,
        duration,
        inputs=design.inputs or None,
        reference=0.0,
        feedforward=chirp,
        params=params,
        settings=settings,
        anti_windup_gain=design.anti_windup_gain,
    )
    nper = round(segment / ts)
    f, pxy = signal.csd(chirp, res.clean.tip_deflection, fs=1 / ts, nperseg=nper)
    _, pxx = signal.welch(chirp, fs=1 / ts, nperseg=nper)
    keep = (f >= f0) & (f <= f1)
    predicted = np.abs(
        disturbance_response(design.controller, design.inputs, params, 2 * np.pi * f[keep], settings=settings)
    )
    return ChirpCheck(
        f[keep], np.abs(pxy[keep] / pxx[keep]), predicted, float(np.max(np.abs(res.torque_applied)))
    )
