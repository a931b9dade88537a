"""The interactive explorer of notebook 07: payload, torque, grid, plant model, PID, disturbance."""

# Beyond the paper's PID plants, the plant "arm_loop" is the FD arm in the laboratory loop of
# flexarm.arm_loop (1 ms, torque saturated at +-1 N m, noisy sensors) under one of the vibration
# controllers of flexarm.vibration (CONTROLLERS, designed once on the identified models of
# notebook 09; and notebook 10's robust and payload-scheduled designs on its family of models
# identified at 0-100 g, family_designs, built the first time the plant is chosen), with a hub
# load-torque step and the payload estimated from a first slew. The computation is the pure
# function explore (settings in, arrays and numbers out), so that tests and the benchmark drive
# it without a browser; plot_result draws it and Explorer wires both to ipywidgets. clear_caches (called by
# flexarm.clear_caches) and narx_model (the network, loaded once) are public but not in __all__.
#

# One concern a module: the choices and settings (_settings.py), the PID plants' cached parts
# (_parts.py), the plant "arm_loop" (_lab.py), explore itself (_compute.py), the figure
# (_figure.py) and the ipywidgets dashboard (_explorer.py).

from ._compute import clear_caches as clear_caches
from ._compute import explore
from ._explorer import Explorer
from ._figure import plot_result, torque_limits
from ._lab import family_designs, vibration_designs
from ._parts import narx_model as narx_model
from ._settings import CONTROLLERS, DISTURBANCES, PLANTS, ExplorerResult, ExplorerSettings

__all__ = [
    "CONTROLLERS",
    "DISTURBANCES",
    "PLANTS",
    "Explorer",
    "ExplorerResult",
    "ExplorerSettings",
    "explore",
    "family_designs",
    "plot_result",
    "torque_limits",
    "vibration_designs",
]
