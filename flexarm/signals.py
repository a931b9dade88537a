"""Test signals of the paper: bang-bang torque, step, Simulink's Repeating Sequence, normalisation."""

from __future__ import annotations

import numpy as np

from ._checks import as_signal, check_finite, check_finite_positive, check_int

__all__ = ["bang_bang", "disturbance_set", "normalize", "repeating_sequence", "step", "time_vector"]


def time_vector(n_samples: int, dt: float) -> np.ndarray:
    """Sample times ``k*dt`` for ``k = 0 .. n_samples-1`` (s)."""
    n = check_int("n_samples", n_samples, low=1)
    return np.arange(n) * check_finite_positive("dt", dt)


def bang_bang(
    t,
    amplitude: float = 0.3,
    t_start: float = 0.0,
    t_switch: float = 0.3,
    t_stop: float = 0.6,
) -> np.ndarray:
    """A bang-bang torque: ``+amplitude`` on [t_start, t_switch), ``-amplitude`` on
    [t_switch, t_stop), zero elsewhere.

    Parameters
    ----------
    t : array_like
        Sample times (s), 1-D.
    amplitude : float
        Torque of each pulse (N m); any finite real.
    t_start, t_switch, t_stop : float
        Switching times (s), with ``t_start <= t_switch <= t_stop``.

    Returns
    -------
    numpy.ndarray
        The torque at ``t`` (N m).

    Raises
    ------
    ValueError
        If a time is not finite, or the switching times are out of order.

    Notes
    -----
    The paper's Fig. 4: equal and opposite pulses, so that the net angular impulse is zero and
    the rigid arm comes to rest (a rest-to-rest manoeuvre) with only the elastic vibration left.
    """
    t = as_signal("t", t)
    a = check_finite("amplitude", amplitude)
    t0, t1, t2 = (
        check_finite(n, v) for n, v in [("t_start", t_start), ("t_switch", t_switch), ("t_stop", t_stop)]
    )
    if t1 < t0:
        raise ValueError(
            f"t_switch must be >= t_start = {t0!r} (the positive pulse would last {t1 - t0!r} s), got {t1!r}"
        )
    if t2 < t1:
        raise ValueError(
            f"t_stop must be >= t_switch = {t1!r} (the negative pulse would last {t2 - t1!r} s), got {t2!r}"
        )
    out = np.zeros_like(t)
    out[(t >= t0) & (t < t1)] = a
    out[(t >= t1) & (t < t2)] = -a
    return out


def step(t, amplitude: float = 1.0, t_step: float = 0.0, initial: float = 0.0) -> np.ndarray:
    """A step from ``initial`` to ``amplitude`` at ``t_step`` (inclusive), like Simulink's Step."""
    t = as_signal("t", t)
    a, ts, y0 = (
        check_finite(n, v) for n, v in [("amplitude", amplitude), ("t_step", t_step), ("initial", initial)]
    )
    return np.where(t >= ts, a, y0)


def repeating_sequence(t, times, values) -> np.ndarray:
    """Simulink's Repeating Sequence: linear interpolation through ``(times, values)``,
    repeated with period ``times[-1] - times[0]``.

    Parameters
    ----------
    t : array_like
        Sample times (s), 1-D.
    times : array_like
        Breakpoint times (s), non-decreasing (a repeated time makes a jump), at least two,
        spanning a positive period.
    values : array_like
        Output at each breakpoint, the same length as ``times``.

    Returns
    -------
    numpy.ndarray
        The signal at ``t``.

    Raises
    ------
    ValueError
        For empty or mismatched pairs, decreasing times, or a zero period.

    Examples
    --------
    A sawtooth of period 2 s (the Simulink block's default pairs [0 2], [0 2]):

    >>> repeating_sequence([0.0, 1.0, 2.5], [0, 2], [0, 2])
    array([0. , 1. , 0.5])
    """
    t = as_signal("t", t)
    times = as_signal("times", times, min_length=2)
    values = as_signal("values", values, min_length=2)
    if len(times) != len(values):
        raise ValueError(f"times and values must pair up: times has {len(times)}, values has {len(values)}")
    steps = np.diff(times)
    if (steps < 0).any():
        i = int(np.argmax(steps < 0))
        raise ValueError(
            f"times must be non-decreasing, got times[{i}]={float(times[i])!r} "
            f"> times[{i + 1}]={float(times[i + 1])!r}"
        )
    period = float(times[-1] - times[0])
    if period <= 0:
        raise ValueError(f"times must span a positive period, got times[-1] - times[0] = {period!r}")
    phase = times[0] + np.mod(t - times[0], period)
    return np.interp(phase, times, values)


def normalize(x) -> tuple[np.ndarray, float]:
    """Scale a signal into [-1, 1] by its largest magnitude; return ``(x / scale, scale)``.

    A pure scaling (no offset) keeps zero at zero, so a linear model without an intercept
    (the ARX model of Eq. 8) stays linear in the normalised units; undo it with ``x_n * scale``.

    Raises
    ------
    ValueError
        If ``x`` is empty, not finite, or identically zero (nothing to scale by).
    """
    x = as_signal("x", x)
    scale = float(np.max(np.abs(x)))
    if scale == 0.0:
        raise ValueError("x must not be identically zero: its scale max|x| is 0")
    return x / scale, scale


def disturbance_set(
    t,
    *,
    step_amplitude: float,
    step_time: float,
    sequence_times,
    sequence_values,
    sequence_start: float,
) -> dict[str, np.ndarray]:
    """The two output disturbances of the paper's Section 4 (Figs. 14, 17, 20): a step, and
    Simulink's Repeating Sequence switched on at ``sequence_start``.

    Parameters
    ----------
    t : array_like
        Sample times (s), 1-D.
    step_amplitude : float
        Height of the step disturbance (output units).
    step_time : float
        Time of the step (s), inclusive.
    sequence_times, sequence_values : array_like
        One period of the repeating sequence (s, and output units), as
        :func:`repeating_sequence` takes them.
    sequence_start : float
        Time (s) from which the sequence acts (inclusive); it is zero before. The sequence keeps
        the phase of ``sequence_times`` (it is not restarted at ``sequence_start``), as a
        Repeating Sequence block behind a switch would.

    Returns
    -------
    dict of str to numpy.ndarray
        ``"step disturbance"`` and ``"repeating sequence"``, each the length of ``t``.

    Raises
    ------
    ValueError
        For a bad ``t``, a non-finite amplitude or time, or a bad sequence (see
        :func:`repeating_sequence`).

    Examples
    --------
    A sawtooth of period 0.5 s switched on at 1 s, and a step of 0.2 at 1 s:

    >>> d = disturbance_set([0.25, 0.75, 1.0, 1.25], step_amplitude=0.2, step_time=1.0,
    ...                     sequence_times=[0, 0.5], sequence_values=[0, 1], sequence_start=1.0)
    >>> d["step disturbance"]
    array([0. , 0. , 0.2, 0.2])
    >>> d["repeating sequence"]
    array([0. , 0. , 0. , 0.5])
    """
    t = as_signal("t", t)
    start = check_finite("sequence_start", sequence_start)
    amplitude = check_finite("step_amplitude", step_amplitude)
    t_step = check_finite("step_time", step_time)
    sequence = repeating_sequence(t, sequence_times, sequence_values)
    return {
        "step disturbance": step(t, amplitude, t_step),
        "repeating sequence": np.where(t >= start, sequence, 0.0),
    }
