"""The FD arm in a digital control loop: ZOH torque, saturation, noisy sensors, disturbances.

Beyond the paper. :func:`simulate` runs the finite-difference arm of
:mod:`flexarm.fd` at its fine step ``h`` under a digital controller sampled every
``dt = m h``:

* **Sampling and hold.** At ``t_k = k dt`` the sensors read the arm, the controller
  computes the torque ``u_k``, and a zero-order hold applies it over ``[t_k, t_k+1)``, i.e.
  over ``m`` fine steps. With the torque constant over a sample, each mode's leapfrog state
  (the recursion of :func:`flexarm.fd.simulate`, modal damping ``params.damping_ratio``
  included) advances by the ``m``-th power of its 2x2 step matrix plus the summed input:
  ``O(n_modes)`` work per controller sample, whatever ``m``. The state is ``(eta^k, eta^k -
  eta^k-1)``, on which the rigid-body mode is summed exactly: over 3 s the loop stays within
  about 4e-13 of the exact leapfrog (computed in extended precision), where
  :func:`flexarm.fd.simulate`'s own recursion on ``(eta^k, eta^k-1)`` drifts to about 3e-9
  of the signal (its double integrator accumulates the rounding).
* **The drive.** The commanded torque (controller output plus an optional feed-forward) is
  saturated at ``+-torque_limit``. *Assumption*: 1 N m by default, a small DC motor on a
  gearbox, about three times the 0.3 N m of the paper's bang-bang; ``inf`` for an ideal
  drive. Anti-windup: see :func:`simulate`.
* **Sensors** (:data:`SENSORS`), read from the state at ``t_k`` (none feeds the current
  torque through, so no loop is algebraic), each with additive white Gaussian noise of the
  standard deviation in :class:`SensorNoise` (seeded; ``SensorNoise.off()`` for none). The
  default levels, typical of a laboratory rig at 1 kHz, are assumptions:

  - ``hub_angle`` ``theta`` (rad): the encoder; 4.4e-4 rad, the quantisation of a
    4096-count encoder taken as white noise, ``(2 pi / 4096) / sqrt(12)``;
  - ``hub_velocity`` (rad/s): the tachometer, 5e-3 rad/s; the leapfrog half-step velocity
    ``(theta^k - theta^k-1) / h``, the rate at ``t_k - h/2``;
  - ``tip_deflection`` ``w(L) - L theta`` (m): strain gauges at the root, 1e-4 m, a bridge
    noise of about 0.5 microstrain (a static tip deflection ``delta`` strains the root by
    ``3 c delta / L^2``, ``c`` half the thickness: 0.19 mm a microstrain);
  - ``tip_displacement`` ``w(L)``, Eq. (1) (m): e.g. a camera tracking the tip, 1e-4 m;
  - ``tip_acceleration`` (m/s^2): a MEMS accelerometer, 2e-2 m/s^2 (2 mg); the leapfrog
    acceleration ``(w^k+1 - 2 w^k + w^k-1) / h^2`` of the tip node without the direct term of
    the load of the current sample. That term is exactly zero for a hub torque on the undamped arm
    (``M^-1 e_0`` has no tip component), of relative order ``zeta omega h`` with damping; for
    a tip force it is ``F / m_tip``, which the accelerometer therefore misses during the
    one sample of a tip-force impulse.
* **Disturbances** (:class:`Disturbance`): a hub torque step and impulse (a load torque added
  to the motor's, not saturated), and a tip force impulse. A force ``F`` on the tip node
  enters ``M q'' + K q = e_0 tau + e_n F`` like the torque enters the hub row: its modal
  participation is ``modes[n, j] / sqrt(mass[n])`` (:attr:`flexarm.fd.FDSystem.modes`).
  Impulses are pulses of their area over one controller sample.
* **A nonlinear drive** (``params`` with hub friction, a gearbox with backlash or an
  amplifier dead zone, :mod:`flexarm.drive`): the modes no longer advance by one map a
  sample; the drive is stepped ``settings.drive_substeps`` times a sample (default None: at
  every fine step, the FD solver's own resolution), each sub-step by the kernel
  :func:`flexarm.fd.simulate` uses, the friction and mesh torques held over it. The dead
  zone acts on the saturated command (``torque_applied`` is the motor torque after it); the
  result carries the friction torque and the motor angle. The linear arm runs the linear
  loop above, unchanged.
"""

# One concern a module: _settings.py (sampling, drive, noise, disturbances), _plant.py (the
# arm's per-sample maps), _controllers.py (every controller as one linear form with
# anti-windup), _kernel.py (the per-sample loop, numba and numpy), _loop.py (simulate).
# The modules are private: the public names are those re-exported below.

from ._controllers import linear_controller, tracking_gain
from ._loop import LoopResult, Sensors, simulate
from ._plant import arm_state_space, clear_caches
from ._settings import (
    ENCODER_COUNTS,
    INPUTS,
    MAX_STEPS_PER_SAMPLE,
    SENSORS,
    SIMULATE_METHODS,
    Disturbance,
    LoopSettings,
    SensorNoise,
)

__all__ = [
    "ENCODER_COUNTS",
    "INPUTS",
    "MAX_STEPS_PER_SAMPLE",
    "SIMULATE_METHODS",
    "SENSORS",
    "Disturbance",
    "LoopResult",
    "LoopSettings",
    "SensorNoise",
    "Sensors",
    "arm_state_space",
    "clear_caches",
    "linear_controller",
    "simulate",
    "tracking_gain",
]
