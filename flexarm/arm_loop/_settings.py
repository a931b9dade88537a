"""The loop's settings: sampling, drive, fine step, sensor noise, disturbances."""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np

from .._checks import check_bool, check_finite, check_finite_positive, check_instance, check_int, check_real

__all__ = [
    "ENCODER_COUNTS",
    "FINE_STEP_TARGET",
    "INPUTS",
    "MAX_STEPS_PER_SAMPLE",
    "SIMULATE_METHODS",
    "SENSORS",
    "Disturbance",
    "LoopSettings",
    "SensorNoise",
    "check_names",
]

#: The sensors of the loop, in the order of :class:`Sensors` (units: rad, rad/s, m, m, m/s^2).
SENSORS = ("hub_angle", "hub_velocity", "tip_deflection", "tip_displacement", "tip_acceleration")

#: The signals a controller may take in, in any order: the reference, then the sensors.
INPUTS = ("reference", *SENSORS)

#: How :func:`simulate` runs the per-sample loop.
SIMULATE_METHODS = ("auto", "numba", "numpy")

#: Counts per revolution of the hub encoder whose quantisation the default hub-angle noise models.
ENCODER_COUNTS = 4096

#: The default fine step of the FD arm is the largest ``dt / m`` at most this (s).
FINE_STEP_TARGET = 4e-5

#: The most fine steps ``m = dt / h`` a controller sample may span (building the
#: sample's map takes ``m`` steps): 100,000, i.e. a dt up to 4 s at the default step.
MAX_STEPS_PER_SAMPLE = 100_000


@dataclass(frozen=True)
class SensorNoise:
    """Standard deviations of the additive white noise on each sensor (SI units, >= 0).

    The defaults are typical of a laboratory rig sampled at 1 kHz.
    """

    # quantisation of a 4096-count encoder taken as white noise: (2 pi / 4096) / sqrt(12)
    hub_angle: float = 2.0 * math.pi / ENCODER_COUNTS / math.sqrt(12.0)  # rad (4.4e-4)
    hub_velocity: float = 5e-3  # rad/s, a tachometer's ripple and noise
    tip_deflection: float = 1e-4  # m, root strain gauges: about 0.5 microstrain of bridge noise
    tip_displacement: float = 1e-4  # m, a camera tracking the tip (0.1 mm)
    tip_acceleration: float = 2e-2  # m/s^2, a MEMS accelerometer (about 2 mg rms)

    def __post_init__(self) -> None:
        for name in SENSORS:
            check_finite_positive(f"noise.{name}", getattr(self, name), allow_zero=True)

    @classmethod
    def off(cls) -> SensorNoise:
        """Noise-free sensors."""
        return cls(**dict.fromkeys(SENSORS, 0.0))

    def as_array(self) -> np.ndarray:
        """The standard deviations in the order of :data:`SENSORS`."""
        return np.array([getattr(self, name) for name in SENSORS])


@dataclass(frozen=True)
class LoopSettings:
    """The digital loop around the arm: sampling, drive, fine step, sensors.

    Raises
    ------
    ValueError
        Naming the field, the value and the valid range.
    """

    dt: float = 1e-3  # controller sampling period Ts (s)
    torque_limit: float = 1.0  # saturation of the drive, +-torque_limit (N m); inf: none. An assumption
    fd_step: float | None = None  # fine step h (s), Ts/h an integer; None: Ts/ceil(Ts/40 us)
    n_segments: int = 20  # FD segments of the arm
    noise: SensorNoise = SensorNoise()  # sensor noise levels
    seed: int = 0  # seed of numpy.random.default_rng for the sensor noise
    anti_windup: bool = True  # False: the controller state winds up freely under saturation
    drive_substeps: int | None = None  # sub-steps a sample for a nonlinear drive; None: every fine step

    def __post_init__(self) -> None:
        check_finite_positive("dt", self.dt)
        check_real("torque_limit", self.torque_limit, low=0.0, low_open=True)
        if self.fd_step is not None:
            check_finite_positive("fd_step", self.fd_step)
        check_int("n_segments", self.n_segments, low=4)
        check_instance("noise", self.noise, SensorNoise)
        check_int("seed", self.seed, low=0)
        object.__setattr__(self, "anti_windup", check_bool("anti_windup", self.anti_windup))
        if self.drive_substeps is not None:
            check_int("drive_substeps", self.drive_substeps, low=1)

    def replace(self, **changes) -> LoopSettings:
        """A copy with some fields changed (validated like the original)."""

        return dataclasses.replace(self, **changes)


@dataclass(frozen=True)
class Disturbance:
    """Load disturbances on the arm: a hub torque step and impulse, a tip force impulse.

    The hub torque adds to the motor's after its saturation. An impulse of area ``a`` at
    time ``t0`` is the pulse ``a / dt`` over the controller sample holding ``t0``.
    """

    hub_torque_step: float = 0.0  # N m, from hub_torque_step_time on
    hub_torque_step_time: float = 0.0  # s
    hub_torque_impulse: float = 0.0  # N m s
    hub_torque_impulse_time: float = 0.0  # s
    tip_force_impulse: float = 0.0  # N s, transverse, on the tip node
    tip_force_impulse_time: float = 0.0  # s

    def __post_init__(self) -> None:
        for name in ("hub_torque_step", "hub_torque_impulse", "tip_force_impulse"):
            check_finite(name, getattr(self, name))
        for name in ("hub_torque_step_time", "hub_torque_impulse_time", "tip_force_impulse_time"):
            check_finite_positive(name, getattr(self, name), allow_zero=True)

    def signals(self, n_samples: int, dt: float) -> tuple[np.ndarray, np.ndarray]:
        """The hub torque (N m) and tip force (N) held over each of ``n_samples`` samples.

        Raises ``ValueError`` for an impulse whose pulse, its area over ``dt``,
        leaves the float range (``hub_torque_impulse=1e306`` over 1 ms), naming both.
        """
        n = check_int("n_samples", n_samples, low=1)
        ts = check_finite_positive("dt", dt)
        for name in ("hub_torque_impulse", "tip_force_impulse"):
            area = getattr(self, name)
            if not math.isfinite(area / ts):
                raise ValueError(
                    f"{name}={area!r} over dt={ts!r} s is a pulse of {area / ts!r}, beyond the "
                    f"float range; use a smaller {name}"
                )
        hub, tip = np.zeros(n), np.zeros(n)

        def index(t0):  # the sample holding t0 (a t0 on a sample instant stays on it)
            return int(math.floor(t0 / ts * (1 + 1e-12) + 1e-9))

        k = index(self.hub_torque_step_time)
        if k < n:
            hub[k:] += self.hub_torque_step
        k = index(self.hub_torque_impulse_time)
        if k < n:
            hub[k] += self.hub_torque_impulse / ts
        k = index(self.tip_force_impulse_time)
        if k < n:
            tip[k] += self.tip_force_impulse / ts
        return hub, tip


def check_names(name, values, valid):
    """Raise ``ValueError`` naming ``name`` unless every entry of ``values`` is one of ``valid``."""
    for v in values:
        if v not in valid:
            raise ValueError(f"{name} must hold names from {valid}, got {v!r}")
