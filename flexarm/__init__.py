"""flexarm: reproduce "Intelligent modelling and active vibration control of flexible
manipulator system" figure by figure: FD arm, ARX by RLS, NARX by Levenberg-Marquardt, PID."""

from __future__ import annotations

import importlib

from .params import ArmParameters

__all__ = ["ArmParameters", "__version__"]
__version__ = "0.1.0"

# Submodules load on first use (``fa.narx`` imports torch, which takes a second or two).
_SUBMODULES = {
    "arm_loop",
    "arx",
    "datasets",
    "diagrams",
    "experiment",
    "fd",
    "files",
    "ident",
    "ident_study",
    "modes",
    "narx",
    "narx_grid",
    "narx_kernel",
    "paths",
    "pid",
    "plotting",
    "report",
    "signals",
    "validation",
    "widgets",
    "workbook",
}


def __getattr__(name: str):
    if name in _SUBMODULES:
        return importlib.import_module(f"{__name__}.{name}")
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def __dir__():
    return sorted(set(globals()) | _SUBMODULES)
