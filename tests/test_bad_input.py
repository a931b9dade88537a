"""Bad input across the public API: every case is refused with ValueError or TypeError, and the
message names the argument (and, where it helps, the value received and the valid range).

A new public function joins :data:`CASES`; :func:`test_every_public_callable_has_a_case` fails
until it does (or until it is added, with a reason, to :data:`NO_BAD_INPUT`).
"""

from __future__ import annotations

import dataclasses
import importlib
import inspect
import math
import pkgutil
import re
from dataclasses import dataclass, field
from fractions import Fraction

import control
import numpy as np
import pandas as pd
import pytest
import torch

import flexarm as fa
from flexarm import (
    arm_loop,
    arx,
    datasets,
    diagrams,
    drive,
    fd,
    files,
    ident,
    modes,
    narx,
    narx_kernel,
    pid,
    plotting,
    report,
    runs,
    signals,
    validation,
    vibration,
    widgets,
    workbook,
)
from flexarm.errors import DivergenceError
from flexarm.params import LAB_DRIVE, ArmParameters, payload_grams
from flexarm.pid import controller, loops, metrics, narx_plant, robustness, tuning

#: Every public module of the package (found, not listed: a new module joins by itself), whose
#: ``__all__`` the meta-test checks.
MODULES = ["flexarm"] + sorted(
    m.name for m in pkgutil.walk_packages(fa.__path__, "flexarm.")
    if not any(part.startswith("_") for part in m.name.split("."))
)

#: Public callables with no argument a user can get wrong, each with the reason.
NO_BAD_INPUT = {
    # figures drawn from fixed content: no arguments
    "flexarm.diagrams.arx_structure": "takes no arguments",
    "flexarm.diagrams.narx_simulation": "takes no arguments",
    "flexarm.diagrams.rls_diagram": "takes no arguments",
    "flexarm.plotting.use_style": "takes no arguments",
    "flexarm.clear_caches": "takes no arguments",
    "flexarm.arm_loop.clear_caches": "takes no arguments",
    "flexarm.datasets.clear_caches": "takes no arguments",
    "flexarm.ident.clear_caches": "takes no arguments",
    "flexarm.fd.clear_caches": "takes no arguments",
    "flexarm.cache.clear_caches": "takes no arguments",
    "flexarm.cache.CacheWarning": "a warning class the cache raises, not called by users",
    # result containers the package builds and hands out (frozen dataclasses, not user input)
    "flexarm.vibration.ChirpCheck": "result of chirp_check",
    "flexarm.vibration.HinfDesign": "result of hinf_design",
    "flexarm.vibration.ModelRun": "result of simulate_on_model",
    "flexarm.ident.MultisineLayout": "result of multisine_layout",
    "flexarm.arx.OrderSelection": "result of select_order",
    "flexarm.arx.RLSResult": "result of rls",
    "flexarm.datasets.PaperRecord": "result of paper_record",
    "flexarm.ident.IdentificationRecord": "result of identification_record",
    "flexarm.fd.FDResult": "result of simulate",
    "flexarm.ident.BLAResult": "result of robust_bla",
    "flexarm.fd.FDSystem": "result of assemble",
    "flexarm.ident.OrderSelection": "result of ident.select_order",
    "flexarm.ident.Comparison": "result of ident.compare",
    "flexarm.ident.ModelUncertainty": "result of ident.oe_uncertainty",
    "flexarm.studies.identification.PayloadStudy": "result of payload_study",
    "flexarm.studies.error_bars.CoverageStudy": "result of coverage",
    "flexarm.ident.HybridModel": "result of ident.hybrid",
    "flexarm.studies.intelligent.DriveRecord": "result of drive_record",
    "flexarm.studies.intelligent.ModelComparison": "result of model_comparison",
    "flexarm.studies.fair_narx.FairNARX": "result of fair_narx",
    "flexarm.studies.fair_narx.Table1Fair": "result of table1_fair",
    "flexarm.studies.friction_compensation.FrictionFit": "result of identify_friction",
    "flexarm.studies.friction_compensation.PositioningMetrics": "result of positioning_metrics",
    "flexarm.vibration.IdentifiedNARX": "result of identified_narx",
    "flexarm.narx.LMHistory": "result of train_lm",
    "flexarm.narx.GridResult": "result of grid_search",
    "flexarm.narx_kernel.NARXWeights": "result of pid.narx_weights (which checks the weights)",
    "flexarm.report.Row": "result of build_report",
    "flexarm.validation.FRF": "result of frf",
    "flexarm.validation.CorrelationTests": "result of correlation_tests",
    "flexarm.widgets.ExplorerResult": "result of explore",
    "flexarm.widgets.vibration_designs": "takes no arguments",
    "flexarm.widgets.family_designs": "takes no arguments",
    "flexarm.workbook.Run": "result of run_notebook",
    "flexarm.pid.loops.ClosedLoopResult": "result of closed_loop",
    "flexarm.pid.tuning.PIDTuning": "result of tune_pid",
    "flexarm.pid.metrics.StepMetrics": "result of step_metrics",
    "flexarm.arm_loop.LoopResult": "result of arm_loop.simulate",
    "flexarm.vibration.ControllerDesign": "result of design_controllers",
    "flexarm.vibration.IdentifiedModels": "result of identified_models",
    "flexarm.vibration.SlewMetrics": "result of slew_metrics",
    # exceptions: raised by the package, with the fields it fills in
    "flexarm.errors.DivergenceError": "an exception the package raises",
    "flexarm.workbook.NotebookFailed": "an exception the package raises",
    "flexarm.workbook.RunLocked": "an exception the package raises",
    "flexarm.runs.SwapInProgress": "an exception the package raises",
    "flexarm.runs.JournalDamaged": "an exception the package raises",
    "flexarm.runs.Notebook": "result of discover",
    # the command line: argparse answers bad arguments itself (usage text and exit status 2)
    "flexarm.workbook.main": "argparse reports bad command lines",
}


@dataclass(frozen=True)
class Case:
    """One bad call: ``func(*args, **kwargs)`` raises ``exc`` with every one of ``names`` in
    its message (the argument's name first, then the value or the range where given)."""

    id: str
    func: object
    args: tuple = ()
    kwargs: dict = field(default_factory=dict)
    exc: type = ValueError
    names: tuple = ()


def C(id, func, *args, exc=ValueError, names=(), **kwargs):  # noqa: N802 - a table row
    return Case(id, func, args, kwargs, exc, (names,) if isinstance(names, str) else tuple(names))


# --- small valid inputs the bad ones are varied from -------------------------------------------

rng = np.random.default_rng(0)
U = rng.standard_normal(300)
Y = np.convolve(U, [0.0, 1.0, 0.5])[:300]
T = np.linspace(0.0, 1.0, 200)
STEP = 1.0 - np.exp(-10 * T)
F = np.linspace(0.0, 50.0, 101)
ONES = np.ones(101)
ARX = arx.ARXModel([-1.5, 0.7], [1.0, 0.5], dt=1.0)
PLANT = arx.PAPER_EQ16.to_tf()
CTRL = pid.DiscretePID(1.0, 1.0, dt=4e-5)
NET = narx.NARXModel(2, 2, dt=1.0)
W = pid.narx_weights(NET)
THETA = NET.get_flat().numpy()  # 13 weights of the 2 x 2 network
SS = ident.to_state_space(ARX)
REC = datasets.paper_record()
SETTINGS = widgets.ExplorerSettings(plant="eq16", horizon=0.2)
CORR = validation.correlation_tests(U, Y - np.convolve(U, [0.0, 1.0, 0.5])[:300] + rng.standard_normal(300))
PD = control.ss([], [], [], [[20.0, -20.0]], 1e-3)  # tau = 20 (r - theta), at the loop's 1 kHz
PI = control.tf([1.0, -0.9], [1.0, -1.0], 1e-3)
RA = ("reference", "hub_angle")
LOOP = arm_loop.simulate(None, 0.01, method="numpy")


def _toy_models(ts=1e-3):
    """A rigid body and one 10 Hz mode, torque -> (hub angle, tip deflection), at 1 kHz: valid
    IdentifiedModels without the identification."""
    wn, zeta, j = 2 * math.pi * 10.0, 0.02, 0.05
    a = np.array([[0, 1, 0, 0], [0, 0, 0, 0], [0, 0, 0, 1], [0, 0, -wn * wn, -2 * zeta * wn]], dtype=float)
    c = np.array([[1.0, 0, 0.02, 0], [0, 0, -0.05, 0]])
    sysd = control.c2d(control.ss(a, [[0.0], [1 / j], [0.0], [1.0]], c, np.zeros((2, 1))), ts, "zoh")
    ad, bd, cd = (np.asarray(m) for m in (sysd.A, sysd.B, sysd.C))
    siso = [control.ss(ad, bd, row[None, :], [[0.0]], ts) for row in (cd[0], cd[1], cd[1] + 0.96 * cd[0])]
    return vibration.IdentifiedModels(
        *siso, control.ss(ad, bd, cd, np.zeros((2, 1)), ts), np.array([10.0]), np.array([zeta]), j, {},
        ts, zeta, 40.0, 0.0, 4,
    )  # fmt: skip


MODELS = _toy_models()
_P = MODELS.plant
NAN_MODELS = dataclasses.replace(MODELS, plant=control.ss(np.full((4, 4), math.nan), _P.B, _P.C, _P.D, _P.dt))
UNSTABLE = control.ss([[2.0]], [[1.0]], [[1.0]], [[0.0]], 1e-3)  # a controller pole at z = 2
TASK = vibration.SlewTask()
SHAPER = vibration.zv_shaper(10.0, 0.02)
PD_HUB = pid.DiscretePID(1.0, 0.0, 0.2, dt=1e-3, tf=5e-3)
ARM0 = ArmParameters(damping_ratio=0.01)
TWO_DOF = vibration.two_dof_design(MODELS, name="two_dof")
DESIGN = vibration.ControllerDesign("pd", "feedforward", PD_HUB, RA, np.full(10, 0.1), np.zeros(10), 0.005,
                                    None, "")  # fmt: skip
TABLE = pd.DataFrame({"controller": ["pd", "pd"], "payload_g": [0, 25], "settling_time": [0.5, math.inf]})
AX = object()  # replaced by a fresh matplotlib Axes when the case runs
NAN, INF = math.nan, math.inf
SS2 = (np.eye(2), np.ones((2, 1)), np.ones((1, 2)), 0.0)  # A, B, C, D of a 2-state system

CASES = [
    # --- flexarm.cache ------------------------------------------------------------------------
    C("cache-name", fa.cache.load_or_compute, "../x", {}, dict, names="name"),
    C("cache-key", fa.cache.load_or_compute, "x", {"a": object()}, dict, names=("key values", "object")),
    C("cache-depends_on", fa.cache.load_or_compute, "x", {}, dict, ["flexarm.nope"],
      names=("depends_on", "flexarm.nope")),
    C("cache-enabled", fa.cache.load_or_compute, "x", {}, dict, enabled="no", exc=TypeError,
      names=("enabled", "'no'")),
    C("cache-load-missing", fa.cache.load, "/nonexistent/x.npz", names=("path", "/nonexistent/x.npz")),
    C("cache-source_closure", fa.cache.source_closure, [3], names=("depends_on", "3")),
    C("cache-full_key", fa.cache.full_key, "x", {1j: 2}, ["flexarm.nope"], names="depends_on"),
    # --- flexarm.params / flexarm.signals ---------------------------------------------------
    C("ArmParameters-length", ArmParameters, names=("length", "-1.0"), length=-1.0),
    C("ArmParameters-density", ArmParameters, names="density", density=NAN),
    C("ArmParameters-payload", ArmParameters, names="payload", payload="a"),
    C("payload_grams-negative", payload_grams, -0.01, names=("payload", "-0.01", "[0, inf)")),
    C("payload_grams-nan", payload_grams, NAN, names=("payload", "nan")),
    C("ArmParameters-damping", ArmParameters, names="damping_ratio", damping_ratio=-0.1),
    C("time_vector-n", signals.time_vector, 0, 1e-3, names=("n_samples", "0")),
    C("time_vector-dt", signals.time_vector, 10, "x", names="dt"),
    C("bang_bang-t", signals.bang_bang, "abc", names="t"),
    C("bang_bang-order", signals.bang_bang, T, 0.3, 0.5, 0.2, 0.6, names="t_switch"),
    C("bang_bang-amplitude", signals.bang_bang, T, NAN, names="amplitude"),
    C("step-t_step", signals.step, T, 1.0, NAN, names="t_step"),
    C("step-amplitude", signals.step, T, "x", names="amplitude"),
    C("normalize-zero", signals.normalize, np.zeros(5), names="x"),
    C("normalize-nan", signals.normalize, [1.0, NAN], names=("x", "nan")),
    C("repeating_sequence-values", signals.repeating_sequence, T, [0.0, 0.2], [1.0], names="values"),
    C("repeating_sequence-times", signals.repeating_sequence, T, [0.2, 0.0], [1.0, 2.0], names="times"),
    C("repeating_sequence-t", signals.repeating_sequence, [[1.0]], [0.0], [1.0], names="t"),
    C("disturbance_set-step_time", signals.disturbance_set, T, step_amplitude=0.1, step_time=NAN,
      sequence_times=[0.0, 0.1], sequence_values=[0.0, 1.0], sequence_start=0.5, names="step_time"),
    # --- flexarm.fd / flexarm.modes -----------------------------------------------------------
    C("simulate-return_field", fd.simulate, np.zeros(10), 4e-5, return_field="no", exc=TypeError,
      names=("return_field", "'no'")),
    C("simulate-return_field-None", fd.simulate, np.zeros(10), 4e-5, return_field=None, exc=TypeError,
      names="return_field"),
    C("simulate-n_segments-memory", fd.simulate, np.zeros(10), 4e-5, n_segments=100_000,
      names=("n_segments", "100000", "MEMORY_LIMIT")),
    C("simulate-field-memory", fd.simulate, np.zeros(2_000_000), 2e-6, n_segments=200, return_field=True,
      names=("n_segments", "MEMORY_LIMIT")),
    C("simulate-fd_step-unstable", fd.simulate, np.zeros(10), 1e-3, names=("fd_step", "stability limit")),
    C("simulate-fd_step-zero", fd.simulate, np.zeros(10), 0.0, names=("fd_step", "(0, inf)")),
    C("simulate-torque", fd.simulate, [0.0, NAN], 4e-5, names=("torque", "nan")),
    C("simulate-params", fd.simulate, np.zeros(10), 4e-5, params={}, names="params"),
    C("simulate-n_segments", fd.simulate, np.zeros(10), 4e-5, n_segments=3, names=("n_segments", "3")),
    C("simulate_stepwise-fd_step", fd.simulate_stepwise, np.zeros(10), -1.0, names="fd_step"),
    C("assemble-n_segments", fd.assemble, ArmParameters(), 2.5, names="n_segments"),
    C("assemble-params", fd.assemble, "arm", names="params"),
    C("modal_maps-m", fd.modal_maps, ArmParameters(), 20, 4e-5, 0, names=("m", "0")),
    C("modal_maps-fd_step", fd.modal_maps, ArmParameters(), 20, 1e-3, 1,
      names=("fd_step", "stability limit")),
    C("friction_torque-params", drive.friction_torque, 0.1, {}, names="params"),
    C("friction_torque-velocity", drive.friction_torque, [0.1, NAN], ArmParameters(), names="velocity"),
    C("odd_multisine-band", ident.odd_multisine, 64, 1e-3, 600.0, 1.0, names=("band_hz", "Nyquist")),
    C("odd_multisine-rms", ident.odd_multisine, 64, 1e-3, 100.0, -1.0, names="rms"),
    C("robust_bla-shape", ident.robust_bla, np.zeros((2, 2, 8)), np.zeros((2, 2, 9)), [1], 1e-3,
      names=("u and y", "shape")),
    C("arm_bla-rms", fa.studies.bla.arm_bla, ArmParameters(), 0.0, names="rms"),
    C("arm_bla-params", fa.studies.bla.arm_bla, None, 0.1, names="params"),
    C("arm_bla-progress", fa.studies.bla.arm_bla, ArmParameters(), 0.1, progress="no", exc=TypeError,
      names=("progress", "'no'")),
    C("MultisineSettings-band", fa.studies.bla.MultisineSettings, band_hz=(5.0, 1.0), names="band_hz"),
    C("max_stable_fd_step-n_segments", fd.max_stable_fd_step, ArmParameters(), 0, names="n_segments"),
    C("fd.natural_frequencies-n_modes", fd.natural_frequencies, ArmParameters(), 20, 0, names="n_modes"),
    C("check_time_step-fd_step", fd.check_time_step, NAN, names="fd_step"),
    C("arm_plant-fd_step", fd.arm_plant, ArmParameters(), 1.0, names=("fd_step", "stability limit")),
    C("arm_plant-output", fd.arm_plant, output="tip", names="output"),
    C("arm_plant-u_scale", fd.arm_plant, u_scale=0.0, names="u_scale"),
    C("pid.arm_plant-y_scale", pid.arm_plant, y_scale=-1.0, names="y_scale"),
    C("beta_l-hub_ratio", modes.beta_l, -1.0, 0.0, names="hub_ratio"),
    C("beta_l-n_modes", modes.beta_l, 1.0, 0.0, 0, names="n_modes"),
    C("frequency_determinant-payload", modes.frequency_determinant, 1.0, 1.0, NAN, names="payload_ratio"),
    C("modes.natural_frequencies-params", modes.natural_frequencies, None, names="params"),
    C("modes.natural_frequencies-n_modes", modes.natural_frequencies, ArmParameters(), "3", names="n_modes"),
    # --- flexarm.datasets / flexarm.ident (records) -------------------------------------------------
    C("paper_record-n_samples-memory", datasets.paper_record, n_samples=10**10,
      names=("n_samples", "10000000000", "MEMORY_LIMIT")),
    C("paper_record-dt-str", datasets.paper_record, dt="abc", names=("dt", "'abc'")),
    C("paper_record-dt-None", datasets.paper_record, dt=None, names=("dt", "None")),
    C("paper_record-dt-unstable", datasets.paper_record, dt=1e-3, names=("dt", "0.001", "stability limit")),
    C("paper_record-params", datasets.paper_record, params={}, names=("params", "dict")),
    C("paper_record-output", datasets.paper_record, "tip", names=("output", "'tip'")),
    C("paper_record-n_samples", datasets.paper_record, n_samples=1, names=("n_samples", "1")),
    C("paper_record-n_segments", datasets.paper_record, n_segments="20", names="n_segments"),
    C("excitation-kind", ident.excitation, "noise", 100, 1e-3, names=("kind", "'noise'")),
    C("excitation-n", ident.excitation, "prbs", 0, 1e-3, names="n_samples"),
    C("excitation-dt", ident.excitation, "prbs", 100, 0.0, names="dt"),
    C("excitation-amplitude", ident.excitation, "prbs", 100, 1e-3, amplitude=NAN, names="amplitude"),
    C("identification_record-excitation", ident.identification_record, "noise", 1.0,
      names="excitation"),
    C("identification_record-duration", ident.identification_record, "prbs", -1.0, names="duration"),
    C("identification_record-snr", ident.identification_record, "prbs", 1.0, snr_db="high",
      names="snr_db"),
    C("identification_record-output", ident.identification_record, "prbs", 1.0, output="hub",
      names="output"),
    C("identification_record-payload", ident.identification_record, "prbs", 1.0, payload=-1.0,
      names="payload"),
    C("ident.multisine_layout-tolerance", ident.multisine_layout, U, tolerance=2.0,
      names=("tolerance", "2.0", "[0, 1)")),
    C("ident.multisine_layout-min_period", ident.multisine_layout, U, min_period=2,
      names=("min_period", "2")),
    C("ident.multisine_layout-u", ident.multisine_layout, [1.0, NAN, 2.0, 3.0], names="u"),
    C("ident.weak_pd-params", ident.weak_pd, "arm", 1e-3, names=("params", "ArmParameters")),
    C("ident.weak_pd-dt", ident.weak_pd, ARM0, -1e-3, names=("dt", "-0.001")),
    C("ident.pd_controller-dt", ident.pd_controller, 0.0, 1.0, 0.1,
      names=("dt", "0.0", "(0, inf)")),
    C("ident.pd_controller-dt-nan", ident.pd_controller, NAN, 1.0, 0.1,
      names=("dt", "nan")),
    C("ident.pd_controller-dt-str", ident.pd_controller, "1e-3", 1.0, 0.1,
      names=("dt", "'1e-3'")),
    C("ident.pd_controller-kp-nan", ident.pd_controller, 1e-3, NAN, 0.1, names=("kp", "nan")),
    C("ident.pd_controller-kp-negative", ident.pd_controller, 1e-3, -1.0, 0.1,
      names=("kp", "-1.0", "[0, inf)")),
    C("ident.pd_controller-kd-inf", ident.pd_controller, 1e-3, 1.0, INF, names=("kd", "inf")),
    C("ident.pd_controller-kp-str", ident.pd_controller, 1e-3, "1", 0.1, names=("kp", "'1'")),
    C("closed_loop_matrices-params", ident.closed_loop_matrices, "arm", 20, 1e-3, 1.0, 0.1,
      names=("params", "str")),
    C("closed_loop_matrices-n_segments", ident.closed_loop_matrices, ArmParameters(), 3, 1e-3, 1.0, 0.1,
      names=("n_segments", "3")),
    C("closed_loop_matrices-n_segments-float", ident.closed_loop_matrices, ArmParameters(), 20.5, 1e-3, 1.0,
      0.1, names=("n_segments", "20.5")),
    C("closed_loop_matrices-dt", ident.closed_loop_matrices, ArmParameters(), 20, -1e-3, 1.0, 0.1,
      names=("dt", "-0.001")),
    C("closed_loop_matrices-kp-bool", ident.closed_loop_matrices, ArmParameters(), 20, 1e-3, True, 0.1,
      names=("kp", "True")),
    C("closed_loop_matrices-kd-str", ident.closed_loop_matrices, ArmParameters(), 20, 1e-3, 1.0, "a",
      names=("kd", "'a'")),
    # --- flexarm.arm_loop ----------------------------------------------------------------------------
    C("SensorNoise-negative", arm_loop.SensorNoise, hub_angle=-1.0, names=("noise.hub_angle", "-1.0")),
    C("SensorNoise-nan", arm_loop.SensorNoise, tip_acceleration=NAN, names=("noise.tip_acceleration", "nan")),
    C("SensorNoise-bool", arm_loop.SensorNoise, hub_velocity=True, names=("noise.hub_velocity", "True")),
    C("LoopSettings-dt", arm_loop.LoopSettings, dt=0.0, names=("dt", "0.0")),
    C("LoopSettings-dt-str", arm_loop.LoopSettings, dt="1e-3",
      names=("dt", "'1e-3'")),
    C("LoopSettings-torque_limit", arm_loop.LoopSettings, torque_limit=0.0,
      names=("torque_limit", "0.0", "(0.0, inf]")),
    C("LoopSettings-torque_limit-nan", arm_loop.LoopSettings, torque_limit=NAN,
      names=("torque_limit", "nan")),
    C("LoopSettings-fd_step", arm_loop.LoopSettings, fd_step=-1e-5,
      names=("fd_step", "-1e-05")),
    C("LoopSettings-n_segments", arm_loop.LoopSettings, n_segments=3, names=("n_segments", "3", "[4, inf]")),
    C("LoopSettings-n_segments-float", arm_loop.LoopSettings, n_segments=20.0, names=("n_segments", "20.0")),
    C("LoopSettings-noise", arm_loop.LoopSettings, noise=0.1, names=("noise", "SensorNoise", "float")),
    C("LoopSettings-seed", arm_loop.LoopSettings, seed=-1, names=("seed", "-1")),
    C("LoopSettings-seed-bool", arm_loop.LoopSettings, seed=True, names=("seed", "True")),
    C("LoopSettings-anti_windup", arm_loop.LoopSettings, anti_windup="no", exc=TypeError,
      names=("anti_windup", "'no'")),
    C("LoopSettings.replace-unknown", arm_loop.LoopSettings().replace, sampletime=1.0, exc=TypeError,
      names="sampletime"),
    C("Disturbance-nan", arm_loop.Disturbance, hub_torque_step=NAN, names=("hub_torque_step", "nan")),
    C("Disturbance-str", arm_loop.Disturbance, hub_torque_impulse="a", names=("hub_torque_impulse", "'a'")),
    C("Disturbance-time-negative", arm_loop.Disturbance, tip_force_impulse_time=-1.0,
      names=("tip_force_impulse_time", "-1.0", "[0, inf)")),
    C("Disturbance-time-inf", arm_loop.Disturbance, hub_torque_step_time=INF,
      names=("hub_torque_step_time", "inf")),
    C("Disturbance.signals-n_samples", arm_loop.Disturbance().signals, 0, 1e-3, names=("n_samples", "0")),
    C("Disturbance.signals-dt", arm_loop.Disturbance().signals, 10, NAN,
      names=("dt", "nan")),
    C("Sensors-name", LOOP.clean.__getitem__, "tip", names=("name", "'tip'", "hub_angle")),
    C("arm_loop.simulate-duration", arm_loop.simulate, None, -1.0, names=("duration", "-1.0")),
    C("arm_loop.simulate-duration-short", arm_loop.simulate, None, 1e-6,
      names=("duration", "1e-06", "1 sample")),
    C("arm_loop.simulate-duration-str", arm_loop.simulate, None, "3", names=("duration", "'3'")),
    C("arm_loop.simulate-duration-memory", arm_loop.simulate, None, 1e12,
      names=("duration", "1000000000000.0", "MEMORY_LIMIT")),
    C("arm_loop.simulate-fine_output-memory", arm_loop.simulate, None, 3000.0, fine_output=True,
      names=("duration", "fine_output", "MEMORY_LIMIT")),
    C("arm_loop.simulate-controller", arm_loop.simulate, "pid", 0.01, inputs=RA, names=("controller", "str")),
    C("arm_loop.simulate-inputs-None", arm_loop.simulate, PD, 0.01, names=("inputs", "None")),
    C("arm_loop.simulate-inputs-str", arm_loop.simulate, PD, 0.01, inputs="hub_angle",
      names=("inputs", "'hub_angle'")),
    C("arm_loop.simulate-inputs-int", arm_loop.simulate, PD, 0.01, inputs=5, names=("inputs", "5")),
    C("arm_loop.simulate-inputs-name", arm_loop.simulate, PD, 0.01, inputs=("reference", "hub"),
      names=("inputs", "'hub'", "hub_angle")),
    C("arm_loop.simulate-inputs-repeat", arm_loop.simulate, PD, 0.01, inputs=("hub_angle", "hub_angle"),
      names=("inputs", "repeat")),
    C("arm_loop.simulate-inputs-count", arm_loop.simulate, PD, 0.01, inputs=("reference",),
      names=("inputs", "2 inputs")),
    C("arm_loop.simulate-inputs-off", arm_loop.simulate, None, 0.01, inputs=("reference",),
      names=("inputs", "controller=None")),
    C("arm_loop.simulate-controller-dt", arm_loop.simulate, control.ss([], [], [], [[1.0, -1.0]], 1e-2), 0.01,
      inputs=RA, names=("controller.dt", "0.01", "0.001")),
    C("arm_loop.simulate-controller-continuous", arm_loop.simulate, control.ss([], [], [], [[1.0, -1.0]]),
      0.01, inputs=RA, names=("controller.dt", "None")),
    C("arm_loop.simulate-pid-dt", arm_loop.simulate, pid.DiscretePID(1.0, dt=1e-2), 0.01, inputs=RA,
      names=("controller.dt", "0.01")),
    C("arm_loop.simulate-pid-inputs", arm_loop.simulate, pid.DiscretePID(1.0, dt=1e-3), 0.01,
      inputs=("hub_angle", "reference"), names=("inputs", "('reference', sensor)")),
    C("arm_loop.simulate-pid-u_limits", arm_loop.simulate, pid.DiscretePID(1.0, dt=1e-3, u_limits=(-2, 2)),
      0.01, inputs=RA, names=("controller.u_limits", "(-2.0, 2.0)")),
    C("arm_loop.simulate-two-outputs", arm_loop.simulate, control.ss([], [], [], [[1.0], [1.0]], 1e-3), 0.01,
      inputs=("hub_angle",), names=("controller", "1 output", "2")),
    C("arm_loop.simulate-improper", arm_loop.simulate, control.tf([1.0, 0, 0], [1.0, 0.5], 1e-3), 0.01,
      inputs=("hub_angle",), names=("controller", "proper")),
    C("arm_loop.simulate-reference-nan", arm_loop.simulate, PD, 0.01, inputs=RA, reference=NAN,
      names=("reference", "nan")),
    C("arm_loop.simulate-reference-length", arm_loop.simulate, PD, 0.01, inputs=RA, reference=[0.0] * 3,
      names=("reference", "10", "3")),
    C("arm_loop.simulate-reference-bool", arm_loop.simulate, PD, 0.01, inputs=RA, reference=True,
      names=("reference", "True")),
    C("arm_loop.simulate-feedforward-scalar", arm_loop.simulate, None, 0.01, feedforward=1.0,
      names="feedforward"),
    C("arm_loop.simulate-feedforward-nan", arm_loop.simulate, None, 0.01, feedforward=[NAN] * 10,
      names=("feedforward", "nan")),
    C("arm_loop.simulate-disturbance", arm_loop.simulate, None, 0.01, disturbance={"hub_torque_step": 1.0},
      names=("disturbance", "dict")),
    C("arm_loop.simulate-params", arm_loop.simulate, None, 0.01, params={}, names=("params", "dict")),
    C("arm_loop.simulate-settings", arm_loop.simulate, None, 0.01, settings={}, names=("settings", "dict")),
    C("arm_loop.simulate-method", arm_loop.simulate, None, 0.01, method="fast", names=("method", "'fast'")),
    C("arm_loop.simulate-method-list", arm_loop.simulate, None, 0.01, method=["numpy"], names="method"),
    C("arm_loop.simulate-fine_output", arm_loop.simulate, None, 0.01, fine_output="yes", exc=TypeError,
      names=("fine_output", "'yes'")),
    C("arm_loop.simulate-fine_output-None", arm_loop.simulate, None, 0.01, fine_output=None, exc=TypeError,
      names=("fine_output", "None")),
    C("arm_loop.simulate-anti_windup_gain-length", arm_loop.simulate, PI, 0.01, inputs=("hub_angle",),
      anti_windup_gain=[1.0, 2.0], names=("anti_windup_gain", "1 finite")),
    C("arm_loop.simulate-anti_windup_gain-str", arm_loop.simulate, PI, 0.01, inputs=("hub_angle",),
      anti_windup_gain="a", names=("anti_windup_gain", "'a'")),
    C("arm_loop.simulate-anti_windup_gain-nan", arm_loop.simulate, PI, 0.01, inputs=("hub_angle",),
      anti_windup_gain=[NAN], names=("anti_windup_gain", "nan")),
    C("arm_loop.simulate-fd_step-divide", arm_loop.simulate, None, 0.01,
      settings=arm_loop.LoopSettings(fd_step=3e-5), names=("fd_step", "3e-05", "whole number")),
    C("arm_loop.simulate-fd_step-unstable", arm_loop.simulate, None, 0.01,
      settings=arm_loop.LoopSettings(fd_step=1e-3), names=("fd_step", "stability limit")),
    C("arm_loop.simulate-dt-steps", arm_loop.simulate, None, 1e301,
      settings=arm_loop.LoopSettings(dt=1e300),
      names=("dt", "1e+300", "MAX_STEPS_PER_SAMPLE")),
    C("arm_state_space-params", arm_loop.arm_state_space, "arm", names=("params", "str")),
    C("arm_state_space-settings", arm_loop.arm_state_space, ArmParameters(), {}, names=("settings", "dict")),
    C("arm_state_space-dt-steps", arm_loop.arm_state_space, ArmParameters(),
      arm_loop.LoopSettings(dt=5.0), names=("dt", "5.0", "125000")),
    C("arm_state_space-n_segments-memory", arm_loop.arm_state_space, ArmParameters(),
      arm_loop.LoopSettings(n_segments=100_000), names=("n_segments", "100000", "MEMORY_LIMIT")),
    C("linear_controller-controller", arm_loop.linear_controller, "pid", RA, names=("controller", "str")),
    C("linear_controller-None", arm_loop.linear_controller, None, None, names=("controller", "None")),
    C("linear_controller-dt-zero", arm_loop.linear_controller, PD, RA, dt=0.0,
      names=("dt", "0.0")),
    C("linear_controller-dt", arm_loop.linear_controller, PD, RA, dt=2e-3,
      names=("controller.dt", "0.001", "0.002")),
    C("linear_controller-inputs", arm_loop.linear_controller, PD, ("reference", "tip"),
      names=("inputs", "'tip'")),
    C("tracking_gain-tracking_time", arm_loop.tracking_gain, PI, 0.0, names=("tracking_time", "0.0")),
    C("tracking_gain-tracking_time-nan", arm_loop.tracking_gain, PI, NAN, names=("tracking_time", "nan")),
    C("tracking_gain-tracking_time-str", arm_loop.tracking_gain, PI, "0.1", names=("tracking_time", "'0.1'")),
    C("tracking_gain-controller", arm_loop.tracking_gain, "pi", 0.1, names=("controller", "str")),
    C("tracking_gain-pid", arm_loop.tracking_gain, pid.DiscretePID(1.0, dt=1e-3), 0.1,
      names=("controller", "DiscretePID")),
    C("tracking_gain-continuous", arm_loop.tracking_gain, control.tf([1.0], [1.0, 0.0]), 0.1,
      names=("controller", "discrete")),
    # --- flexarm.arx -----------------------------------------------------------------------------
    C("rls-history", arx.rls, U, Y, 2, 2, history="no", exc=TypeError, names=("history", "'no'")),
    C("rls-memory", arx.rls, REC.u, REC.y, 300, 300, names=("na + nb", "600", "MEMORY_LIMIT")),
    C("rls-forgetting", arx.rls, U, Y, 2, 2, 1.5, names=("forgetting", "1.5", "(0.0, 1.0]")),
    C("rls-p0", arx.rls, U, Y, 2, 2, p0=0.0, names=("p0", "0.0")),
    C("rls-theta0", arx.rls, U, Y, 2, 2, theta0=[0.0], names=("theta0", "4")),
    C("rls-block", arx.rls, U, Y, 2, 2, block=0, names=("block", "0")),
    C("rls-na", arx.rls, U, Y, 0, 2, names=("na", "0")),
    C("rls-lengths", arx.rls, U, Y[:-1], 2, 2, names=("u", "y", "same length")),
    C("rls-too-short", arx.rls, U[:5], Y[:5], 2, 2, names=("na=2", "5 samples")),
    C("rls_reference-forgetting", arx.rls_reference, U, Y, 2, 2, 0.0, names="forgetting"),
    C("least_squares-nb", arx.least_squares, U, Y, 2, "2", names="nb"),
    C("arx.regressors-u", arx.regressors, "u", Y, 2, 2, names="u"),
    C("ARXModel-dt", arx.ARXModel, [0.5], [1.0], dt=0.0, names=("dt", "0.0")),
    C("ARXModel-dt-missing", arx.ARXModel, [0.5], [1.0], exc=TypeError, names="dt"),
    C("ARXModel-a", arx.ARXModel, [NAN], [1.0], dt=1.0, names="a"),
    C("ARXModel.fit-dt-missing", arx.ARXModel.fit, U, Y, 2, 2, exc=TypeError, names="dt"),
    C("ARXModel.fit-dt", arx.ARXModel.fit, U, Y, 2, 2, dt="1", names="dt"),
    C("ARXModel.fit-method", arx.ARXModel.fit, U, Y, 2, 2, method="ls", dt=1.0, names=("method", "'ls'")),
    C("ARXModel.simulate-y0", ARX.simulate, U, y0=[0.0], names=("y0", "na = 2")),
    C("ARXModel.predict-y", ARX.predict, U, Y[:10], names=("u", "y")),
    C("ARXModel.frequency_response-f", ARX.frequency_response, "abc", names="f"),
    C("select_order-orders-int", arx.select_order, U, Y, orders=5, dt=1.0, names=("orders", "5")),
    C("select_order-orders-empty", arx.select_order, U, Y, orders=[], dt=1.0, names="orders"),
    C("select_order-orders-zero", arx.select_order, U, Y, orders=[0], dt=1.0, names="orders[0]"),
    C("select_order-train_fraction-tiny", arx.select_order, U, Y, train_fraction=1e-6, dt=1.0,
      names=("train_fraction", "1e-06")),
    C("select_order-train_fraction", arx.select_order, U, Y, train_fraction=0.0, dt=1.0,
      names=("train_fraction", "(0.0, 1.0]")),
    C("select_order-dt-missing", arx.select_order, U, Y, exc=TypeError, names="dt"),
    C("select_order-dt", arx.select_order, U, Y, dt=-1.0, names="dt"),
    C("select_order-criterion", arx.select_order, U, Y, dt=1.0, criterion=["aic"], names="criterion"),
    # --- flexarm.ident -----------------------------------------------------------------------------
    C("ident.arx_lstsq-dt", ident.arx_lstsq, U, Y, 0.0, 2, names="dt"),
    C("ident.arx_lstsq-na", ident.arx_lstsq, U, Y, 1.0, 0, names="na"),
    C("n4sid-order", ident.n4sid, U, Y, 1.0, 0, names="order"),
    C("n4sid-decimation", ident.n4sid, U, Y, 1.0, 2, decimation=0, names="decimation"),
    C("oe-dt", ident.oe, U, Y, NAN, 2, names="dt"),
    C("oe-max_nfev", ident.oe, U, Y, 1.0, 2, max_nfev=0, names="max_nfev"),
    C("ident.select_order-method", ident.select_order, U, Y, U, Y, 1.0, method="lsq", names="method"),
    C("ident.select_order-orders", ident.select_order, U, Y, U, Y, 1.0, orders=4, names="orders"),
    C("ident.select_order-tolerance", ident.select_order, U, Y, U, Y, 1.0, tolerance=-0.1,
      names=("tolerance", "-0.1")),
    C("ident.free_run-sys", ident.free_run, "sys", U, names="sys"),
    C("ident.free_run-u", ident.free_run, SS, [NAN], names="u"),
    C("ident.free_run-bound", ident.free_run, SS, U, bound=0.0, names=("bound", "0.0")),
    C("ident.free_run-bound-str", ident.free_run, SS, U, bound="big", names="bound"),
    C("n4sid_orders-orders", ident.n4sid_orders, U, Y, 1.0, [], names="orders"),
    C("n4sid_orders-orders-int", ident.n4sid_orders, U, Y, 1.0, 3, names="orders"),
    C("n4sid_orders-order-0", ident.n4sid_orders, U, Y, 1.0, [2, 0], names="order"),
    C("n4sid_orders-dt", ident.n4sid_orders, U, Y, -1.0, [2], names="dt"),
    C("n4sid_orders-u", ident.n4sid_orders, "u", Y, 1.0, [2], names="u"),
    C("ident.poles-sys", ident.poles, 3.0, names="sys"),
    C("resonances-max_hz", ident.resonances, SS, max_hz=-1.0, names="max_hz"),
    C("n_parameters-sys", ident.n_parameters, None, names="sys"),
    C("aic-n_params", ident.aic, U, -1, names="n_params"),
    C("aic-residuals", ident.aic, "r", 2, names="residuals"),
    C("model_entry-sys", ident.model_entry, "m", "sys", payload=0.0, output="y", names=("sys", "str")),
    C("model_entry-payload", ident.model_entry, "m", SS, payload=-1.0, output="y", names=("payload", "-1.0")),
    C("model_entry-payload-nan", ident.model_entry, "m", SS, payload=NAN, output="y",
      names=("payload", "nan")),
    C("model_entry-name", ident.model_entry, 5, SS, payload=0.0, output="y", names=("name", "5")),
    C("model_entry-name-empty", ident.model_entry, "", SS, payload=0.0, output="y", names=("name", "''")),
    C("model_entry-output", ident.model_entry, "m", SS, payload=0.0, output=3, names=("output", "3")),
    C("model_entry-missing", ident.model_entry, "m", SS, exc=TypeError, names=("output",)),
    C("model_entry-extra", ident.model_entry, "m", SS, output="y", dt=2.0, names=("extra", "dt")),
    C("model_from_entry-entry", ident.model_from_entry, [1.0], names=("entry", "list")),
    C("model_from_entry-missing", ident.model_from_entry, {"A": [[0.5]]}, names=("entry", "dt")),
    C("save_model-sys", ident.save_model, "/nonexistent/m.json", "sys", name="m", output="y", names="sys"),
    C("load_model-path", ident.load_model, "/nonexistent/m.json", names=("path", "m.json")),
    C("compare-initial_state", ident.compare, SS, U, Y, initial_state="rest",
      names=("initial_state", "rest")),
    C("compare-initial_state-length", ident.compare, SS, U, Y, initial_state=[0.0], names="initial_state"),
    C("compare-u", ident.compare, SS, "u", Y, names="u"),
    C("oe_uncertainty-sys", ident.oe_uncertainty, "sys", U, Y, names="sys"),
    C("oe_uncertainty-y", ident.oe_uncertainty, SS, U, Y[:10], names=("u", "y")),
    C("load_record-path", ident.load_record, "/nonexistent/r.csv", input=0, output=1, dt=1.0, names="path"),
    C("load_record-dt", ident.load_record, __file__, input=0, output=1, dt=-1.0, names="dt"),
    C("min_samples-order", ident.min_samples, 0, names=("order", "0")),
    C("Record-dt", ident.Record, U, Y, 0.0, ("u", "y"), ("", ""), names="dt"),
    C("Record-names", ident.Record, U, Y, 1.0, ("u",), ("", ""), names="names"),
    C("to_state_space-model", ident.to_state_space, "m", names="model"),
    # --- flexarm.validation ------------------------------------------------------------------------
    C("mse-overflow", validation.mse, [1e200], [-1e200], names=("y", "y_hat", "float64 range")),
    C("mse-nan", validation.mse, [1.0, NAN], [1.0, 1.0], names=("y", "nan")),
    C("mse-lengths", validation.mse, [1.0], [1.0, 2.0], names=("y", "y_hat")),
    C("mse-2d", validation.mse, [[1.0]], [[1.0]], names="y"),
    C("fit_percent-constant", validation.fit_percent, np.ones(5), np.ones(5), names="y"),
    C("frf-fs", validation.frf, U, Y, 0.0, names="fs"),
    C("frf-nperseg", validation.frf, U, Y, 1.0, nperseg=1, names="nperseg"),
    C("frf-lengths", validation.frf, U, Y[:10], 1.0, names=("u", "y")),
    C("correlation_tests-max_lag", validation.correlation_tests, U, Y, 0, names="max_lag"),
    C("correlation_tests-e", validation.correlation_tests, U, "e", names="e"),
    # --- flexarm.narx / narx_kernel ------------------------------------------------------
    C("NARXModel-memory", narx.NARXModel, 10**6, 10**3, names=("neurons", "1000000", "MEMORY_LIMIT")),
    C("NARXModel-neurons", narx.NARXModel, 0, 2, names=("neurons", "0")),
    C("NARXModel-delays", narx.NARXModel, 2, 1.5, names="delays"),
    C("NARXModel-seed", narx.NARXModel, 2, 2, -1, names="seed"),
    C("NARXModel-dt", narx.NARXModel, 2, 2, dt=0.0, names=("dt", "0.0")),
    C("NARXModel.predict-u", NET.predict, "u", Y, names="u"),
    C("NARXModel.simulate-y0", NET.simulate, U, [0.0], names="y0"),
    C("NARXModel.simulate-bound", NET.simulate, U, bound=-1.0, names="bound"),
    C("NARXModel.set_flat", NET.set_flat, np.zeros(3), names="theta"),
    C("NARXModel.initialize-seed", NET.initialize, "0", names="seed"),
    C("NARXModel.permute_neurons", NET.permute_neurons, [0, 0], names="order"),
    C("NARXModel.load-missing", narx.NARXModel.load, "/nonexistent/x.pt", exc=FileNotFoundError,
      names="x.pt"),
    C("LMOptions-epochs", narx.LMOptions, epochs=-1, names="epochs"),
    C("LMOptions-mu_dec", narx.LMOptions, mu_dec=2.0, names="mu_dec"),
    C("LMOptions-val_fraction", narx.LMOptions, val_fraction=1.0, names="val_fraction"),
    C("LMOptions.resolve-unknown", narx.LMOptions.resolve, epoch=3, names=("epoch", "valid")),
    C("train_lm-model", narx.train_lm, "net", U, Y, names="model"),
    C("train_lm-u", narx.train_lm, NET, [NAN, 1.0, 2.0, 3.0], [0.0] * 4, names="u"),
    C("train_lm-option", narx.train_lm, NET, U, Y, epochs=-1, names="epochs"),
    C("train_lm-mode", narx.train_lm, NET, U, Y, mode="free", names=("mode", "'free'")),
    C("train_lm-chunk-mode", narx.train_lm, NET, U, Y, chunk=50, names=("chunk", "parallel")),
    C("train_lm-init", narx.train_lm, NET, U, Y, mode="parallel", init="zeros",
      names=("init", "'zeros'")),
    C("train_lm-chunk", narx.train_lm, NET, U, Y, mode="parallel", chunk=0, names=("chunk", "0")),
    C("train_lm-progress", narx.train_lm, NET, U, Y, progress="no", exc=TypeError,
      names=("progress", "'no'")),
    C("train_lm-progress-parallel", narx.train_lm, NET, U, Y, mode="parallel", progress=None, exc=TypeError,
      names=("progress", "None")),
    C("train_lm-val_fraction", narx.train_lm, NET, U[:4], Y[:4], val_fraction=0.9,
      names=("val_fraction", "0.9")),
    C("LMOptions-threads", narx.LMOptions, threads=0, names="threads"),
    C("n_parameters-neurons", narx._parallel.n_parameters, 0, 2, names=("neurons", "0")),
    C("n_parameters-delays-str", narx._parallel.n_parameters, 2, "2", names="delays"),
    C("chunked_free_run-theta-length", narx.chunked_free_run, THETA[:-1], U, Y, 2, 2,
      names=("theta", "13", "12")),
    C("chunked_free_run-theta-str", narx.chunked_free_run, "w", U, Y, 2, 2,
      names=("theta", "str")),
    C("chunked_free_run-theta-nan", narx.chunked_free_run, np.r_[THETA[:-1], NAN], U, Y, 2, 2,
      names=("theta", "finite")),
    C("chunked_free_run-u", narx.chunked_free_run, THETA, U[:-1], Y, 2, 2, names=("u", "y")),
    C("chunked_free_run-y", narx.chunked_free_run, THETA, U, np.r_[Y[:-1], INF], 2, 2,
      names="y"),
    C("chunked_free_run-neurons", narx.chunked_free_run, THETA, U, Y, 0, 2, names="neurons"),
    C("chunked_free_run-start", narx.chunked_free_run, THETA, U, Y, 2, 2, start=1,
      names=("start", "1")),
    C("chunked_free_run-stop", narx.chunked_free_run, THETA, U, Y, 2, 2, start=10, stop=10,
      names=("stop", "10")),
    C("chunked_free_run-chunk", narx.chunked_free_run, THETA, U, Y, 2, 2, chunk=0,
      names=("chunk", "0")),
    C("chunked_free_run-jacobian", narx.chunked_free_run, THETA, U, Y, 2, 2, jacobian="yes",
      exc=TypeError, names=("jacobian", "yes")),
    C("chunked_free_run-compiled", narx.chunked_free_run, THETA, U, Y, 2, 2, compiled=None,
      exc=TypeError, names=("compiled", "None")),
    C("weights_sha256-str", narx.weights_sha256, "x", names=("state_dict", "str")),
    C("weights_sha256-None", narx.weights_sha256, None, names=("state_dict", "NoneType")),
    C("weights_sha256-model", narx.weights_sha256, NET, names=("state_dict", "NARXModel", "state_dict()")),
    C("weights_sha256-array", narx.weights_sha256, {"w": np.zeros(3)},
      names=("state_dict", "'w'", "ndarray")),
    C("weights_sha256-key", narx.weights_sha256, {1: torch.zeros(2)}, names=("state_dict", "1", "str")),
    C("torch_threads-n", narx.torch_threads, 0, names="n"),
    C("narx.regressors-delays", narx.regressors, U, Y, 300, names="delays"),
    C("grid_search-neurons-int", narx.grid_search, U, Y, neurons=2, names=("neurons", "2")),
    C("grid_search-delays-int", narx.grid_search, U, Y, delays=2, names=("delays", "2")),
    C("grid_search-neurons-empty", narx.grid_search, U, Y, neurons=[], names="neurons"),
    C("grid_search-restarts", narx.grid_search, U, Y, restarts=0, names="restarts"),
    C("grid_search-n_jobs", narx.grid_search, U, Y, n_jobs=0, names="n_jobs"),
    C("grid_search-progress", narx.grid_search, U, Y, progress="yes", exc=TypeError, names="progress"),
    C("grid_search-free_run", narx.grid_search, U, Y, free_run=U, names="free_run"),
    C("trained_model-record", narx.trained_model, record="x", names=("record", "str")),
    C("trained_model-neurons", narx.trained_model, 0, names="neurons"),
    C("trained_model-cache", narx.trained_model, cache="no", exc=TypeError, names="cache"),
    C("trained_model-progress", narx.trained_model, progress=1, exc=TypeError, names=("progress", "1")),
    C("deterministic_torch-threads", narx.deterministic_torch, 0, names=("threads", "0")),
    C("kernel.check_delays", narx_kernel.check_delays, 10, 5, names=("delays", "10")),
    C("kernel.regressors-delays", narx_kernel.regressors, U, Y, 0, names="delays"),
    C("kernel.free_run-u", narx_kernel.free_run, W, [NAN], names="u"),
    C("kernel.free_run-y0", narx_kernel.free_run, W, U, [0.0], names="y0"),
    C("kernel.free_run-bound", narx_kernel.free_run, W, U, None, NAN, names="bound"),
    C("kernel.closed_loop-dt", narx_kernel.closed_loop, W, np.ones(10), kp=1.0, dt=0.0, names="dt"),
    C("kernel.closed_loop-kp", narx_kernel.closed_loop, W, np.ones(10), kp=NAN, dt=1.0, names="kp"),
    C("kernel.closed_loop-reference", narx_kernel.closed_loop, W, "r", kp=1.0, dt=1.0, names="reference"),
    C("kernel.closed_loop-weights", narx_kernel.closed_loop, "w", np.ones(10), kp=1.0, dt=1.0,
      names="weights"),
    C("kernel.held_activation-weights", narx_kernel.held_activation, None, 0.0, 0.0, names="weights"),
    C("kernel.held_activation-y", narx_kernel.held_activation, W, "y", 0.0, names="y"),
    C("kernel.jacobian-y_past", narx_kernel.jacobian, W, [0.0], [0.0, 0.0], names="y_past"),
    C("kernel.jacobian-compiled", narx_kernel.jacobian, W, [0.0, 0.0], [0.0, 0.0], compiled="no",
      exc=TypeError, names=("compiled", "'no'")),
    C("kernel.jacobian_at-z", narx_kernel.jacobian_at, W, "z", names="z"),
    C("kernel.output-z", narx_kernel.output, W, "z", names="z"),
    # --- flexarm.pid -----------------------------------------------------------------------------------
    C("DiscretePID-dt-missing", pid.DiscretePID, 1.0, exc=TypeError, names="dt"),
    C("DiscretePID-dt", controller.DiscretePID, 1.0, dt=0.0, names=("dt", "0.0", "(0, inf)")),
    C("DiscretePID-kp", pid.DiscretePID, NAN, dt=1.0, names=("kp", "nan")),
    C("DiscretePID-tf", pid.DiscretePID, 1.0, 0.0, 1.0, dt=1.0, tf=0.1, names=("tf", "0.1")),
    C("DiscretePID-u_limits-3", pid.DiscretePID, 1, dt=1.0, u_limits=(0, 1, 2),
      names=("u_limits", "(0, 1, 2)")),
    C("DiscretePID-u_limits-5", pid.DiscretePID, 1, dt=1.0, u_limits=5, names=("u_limits", "5")),
    C("DiscretePID-u_limits-order", pid.DiscretePID, 1, dt=1.0, u_limits=(1, -1), names="u_limits"),
    C("DiscretePID-u_limits-str", pid.DiscretePID, 1, dt=1.0, u_limits="ab", names="u_limits"),
    C("DiscretePID.step-nan", CTRL.step, NAN, names=("error", "nan")),
    C("DiscretePID.step-str", CTRL.step, "x", names=("error", "'x'")),
    C("DiscretePID.step-None", CTRL.step, None, names=("error", "None")),
    C("DiscretePID.frequency_response-nan", CTRL.frequency_response, [NAN], names=("omega", "non-finite")),
    C("DiscretePID.frequency_response-str", CTRL.frequency_response, "abc", names=("omega", "'abc'")),
    C("step_metrics-rise_limits-reversed", pid.step_metrics, T, STEP, 1.0, rise_limits=(0.9, 0.1),
      names=("rise_limits", "(0.9, 0.1)", "0 <= lo < hi <= 1")),
    C("step_metrics-rise_limits-above", metrics.step_metrics, T, STEP, 1.0, rise_limits=(2, 3),
      names=("rise_limits[0]", "2", "[0.0, 1.0]")),
    C("step_metrics-rise_limits-nan", pid.step_metrics, T, STEP, 1.0, rise_limits=(NAN, 0.9),
      names=("rise_limits[0]", "nan")),
    C("step_metrics-rise_limits-scalar", pid.step_metrics, T, STEP, 1.0, rise_limits=0.5,
      names="rise_limits"),
    C("step_metrics-t-decreasing", pid.step_metrics, T[::-1], STEP, 1.0, names=("t must be", "increasing")),
    C("step_metrics-t_step", pid.step_metrics, T, STEP, 1.0, t_step=5.0, names=("t_step", "5.0")),
    C("step_metrics-reference", pid.step_metrics, T, STEP, NAN, names="reference"),
    C("step_metrics-threshold", pid.step_metrics, T, STEP, 1.0, settling_threshold=0.0,
      names="settling_threshold"),
    C("attenuation_db-zero", pid.attenuation_db, F, ONES, np.zeros(101), [10],
      names=("h_controlled", "10.0")),
    C("attenuation_db-freqs-str", pid.attenuation_db, F, ONES, ONES, ["a"], names=("freqs", "'a'")),
    C("attenuation_db-freqs-nan", metrics.attenuation_db, F, ONES, ONES, [NAN], names="freqs"),
    C("attenuation_db-h-str", pid.attenuation_db, F, ["x"] * 101, ONES, [10], names="h_uncontrolled"),
    C("attenuation_db-half_width", pid.attenuation_db, F, ONES, ONES, [10], 0.0, names="half_width"),
    C("attenuation_db-band", pid.attenuation_db, F, ONES, ONES, [500], names=("band", "500")),
    C("linearize_narx-dt", pid.linearize_narx, NET, 2.0, names=("dt", "model.dt", "2.0")),
    C("linearize_narx-dt-None", narx_plant.linearize_narx, narx.NARXModel(2, 2), names=("dt", "None")),
    C("linearize_narx-y0", pid.linearize_narx, NET, y0=NAN, names="y0"),
    C("narx_weights-model", pid.narx_weights, "net", names="model"),
    C("tf_polynomials-plant", pid.tf_polynomials, "G", names="plant"),
    C("zinv_coefficients-den", pid.zinv_coefficients, [1.0], [0.0, 1.0], names="den"),
    C("closed_loop-controller", pid.closed_loop, PLANT, "pid", np.ones(10), names="controller"),
    C("closed_loop-reference", loops.closed_loop, PLANT, CTRL, [NAN], names="reference"),
    C("closed_loop-disturbance_at", pid.closed_loop, PLANT, CTRL, np.ones(10), None, "middle",
      names="disturbance_at"),
    C("closed_loop-method", pid.closed_loop, PLANT, CTRL, np.ones(10), method="fast", names="method"),
    C("closed_loop-dt", pid.closed_loop, NET, pid.DiscretePID(1.0, dt=2.0), np.ones(10),
      names=("plant.dt", "controller dt")),
    C("closed_loop-plant", pid.closed_loop, "G", CTRL, np.ones(10), names="plant"),
    C("closed_loop_poles-controller", pid.closed_loop_poles, PLANT, None, names="controller"),
    C("loop_transfer-plant", pid.loop_transfer, 3, CTRL, names="plant"),
    C("tune_pid-phase_margin", pid.tune_pid, PLANT, 95.0, names=("phase_margin", "95.0")),
    C("tune_pid-form", tuning.tune_pid, PLANT, form="PIDF", names=("form", "'PIDF'")),
    C("tune_pid-max_sensitivity", pid.tune_pid, PLANT, max_sensitivity=0.5, names="max_sensitivity"),
    C("tune_pid-plant", pid.tune_pid, "G", names="plant"),
    C("design_at_crossover-crossover", pid.design_at_crossover, PLANT, -1.0, names="crossover"),
    C("design_at_crossover-loop_sign", pid.design_at_crossover, PLANT, 10.0, loop_sign=2, names="loop_sign"),
    C("payload_sweep-controllers", robustness.payload_sweep, "pid", [0.0], np.ones(10), np.ones(10),
      names="controllers"),
    C("payload_sweep-payloads", pid.payload_sweep, {"c": CTRL}, [-5.0], np.ones(10), np.ones(10),
      names="payloads"),
    C("payload_sweep-dt", pid.payload_sweep, {"c": CTRL}, [0.0], np.ones(10), np.ones(10), dt=1.0,
      names="dt"),
    # --- flexarm.widgets ---------------------------------------------------------------------------------
    C("ExplorerSettings-auto_tune-str", widgets.ExplorerSettings, auto_tune="no", exc=TypeError,
      names=("auto_tune", "'no'")),
    C("ExplorerSettings-auto_tune-None", widgets.ExplorerSettings, auto_tune=None, exc=TypeError,
      names=("auto_tune", "None")),
    C("ExplorerSettings-eq16-dt", widgets.ExplorerSettings, plant="eq16", dt=1e-3,
      names=("dt", "0.001", "4e-05", "eq16")),
    C("ExplorerSettings-narx-dt", widgets.ExplorerSettings, plant="narx", dt=1e-3, names=("dt", "narx")),
    C("ExplorerSettings-dt-large", widgets.ExplorerSettings, dt=0.5, names=("dt", "0.5")),
    C("ExplorerSettings-few-samples", widgets.ExplorerSettings, horizon=0.15, dt=2e-4,
      names=("horizon / dt", "1000")),
    C("ExplorerSettings-horizon-memory", widgets.ExplorerSettings, horizon=1e5,
      names=("horizon", "100000.0")),
    C("ExplorerSettings-horizon-memory-limit", widgets.ExplorerSettings, horizon=3000.0,
      names=("horizon", "MEMORY_LIMIT")),
    C("ExplorerSettings-horizon-short", widgets.ExplorerSettings, horizon=1e-6, names=("horizon", "1e-06")),
    C("ExplorerSettings-plant-list", widgets.ExplorerSettings, plant=["arx"], names=("plant", "['arx']")),
    C("ExplorerSettings-plant", widgets.ExplorerSettings, plant="ARX", names=("plant", "'ARX'")),
    C("ExplorerSettings-payload", widgets.ExplorerSettings, payload=0.15, names=("payload", "0.15")),
    C("ExplorerSettings-n_segments", widgets.ExplorerSettings, n_segments=4, names=("n_segments", "4")),
    C("ExplorerSettings-phase_margin", widgets.ExplorerSettings, phase_margin=90.0, names="phase_margin"),
    C("ExplorerSettings-kp", widgets.ExplorerSettings, kp=INF, names="kp"),
    C("ExplorerSettings-reference", widgets.ExplorerSettings, reference="ramp", names="reference"),
    C("ExplorerSettings-controller", widgets.ExplorerSettings,
      controller="PID", names=("controller", "'PID'")),
    C("ExplorerSettings-load_torque", widgets.ExplorerSettings,
      load_torque=2.0, names=("load_torque", "2.0")),
    C("ExplorerSettings-load_torque-nan", widgets.ExplorerSettings,
      load_torque=math.nan, names="load_torque"),
    C("torque_limits-str", widgets.torque_limits, ["a", "b"], names="torque"),
    C("explore-settings", widgets.explore, {"plant": "arx"}, names="settings"),
    C("Explorer-settings", widgets.Explorer, "arx", names="settings"),
    C("plot_result-result", widgets.plot_result, SETTINGS, names="result"),
    # --- flexarm.vibration (every case is refused before identification, design or a run) --------
    C("frequency_response-dt", vibration.frequency_response, *SS2, 0.0, [1.0],
      names=("dt", "0.0", "(0, inf)")),
    C("frequency_response-omega", vibration.frequency_response, *SS2, 1e-3, [NAN], names=("omega", "nan")),
    C("frequency_response-blocks", vibration.frequency_response, *SS2, 1e-3, [1.0], blocks=-2,
      names=("blocks", "-2", "[0, inf]")),
    C("frequency_response-blocks-bool", vibration.frequency_response, *SS2, 1e-3, [1.0], blocks=True,
      names=("blocks", "True")),
    C("SlewTask-angle", vibration.SlewTask, angle=-0.5, names=("angle", "-0.5", "(0, inf)")),
    C("as_identified_models-type", vibration.as_identified_models, [1.0], names=("model", "list")),
    C("as_identified_models-missing", vibration.as_identified_models, {"hub_angle": None},
      names=("model", "'tip_deflection'")),
    C("as_identified_models-length", vibration.as_identified_models, {}, length=-1.0,
      names=("length", "-1.0")),
    C("simulate_on_model-design", vibration.simulate_on_model, "robust_pid", None, names="design"),
    C("SlewTask-angle-str", vibration.SlewTask, angle="0.5", names=("angle", "'0.5'")),
    C("SlewTask-horizon-bool", vibration.SlewTask, horizon=True, names=("horizon", "True")),
    C("SlewTask-start-nan", vibration.SlewTask, start=NAN, names=("start", "nan")),
    C("SlewTask-step-inf", vibration.SlewTask, step=INF, names=("step", "inf")),
    C("SlewTask-impulse-nan", vibration.SlewTask, impulse=NAN, names=("impulse", "nan")),
    C("SlewTask-settle_band", vibration.SlewTask, settle_band=0.0, names=("settle_band", "0.0")),
    C("SlewTask-step_time", vibration.SlewTask, step_time=0.5, names=("step_time", "0.5", "[2.7, 6.5]")),
    C("bang_bang_command-task", vibration.bang_bang_command, "slew", 1.0, 1e-3,
      names=("task", "SlewTask", "str")),
    C("bang_bang_command-amplitude", vibration.bang_bang_command, TASK, INF, 1e-3,
      names=("amplitude", "inf")),
    C("bang_bang_command-amplitude-nan", vibration.bang_bang_command, TASK, NAN, 1e-3,
      names=("amplitude", "nan")),
    C("bang_bang_command-dt", vibration.bang_bang_command, TASK, 1.0, 0.0,
      names=("dt", "0.0")),
    C("bang_bang_command-dt-horizon", vibration.bang_bang_command, TASK, 1.0, 100.0,
      names=("dt", "100.0", "6.5")),
    C("bang_bang_command-dt-memory", vibration.bang_bang_command, TASK, 1.0, 1e-12,
      names=("dt", "1e-12", "MEMORY_LIMIT")),
    C("rigid_trajectory-torque", vibration.rigid_trajectory, "abc", 1e-3, 1.0, names=("torque", "'abc'")),
    C("rigid_trajectory-dt", vibration.rigid_trajectory, [1.0], NAN, 1.0,
      names=("dt", "nan")),
    C("rigid_trajectory-inertia", vibration.rigid_trajectory, [1.0], 1e-3, 0.0, names=("inertia", "0.0")),
    C("zv_shaper-frequency", vibration.zv_shaper, -1.0, 0.1, names=("frequency_hz", "-1.0")),
    C("zv_shaper-damping", vibration.zv_shaper, 1.0, 1.0, names=("damping_ratio", "1.0", "[0.0, 1.0)")),
    C("zvd_shaper-damping-bool", vibration.zvd_shaper, 1.0, True, names=("damping_ratio", "True")),
    C("zvd_shaper-frequency-str", vibration.zvd_shaper, "10", 0.1, names=("frequency_hz", "'10'")),
    C("Shaper-length", vibration.Shaper, np.array([0.0, 0.1]), np.array([1.0]),
      names=("times", "amplitudes", "2", "1")),
    C("Shaper-times-str", vibration.Shaper, "a", np.array([1.0]), names=("times", "'a'")),
    C("Shaper-times-descending", vibration.Shaper, np.array([0.0, -0.1]), np.array([0.5, 0.5]),
      names=("times", "ascending", "-0.1")),
    C("Shaper-amplitudes-nan", vibration.Shaper, np.array([0.0]), np.array([NAN]),
      names=("amplitudes", "nan")),
    C("Shaper.convolve-other", SHAPER.convolve, 3, names=("other", "Shaper", "int")),
    C("shape-shaper", vibration.shape, np.ones(10), 1e-3, "zv", names=("shaper", "Shaper", "str")),
    C("shape-command", vibration.shape, [[1.0]], 1e-3, SHAPER, names=("command", "(1, 1)")),
    C("shape-dt", vibration.shape, np.ones(10), -1e-3, SHAPER, names=("dt", "-0.001")),
    C("residual_vibration-shaper", vibration.residual_vibration, None, 1.0, 0.1,
      names=("shaper", "Shaper", "NoneType")),
    C("residual_vibration-frequency", vibration.residual_vibration, SHAPER, NAN, 0.1,
      names=("frequency_hz", "nan")),
    C("residual_vibration-damping", vibration.residual_vibration, SHAPER, 10.0, -0.1,
      names=("damping_ratio", "-0.1")),
    C("identified_models-dt", vibration.identified_models, dt=0.0,
      names=("dt", "0.0")),
    C("identified_models-dt-memory", vibration.identified_models, dt=1e-9,
      names=("dt", "1e-09", "MEMORY_LIMIT")),
    C("identified_models-payload", vibration.identified_models, payload=-1.0, names=("payload", "-1.0")),
    C("identified_models-damping", vibration.identified_models, damping_ratio=1.0,
      names=("damping_ratio", "1.0", "[0.0, 1.0)")),
    C("identified_models-snr", vibration.identified_models, snr_db=NAN, names=("snr_db", "nan")),
    C("identified_models-order", vibration.identified_models, order=2, names=("order", "2", "[4, inf]")),
    C("identified_models-order-float", vibration.identified_models, order=8.0, names=("order", "8.0")),
    C("identified_models-block_rows", vibration.identified_models, block_rows=4, names=("block_rows", "4")),
    C("identified_models-block_rows-record", vibration.identified_models, block_rows=10**6,
      names=("block_rows", "4999", "1000000")),
    C("identified_models-dt-record", vibration.identified_models, dt=1.0,
      names=("block_rows", "dt = 1.0")),
    C("closed_loop_spectral_radius-neither", vibration.closed_loop_spectral_radius, PD_HUB, RA,
      names=("params", "models")),
    C("closed_loop_spectral_radius-both", vibration.closed_loop_spectral_radius, PD_HUB, RA,
      params=ArmParameters(), models=MODELS, names=("params", "models")),
    C("closed_loop_spectral_radius-models", vibration.closed_loop_spectral_radius, PD_HUB, RA, models="m",
      names=("models", "IdentifiedModels", "str")),
    C("closed_loop_spectral_radius-params", vibration.closed_loop_spectral_radius, PD_HUB, RA, params="arm",
      names=("params", "ArmParameters", "str")),
    C("closed_loop_spectral_radius-settings", vibration.closed_loop_spectral_radius, PD_HUB, RA,
      params=ArmParameters(), settings={}, names=("settings", "LoopSettings", "dict")),
    C("closed_loop_spectral_radius-inputs", vibration.closed_loop_spectral_radius, PD_HUB,
      ("reference", "tip_acceleration"), models=MODELS, names=("inputs", "'tip_acceleration'")),
    C("closed_loop_spectral_radius-controller", vibration.closed_loop_spectral_radius, "pid", RA,
      models=MODELS, names=("controller", "str")),
    C("loop_margins-models", vibration.loop_margins, PD_HUB, RA, "m", names=("models", "IdentifiedModels")),
    C("loop_margins-n_frequencies", vibration.loop_margins, PD_HUB, RA, MODELS, n_frequencies=5,
      names=("n_frequencies", "5", "[10, inf]")),
    C("loop_margins-n_frequencies-memory", vibration.loop_margins, PD_HUB, RA, MODELS, n_frequencies=10**9,
      names=("n_frequencies", "1000000000", "MEMORY_LIMIT")),
    C("loop_margins-inputs", vibration.loop_margins, PD_HUB, "hub_angle", MODELS, names="inputs"),
    C("loop_margins-inputs-sensor", vibration.loop_margins, PD_HUB, ("reference", "tip_acceleration"), MODELS,
      names=("inputs", "'tip_acceleration'")),
    C("itae-length", vibration.itae, T, STEP[:50], names=("t", "error", "200", "50")),
    C("itae-t", vibration.itae, "t", STEP, names=("t", "'t'")),
    C("itae-error-nan", vibration.itae, T[:2], [0.0, NAN], names=("error", "nan")),
    C("hinf_design-models", vibration.hinf_design, [], names="models"),
    C("hinf_design-nominal", vibration.hinf_design, [MODELS], nominal=1, names=("nominal", "1")),
    C("hinf_design-max_sensitivity", vibration.hinf_design, [MODELS], max_sensitivity=0.5,
      names=("max_sensitivity", "0.5")),
    C("robust_designs-nominal", vibration.robust_designs, [MODELS], nominal=-1, names=("nominal", "-1")),
    C("lqg_ltr_design-q", vibration.lqg_ltr_design, MODELS, -1.0, names=("q", "-1.0")),
    C("lqr_margins-K", vibration.lqr_margins, MODELS, [1.0], names=("K", "5")),
    C("multiplicative_uncertainty-dt", vibration.multiplicative_uncertainty, MODELS.hub_angle,
      [MODELS.hub_angle], 0.0, [1.0], names=("dt", "0.0")),
    C("w_plane-dt", vibration.w_plane, MODELS.hub_angle, -1.0, names=("dt", "-1.0")),
    C("lqg_design-models", vibration.lqg_design, "m", names=("models", "IdentifiedModels", "str")),
    C("lqg_design-tip_weight", vibration.lqg_design, MODELS, tip_weight=0.0, names=("tip_weight", "0.0")),
    C("lqg_design-deflection_weight", vibration.lqg_design, MODELS, deflection_weight=NAN,
      names=("deflection_weight", "nan")),
    C("lqg_design-torque_weight", vibration.lqg_design, MODELS, torque_weight=-1.0,
      names=("torque_weight", "-1.0", "(0, inf)")),
    C("lqg_design-integral_weight", vibration.lqg_design, MODELS, integral_weight="a",
      names=("integral_weight", "'a'")),
    C("lqg_design-disturbance_std", vibration.lqg_design, MODELS, disturbance_std=-1.0,
      names=("disturbance_std", "-1.0")),
    C("lqg_design-state_noise", vibration.lqg_design, MODELS, state_noise=NAN, names=("state_noise", "nan")),
    C("lqg_design-noise", vibration.lqg_design, MODELS, noise=0.1, names=("noise", "SensorNoise", "float")),
    C("lqg_design-tracking_time", vibration.lqg_design, MODELS, tracking_time=0.0,
      names=("tracking_time", "0.0")),
    C("optimise_pid-start", vibration.optimise_pid, MODELS.tip_displacement, np.ones(100), "pid",
      names=("start", "DiscretePID", "str")),
    C("optimise_pid-plant", vibration.optimise_pid, "plant", np.ones(100), PD_HUB,
      names=("plant", "StateSpace", "str")),
    C("optimise_pid-plant-mimo", vibration.optimise_pid, MODELS.plant, np.ones(100), PD_HUB,
      names=("plant", "SISO", "2 outputs")),
    C("optimise_pid-plant-dt", vibration.optimise_pid, control.ss([[0.5]], [[1.0]], [[1.0]], [[0.0]], 0.01),
      np.ones(100), PD_HUB, max_evaluations=4, names=("plant.dt", "0.01")),
    C("optimise_pid-reference", vibration.optimise_pid, MODELS.tip_displacement, [NAN], PD_HUB,
      names=("reference", "nan")),
    C("optimise_pid-torque_limit", vibration.optimise_pid, MODELS.tip_displacement, np.ones(100), PD_HUB,
      torque_limit=-1.0, names=("torque_limit", "-1.0", "(0.0, inf]")),
    C("optimise_pid-torque_penalty", vibration.optimise_pid, MODELS.tip_displacement, np.ones(100), PD_HUB,
      torque_penalty=NAN, names=("torque_penalty", "nan")),
    C("optimise_pid-max_sensitivity", vibration.optimise_pid, MODELS.tip_displacement, np.ones(100), PD_HUB,
      max_sensitivity="2", names=("max_sensitivity", "'2'")),
    C("optimise_pid-max_sensitivity-low", vibration.optimise_pid, MODELS.tip_displacement, np.ones(100),
      PD_HUB,
      max_sensitivity=0.5, names=("max_sensitivity", "0.5", "(1.0, inf]")),
    C("optimise_pid-max_evaluations", vibration.optimise_pid, MODELS.tip_displacement, np.ones(100), PD_HUB,
      max_evaluations=2, names=("max_evaluations", "2")),
    C("optimise_pid-seed", vibration.optimise_pid, MODELS.tip_displacement, np.ones(100), PD_HUB, seed=-1,
      names=("seed", "-1")),
    C("optimise_pid-seed-float", vibration.optimise_pid, MODELS.tip_displacement, np.ones(100), PD_HUB,
      seed=0.5, names=("seed", "0.5")),
    C("chirp_check-design", vibration.chirp_check, "d", ARM0, names=("design", "ControllerDesign", "str")),
    C("chirp_check-band", vibration.chirp_check, TWO_DOF, ARM0, band_hz=(50.0, 5.0),
      names=("band_hz", "(50.0, 5.0)")),
    C("disturbance_attenuation-params", vibration.disturbance_attenuation, None, (), "p",
      names=("params", "ArmParameters", "str")),
    C("disturbance_response-disturbance", vibration.disturbance_response, None, (), ARM0, [1.0],
      disturbance="hub", names=("disturbance", "'hub'")),
    C("estimate_inertia-p0", vibration.estimate_inertia, T, STEP, STEP, p0=-1.0, names=("p0", "-1.0")),
    C("estimate_inertia-length", vibration.estimate_inertia, T, STEP[:10], STEP, names=("hub_angle", "10")),
    C("floor_time-angle", vibration.floor_time, -0.5, 0.05, 1.0, names=("angle", "-0.5")),
    C("hub_pid-inertia", vibration.hub_pid, -1.0, 1e-3, names=("inertia", "-1.0")),
    C("integrator_time_constant-dt", vibration.integrator_time_constant, [0.5], 0.0,
      names=("dt", "0.0")),
    C("itae_torque_cost-penalty", vibration.itae_torque_cost, -1.0, names=("torque_penalty", "-1.0")),
    C("minimum_time_task-task", vibration.minimum_time_task, "t", 0.05, 1.0,
      names=("task", "SlewTask", "str")),
    C("minimum_time_task-headroom", vibration.minimum_time_task, vibration.SlewTask(), 0.05, 1.0,
      headroom=1.5,
      names=("headroom", "1.5")),
    C("modal_damping-params", vibration.modal_damping, None, (), "p",
      names=("params", "ArmParameters", "str")),
    C("rate_gain_limit-dt", vibration.rate_gain_limit, ARM0, 0.0, names=("dt", "0.0")),
    C("scheduled_family-payloads", vibration.scheduled_family, [0.0], names=("payloads", "at least 2")),
    C("scheduled_family-progress", vibration.scheduled_family, [0.0, 0.01], progress="yes", exc=TypeError,
      names=("progress", "'yes'")),
    C("ScheduledFamily-inertias", vibration.ScheduledFamily, np.array([0.0, 0.1]), (MODELS, MODELS),
      np.array([0.1, 0.05]), names=("inertias", "ascend")),
    C("ScheduledDesign-family", vibration.ScheduledDesign, "s", "fam", TWO_DOF,
      names=("family", "ScheduledFamily")),
    C("two_dof_design-models", vibration.two_dof_design, "m", names=("models", "IdentifiedModels", "str")),
    C("two_dof_design-shaper", vibration.two_dof_design, MODELS, shaper="zx", names=("shaper", "'zx'")),
    C("weakest_stabilising_pd-params", vibration.weakest_stabilising_pd, "p",
      names=("params", "ArmParameters")),
    C("design_controllers-models", vibration.design_controllers, "m", names=("models", "IdentifiedModels")),
    C("design_controllers-task", vibration.design_controllers, MODELS, "slew",
      names=("task", "SlewTask", "str")),
    C("design_controllers-settings", vibration.design_controllers, MODELS, settings={},
      names=("settings", "LoopSettings", "dict")),
    C("design_controllers-dt", vibration.design_controllers, MODELS,
      settings=arm_loop.LoopSettings(dt=2e-3), names=("settings.dt", "0.001", "0.002")),
    C("design_controllers-pd_bandwidth", vibration.design_controllers, MODELS, pd_bandwidth_hz=-1.0,
      names=("pd_bandwidth_hz", "-1.0", "(0, inf)")),
    C("design_controllers-pd_damping", vibration.design_controllers, MODELS, pd_damping=NAN,
      names=("pd_damping", "nan")),
    C("design_controllers-derivative_filter", vibration.design_controllers, MODELS, derivative_filter=0.0,
      names=("derivative_filter", "0.0")),
    C("design_controllers-optimiser_evaluations", vibration.design_controllers, MODELS,
      optimiser_evaluations=1,
      names=("optimiser_evaluations", "1", "[4, inf]")),
    C("run_task-design", vibration.run_task, "pd", names=("design", "ControllerDesign", "str")),
    C("run_task-task", vibration.run_task, DESIGN, "slew", names=("task", "SlewTask")),
    C("run_task-payload", vibration.run_task, DESIGN, payload=-1.0, names=("payload", "-1.0")),
    C("run_task-damping", vibration.run_task, DESIGN, damping_ratio=2.0, names=("damping_ratio", "2.0")),
    C("run_task-settings", vibration.run_task, DESIGN, settings=1, names=("settings", "LoopSettings", "int")),
    C("settling_time-final", vibration.settling_time, T, STEP, NAN, 0.1, names=("final", "nan")),
    C("settling_time-band", vibration.settling_time, T, STEP, 1.0, 0.0, names=("band", "0.0", "(0, inf)")),
    C("settling_time-length", vibration.settling_time, T, STEP[:5], 1.0, 0.1, names=("t", "y", "200", "5")),
    C("settling_time-start", vibration.settling_time, T, STEP, 1.0, 0.1, start=NAN, names=("start", "nan")),
    C("settling_time-end", vibration.settling_time, T, STEP, 1.0, 0.1, end="x", names=("end", "'x'")),
    C("settling_time-window", vibration.settling_time, T, STEP, 1.0, 0.1, start=0.5, end=0.1,
      names=("end", "start", "0.5", "0.1")),
    C("spectrum-resolution", vibration.spectrum, T, STEP, start=0.0, end=0.5, resolution_hz=0.0,
      names=("resolution_hz", "0.0")),
    C("spectrum-resolution-memory", vibration.spectrum, T, STEP, start=0.0, end=0.5, resolution_hz=1e-12,
      names=("resolution_hz", "1e-12", "MEMORY_LIMIT")),
    C("spectrum-window", vibration.spectrum, T, STEP, start=5.0, end=6.0,
      names=("start", "end", "[5.0, 6.0)")),
    C("spectrum-end", vibration.spectrum, T, STEP, start=0.5, end=0.1, names=("end", "0.1", "(0.5, inf]")),
    C("spectrum-start", vibration.spectrum, T, STEP, start=NAN, end=1.0, names=("start", "nan")),
    C("spectrum-length", vibration.spectrum, T, STEP[:5], start=0.0, end=1.0, names=("t", "y", "200", "5")),
    C("spectrum-t", vibration.spectrum, T[::-1], STEP, start=0.0, end=1.0, names=("t", "increasing")),
    C("slew_metrics-result", vibration.slew_metrics, "run", DESIGN, TASK, (F, ONES), [1.0, 2.0, 3.0],
      names=("result", "LoopResult", "str")),
    C("slew_metrics-design", vibration.slew_metrics, LOOP, None, TASK, (F, ONES), [1.0, 2.0, 3.0],
      names=("design", "ControllerDesign")),
    C("slew_metrics-task", vibration.slew_metrics, LOOP, DESIGN, {}, (F, ONES), [1.0, 2.0, 3.0],
      names=("task", "SlewTask", "dict")),
    C("slew_metrics-reference_spectrum", vibration.slew_metrics, LOOP, DESIGN, TASK, ONES, [1.0, 2.0, 3.0],
      names=("reference_spectrum", "pair", "ndarray")),
    C("evaluate-designs", vibration.evaluate, [DESIGN], MODELS, names=("designs", "dict", "list")),
    C("evaluate-designs-bang_bang", vibration.evaluate, {"pd": DESIGN}, MODELS,
      names=("designs", "'bang_bang'", "['pd']")),
    C("evaluate-designs-value", vibration.evaluate, {"bang_bang": 1}, MODELS,
      names=("designs['bang_bang']", "ControllerDesign", "int")),
    C("evaluate-models", vibration.evaluate, {"bang_bang": DESIGN}, "m",
      names=("models", "IdentifiedModels")),
    C("evaluate-task", vibration.evaluate, {"bang_bang": DESIGN}, MODELS, "slew", names=("task", "SlewTask")),
    C("evaluate-payloads", vibration.evaluate, {"bang_bang": DESIGN}, MODELS, payloads=[0.0, -1.0],
      names=("payloads[1]", "-1.0", "[0, inf)")),
    C("evaluate-payloads-float", vibration.evaluate, {"bang_bang": DESIGN}, MODELS, payloads=0.0,
      names=("payloads", "0.0")),
    C("evaluate-payloads-empty", vibration.evaluate, {"bang_bang": DESIGN}, MODELS, payloads=[],
      names="payloads"),
    C("evaluate-damping", vibration.evaluate, {"bang_bang": DESIGN}, MODELS, damping_ratio=NAN,
      names=("damping_ratio", "nan")),
    C("evaluate-settings", vibration.evaluate, {"bang_bang": DESIGN}, MODELS, settings="s",
      names=("settings", "LoopSettings", "str")),
    C("evaluate-progress", vibration.evaluate, {"bang_bang": DESIGN}, MODELS, progress="yes",
      exc=TypeError, names=("progress", "'yes'")),
    C("export_controllers-designs", vibration.export_controllers, [DESIGN],
      names=("designs", "dict", "list")),
    C("export_controllers-designs-value", vibration.export_controllers, {"a": 1},
      names=("designs['a']", "ControllerDesign", "int")),
    C("export_controllers-settings", vibration.export_controllers, {"pd": DESIGN}, "s",
      names=("settings", "LoopSettings", "str")),
    C("export_controllers-damping", vibration.export_controllers, {"pd": DESIGN}, None, "x",
      names=("damping_ratio", "'x'")),
    # --- silent nonsense a probe found: a loop that diverges, matrices and signals out of range ------
    C("arm_loop.simulate-unstable-controller", arm_loop.simulate, UNSTABLE, 3.0, inputs=("hub_angle",),
      settings=arm_loop.LoopSettings(torque_limit=INF), exc=DivergenceError,
      names=("diverged at sample 37 of 3000", "commanded torque", "beyond 1e+06")),
    C("arm_loop.simulate-unstable-controller-windup", arm_loop.simulate, UNSTABLE, 3.0, inputs=("hub_angle",),
      settings=arm_loop.LoopSettings(anti_windup=False), exc=DivergenceError,
      names=("diverged at sample 37 of 3000", "winds up")),
    C("arm_loop.simulate-unstable-controller-drive", arm_loop.simulate, UNSTABLE, 3.0, inputs=("hub_angle",),
      params=ArmParameters(**LAB_DRIVE), settings=arm_loop.LoopSettings(torque_limit=INF, drive_substeps=1),
      exc=DivergenceError, names=("diverged at sample", "commanded torque", "beyond 1e+06")),
    C("arm_loop.simulate-positive-feedback", arm_loop.simulate, control.ss([], [], [], [[-20.0, 20.0]], 1e-3),
      3.0, inputs=RA, reference=0.1, settings=arm_loop.LoopSettings(torque_limit=INF), exc=DivergenceError,
      names=("diverged at sample", "unstable")),
    C("arm_loop.simulate-inf-gain", arm_loop.simulate, control.ss([], [], [], [[INF, -20.0]], 1e-3), 0.01,
      inputs=RA, names=("controller.D", "inf", "(0, 0)")),
    C("arm_loop.simulate-nan-A", arm_loop.simulate, control.ss([[NAN]], [[1.0]], [[1.0]], [[0.0]], 1e-3),
      0.01, inputs=("hub_angle",), names=("controller.A", "nan")),
    C("arm_loop.simulate-nan-tf", arm_loop.simulate, control.tf([1.0, NAN], [1.0, 0.5], 1e-3), 0.01,
      inputs=("hub_angle",), names=("controller.num", "nan", "index 1")),
    C("arm_loop.simulate-impulse-overflow", arm_loop.simulate, None, 0.01,
      disturbance=arm_loop.Disturbance(hub_torque_impulse=1e306),
      names=("hub_torque_impulse=1e+306", "dt=0.001", "float range")),
    C("Disturbance.signals-overflow", arm_loop.Disturbance(tip_force_impulse=1e306).signals, 10, 1e-3,
      names=("tip_force_impulse=1e+306", "dt=0.001")),
    C("tracking_gain-nan", arm_loop.tracking_gain, control.ss([[1.0]], [[1.0]], [[INF]], [[0.0]], 1e-3), 0.1,
      names=("controller.C", "inf")),
    C("linear_controller-nan", arm_loop.linear_controller, control.ss([], [], [], [[NAN, 1.0]], 1e-3), RA,
      names=("controller.D", "nan")),
    C("closed_loop_spectral_radius-nan-controller", vibration.closed_loop_spectral_radius,
      control.ss([[NAN]], [[1.0, 0.0]], [[1.0]], [[0.0, 0.0]], 1e-3), RA, params=ArmParameters(),
      names=("controller.A", "nan")),
    C("closed_loop_spectral_radius-nan-models", vibration.closed_loop_spectral_radius, PD_HUB, RA,
      models=NAN_MODELS, names=("models.plant.A", "nan")),
    C("loop_margins-nan-models", vibration.loop_margins, PD_HUB, RA, NAN_MODELS,
      names=("models.plant.A", "nan")),
    C("mse-complex", validation.mse, [1 + 1j, 2.0], [1.0, 2.0], names=("y", "real", "complex")),
    C("fd.simulate-complex", fd.simulate, np.zeros(10, dtype=complex), 4e-5, names=("torque", "complex")),
    C("rls-complex", arx.rls, U + 0j, Y, 2, 2, names=("u", "complex")),
    C("Shaper-sum", vibration.Shaper, [0.0], [5.0], names=("amplitudes", "sum to 1", "5.0")),
    C("Shaper-sum-zero", vibration.Shaper, [0.0, 0.1], [0.5, -0.5], names=("amplitudes", "sum to 1", "0.0")),
    C("settling_time-decreasing", vibration.settling_time, T[::-1], STEP, 1.0, 0.1,
      names=("t must be strictly increasing", "t[0] = 1.0", "t[1]")),
    C("frf-detrend", validation.frf, U, Y, 1.0, detrend="bogus", names=("detrend", "'bogus'", "'linear'")),
    C("frf-detrend-true", validation.frf, U, Y, 1.0, detrend=True, names=("detrend", "True")),
    # identification: bounds, flags, matrices and the argument the caller gave
    C("free_run-unstable", ident.free_run, control.ss([[1.2]], [[1.0]], [[1.0]], [[0.0]], 1.0), U,
      exc=DivergenceError, names=("diverged at sample", "largest pole modulus 1.2", "above the bound")),
    C("free_run-nan-A", ident.free_run, control.ss([[INF]], [[1.0]], [[1.0]], [[0.0]], 1.0), U,
      names=("sys.A", "inf")),
    C("poles-nan-B", ident.poles, control.ss([[0.5]], [[NAN]], [[1.0]], [[0.0]], 1.0),
      names=("sys.B", "nan")),
    C("model_entry-nan", ident.model_entry, "m", control.ss([[0.5]], [[1.0]], [[NAN]], [[0.0]], 1.0),
      payload=0.0, output="y", names=("sys.C", "nan")),
    C("oe-init-nan", ident.oe, U, Y, 1.0, init=control.ss([[NAN]], [[1.0]], [[1.0]], [[0.0]], 1.0),
      names=("init.A", "nan")),
    C("oe-init-str", ident.oe, U, Y, 1.0, init="n4sid", names=("init", "StateSpace", "str")),
    C("oe-init-continuous", ident.oe, U, Y, 1.0, init=control.ss([[-1.0]], [[1.0]], [[1.0]], [[0.0]]),
      names=("init", "discrete-time")),
    C("oe-feedthrough", ident.oe, U, Y, 1.0, 2, feedthrough="no", exc=TypeError,
      names=("feedthrough", "'no'")),
    C("n4sid-order-record", ident.n4sid, U[:50], Y[:50], 1.0, 10,
      names=("order=10", "82 samples", "got 50")),
    C("ident.select_order-order-record", ident.select_order, U[:50], Y[:50], U, Y, 1.0, orders=[10],
      names=("order=10", "82 samples")),
    C("ident.select_order-y_val", ident.select_order, U, Y, U, np.zeros(300), 1.0, orders=[2],
      names=("y_val", "constant", "0.0")),
    C("aic-zeros", ident.aic, np.zeros(10), 2, names=("residuals", "zero")),
    C("identification_record-payload-loop", ident.identification_record, "prbs", 1.0, payload=1e6,
      names=("payload=1000000.0", "unstable", "smaller payload")),
    C("identification_record-amplitude-range", ident.identification_record, "prbs", 1.0, amplitude=1e200,
      names=("amplitude=1e+200", "float range")),
    C("identification_record-duration-memory", ident.identification_record, "prbs", 1e8,
      names=("duration", "100000000.0", "MEMORY_LIMIT")),
    C("excitation-memory", ident.excitation, "prbs", 10**11, 1e-3,
      names=("n_samples", "100000000000", "MEMORY_LIMIT")),
    C("payload_study-cache", fa.studies.identification.payload_study, 0.0, cache="no", exc=TypeError,
      names=("cache", "'no'")),
    # --- flexarm.files / plotting savers / report / diagrams / workbook -------------------------------
    C("save_results-name", files.save_results, "../x", {}, names=("name", "'../x'")),
    C("save_results-results", files.save_results, "x", [1, 2], names="results"),
    C("save_table-df", files.save_table, [1, 2], "x", names="df"),
    C("save_table-name", files.save_table, pd.DataFrame(), "a/b", names=("name", "'a/b'")),
    C("load_results-name", files.load_results, 5, names=("name", "5")),
    C("output_folder-name", files.output_folder, "a/b", names="name"),
    C("destination-path", files.destination, 3, names="path"),
    C("atomic_path-path", files.atomic_path, None, names="path"),
    C("savefig-name", plotting.savefig, None, "fig/../x", names="name"),
    C("savefig-fig", plotting.savefig, "fig", "x", names="fig"),
    C("step_metrics_table-runs", plotting.step_metrics_table, [], T, STEP, step_time=0.1,
      disturbance_time=0.5, names="runs"),
    C("error_figure-errors", plotting.error_figure, T, [1.0], names="errors"),
    C("frf_comparison_figure-fmax", plotting.frf_comparison_figure, {}, fmax=-1.0, names="fmax"),
    C("loop_response_figure-results", plotting.loop_response_figure, [], names="results"),
    C("plot_frf-axes", plotting.plot_frf, None, F, ONES, names="axes"),
    C("plot_correlation_test-ax", plotting.plot_correlation_test, None, CORR, "phi_ee", names="ax"),
    C("plot_correlation_test-result", plotting.plot_correlation_test, AX, None, "phi_ee", names="result"),
    C("plot_correlation_test-name", plotting.plot_correlation_test, AX, CORR, "phi_xx",
      names=("name", "'phi_xx'")),
    C("mark_frequencies-freqs", plotting.mark_frequencies, AX, "f", names="freqs"),
    C("mark_frequencies-ax", plotting.mark_frequencies, "ax", [1.0], names="ax"),
    C("frf_axes-fig", plotting.frf_axes, "fig", names="fig"),
    C("frf_coherence_axes-fig", plotting.frf_coherence_axes, "fig", names="fig"),
    C("zoomed_record_axes-zooms", plotting.zoomed_record_axes, 5, names="zooms"),
    C("bla_figure-results", plotting.bla_figure, {"a": 1.0}, title="t", names="results"),
    C("metric_by_payload_figure-table", plotting.metric_by_payload_figure, [1], "settling_time", ylabel="s",
      title="t", names=("table", "DataFrame", "list")),
    C("metric_by_payload_figure-column", plotting.metric_by_payload_figure, TABLE, "rms", ylabel="s",
      title="t",
      names=("column", "'rms'", "settling_time")),
    C("metric_by_payload_figure-columns", plotting.metric_by_payload_figure, TABLE[["settling_time"]],
      "settling_time", ylabel="s", title="t", names=("table", "controller", "payload_g")),
    C("metric_by_payload_figure-values", plotting.metric_by_payload_figure,
      TABLE.assign(settling_time=["a", "b"]),
      "settling_time", ylabel="s", title="t", names=("column", "'settling_time'", "numbers")),
    C("metric_by_payload_figure-log", plotting.metric_by_payload_figure, TABLE, "settling_time", ylabel="s",
      title="t", log="no", exc=TypeError, names=("log", "'no'")),
    C("metric_by_payload_figure-goal", plotting.metric_by_payload_figure, TABLE, "settling_time", ylabel="s",
      title="t", goal=NAN, names=("goal", "nan")),
    C("slew_response_figure-runs", plotting.slew_response_figure, [], ["pd"], [0], angle=0.5, length=1.0,
      names=("runs", "dict", "list")),
    C("slew_response_figure-runs-missing", plotting.slew_response_figure, {("pd", 0.0): LOOP}, ["pd"],
      [0.0, 0.025], angle=0.5, length=1.0, names=("runs", "('pd', 0.025)")),
    C("slew_response_figure-names", plotting.slew_response_figure, {}, "pd", [0], angle=0.5, length=1.0,
      names=("names", "'pd'")),
    C("slew_response_figure-payloads", plotting.slew_response_figure, {}, ["pd"], [], angle=0.5, length=1.0,
      names="payloads"),
    C("slew_response_figure-payloads-int", plotting.slew_response_figure, {}, ["pd"], 0, angle=0.5,
      length=1.0,
      names=("payloads", "0")),
    C("slew_response_figure-angle", plotting.slew_response_figure, {}, ["pd"], [0], angle=NAN, length=1.0,
      names=("angle", "nan")),
    C("slew_response_figure-length", plotting.slew_response_figure, {}, ["pd"], [0], angle=0.5, length=-1.0,
      names=("length", "-1.0")),
    C("build_report-folder", report.build_report, 5, names="folder"),
    C("figure_index-folder", report.figure_index, 5, names="folder"),
    C("Diagram-width", diagrams.Diagram, -1.0, 1.0, names="width"),
    C("arm_schematic-deflection", diagrams.arm_schematic, NAN, names="deflection"),
    C("narx_structure-neurons", diagrams.narx_structure, 0, names="neurons_shown"),
    C("pid_loop-disturbance_at", diagrams.pid_loop, "G", disturbance_at="middle", names="disturbance_at"),
    C("discover-folder", workbook.discover, 5, names="folder"),
    C("figures_written-path", workbook.figures_written, 5, names="path"),
    C("strip_volatile-nb", workbook.strip_volatile, "nb", names="nb"),
    C("notebook_defaults-text", workbook.notebook_defaults, 5, names="text"),
    C("changed_parameters-values", workbook.changed_parameters, {}, [1], names="values"),
    C("run_name-number", workbook.run_name, 5, {}, names="number"),
    C("run_notebook-notebook", workbook.run_notebook, "05", names="notebook"),
    C("recover-root", workbook.recover, 5, names="root"),
    C("check_parameters-values", runs.check_parameters, {}, [1], names="values"),
    C("check_parameters-bool", runs.check_parameters, {"q": False}, {"q": "no"}, names=("q", "bool", "'no'")),
    C("parse_value-text", runs.parse_value, 5, names="text"),
    C("refuse_mid_swap-folder", runs.refuse_mid_swap, 5, names="folder"),
    C("read_json-path", files.read_json, 5, names="path"),
    # notebook 09's study and notebook 10's NARX-tuned PID
    C("payload_study-payload", fa.studies.identification.payload_study, -1.0, names="payload"),
    C("payload_study-progress", fa.studies.identification.payload_study, 0.0, progress="no", exc=TypeError,
      names=("progress", "'no'")),
    C("coverage-n_seeds", fa.studies.error_bars.coverage, n_seeds=1, names=("n_seeds", "1")),
    C("coverage-level", fa.studies.error_bars.coverage, level=1.5, names=("level", "1.5")),
    C("coverage-progress", fa.studies.error_bars.coverage, progress="no", exc=TypeError,
      names=("progress", "'no'")),
    C("true_modes-n_modes", fa.studies.error_bars.true_modes,
      fa.ident.identification_record("prbs", 0.1), n_modes=0, names=("n_modes", "0")),
    C("StudySettings-narx_parallel_chunk",
      fa.studies.identification.StudySettings(narx_parallel_chunk=0).validated, names="narx_parallel_chunk"),
    C("identified_narx-output", fa.vibration.identified_narx, output="tip", names="output"),
    # notebook 11's hybrid model, its fits both ways and its study
    C("hybrid-hidden", ident.hybrid, U, Y, 1.0, 2, hidden=0, names=("hidden", "0")),
    C("hybrid-order", ident.hybrid, U, Y, 1.0, chunk=100, names="order"),
    C("compare_hybrid-model", ident.compare_hybrid, SS, U, Y, names=("model", "StateSpace")),
    C("free_run_fits-y_clean", ident.free_run_fits, SS, U, Y, Y[:-1], names="y_clean"),
    C("fit_noise_free-model", ident.fit_noise_free, object(), U, Y, names="model"),
    C("drive_record-excitation", fa.studies.intelligent.drive_record, ARM0, "sine", 1.0,
      names=("excitation", "sine")),
    C("model_comparison-params", fa.studies.intelligent.model_comparison, None, names="params"),
    C("ComparisonSettings-hidden", fa.studies.intelligent.ComparisonSettings, hidden=0,
      names=("hidden", "0")),
    C("ComparisonSettings-held_out-twice", fa.studies.intelligent.ComparisonSettings,
      held_out=(("bang_bang", 5.0, 2), ("bang_bang", 5.0, 3)), names=("held_out", "each kind once")),
    C("ComparisonSettings-selection-pair", fa.studies.intelligent.ComparisonSettings,
      selection=("chirp", 5.0), names=("selection", "(kind, duration, seed)")),
    C("ComparisonSettings-held_out-kind", fa.studies.intelligent.ComparisonSettings,
      held_out=(("sine", 5.0, 2),), names=("held_out[0] kind", "'sine'")),
    C("ComparisonSettings-estimation-duration", fa.studies.intelligent.ComparisonSettings,
      estimation=(("prbs",), -1.0, 0), names=("estimation duration", "-1.0")),
    C("fair_narx-neurons", fa.studies.fair_narx.fair_narx, U, Y, neurons=0, names=("neurons", "0")),
    C("identify_friction-params", fa.studies.friction_compensation.identify_friction, "arm", names="params"),
    C("identify_friction-duration", fa.studies.friction_compensation.identify_friction, ARM0, duration=-1.0,
      names=("duration", "-1.0")),
    C("friction_feedforward-fit", fa.studies.friction_compensation.friction_feedforward, np.ones(10), 1e-3,
      "fit", names="fit"),
    C("positioning_metrics-result", fa.studies.friction_compensation.positioning_metrics, None,
      fa.vibration.SlewTask(), 0.5, names="result"),
    C("compensation_runs-design", fa.studies.friction_compensation.compensation_runs, None,
      fa.vibration.SlewTask(), ARM0, None, names="design"),
    C("FairSettings-parallel_epochs", fa.studies.fair_narx.FairSettings, parallel_epochs=-1,
      names=("parallel_epochs", "-1")),
    C("table1_fair-records", fa.studies.fair_narx.table1_fair, U, Y, {}, names="records"),
    C("optimise_pid_narx-network", fa.vibration.optimise_pid_narx, None, [0.0, 1.0],
      pid.DiscretePID(1.0, dt=1e-3), names="network"),
]


@pytest.mark.parametrize("case", CASES, ids=[c.id for c in CASES])
def test_bad_input_is_refused(case):
    args = case.args
    if any(a is AX for a in args):
        import matplotlib.pyplot as plt

        args = tuple(plt.figure().add_subplot() if a is AX else a for a in args)
    with pytest.raises(case.exc) as info:
        result = case.func(*args, **case.kwargs)
        if inspect.isgenerator(result) or hasattr(result, "__enter__"):  # a context manager
            with result:
                pass
    message = str(info.value)
    for name in case.names:
        assert name in message, f"{name!r} not in the message {message!r}"
    assert type(info.value).__name__ not in ("AttributeError", "KeyError", "IndexError")


def test_case_ids_are_unique_and_every_case_calls_the_package():
    assert len({c.id for c in CASES}) == len(CASES), "case ids must be unique"
    outside = [c.id for c in CASES if not (_qualname(c.func) or "").startswith("flexarm.")]
    assert not outside, f"cases that call nothing of flexarm: {outside}"


def _qualname(obj) -> str | None:
    """``module.name`` of the public callable a case calls (a bound or unbound method counts
    for its class)."""
    owner = getattr(obj, "__self__", None)
    if owner is not None and not isinstance(owner, type(math)):
        obj = owner if isinstance(owner, type) else type(owner)
    elif "." in getattr(obj, "__qualname__", "") and not inspect.isclass(obj):
        mod = importlib.import_module(obj.__module__)
        obj = getattr(mod, obj.__qualname__.split(".")[0], obj)
    return f"{obj.__module__}.{obj.__qualname__}" if hasattr(obj, "__qualname__") else None


def test_every_public_callable_has_a_case():
    covered = {_qualname(c.func) for c in CASES}
    missing = []
    for module_name in MODULES:
        mod = importlib.import_module(module_name)
        for name in mod.__all__:
            obj = getattr(mod, name)
            if not callable(obj):
                continue
            where = f"{obj.__module__}.{obj.__qualname__}"
            if where in covered or where in NO_BAD_INPUT or f"{module_name}.{name}" in NO_BAD_INPUT:
                continue
            missing.append(f"{module_name}.{name}")
    assert not missing, f"public callables without a bad-input case: {sorted(set(missing))}"


def test_no_bad_input_lists_only_public_callables():
    for where in NO_BAD_INPUT:
        module_name, name = where.rsplit(".", 1)
        mod = importlib.import_module(module_name)
        assert name in mod.__all__ and callable(getattr(mod, name)), where


# --- the numbers behind a few refusals ---------------------------------------------------------------


def test_mse_does_not_overflow_where_the_result_is_a_float():
    # squares of 1e154 are 1e308, their sum over ten samples leaves the float range; the mean
    # does not
    y, y_hat = [1e154] * 5 + [-3e153] * 5, [0.0] * 10
    exact = sum(Fraction(v) ** 2 for v in y) / len(y)
    assert validation.mse(y, y_hat) == pytest.approx(float(exact), rel=1e-15)
    # and ordinary data keep the plain formula's arithmetic, bit for bit
    assert validation.mse(U, Y) == float(np.mean((U - Y) ** 2))


def test_memory_limit_is_public_and_stated():
    # the refusal states the public limit, in GiB
    stated = f"flexarm.MEMORY_LIMIT = {fa.MEMORY_LIMIT / 2**30:g} GiB"
    with pytest.raises(ValueError, match=re.escape(stated)):
        narx.NARXModel(10**6, 10**3)


def test_narx_model_keeps_its_dt_through_a_file(tmp_path):
    path = narx.NARXModel(2, 3, seed=1, dt=4e-5).save(tmp_path / "net.pt")
    assert narx.NARXModel.load(path).dt == 4e-5


def test_narx_load_of_a_text_file_names_the_file(tmp_path):
    path = tmp_path / "notes.pt"
    path.write_text("not a network")
    with pytest.raises(ValueError) as info:
        narx.NARXModel.load(path)
    assert "notes.pt" in str(info.value) and "is not a valid flexarm NARX file" in str(info.value)
    assert "pickle" not in str(info.value).lower()


def test_explorer_accepts_the_paper_rate_for_fixed_models():
    assert widgets.ExplorerSettings(plant="narx", dt=4e-5).dt == 4e-5
    assert widgets.ExplorerSettings(plant="eq16", auto_tune=np.bool_(False)).auto_tune is not None


def test_permuted_network_keeps_dt():
    net = narx.NARXModel(3, 2, dt=4e-5)
    assert net.permute_neurons([2, 0, 1]).dt == 4e-5


def test_linearize_narx_takes_the_model_dt():
    lin = pid.linearize_narx(narx.NARXModel(2, 2, dt=0.01))
    assert lin.dt == 0.01


def test_loop_flags_take_numpy_bools_as_the_rest_of_the_package():
    settings = arm_loop.LoopSettings(anti_windup=np.bool_(False))
    assert settings.anti_windup is False
    res = arm_loop.simulate(None, 0.01, fine_output=np.bool_(True), method="numpy")
    assert res.t_fine is not None and len(res.t_fine) == 10 * res.steps_per_sample


def test_vibration_submodules_are_private():
    # as arm_loop: the public surface is the package's __init__
    assert [m for m in MODULES if m.startswith("flexarm.vibration.")] == []
    assert {"design_controllers", "evaluate", "identified_models", "SlewTask"} <= set(vibration.__all__)


def test_shaper_fields_are_float_arrays():
    sh = vibration.Shaper([0, 1], [0.5, 0.5])
    assert sh.times.dtype == np.float64 and sh.amplitudes.tolist() == [0.5, 0.5]


def test_arm_loop_submodules_are_private():
    # the package's public surface is its __init__: pkgutil finds no public submodule
    assert [m for m in MODULES if m.startswith("flexarm.arm_loop.")] == []


def test_a_diverging_arm_loop_says_where_as_the_identified_models_do():
    # a controller pole at z = 2 fed by the encoder noise: the commanded torque doubles each
    # sample and leaves 1e6 times its scale (1 N m) at the same sample in both kernels
    for method in ("numpy", "numba"):
        with pytest.raises(DivergenceError) as info:
            arm_loop.simulate(UNSTABLE, 3.0, inputs=("hub_angle",), method=method,
                              settings=arm_loop.LoopSettings(torque_limit=INF))  # fmt: skip
        assert (info.value.sample, info.value.bound) == (37, pid.DIVERGENCE_FACTOR * 1.0)
        assert abs(info.value.value) > info.value.bound
    # the scale follows the drive: a 5 N m drive allows 5e6 N m before the loop counts as diverged
    with pytest.raises(DivergenceError) as info:
        arm_loop.simulate(UNSTABLE, 3.0, inputs=("hub_angle",),
                          settings=arm_loop.LoopSettings(torque_limit=5.0, anti_windup=False))  # fmt: skip
    assert info.value.bound == 5e6


def test_a_stable_loop_with_an_ideal_drive_needs_no_anti_windup_gain():
    # the drive never saturates at torque_limit=inf, so an unstable controller (here a PI's
    # integrator) runs without the gain it would need with a finite limit
    pi = control.tf([1.0, -0.9], [1.0, -1.0], 1e-3)
    res = arm_loop.simulate(pi, 0.05, inputs=("hub_angle",), settings=arm_loop.LoopSettings(torque_limit=INF))
    assert not res.saturated.any()


def test_fit_percent_does_not_depend_on_the_scale_of_y():
    # squares of subnormal or huge samples under- or overflow; the fit is the same ratio
    # (samples of a few bits, so that the subnormal ones hold them exactly)
    y, y_hat = np.array([1.0, 2.0, 3.0, 2.5]), np.array([1.125, 1.875, 3.25, 2.0])
    plain = validation.fit_percent(y, y_hat)
    assert validation.fit_percent(y * 2.0**-1060, y_hat * 2.0**-1060) == pytest.approx(plain, rel=1e-12)
    assert validation.fit_percent(y * 2.0**1000, y_hat * 2.0**1000) == pytest.approx(plain, rel=1e-12)
    with pytest.raises(ValueError, match=r"y must not be constant \(every sample is 5e-324\)"):
        validation.fit_percent([5e-324] * 3, [0.0] * 3)


def test_check_choice_matches_a_value_of_its_own_kind():
    from flexarm._checks import check_choice, check_instance

    assert check_choice("m", np.str_("numpy"), arm_loop.SIMULATE_METHODS) == "numpy"
    assert type(check_choice("s", np.int64(-1), (1, -1))) is int
    assert check_choice("d", False, (False, "linear")) is False
    for bad in (0, True, ["numpy"], None, "NUMPY"):
        with pytest.raises(ValueError, match=r"^m must be one of \('auto', 'numba', 'numpy'\), got "):
            check_choice("m", bad, arm_loop.SIMULATE_METHODS)
    with pytest.raises(ValueError, match="^d must be one of \\(False, 'linear'\\), got 0$"):
        check_choice("d", 0, (False, "linear"))
    assert check_instance("x", 3, int) == 3
    with pytest.raises(ValueError, match="^x must be an int or str, got float$"):
        check_instance("x", 3.0, (int, str))
    with pytest.raises(ValueError, match="^p must be an ArmParameters, got dict$"):
        check_instance("p", {}, ArmParameters)


def test_n4sid_of_a_huge_input_is_the_model_of_the_scaled_one():
    # u * 1e300: the spread's squares overflow; the model scales instead of losing B (a plant
    # with distinct poles, whose model is well conditioned)
    from scipy import signal

    y = signal.lfilter([0.0, 1.0, 0.5], [1.0, -1.5, 0.7], U)
    plain = ident.free_run(ident.n4sid(U, y, 1.0, 2), U)
    for k in (1e300, 1e-300):
        huge = ident.free_run(ident.n4sid(U * k, y, 1.0, 2), U * k)
        np.testing.assert_allclose(huge, plain, rtol=0, atol=1e-12 * np.max(np.abs(plain)))


def test_free_run_default_bound_lets_every_stable_model_through():
    # a lightly damped pair at 0.9999 and a pole at 1 (an integrator): bounded by n s, far
    # below the default 1e6 n s; a pole at 1.2 leaves it, as ARXModel.simulate's default does
    wn, r = 0.05, 0.9999
    a = [[2 * r * math.cos(wn), -r * r], [1.0, 0.0]]
    lightly = control.ss(a, [[1.0], [0.0]], [[0.0, 1.0]], [[0.0]], 1.0)
    integrator = control.ss([[1.0]], [[1.0]], [[1.0]], [[0.0]], 1.0)
    for sys in (lightly, integrator):
        assert np.all(np.isfinite(ident.free_run(sys, np.ones(5000))))
    unstable = control.ss([[1.2]], [[1.0]], [[1.0]], [[0.0]], 1.0)
    with pytest.raises(DivergenceError) as info:
        ident.free_run(unstable, np.ones(300))
    # the bound is 1e6 n max|u| |r|, r = C B = 1: y_k = (1.2^k - 1) / 0.2 passes 3e8 at k = 99
    assert (info.value.sample, info.value.bound) == (99, 1e6 * 300 * 1.0)
    assert ident.free_run(unstable, np.ones(300), bound=math.inf)[-1] > 1e20


def test_aic_does_not_depend_on_the_scale_of_the_residuals_but_for_its_log():
    e = np.array([0.5, -1.0, 0.25, 2.0])
    for k in (-1060, 1000):
        shifted = ident.aic(e, 3) + 2 * len(e) * k * math.log(2.0)
        assert ident.aic(e * 2.0**k, 3) == pytest.approx(shifted, rel=1e-12)
