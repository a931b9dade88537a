"""Digital PID control of the identified models (Section 4): controller, tuner, closed loops.

The controller is MATLAB's discrete ``pid`` in parallel form with forward-Euler integral and
derivative (:class:`DiscretePID`, in :mod:`~flexarm.pid.controller`); :func:`tune_pid` is an
automatic loop-shaping tuner in the spirit of MATLAB's ``pidtune`` (python-control has none;
:mod:`~flexarm.pid.tuning`); :func:`closed_loop` runs the loop of Figs. 15 and 19 around a
discrete LTI plant (the ARX model of Eq. 16) or a NARX network (:mod:`~flexarm.pid.loops`,
with the network as a plant in :mod:`~flexarm.pid.narx_plant`); :func:`step_metrics` measures
overshoot, steady-state error, rise and settling (:mod:`~flexarm.pid.metrics`);
:func:`payload_sweep` tries the controllers on the arm with tip payloads
(:mod:`~flexarm.pid.robustness`).
:func:`arm_plant` (from :mod:`flexarm.fd`) turns the finite-difference arm itself into a
discrete plant, for the "beyond the paper" check of a controller on the system its model
stands for.
"""

from ..errors import DivergenceError
from ..fd import arm_plant
from ._lti import tf_polynomials, zinv_coefficients
from .controller import DiscretePID
from .loops import DIVERGENCE_BOUND, METHODS, ClosedLoopResult, closed_loop
from .metrics import StepMetrics, attenuation_db, step_metrics
from .narx_plant import linearize_narx, narx_weights
from .robustness import UNIT_CIRCLE_TOLERANCE, payload_sweep
from .tuning import FORMS, PIDTuning, closed_loop_poles, design_at_crossover, loop_transfer, tune_pid

__all__ = [
    "DIVERGENCE_BOUND",
    "FORMS",
    "METHODS",
    "ClosedLoopResult",
    "DivergenceError",
    "DiscretePID",
    "PIDTuning",
    "StepMetrics",
    "UNIT_CIRCLE_TOLERANCE",
    "arm_plant",
    "attenuation_db",
    "closed_loop",
    "closed_loop_poles",
    "design_at_crossover",
    "linearize_narx",
    "loop_transfer",
    "narx_weights",
    "payload_sweep",
    "step_metrics",
    "tf_polynomials",
    "tune_pid",
    "zinv_coefficients",
]
