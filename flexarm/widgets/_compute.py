"""The pure computation of the explorer: explore (settings in, ExplorerResult out), clear_caches."""

from __future__ import annotations

import dataclasses
import time

from .._checks import check_instance
from ..params import ArmParameters
from . import _lab, _parts
from ._settings import ExplorerResult, ExplorerSettings

__all__ = ["clear_caches", "explore"]


def explore(settings: ExplorerSettings = ExplorerSettings()) -> ExplorerResult:
    """Compute everything the explorer shows for one set of control values.

    The bang-bang torque (``torque_amplitude``, two pulses of ``pulse_width`` from 0.1 s)
    drives the uncontrolled plant; the PID loop tracks the chosen reference (a unit step, or
    the normalised bang-bang torque as in Figs. 16 and 21) with the chosen output disturbance.
    The identified ARX model is re-identified from the FD arm with this payload and grid; the
    paper's Eq. (16) and the NARX network are fixed models and do not see the payload.

    Each part (the plant's free run, the controller, each closed loop) is cached under the
    settings it depends on alone, so that a change of one control recomputes only the parts
    that see it: a new phase margin re-tunes and re-runs the loops but not the free run, and
    switching the reference to the bang-bang torque runs no loop (it ran already, for the FRF
    of a stable loop).

    The plant ``"arm_loop"`` instead runs the slew of :class:`flexarm.vibration.SlewTask` on
    the FD arm in :mod:`flexarm.arm_loop`'s loop, twice (:func:`flexarm.vibration.run_task`):
    open loop (the bang-bang design, no load) and under the chosen design of
    :func:`vibration_designs` with the hub load-torque step ``load_torque`` at 3.5 s; its FRF is
    the load torque to the tip deflection of the linear loop (see :class:`ExplorerResult`).
    The runs are cached by (controller, payload, grid, load), the FRF by (controller,
    payload, grid).

    Examples
    --------
    >>> r = explore(ExplorerSettings(plant="eq16", horizon=0.2))
    >>> r.phase_margin > 59.0
    True
    """

    check_instance("settings", settings, ExplorerSettings)
    start = time.perf_counter()
    s = settings
    if s.plant == "arm_loop":
        core = _lab.loop_core(s)
    else:
        core = _parts.pid_core(s)
    return ExplorerResult(
        settings=s,
        resonances=_parts.resonances(ArmParameters(payload=s.payload)),
        seconds=time.perf_counter() - start,
        **{f.name: getattr(core, f.name) for f in dataclasses.fields(core)},  # shared, read-only
    )


def clear_caches() -> None:
    """Forget every cached part (models, controllers, runs): the next update recomputes all.

    The vibration designs of :func:`vibration_designs` are kept: they are made once a session."""
    _parts.clear()
    _lab.clear()
