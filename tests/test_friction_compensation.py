"""Friction identification and compensation on the nonlinear arm (flexarm.studies.friction_compensation)."""

import numpy as np
import pytest

import flexarm as fa
from flexarm.studies import friction_compensation as fc

ZETA = 0.01
LAB = fa.params.LAB_DRIVE
# a short slew task with no load disturbances, the hub positioning at its end
TASK = fa.vibration.SlewTask(step=0.0, impulse=0.0, step_time=6.5, horizon=6.5)
SETTINGS = fa.arm_loop.LoopSettings(torque_limit=1.0, noise=fa.arm_loop.SensorNoise.off())


@pytest.fixture(scope="module")
def nonlinear_fit():
    return fc.identify_friction(fa.ArmParameters(damping_ratio=ZETA, **LAB), (0.2, 0.5, 1.0), duration=2.0,
                                settle=1.0)


@pytest.fixture(scope="module")
def design():
    m50 = fa.vibration.identified_models(damping_ratio=ZETA, snr_db=40.0, payload=0.05)
    m100 = fa.vibration.identified_models(damping_ratio=ZETA, snr_db=40.0, payload=0.1)
    return fa.vibration.two_dof_design(m50, TASK, settings=SETTINGS, pid_inertia=m100.inertia,
                                       name="robust_pid")


def test_identified_friction_recovers_the_drive(nonlinear_fit):
    # noise-free record: the Coulomb level to 1 %, the viscous coefficient to 5 % (the beam's
    # modal damping and the gear mesh add a little to the hub's apparent viscous friction)
    assert nonlinear_fit.coulomb == pytest.approx(LAB["coulomb_friction"], rel=0.01)
    assert nonlinear_fit.viscous == pytest.approx(LAB["viscous_friction"], rel=0.05)
    assert nonlinear_fit.residual_rms < 0.01 * LAB["coulomb_friction"]
    assert np.all(np.sign(nonlinear_fit.velocities) == np.sign(nonlinear_fit.torques))


def test_linear_arm_has_no_friction_to_identify():
    fit = fc.identify_friction(fa.ArmParameters(damping_ratio=ZETA), (0.2, 1.0))
    assert abs(fit.coulomb) < 1e-3 * LAB["coulomb_friction"]
    assert abs(fit.viscous) < 0.05 * LAB["viscous_friction"]


def test_feedforward_is_coulomb_plus_viscous_on_the_reference_velocity():
    fit = fc.FrictionFit(0.02, 0.015, np.zeros(2), np.zeros(2), 0.0)
    r = np.r_[np.zeros(3), 0.5 * np.arange(1, 6) * 1e-3, np.full(3, 2.5e-3)]  # a ramp at 0.5 rad/s
    ff = fc.friction_feedforward(r, 1e-3, fit)
    assert ff[5] == pytest.approx(0.02 + 0.015 * 0.5)
    assert ff[0] == 0.0 and ff[-1] == 0.0


def test_compensation_reduces_the_final_hub_error(design, nonlinear_fit):
    p = fa.ArmParameters(payload=0.1, damping_ratio=ZETA, **LAB)
    errors = [abs(fc.positioning_metrics(fc.compensation_runs(design, TASK, p, fit, settings=SETTINGS), TASK,
                                         p.length).hub_error) for fit in (None, nonlinear_fit)]
    assert errors[1] < 0.5 * errors[0]


def test_compensation_with_the_drive_off_changes_nothing_material(design):
    p = fa.ArmParameters(damping_ratio=ZETA)
    fit = fc.identify_friction(p, (0.2, 1.0))
    plain, comp = (fc.positioning_metrics(fc.compensation_runs(design, TASK, p, f, settings=SETTINGS), TASK,
                                          p.length) for f in (None, fit))
    # the fit's leftover viscous term (about 2e-4 N m s/rad, 1.6 % of the drive's) moves the
    # final hub by about 1e-6 rad, 2e-6 of the slew
    assert abs(comp.hub_error - plain.hub_error) < 1e-5
    assert abs(comp.tip_error - plain.tip_error) < 1e-5
    assert abs(comp.settling_time - plain.settling_time) <= 0.01


@pytest.mark.parametrize(("kwargs", "name"), [
    ({"velocities": (0.5,)}, "velocities"), ({"velocities": (0.5, -1.0)}, "velocities"),
    ({"duration": -1.0}, "duration"), ({"settle": 3.0}, "settle"), ({"params": "arm"}, "params"),
])
def test_bad_inputs_name_the_argument(kwargs, name):
    args = {"params": fa.ArmParameters(), **kwargs}
    with pytest.raises(ValueError, match=name):
        fc.identify_friction(**args)


def test_bad_feedforward_inputs_name_the_argument():
    fit = fc.FrictionFit(0.02, 0.015, np.zeros(2), np.zeros(2), 0.0)
    with pytest.raises(ValueError, match="reference"):
        fc.friction_feedforward([0.0, np.nan], 1e-3, fit)
    with pytest.raises(ValueError, match="dt"):
        fc.friction_feedforward([0.0, 1.0], 0.0, fit)
    with pytest.raises(ValueError, match="fit"):
        fc.friction_feedforward([0.0, 1.0], 1e-3, (0.02, 0.015))


def test_bad_run_inputs_name_the_argument(design):
    p = fa.ArmParameters()
    with pytest.raises(ValueError, match="design"):
        fc.compensation_runs("robust_pid", TASK, p, None)
    with pytest.raises(ValueError, match="task"):
        fc.compensation_runs(design, 6.5, p, None)
    with pytest.raises(ValueError, match="fit"):
        fc.compensation_runs(design, TASK, p, (0.02, 0.015))
    run = fc.compensation_runs(design, TASK, p, None, settings=SETTINGS)
    with pytest.raises(ValueError, match="final_window"):
        fc.positioning_metrics(run, TASK, p.length, final_window=10.0)
    with pytest.raises(ValueError, match="length"):
        fc.positioning_metrics(run, TASK, -1.0)
