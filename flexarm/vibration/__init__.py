"""Active vibration control of the FD arm, designed on identified models (beyond the paper).

Beyond the paper. Every controller here is designed on the *identified* models of notebook
09 (:func:`identified_models`: lab records of the damped FD arm, N4SID started OE state
spaces at 1 kHz), never on the FD arm's own matrices, and is then run on the FD arm in the
digital loop of :mod:`flexarm.arm_loop` (ZOH, saturation at ``torque_limit``, noisy sensors):

* **Feed-forward** (:func:`zv_shaper`, :func:`zvd_shaper`, :func:`shape`,
  :func:`bang_bang_command`): the paper's bang-bang torque, and the same torque shaped by ZV
  and ZVD shapers of the identified modes 1-3; a hub-angle PD holds the rigid-body
  trajectory of the command (an open-loop rest-to-rest slew needs an exact profile).
* **Feedback** (:func:`design_controllers`): a PID on the tip displacement by
  :func:`flexarm.pid.tune_pid`; a hub-angle PD plus tip-deflection-rate feedback (not collocated);
  LQG (``control.dlqr`` and ``control.dlqe``) with integral action and reference
  feed-forward; and a PID tuned by simulation-based optimisation (:func:`optimise_pid`,
  ITAE plus a torque penalty), and the same by simulation on a NARX network of the tip
  displacement (:func:`identified_narx`, :func:`optimise_pid_narx`).
* **The task and its metrics** (:class:`SlewTask`, :func:`run_task`, :func:`slew_metrics`,
  :func:`evaluate`): a 0.5 rad rest-to-rest slew, then a hub torque step and impulse.
* **Another arm's model** (:func:`as_identified_models`, :func:`simulate_on_model`): any
  identified model with a hub angle and a tip deflection (a ``control.StateSpace`` with those
  outputs, or one model of each) as the designs take it, and a design's slew on it.

All signals in SI units: torque in N m, angles in rad, displacements in m.
"""

# One concern a module: _models.py (identification), _task.py (slew command, shapers),
# _loops.py (poles, margins, disturbance responses), _design.py (the controllers), _schedule.py (2-DOF,
# the payload estimate, the scheduled family), _run.py (the task on the arm), _metrics.py (metrics,
# export); _common.py holds the helpers several need. The modules are private: the
# public names are those re-exported below.

from ._common import FEEDBACK, PAYLOADS, frequency_response
from ._design import (
    ControllerDesign,
    design_controllers,
    itae,
    itae_torque_cost,
    lqg_design,
    optimise_pid,
    optimise_pid_narx,
)
from ._loops import (
    STABILITY_MARGIN,
    closed_loop_spectral_radius,
    disturbance_attenuation,
    disturbance_response,
    floor_time,
    integrator_time_constant,
    loop_margins,
    modal_damping,
    weakest_stabilising_pd,
)
from ._metrics import (
    ChirpCheck,
    SlewMetrics,
    chirp_check,
    evaluate,
    export_controllers,
    settling_time,
    slew_metrics,
    spectrum,
)
from ._models import (
    IdentifiedModels,
    IdentifiedNARX,
    as_identified_models,
    identified_models,
    identified_narx,
)
from ._run import ModelRun, run_task, simulate_on_model
from ._schedule import (
    TAP_RATE_GAIN,
    ScheduledDesign,
    ScheduledFamily,
    estimate_inertia,
    hub_pid,
    minimum_time_task,
    rate_gain_limit,
    scheduled_family,
    two_dof_design,
)
from ._task import (
    Shaper,
    SlewTask,
    bang_bang_command,
    residual_vibration,
    rigid_trajectory,
    shape,
    zv_shaper,
    zvd_shaper,
)

__all__ = [
    "FEEDBACK",
    "STABILITY_MARGIN",
    "TAP_RATE_GAIN",
    "ScheduledDesign",
    "ScheduledFamily",
    "disturbance_attenuation",
    "disturbance_response",
    "estimate_inertia",
    "floor_time",
    "frequency_response",
    "hub_pid",
    "integrator_time_constant",
    "minimum_time_task",
    "modal_damping",
    "rate_gain_limit",
    "scheduled_family",
    "two_dof_design",
    "weakest_stabilising_pd",
    "PAYLOADS",
    "ChirpCheck",
    "ControllerDesign",
    "chirp_check",
    "IdentifiedModels",
    "IdentifiedNARX",
    "ModelRun",
    "Shaper",
    "SlewMetrics",
    "SlewTask",
    "as_identified_models",
    "bang_bang_command",
    "closed_loop_spectral_radius",
    "design_controllers",
    "evaluate",
    "export_controllers",
    "identified_models",
    "identified_narx",
    "itae",
    "itae_torque_cost",
    "lqg_design",
    "loop_margins",
    "optimise_pid",
    "optimise_pid_narx",
    "residual_vibration",
    "rigid_trajectory",
    "run_task",
    "settling_time",
    "shape",
    "simulate_on_model",
    "slew_metrics",
    "spectrum",
    "zv_shaper",
    "zvd_shaper",
]
