"""The FD arm in a digital loop: against fd.simulate, exact arithmetic, python-control, physics."""

import math

import control
import numpy as np
import pytest

from flexarm import arm_loop, fd, ident, signals
from flexarm.arm_loop import Disturbance, LoopSettings, SensorNoise
from flexarm.params import ArmParameters
from flexarm.pid import DiscretePID

TS, H, M = 1e-3, 4e-5, 25
QUIET = LoopSettings(noise=SensorNoise.off(), torque_limit=math.inf)
DAMPED = ArmParameters(damping_ratio=0.01)


def _rel(a, b):
    return float(np.max(np.abs(np.asarray(a) - np.asarray(b))) / np.max(np.abs(b)))


def _bang_bang(n=3000, amplitude=0.3):
    return signals.bang_bang(np.arange(n) * TS, amplitude, 0.1, 0.3, 0.6)


def _leapfrog_extended(params, h, tau, force, n_segments=20):
    """The fine-step modal leapfrog of fd.simulate in extended precision (np.longdouble),
    with the hub torque ``tau`` and the tip force ``force`` per fine step: (hub, tip)."""
    sys_ = fd.assemble(params, n_segments)
    ld = np.longdouble
    lam = sys_.eigenvalues.astype(ld)
    hl = ld(h)
    c = ld(0.5) * hl * ld(2.0 * params.damping_ratio) * np.sqrt(lam)
    g = 1 / (1 + c)
    a1, a2 = (2 - hl * hl * lam) * g, (1 - c) * g
    f = sys_.torque_participation.astype(ld) * hl * hl * g
    p = (sys_.modes[-1] / np.sqrt(sys_.mass[-1])).astype(ld) * hl * hl * g
    gains = sys_.output_gains([0, n_segments]).astype(ld)
    e0 = np.zeros(len(lam), dtype=ld)
    e1 = np.zeros(len(lam), dtype=ld)
    out = np.empty((len(tau), 2), dtype=ld)
    for k, (tk, fk) in enumerate(zip(tau.astype(ld), force.astype(ld), strict=True)):
        out[k] = gains @ e0
        e0, e1 = a1 * e0 - a2 * e1 + f * tk + p * fk, e0
    return out[:, 0].astype(float), out[:, 1].astype(float)


def _full_matrix_plant(params, h, m, ts, n_segments=20):
    """The arm sampled at ``ts`` from the full M, K (and modal C) matrices, independently of
    arm_loop: the damped leapfrog of fd.simulate_stepwise on [q^k, q^k - q^k-1], its m-th power,
    inputs (torque, tip force), outputs arm_loop.SENSORS. (On [q^k, q^k-1] the free rigid
    rotation's map cancels digits every sample: 4e-8 off in 2 s.)"""
    sys_ = fd.assemble(params, n_segments)
    N = len(sys_.mass)
    s = np.sqrt(sys_.mass)
    damping = (sys_.modes * sys_.modal_damping) @ sys_.modes.T * np.outer(s, s)
    lhs_inv = np.linalg.inv(np.diag(sys_.mass) + 0.5 * h * damping)
    a_k, a_c = lhs_inv @ (h * h * sys_.stiffness), lhs_inv @ (h * damping)
    eye = np.eye(N)
    # on [q^k, d^k = q^k - q^k-1]: q+ = (I - a_k) q + (I - a_c) d + b u, d+ = -a_k q + (I - a_c) d + b u
    A_f = np.block([[eye - a_k, eye - a_c], [-a_k, eye - a_c]])
    B_f = np.zeros((2 * N, 2))
    B_f[:N, 0], B_f[:N, 1] = h * h * lhs_inv[:, 0], h * h * lhs_inv[:, -1]
    B_f[N:] = B_f[:N]
    A_s, B_s, power = np.eye(2 * N), np.zeros((2 * N, 2)), np.eye(2 * N)
    for _ in range(m):
        B_s = B_s + power @ B_f
        power = A_f @ power
    A_s = power
    C = np.zeros((5, 2 * N))
    L = params.length
    C[0, 0] = 1.0
    C[1, N] = 1 / h
    C[2, N - 1], C[2, 0] = 1.0, -L
    C[3, N - 1] = 1.0
    C[4, :N] = -a_k[-1] / h**2  # (q+ - 2 q + q-) / h^2 = (d+ - d) / h^2 without the load
    C[4, N:] = -a_c[-1] / h**2
    return control.ss(
        A_s, B_s, C, np.zeros((5, 2)), ts, inputs=["torque", "tip_force"], outputs=list(arm_loop.SENSORS)
    )


def _hub_pid_ss(kp, ki, kd, tf):
    """A PID on r - theta as a state space on (reference, hub_angle)."""
    A, B, C, D = DiscretePID(kp, ki, kd, dt=TS, tf=tf).state_space()
    return control.ss(A, np.hstack([B, -B]), C, np.hstack([D, -D]), TS)


# --------------------------------------------------------------------------- controller off


@pytest.mark.parametrize("params", [ArmParameters(), DAMPED])
def test_controller_off_is_fd_simulate_and_the_exact_leapfrog(params):
    ff = _bang_bang()
    res = arm_loop.simulate(None, 3.0, feedforward=ff, params=params, settings=QUIET, fine_output=True)
    assert (res.fd_step, res.steps_per_sample) == (H, M)
    np.testing.assert_array_equal(res.torque_applied, ff)
    sim = fd.simulate(np.repeat(ff, M), H, params)
    # fd.simulate's own recursion carries the rigid mode's accumulated rounding (3e-9 in 3 s)
    for name in ("hub_angle", "tip_deflection", "tip_displacement"):
        assert _rel(res.clean[name], getattr(sim, name)[::M]) < 1e-8
        assert _rel(getattr(res, f"{name}_fine"), getattr(sim, name)) < 1e-8
        np.testing.assert_allclose(getattr(res, f"{name}_fine")[::M], res.clean[name], rtol=0,
                                   atol=1e-12 * np.max(np.abs(res.clean[name])))  # fmt: skip
    # against the same leapfrog in extended precision the loop is exact to 1e-12
    n = 1500
    hub, tip = _leapfrog_extended(params, H, np.repeat(ff[:n], M), np.zeros(n * M))
    short = arm_loop.simulate(None, n * TS, feedforward=ff[:n], params=params, settings=QUIET)
    assert _rel(short.clean.hub_angle, hub[::M]) < 1e-12
    assert _rel(short.clean.tip_displacement, tip[::M]) < 1e-12
    assert _rel(short.clean.tip_deflection, (tip - params.length * hub)[::M]) < 1e-12


def test_sensors_are_the_fine_signals_differenced():
    res = arm_loop.simulate(None, 1.0, feedforward=_bang_bang(1000), settings=QUIET, fine_output=True)
    hub, disp = res.hub_angle_fine, res.tip_displacement_fine
    k = np.arange(1, 1000) * M
    np.testing.assert_allclose(res.clean.hub_velocity[1:], (hub[k] - hub[k - 1]) / H, rtol=1e-9, atol=1e-12)
    acc = (disp[k + 1] - 2 * disp[k] + disp[k - 1]) / H**2  # undamped: no direct torque term
    np.testing.assert_allclose(res.clean.tip_acceleration[1:], acc, rtol=0, atol=1e-6 * np.max(np.abs(acc)))
    np.testing.assert_allclose(
        res.clean.tip_deflection, res.clean.tip_displacement - 0.96 * res.clean.hub_angle, atol=1e-15
    )


def test_arm_state_space_is_the_full_matrix_leapfrog():
    ss = arm_loop.arm_state_space(DAMPED)
    ref = _full_matrix_plant(DAMPED, H, M, TS)
    t = np.arange(2000) * TS
    u = np.vstack([_bang_bang(2000), 0.05 * np.sin(2 * np.pi * 20 * t)])
    y = control.forced_response(ss, T=t, U=u).outputs
    y_ref = control.forced_response(ref, T=t, U=u).outputs
    for i, name in enumerate(arm_loop.SENSORS):
        assert _rel(y[i], y_ref[i]) < 1e-9, name


# --------------------------------------------------------------------------- closed loops


def _mimo_controller():
    """A filtered hub-angle PD plus tip-deflection feedback, on (reference, hub_angle,
    tip_deflection): stable on the damped arm (checked where it is used)."""
    j = DAMPED.total_inertia
    w = 2 * np.pi * 2.0
    A, B, C, D = DiscretePID(j * w**2, 0.0, 1.4 * j * w, dt=TS, tf=5 * TS).state_space()
    return control.ss(A, np.hstack([B, -B, [[0.0]]]), C, np.hstack([D, -D, [[-5.0]]]), TS)


def test_linear_loop_is_python_controls_closed_loop():
    ctrl = _mimo_controller()
    inputs = ("reference", "hub_angle", "tip_deflection")
    t = np.arange(3000) * TS
    ref = 0.5 * np.clip(t / 0.5, 0, 1)
    res = arm_loop.simulate(ctrl, 3.0, inputs=inputs, reference=ref, params=DAMPED, settings=QUIET)
    plant = _full_matrix_plant(DAMPED, H, M, TS)[
        ["hub_angle", "tip_deflection", "tip_displacement"], "torque"
    ]
    plant = control.ss(plant.A, plant.B, plant.C, plant.D, TS, inputs="u", outputs=["theta", "delta", "w"])
    k = control.ss(ctrl.A, ctrl.B, ctrl.C, ctrl.D, TS, inputs=["r", "theta", "delta"], outputs="u")
    loop = control.interconnect([plant, k], inplist=["r"], outlist=["theta", "delta", "w", "u"])
    assert np.max(np.abs(loop.poles())) < 1.0  # a stable loop: the comparison means something
    y = control.forced_response(loop, T=t, U=ref).outputs
    assert _rel(res.clean.hub_angle, y[0]) < 1e-9
    assert _rel(res.clean.tip_deflection, y[1]) < 1e-9
    assert _rel(res.clean.tip_displacement, y[2]) < 1e-9
    assert _rel(res.torque_applied, y[3]) < 1e-9
    assert res.inputs == inputs


def test_feedforward_and_load_torque_add_to_the_controllers_torque():
    """The same loop in python-control with the feed-forward before and the load torque after
    the (inactive) saturation: u = C(r, y) + ff, tau = u + d."""
    ctrl = _mimo_controller()
    inputs = ("reference", "hub_angle", "tip_deflection")
    ff = _bang_bang(2000, 0.2)
    dist = Disturbance(hub_torque_step=0.05, hub_torque_step_time=1.2)
    res = arm_loop.simulate(ctrl, 2.0, inputs=inputs, feedforward=ff, disturbance=dist, params=DAMPED,
                            settings=QUIET)  # fmt: skip
    plant = _full_matrix_plant(DAMPED, H, M, TS)[["hub_angle", "tip_deflection"], "torque"]
    plant = control.ss(plant.A, plant.B, plant.C, plant.D, TS, inputs="tau", outputs=["theta", "delta"])
    k = control.ss(ctrl.A, ctrl.B, ctrl.C, ctrl.D, TS, inputs=["r", "theta", "delta"], outputs="c")
    add_ff = control.summing_junction(["c", "ff"], "u", dt=TS)
    add_d = control.summing_junction(["u", "d"], "tau", dt=TS)
    loop = control.interconnect([plant, k, add_ff, add_d], inplist=["r", "ff", "d"], outlist=["theta", "u"])
    d_hub, _ = dist.signals(2000, TS)
    y = control.forced_response(loop, T=res.t, U=np.vstack([np.zeros(2000), ff, d_hub])).outputs
    assert _rel(res.clean.hub_angle, y[0]) < 1e-9
    assert _rel(res.torque_commanded, y[1]) < 1e-9
    np.testing.assert_array_equal(res.feedforward, ff)


def test_a_transfer_function_controller_runs_like_the_pid_it_came_from():
    pid = DiscretePID(3.0, 10.0, 0.5, dt=TS, tf=5 * TS)
    kick = Disturbance(hub_torque_impulse=0.01, hub_torque_impulse_time=0.1)
    kw = dict(disturbance=kick, params=DAMPED, settings=QUIET)
    a = arm_loop.simulate(pid, 2.0, inputs=("reference", "hub_angle"), **kw)
    b = arm_loop.simulate(-pid.to_tf(), 2.0, inputs=("hub_angle",), **kw)  # u = C(z) (0 - theta)
    assert np.max(np.abs(a.torque_applied)) > 0.01
    assert _rel(b.torque_applied, a.torque_applied) < 1e-9
    with pytest.raises(ValueError, match="give a multi-input controller as a control.StateSpace"):
        arm_loop.simulate(
            control.tf([[[1.0], [1.0]]], [[[1.0], [1.0]]], TS), 0.1, inputs=("reference", "hub_angle")
        )


def test_numba_and_numpy_loops_agree():
    ctrl = _mimo_controller()
    kw = dict(
        inputs=("reference", "hub_angle", "tip_deflection"),
        reference=0.5,
        feedforward=_bang_bang(2000, 0.1),
        disturbance=Disturbance(hub_torque_step=0.05, hub_torque_step_time=1.0, tip_force_impulse=0.01,
                                tip_force_impulse_time=1.5),
        params=DAMPED,
        settings=LoopSettings(torque_limit=0.4, seed=7),
    )  # fmt: skip
    a = arm_loop.simulate(ctrl, 2.0, method="numba", **kw)
    b = arm_loop.simulate(ctrl, 2.0, method="numpy", **kw)
    assert a.saturated.any()
    for name in arm_loop.SENSORS:
        assert _rel(a.measured[name], b.measured[name]) < 1e-12
        assert _rel(a.clean[name], b.clean[name]) < 1e-12
    assert _rel(a.torque_applied, b.torque_applied) < 1e-12
    pid = DiscretePID(3.0, 10.0, 0.5, dt=TS, tf=5 * TS)
    kw.update(inputs=("reference", "hub_angle"))
    a = arm_loop.simulate(pid, 2.0, method="numba", **kw)
    b = arm_loop.simulate(pid, 2.0, method="numpy", **kw)
    assert a.saturated.any()
    assert _rel(a.torque_commanded, b.torque_commanded) < 1e-12


def test_a_discrete_pid_runs_as_its_own_step_with_clamping():
    """The loop's PID is DiscretePID.step with u_limits = +-torque_limit, clamping included."""
    limit = 0.3
    pid = DiscretePID(5.8, 12.2, 0.93, dt=TS, tf=5 * TS)
    settings = LoopSettings(noise=SensorNoise.off(), torque_limit=limit)
    res = arm_loop.simulate(pid, 3.0, inputs=("reference", "hub_angle"), reference=0.5, params=DAMPED,
                            settings=settings)  # fmt: skip
    assert res.saturated.sum() > 100
    # replay: the arm's sampled state space, and the PID stepped by its own method
    plant = arm_loop.arm_state_space(DAMPED, settings)
    A, B, C = plant.A, plant.B[:, 0], plant.C[0]
    ref_pid = DiscretePID(5.8, 12.2, 0.93, dt=TS, tf=5 * TS, u_limits=(-limit, limit))
    x = np.zeros(len(A))
    u = np.empty(3000)
    for k in range(3000):
        u[k] = ref_pid.step(0.5 - C @ x)
        x = A @ x + B * u[k]
    np.testing.assert_allclose(res.torque_applied, u, rtol=0, atol=1e-10)


def test_linear_controller_is_what_the_loop_runs():
    pid = DiscretePID(3.0, 10.0, 0.5, dt=TS, tf=5 * TS)
    lin = arm_loop.linear_controller(pid, ("reference", "tip_deflection"))
    assert lin.input_labels == ["reference", "tip_deflection"] and lin.output_labels == ["torque"]
    w = np.array([0.3, 3.0, 30.0, 300.0])
    resp = lin(np.exp(1j * w * TS))  # (1, 2, n)
    np.testing.assert_allclose(resp[0, 0], pid.frequency_response(w), rtol=1e-12)
    np.testing.assert_allclose(resp[0, 1], -pid.frequency_response(w), rtol=1e-12)
    kw = dict(inputs=("reference", "hub_angle"), reference=0.2, params=DAMPED, settings=QUIET)
    a = arm_loop.simulate(pid, 2.0, **kw)
    b = arm_loop.simulate(arm_loop.linear_controller(pid, kw["inputs"]), 2.0, **kw)
    assert _rel(a.torque_applied, b.torque_applied) < 1e-12
    ctrl = _mimo_controller()
    lin = arm_loop.linear_controller(ctrl, ("reference", "hub_angle", "tip_deflection"))
    for x, y in zip((lin.A, lin.B, lin.C, lin.D), (ctrl.A, ctrl.B, ctrl.C, ctrl.D), strict=True):
        np.testing.assert_array_equal(x, y)


# --------------------------------------------------------------------------- saturation, anti-windup


def _overshoot(res, target):
    return float(np.max(res.clean.hub_angle) - target) / target


@pytest.mark.parametrize("kind", ["pid", "state_space"])
def test_saturation_holds_and_anti_windup_prevents_the_wound_up_overshoot(kind):
    # a PID on the hub angle placing the rigid mode at a triple pole of 1 Hz; 0.3 N m drive
    j, w = DAMPED.total_inertia, 2 * np.pi * 1.0
    kp, ki, kd = 3 * j * w**2, j * w**3, 3 * j * w
    ctrl = DiscretePID(kp, ki, kd, dt=TS, tf=5 * TS) if kind == "pid" else _hub_pid_ss(kp, ki, kd, 5 * TS)
    # the PID's own clamping; for the state space the observer form tracking in sqrt(Ti Td)
    gain = None if kind == "pid" else arm_loop.tracking_gain(ctrl, math.sqrt(kd / ki))
    runs = {}
    for aw in (True, False):
        settings = LoopSettings(noise=SensorNoise.off(), torque_limit=0.3, anti_windup=aw)
        runs[aw] = arm_loop.simulate(ctrl, 6.0, inputs=("reference", "hub_angle"), reference=1.0,
                                     params=DAMPED, settings=settings, anti_windup_gain=gain)  # fmt: skip
        assert np.all(np.abs(runs[aw].torque_applied) <= 0.3)
        assert runs[aw].saturated.sum() > 200
        assert np.max(np.abs(runs[aw].torque_commanded)) > 1.0  # the controller asked for more
    linear = arm_loop.simulate(ctrl, 6.0, inputs=("reference", "hub_angle"), reference=1.0, params=DAMPED,
                               settings=QUIET)  # fmt: skip
    wound, guarded = _overshoot(runs[False], 1.0), _overshoot(runs[True], 1.0)
    assert wound > 0.5  # the integrator wound up during the saturated slew
    assert guarded < 0.5 * wound
    assert guarded < _overshoot(linear, 1.0) + 0.15  # close to the unsaturated loop's
    assert abs(runs[True].clean.hub_angle[-1] - 1.0) < 0.05  # and it settles


def test_an_unstable_controller_without_feedthrough_needs_an_anti_windup_gain():
    integrator = control.ss([[1.0]], [[1.0, -1.0]], [[0.01]], [[0.0, 0.0]], TS)
    with pytest.raises(ValueError, match="anti_windup_gain must be given"):
        arm_loop.simulate(integrator, 0.1, inputs=("reference", "hub_angle"))
    res = arm_loop.simulate(integrator, 0.1, inputs=("reference", "hub_angle"), anti_windup_gain=[50.0])
    assert res.t.shape == (100,)
    with pytest.raises(ValueError, match=r"anti_windup_gain must be 1 finite numbers"):
        arm_loop.simulate(integrator, 0.1, inputs=("reference", "hub_angle"), anti_windup_gain=[1.0, 2.0])


# --------------------------------------------------------------------------- noise and disturbances


def test_noise_is_seeded_at_the_stated_levels():
    kw = dict(duration=4.0, feedforward=_bang_bang(4000))
    a = arm_loop.simulate(None, settings=LoopSettings(seed=3), **kw)
    b = arm_loop.simulate(None, settings=LoopSettings(seed=3), **kw)
    c = arm_loop.simulate(None, settings=LoopSettings(seed=4), **kw)
    noise = SensorNoise()
    assert noise.hub_angle == pytest.approx(2 * np.pi / 4096 / np.sqrt(12))
    for name in arm_loop.SENSORS:
        np.testing.assert_array_equal(a.measured[name], b.measured[name])
        assert not np.array_equal(a.measured[name], c.measured[name])
        e = a.measured[name] - a.clean[name]
        assert np.std(e) == pytest.approx(getattr(noise, name), rel=0.05)
        assert abs(np.mean(e)) < 4 * getattr(noise, name) / np.sqrt(len(e))
    np.testing.assert_array_equal(a.clean.hub_angle, c.clean.hub_angle)  # open loop: noise stays out
    off = arm_loop.simulate(None, settings=LoopSettings(noise=SensorNoise.off()), **kw)
    np.testing.assert_array_equal(off.measured.tip_deflection, off.clean.tip_deflection)


def test_noise_enters_a_closed_loop():
    pid = DiscretePID(2.0, 0.0, 0.3, dt=TS, tf=5 * TS)
    kw = dict(inputs=("reference", "hub_angle"), reference=0.1, params=DAMPED)
    noisy = arm_loop.simulate(pid, 1.0, settings=LoopSettings(), **kw)
    quiet = arm_loop.simulate(pid, 1.0, settings=LoopSettings(noise=SensorNoise.off()), **kw)
    assert not np.array_equal(noisy.clean.hub_angle, quiet.clean.hub_angle)
    assert _rel(noisy.clean.hub_angle, quiet.clean.hub_angle) < 0.05


def test_a_hub_torque_step_accelerates_the_rigid_inertia():
    tau0 = 0.2
    res = arm_loop.simulate(None, 3.0, disturbance=Disturbance(hub_torque_step=tau0), settings=QUIET)
    np.testing.assert_array_equal(res.hub_disturbance, tau0)
    np.testing.assert_array_equal(res.torque_applied, 0.0)
    t = res.t
    # theta = a t^2 / 2 plus the flexible modes' ringing, which a quadratic fit averages out
    coef = np.polyfit(t, res.clean.hub_angle, 2)
    accel = 2 * coef[0]
    J = ArmParameters().total_inertia  # I_h + rho L^3 / 3 + M_p L^2
    assert accel == pytest.approx(tau0 / J, rel=5e-3)  # the FD inertia is 0.13 % above it
    sys_ = fd.assemble(ArmParameters(), 20)
    j_fd = float(sys_.mass @ np.concatenate([[1.0], sys_.x[1:] ** 2]))
    assert accel == pytest.approx(tau0 / j_fd, rel=1e-3)


def test_tip_force_enters_through_the_tip_node():
    # against the full-matrix leapfrog with the force on the tip node's row (M q'' + K q = e_n F)
    area, t0 = 0.02, 0.2
    kick = Disturbance(tip_force_impulse=area, tip_force_impulse_time=t0)
    res = arm_loop.simulate(None, 2.0, disturbance=kick, params=DAMPED, settings=QUIET, fine_output=True)
    k0 = round(t0 / TS)
    assert res.tip_force[k0] == pytest.approx(area / TS)
    assert res.tip_force.sum() * TS == pytest.approx(area)
    plant = _full_matrix_plant(DAMPED, H, M, TS)
    y = control.forced_response(plant, T=res.t, U=np.vstack([np.zeros(2000), res.tip_force])).outputs
    for i, name in enumerate(arm_loop.SENSORS[:4]):  # the dense reference's own rounding: 2e-9
        assert _rel(res.clean[name], y[i]) < 1e-8, name
    hub, tip = _leapfrog_extended(DAMPED, H, np.zeros(2000 * M), np.repeat(res.tip_force, M))
    assert _rel(res.clean.hub_angle, hub[::M]) < 1e-12  # the loop's arithmetic: exact
    assert _rel(res.clean.tip_displacement, tip[::M]) < 1e-12
    # the impulse's moment about the hub, area * L, sets the arm turning at area L / J
    sys_ = fd.assemble(DAMPED, 20)
    j_fd = float(sys_.mass @ np.concatenate([[1.0], sys_.x[1:] ** 2]))
    after = res.t > t0 + TS
    slope = np.polyfit(res.t[after], res.clean.hub_angle[after], 1)[0]
    assert slope == pytest.approx(area * 0.96 / j_fd, rel=1e-2)


def test_a_hub_torque_impulse_gives_its_angular_momentum():
    area = 0.01
    res = arm_loop.simulate(None, 2.0, disturbance=Disturbance(hub_torque_impulse=area,
                            hub_torque_impulse_time=0.5), params=DAMPED, settings=QUIET)  # fmt: skip
    assert np.count_nonzero(res.hub_disturbance) == 1
    sys_ = fd.assemble(DAMPED, 20)
    j_fd = float(sys_.mass @ np.concatenate([[1.0], sys_.x[1:] ** 2]))
    after = res.t > 0.6
    slope = np.polyfit(res.t[after], res.clean.hub_angle[after], 1)[0]
    assert slope == pytest.approx(area / j_fd, rel=1e-2)


# --------------------------------------------------------------------------- experiment.py on this loop


def test_identification_records_pd_loop_is_the_exact_loop():
    """identification_record's applied torque (its PD, rate low-pass included, runs on arm_loop)
    is the same digital PD on the leapfrog computed in extended precision, to 1e-12."""
    rec = ident.identification_record("prbs", 2.0, snr_db=math.inf)
    m = round(rec.dt / rec.fd_step)
    sys_ = fd.assemble(rec.params, rec.n_segments)
    ld = np.longdouble
    lam, hl, zeta = sys_.eigenvalues.astype(ld), ld(rec.fd_step), ld(rec.params.damping_ratio)
    c = hl * zeta * np.sqrt(lam)
    g = 1 / (1 + c)
    a1, a2, b = (2 - hl * hl * lam) * g, (1 - c) * g, hl * hl * sys_.torque_participation.astype(ld) * g
    read = sys_.output_gains(0)[0].astype(ld)
    e0, e1, prev, v = np.zeros(len(lam), dtype=ld), np.zeros(len(lam), dtype=ld), ld(0), ld(0)
    u = np.empty(rec.n)
    kp, kd, ts = ld(rec.kp), ld(rec.kd), ld(rec.dt)
    alpha = np.exp(ld(-2) * ld(np.pi) * ld(ident.PD_RATE_FILTER_HZ) * ts)  # the rate's low-pass
    beta = (1 - alpha) / ts
    for k, rk in enumerate(rec.r):
        theta = read @ e0
        v = alpha * v + beta * (theta - prev)
        uk = ld(rk) - kp * theta - kd * v
        prev, u[k] = theta, float(uk)
        for _ in range(m):
            e0, e1 = a1 * e0 - a2 * e1 + b * uk, e0
    np.testing.assert_allclose(rec.u, u, rtol=0, atol=1e-12 * np.max(np.abs(u)))


# --------------------------------------------------------------------------- bad input


def test_disturbance_signals():
    hub, tip = Disturbance(hub_torque_step=0.1, hub_torque_step_time=0.003, hub_torque_impulse=2e-3,
                           hub_torque_impulse_time=0.001, tip_force_impulse=1e-3).signals(5, TS)  # fmt: skip
    np.testing.assert_allclose(hub, [0, 2, 0, 0.1, 0.1])
    np.testing.assert_allclose(tip, [1, 0, 0, 0, 0])


def test_bad_input_names_the_argument_the_value_and_the_range():
    pd = control.ss([], [], [], [[1.0, -1.0]], TS)
    hub = ("reference", "hub_angle")
    with pytest.raises(ValueError, match=r"settings.fd_step must divide .* got 3e-05 s"):
        arm_loop.simulate(None, 0.1, settings=LoopSettings(fd_step=3e-5))
    with pytest.raises(ValueError, match=r"settings.fd_step: fd_step must be below the stability limit"):
        arm_loop.simulate(None, 0.1, settings=LoopSettings(fd_step=5e-4))
    with pytest.raises(
        ValueError, match=r"controller.dt must equal settings.dt = 0.001 s .* got 0.002"
    ):
        arm_loop.simulate(control.ss([], [], [], [[1.0, -1.0]], 2e-3), 0.1, inputs=hub)
    with pytest.raises(ValueError, match=r"controller.dt must equal .* got None"):
        arm_loop.simulate(control.ss([], [], [], [[1.0, -1.0]]), 0.1, inputs=hub)
    with pytest.raises(ValueError, match=r"controller.dt must equal .* got 0.002"):
        arm_loop.simulate(DiscretePID(1.0, dt=2e-3), 0.1, inputs=hub)
    with pytest.raises(
        ValueError, match=r"inputs must hold names from \('reference', 'hub_angle'.* 'tip_angle'"
    ):
        arm_loop.simulate(pd, 0.1, inputs=("reference", "tip_angle"))
    with pytest.raises(ValueError, match=r"inputs must name the controller's 2 inputs, got 1"):
        arm_loop.simulate(pd, 0.1, inputs=("hub_angle",))
    with pytest.raises(ValueError, match=r"inputs must not repeat a name"):
        arm_loop.simulate(pd, 0.1, inputs=("hub_angle", "hub_angle"))
    with pytest.raises(ValueError, match=r"inputs must name the controller's input signals .* got None"):
        arm_loop.simulate(pd, 0.1)
    with pytest.raises(ValueError, match=r"inputs must be \('reference', sensor\) for a DiscretePID"):
        arm_loop.simulate(DiscretePID(1.0, dt=TS), 0.1, inputs=("hub_angle", "reference"))
    with pytest.raises(ValueError, match=r"controller.u_limits must be None or \(-torque_limit"):
        arm_loop.simulate(DiscretePID(1.0, dt=TS, u_limits=(-2.0, 2.0)), 0.1, inputs=hub)
    with pytest.raises(ValueError, match=r"reference must be finite, got nan at index 2"):
        arm_loop.simulate(pd, 0.005, inputs=hub, reference=[0, 0, np.nan, 0, 0])
    with pytest.raises(ValueError, match=r"reference must be finite, got inf"):
        arm_loop.simulate(pd, 0.005, inputs=hub, reference=np.inf)
    with pytest.raises(ValueError, match=r"feedforward must hold one sample per controller sample, 5, got 4"):
        arm_loop.simulate(None, 0.005, feedforward=np.zeros(4))
    with pytest.raises(ValueError, match=r"torque_limit must be in \(0.0, inf\], got -1.0"):
        LoopSettings(torque_limit=-1.0)
    with pytest.raises(ValueError, match=r"dt must be finite and in \(0, inf\), got 0.0"):
        LoopSettings(dt=0.0)
    with pytest.raises(
        ValueError, match=r"noise.tip_deflection must be finite and in \[0, inf\), got -1e-05"
    ):
        SensorNoise(tip_deflection=-1e-5)
    with pytest.raises(ValueError, match=r"duration must hold at least 1 sample of 0.001 s, got 0.0001 s"):
        arm_loop.simulate(None, 1e-4)
    with pytest.raises(ValueError, match=r"controller must have 1 output \(the torque\), got 2"):
        arm_loop.simulate(control.ss([], [], [], [[1.0], [1.0]], TS), 0.1, inputs=("hub_angle",))
    with pytest.raises(ValueError, match=r"controller must be None, a DiscretePID.* got list"):
        arm_loop.simulate([1.0], 0.1, inputs=hub)
    with pytest.raises(ValueError, match=r"method must be one of \('auto', 'numba', 'numpy'\), got 'c'"):
        arm_loop.simulate(None, 0.1, method="c")
    with pytest.raises(ValueError, match=r"tip_force_impulse must be in \[-inf, inf\], got nan"):
        Disturbance(tip_force_impulse=np.nan)
    with pytest.raises(ValueError, match=r"name must hold names from .* got 'torque'"):
        arm_loop.simulate(None, 0.01).clean["torque"]
