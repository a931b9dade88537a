"""A laboratory identification experiment on the FD arm: excitation, weak stabiliser, sensors.

Beyond the paper. The paper identifies the arm from a noise-free, undamped record
sampled at the solver's 0.04 ms. A lab instead samples the sensors at a controller's rate,
through anti-alias filters, with noise, while the arm moves under an excitation it can
survive. :func:`identification_record` simulates that experiment:

* **The arm.** :func:`flexarm.fd.simulate` at its own fine step ``fd_step`` (an integer
  fraction of ``dt``, at most 0.1 ms and half the stability limit), with modal
  damping ``damping_ratio`` (:class:`flexarm.params.ArmParameters`).
* **The experiment.** Torque to tip displacement or hub angle holds the rigid-body double
  integrator: an open-loop PRBS makes the arm wander off (in a lab, into its end stops). The
  experiment therefore runs under a *weak stabilising PD on the hub angle*, as a lab would:
  ``tau_k = r_k - K_p theta_k - K_d v_k``, computed at the sample rate from the encoder and
  held over the sample (ZOH), with the rate ``v_k`` the backward difference
  ``(theta_k - theta_{k-1}) / T_s`` through a first-order low-pass at 100 Hz. Its gains place
  the rigid-body mode at 0.5 Hz with damping ratio 0.7 (``K_p = J pi^2``,
  ``K_d = 2 0.7 J pi``, ``J`` the rigid inertia), far below the first flexible mode
  (9-12 Hz), so the PD hardly touches the vibration. A stiffer loop would not do: at 1 Hz
  the sampled derivative's lag (about ``omega T_s``) feeds energy into the bending modes
  of the 100 g arm (at 1 ms its 289 Hz mode rings up until it dominates the record). The
  closed loop's poles are checked before the record is made (:func:`closed_loop_matrices`).
  The identification input ``u`` is the torque actually applied at the hub,
  PD included (a lab logs the motor current); ``r`` is the injected excitation.
  The encoder is taken as exact (its resolution is far below the noise floor), so the
  measurement noise on ``y`` does not enter the loop: ``u`` is independent of that noise
  and open-loop estimators stay consistent. ``stabilizer=None`` runs open loop.
* **The sensors.** Each output is low-pass filtered *causally* at the fine step by a
  4th-order Butterworth at 0.4 times the sampling rate (an analogue anti-alias filter: its
  small phase lag below the third mode is part of the data, as in a lab), sampled every
  ``dt``, and white Gaussian noise is added at ``snr_db`` (seeded).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache

import numpy as np
from scipy import signal

from .. import fd, modes
from .._checks import (
    check_choice,
    check_finite_positive,
    check_instance,
    check_int,
    check_memory,
    check_real,
    read_only,
)
from ..params import ArmParameters

__all__ = [
    "EXCITATIONS",
    "PD_RATE_FILTER_HZ",
    "RECORD_OUTPUTS",
    "STABILIZERS",
    "IdentificationRecord",
    "clear_caches",
    "closed_loop_matrices",
    "pd_controller",
    "weak_pd",
    "excitation",
    "identification_record",
]

#: Excitation signals of :func:`excitation`.
EXCITATIONS = ("prbs", "multisine", "chirp", "bang_bang")

#: Sensor outputs :func:`identification_record` can measure, with their SI units.
RECORD_OUTPUTS = {
    "hub_angle": "rad",  # encoder
    "hub_velocity": "rad/s",  # tachometer
    "tip_deflection": "m",  # elastic deflection w(L) - L theta (strain gauges or camera)
    "tip_displacement": "m",  # w(L), Eq. (1)
    "tip_acceleration": "m/s^2",  # accelerometer at the tip, d^2 w(L) / dt^2
}

#: Stabilisers of the experiment: a weak hub-angle PD, or none (open loop).
STABILIZERS = ("pd", None)

#: The closed-loop rigid-body mode the stabilising PD places: 0.5 Hz, damping ratio 0.7.
PD_BANDWIDTH_HZ = 0.5
PD_DAMPING = 0.7
PD_RATE_FILTER_HZ = 100.0  # the low-pass on the PD's rate estimate

#: Anti-alias filter: Butterworth order and cutoff as a fraction of the sampling rate.
ANTI_ALIAS_ORDER = 4
ANTI_ALIAS_CUTOFF = 0.4

#: The excitation band reaches this factor times the third exact resonance.
BAND_FACTOR = 1.5


@dataclass(frozen=True)
class IdentificationRecord:
    """What :func:`identification_record` returns; arrays are read-only, SI units.

    Attributes
    ----------
    t : numpy.ndarray
        Sample times ``k * dt`` (s).
    dt : float
        Sampling period (s).
    u : numpy.ndarray
        Applied hub torque (N m), the stabiliser's share included.
    y : numpy.ndarray
        Measured output (unit ``RECORD_OUTPUTS[output]``), noise included.
    y_clean : numpy.ndarray
        The same output before the noise was added (anti-alias filtered and sampled).
    r : numpy.ndarray
        The injected excitation torque (N m); ``u = r`` without a stabiliser.
    excitation : str
        One of :data:`EXCITATIONS`.
    output : str
        One of :data:`RECORD_OUTPUTS`.
    params : ArmParameters
        The arm simulated (its payload and damping ratio included).
    n_segments : int
        FD segments of the arm.
    fd_step : float
        The solver's fine step (s); ``dt / fd_step`` is an integer.
    band_hz : float
        Upper edge of the excitation band (Hz).
    snr_db : float
        Signal-to-noise ratio ``20 log10(std(y_clean) / noise_std)`` (dB); ``inf``: no noise.
    noise_std : float
        Standard deviation of the added noise (output units).
    stabilizer : str or None
        ``"pd"`` or ``None``.
    kp, kd : float
        PD gains (N m/rad, N m s/rad); 0 without a stabiliser.
    seed : int
        Seed of the excitation's and the noise's random numbers.
    """

    t: np.ndarray
    dt: float
    u: np.ndarray
    y: np.ndarray
    y_clean: np.ndarray
    r: np.ndarray
    excitation: str
    output: str
    params: ArmParameters
    n_segments: int
    fd_step: float
    band_hz: float
    snr_db: float
    noise_std: float
    stabilizer: str | None
    kp: float
    kd: float
    seed: int

    @property
    def n(self) -> int:
        """Number of samples."""
        return len(self.t)

    @property
    def unit(self) -> str:
        """SI unit of ``y``."""
        return RECORD_OUTPUTS[self.output]


def excitation(
    kind: str,
    n_samples: int,
    dt: float,
    *,
    amplitude: float = 0.3,
    band_hz: float = 90.0,
    seed: int = 0,
) -> np.ndarray:
    """An excitation torque (N m) of ``n_samples`` at ``dt``, peak ``amplitude``.

    Parameters
    ----------
    kind : {"prbs", "multisine", "chirp", "bang_bang"}
        * ``"prbs"``: a maximum-length binary sequence of +-``amplitude`` whose clock period
          is the whole number of samples nearest ``1 / (2.5 band_hz)``, so that its spectrum
          is within 3 dB of flat up to about ``1.1 band_hz``; the seed picks the start state.
        * ``"multisine"``: a random-phase multisine (seeded phases) with equal amplitudes at
          every harmonic of ``1 / (n_samples dt)`` up to ``band_hz``, one period
          long, scaled to the peak ``amplitude``.
        * ``"chirp"``: a linear sweep from 0.5 Hz to ``band_hz`` over the record.
        * ``"bang_bang"``: the paper's rest-to-rest manoeuvre (+``amplitude`` for 0.3 s,
          then -``amplitude`` for 0.3 s, from 0.1 s), repeated every 2 s in alternating
          directions. Its spectrum falls off above a few hertz: a validation record.
    n_samples : int
        At least 2.
    dt : float
        Sampling period (s), below ``1 / (2 band_hz)``.
    amplitude : float
        Peak torque (N m), > 0.
    band_hz : float
        Upper edge of the band (Hz), > 0.
    seed : int
        Seed of :func:`numpy.random.default_rng` (PRBS start, multisine phases), >= 0.

    Returns
    -------
    numpy.ndarray

    Raises
    ------
    ValueError
        Naming the argument, the value and the valid range.
    """
    check_choice("kind", kind, EXCITATIONS)
    n = check_int("n_samples", n_samples, low=2)
    # the signal, its time vector and the PRBS or multisine work arrays: about 8 float64 a sample
    check_memory("n_samples", n, 64.0 * n, f"an excitation of {n} samples")
    ts = check_finite_positive("dt", dt)
    a = check_finite_positive("amplitude", amplitude)
    fb = check_finite_positive("band_hz", band_hz)
    seed = check_int("seed", seed, low=0)
    if fb >= 0.5 / ts:
        raise ValueError(
            f"dt must be below 1 / (2 band_hz) = {0.5 / fb:.6g} s to sample the band "
            f"up to {fb:.6g} Hz, got {ts!r}"
        )
    rng = np.random.default_rng(seed)
    t = np.arange(n) * ts
    if kind == "prbs":
        clock = max(1, round(1.0 / (2.5 * fb * ts)))
        chips = -(-n // clock)
        nbits = max(4, math.ceil(math.log2(chips + 1)))
        state = rng.integers(0, 2, nbits)
        state[rng.integers(nbits)] = 1  # an all-zero state would give all zeros
        seq = signal.max_len_seq(nbits, state=state, length=chips)[0]
        return a * (2.0 * np.repeat(seq, clock)[:n] - 1.0)
    if kind == "multisine":
        f0 = 1.0 / (n * ts)
        k = np.arange(1, min(n // 2, int(fb / f0)) + 1)
        if len(k) == 0:
            raise ValueError(
                f"n_samples * dt must be longer than 1 / band_hz = {1 / fb:.6g} s for a "
                f"multisine, got {n * ts!r} s"
            )
        spec = np.zeros(n // 2 + 1, dtype=complex)
        spec[k] = np.exp(2j * np.pi * rng.random(len(k)))
        x = np.fft.irfft(spec, n)
        return a * x / np.max(np.abs(x))
    if kind == "chirp":
        return a * signal.chirp(t, f0=min(0.5, fb / 2), t1=t[-1], f1=fb, method="linear", phi=-90)
    # bang_bang
    period = 2.0
    tt = t + 1e-6 * ts  # switching instants that fall on a sample stay on it despite rounding
    phase = np.mod(tt, period)
    sign = np.where(np.mod(np.floor(tt / period), 2) == 0, 1.0, -1.0)
    out = np.where((phase >= 0.1) & (phase < 0.4), a, 0.0) + np.where((phase >= 0.4) & (phase < 0.7), -a, 0.0)
    return sign * out


def _fd_step(params, n_segments, dt):
    """Fine step: ``dt / m`` for the smallest integer ``m`` giving at most 0.1 ms and
    half the stability limit."""
    target = min(1e-4, 0.5 * fd.max_stable_fd_step(params, n_segments))
    m = max(1, math.ceil(dt / target * (1 - 1e-12)))
    return dt / m, m


def pd_controller(dt: float, kp: float, kd: float):
    """The weak stabilising PD as a discrete state space on ``(reference, hub_angle)``.

    ``tau_k = r_k - K_p theta_k - K_d v_k``, with the rate ``v_k = alpha v_{k-1} + beta
    (theta_k - theta_{k-1})`` through a first-order low-pass at :data:`PD_RATE_FILTER_HZ`
    (``alpha = exp(-2 pi f_c T_s)``, ``beta = (1 - alpha) / T_s``). States ``(theta_{k-1},
    v_{k-1})``; the torque in N m, the reference torque ``r`` added to it.

    Raises
    ------
    ValueError
        For a ``dt`` (s) not finite and positive, or a gain ``kp`` (N m/rad) or ``kd``
        (N m s/rad) not finite and >= 0.
    """
    import control

    dt = check_finite_positive("dt", dt)
    kp = check_finite_positive("kp", kp, allow_zero=True)
    kd = check_finite_positive("kd", kd, allow_zero=True)
    alpha = math.exp(-2 * math.pi * PD_RATE_FILTER_HZ * dt)
    beta = (1.0 - alpha) / dt
    return control.ss(
        [[0.0, 0.0], [-beta, alpha]],
        [[0.0, 1.0], [0.0, beta]],
        [[kd * beta, -kd * alpha]],
        [[1.0, -(kp + kd * beta)]],
        dt,
    )


def weak_pd(params: ArmParameters, dt: float):
    """The weak stabilising hub PD of the lab experiments on ``params``' arm
    (:func:`pd_controller`): bandwidth :data:`PD_BANDWIDTH_HZ` and damping :data:`PD_DAMPING`
    on the inertia the hub drives, the arm's :attr:`~flexarm.params.ArmParameters.total_inertia`
    plus its drive's ``motor_inertia``; on ``(reference, hub_angle)``.

    Raises
    ------
    ValueError
        For ``params`` not an :class:`~flexarm.params.ArmParameters`, or the errors of
        :func:`pd_controller`.
    """
    check_instance("params", params, ArmParameters)
    inertia = params.total_inertia + params.motor_inertia
    wc = 2 * math.pi * PD_BANDWIDTH_HZ
    return pd_controller(dt, inertia * wc**2, 2 * PD_DAMPING * inertia * wc)


def _loop_settings(params, n_segments, dt):
    """The arm loop of the experiment: exact encoder, ideal drive, the fine step of _fd_step."""
    from .. import arm_loop

    h, _ = _fd_step(params, n_segments, dt)
    return arm_loop.LoopSettings(
        dt=dt,
        torque_limit=math.inf,
        fd_step=h,
        n_segments=n_segments,
        noise=arm_loop.SensorNoise.off(),
        anti_windup=False,
    )


def closed_loop_matrices(params: ArmParameters, n_segments: int, dt: float, kp: float, kd: float):
    """The digital PD loop on the FD arm as a sample-rate state-space model ``(A, B, C, D)``.

    From the injected torque ``r_k`` to the applied torque ``tau_k``: the arm of
    :func:`flexarm.arm_loop.arm_state_space` (its modal states, ``m`` fine steps a sample with
    the torque held) closed by :func:`pd_controller`. The loop is stable when every
    eigenvalue of ``A`` lies inside the unit circle, the rigid-body pair included.

    Raises
    ------
    ValueError
        Naming the argument: ``params`` not an ArmParameters, ``n_segments`` not an integer
        >= 4, ``dt`` not finite and positive, ``kp`` or ``kd`` not finite and >= 0.
    """
    from .. import arm_loop

    check_instance("params", params, ArmParameters)
    dt = check_finite_positive("dt", dt)  # before the loop settings check it
    plant = arm_loop.arm_state_space(params, _loop_settings(params, n_segments, dt))
    pd = pd_controller(dt, kp, kd)
    ap, bp, cp = plant.A, plant.B[:, :1], plant.C[:1, :]  # torque in, hub angle out
    ac, bc, cc, dc = pd.A, pd.B, pd.C, pd.D
    a = np.block([[ap + bp * dc[0, 1] @ cp, bp @ cc], [bc[:, 1:] @ cp, ac]])
    b = np.concatenate([bp[:, 0] * dc[0, 0], bc[:, 0]])
    c = np.concatenate([dc[0, 1] * cp[0], cc[0]])
    return a, b, c, float(dc[0, 0])


def _closed_loop_torque(r, params, n_segments, ts, kp, kd):
    """The applied torque of the digital PD loop on the FD arm (:func:`flexarm.arm_loop.simulate`);
    ValueError if the loop is unstable."""
    from .. import arm_loop

    a, *_ = closed_loop_matrices(params, n_segments, ts, kp, kd)
    radius = float(np.max(np.abs(np.linalg.eigvals(a))))
    if radius >= 1.0 and params.payload > 0:  # the PD is tuned to the total inertia
        raise ValueError(
            f"payload={params.payload!r} kg leaves the stabilising PD loop unstable at dt={ts!r} s "
            f"(largest closed-loop pole modulus {radius:.6g}); use a smaller payload, a shorter dt "
            "or stabilizer=None"
        )
    if radius >= 1.0:
        raise ValueError(
            f"dt={ts!r} s leaves the stabilising PD loop unstable for this arm (largest "
            f"closed-loop pole modulus {radius:.6g}); use a shorter dt or stabilizer=None"
        )
    res = arm_loop.simulate(
        pd_controller(ts, kp, kd),
        len(r) * ts,
        inputs=("reference", "hub_angle"),
        reference=r,
        params=params,
        settings=_loop_settings(params, n_segments, ts),
    )
    return np.array(res.torque_applied)


def _sensor(sim, output, h):
    """The output signal at the fine step (SI)."""
    if output == "hub_velocity":
        return np.gradient(sim.hub_angle, h)
    if output == "tip_acceleration":
        w = sim.tip_displacement
        acc = np.zeros_like(w)
        acc[1:-1] = (w[2:] - 2.0 * w[1:-1] + w[:-2]) / (h * h)
        acc[-1] = acc[-2]
        return acc
    return getattr(sim, output)


def identification_record(
    excitation: str,
    duration: float,
    *,
    dt: float = 1e-3,
    amplitude: float = 0.3,
    snr_db: float = 40.0,
    payload: float = 0.0,
    damping_ratio: float = 0.01,
    output: str = "tip_deflection",
    seed: int = 0,
    stabilizer: str | None = "pd",
    n_segments: int = 20,
) -> IdentificationRecord:
    """A laboratory identification record of the FD arm (see the module docstring).

    Parameters
    ----------
    excitation : {"prbs", "multisine", "chirp", "bang_bang"}
        The injected torque, see :func:`excitation`; its band reaches 1.5 times the third
        exact resonance of the arm (:func:`flexarm.modes.natural_frequencies`).
    duration : float
        Record length (s), > 0, at least two samples.
    dt : float
        Sampling period (s) of the sensors and the stabiliser, > 0 and below half the period
        of the band's upper edge.
    amplitude : float
        Peak excitation torque (N m), > 0.
    snr_db : float
        Output signal-to-noise ratio (dB), any real; ``inf`` for no noise.
    payload : float
        Tip mass (kg), >= 0.
    damping_ratio : float
        Modal damping ratio of every flexible mode, in [0, 1).
    output : str
        One of :data:`RECORD_OUTPUTS`.
    seed : int
        Seed (>= 0) of the excitation and the noise.
    stabilizer : {"pd", None}
        The weak hub-angle PD of the module docstring, or open loop.
    n_segments : int
        FD segments (>= 4).

    Returns
    -------
    IdentificationRecord
        Cached per argument set.

    Raises
    ------
    ValueError
        Naming the argument, the value received and the valid range.
    """
    check_choice("excitation", excitation, EXCITATIONS)
    check_choice("output", output, RECORD_OUTPUTS)
    check_choice("stabilizer", stabilizer, STABILIZERS)
    duration = check_finite_positive("duration", duration)
    ts = check_finite_positive("dt", dt)
    amplitude = check_finite_positive("amplitude", amplitude)
    snr = check_real("snr_db", snr_db, low=-math.inf, low_open=True)
    payload = check_finite_positive("payload", payload, allow_zero=True)
    zeta = check_real("damping_ratio", damping_ratio, low=0.0, high=1.0, high_open=True)
    seed = check_int("seed", seed, low=0)
    n_segments = check_int("n_segments", n_segments, low=4)
    n = round(duration / ts)
    if n < 2:
        raise ValueError(f"duration must hold at least 2 samples of {ts!r} s, got {duration!r} s")
    _, m = _fd_step(ArmParameters(payload=payload, damping_ratio=zeta), n_segments, ts)
    # per sample: the record's five arrays, the loop's (arm_loop.simulate, about 40), and m FD
    # steps of the simulation, its sensor and anti-alias filter (about 8 float64 each)
    check_memory("duration", duration, 8.0 * n * (48 + 8 * m), f"{n} samples of {m} FD steps")
    return _record(excitation, n, ts, amplitude, snr, payload, zeta, output, seed, stabilizer, n_segments)


def clear_caches() -> None:
    """Forget the records :func:`identification_record` keeps (the next call simulates anew)."""
    _record.cache_clear()


@lru_cache(maxsize=32)
def _record(kind, n, ts, amplitude, snr, payload, zeta, output, seed, stabilizer, n_segments):
    params = ArmParameters(payload=payload, damping_ratio=zeta)
    band = BAND_FACTOR * float(modes.natural_frequencies(params, 3)[-1])
    rng = np.random.default_rng(seed)
    r = excitation(kind, n, ts, amplitude=amplitude, band_hz=band, seed=int(rng.integers(2**31)))
    h, m = _fd_step(params, n_segments, ts)
    if stabilizer == "pd":
        inertia = params.total_inertia
        wc = 2 * np.pi * PD_BANDWIDTH_HZ
        kp, kd = inertia * wc**2, 2 * PD_DAMPING * inertia * wc
        u = _closed_loop_torque(r, params, n_segments, ts, kp, kd)
    else:
        kp = kd = 0.0
        u = r.copy()
    with np.errstate(over="ignore", invalid="ignore"):  # an out-of-range record is named below
        sim = fd.simulate(np.repeat(u, m), h, params, n_segments)
        sos = signal.butter(ANTI_ALIAS_ORDER, ANTI_ALIAS_CUTOFF / ts, fs=1.0 / h, output="sos")
        y_clean = signal.sosfilt(sos, _sensor(sim, output, h))[::m].copy()
        noise_std = 0.0 if math.isinf(snr) else float(np.std(y_clean)) * 10.0 ** (-snr / 20.0)
        y = y_clean + noise_std * rng.standard_normal(n) if noise_std > 0 else y_clean.copy()
    if not (np.all(np.isfinite(y)) and math.isfinite(noise_std)):
        raise ValueError(
            f"amplitude={amplitude!r} N m drives the record of {output} beyond the float range (its "
            f"largest |y| or its noise level is not finite); the arm is linear: use a smaller amplitude"
        )
    t = np.arange(n) * ts
    read_only(t, u, y, y_clean, r)
    return IdentificationRecord(
        t=t, dt=ts, u=u, y=y, y_clean=y_clean, r=r, excitation=kind, output=output, params=params,
        n_segments=n_segments, fd_step=h, band_hz=band, snr_db=snr, noise_std=noise_std,
        stabilizer=stabilizer, kp=float(kp), kd=float(kd), seed=seed,
    )
