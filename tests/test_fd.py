"""The finite-difference solver: agreement with its reference loop, invariants, convergence."""

import numpy as np
import pytest

from flexarm import fd, modes, signals
from flexarm.params import ArmParameters

DT = 4e-5


def _torque(n=12_000, seed=0):
    rng = np.random.default_rng(seed)
    t = signals.time_vector(n, DT)
    return signals.bang_bang(t, 0.3, 0.01, 0.11, 0.21) + 0.05 * rng.standard_normal(n) * (t < 0.21)


@pytest.mark.parametrize("payload", [0.0, 0.05])
def test_modal_fast_path_equals_the_stepwise_loop(payload):
    p = ArmParameters(payload=payload)
    tau = _torque()
    fast = fd.simulate(tau, DT, p, 12)
    ref = fd.simulate_stepwise(tau, DT, p, 12)
    scale = np.max(np.abs(ref.tip_displacement))
    np.testing.assert_allclose(fast.tip_displacement, ref.tip_displacement, rtol=0, atol=1e-9 * scale)
    np.testing.assert_allclose(
        fast.hub_angle, ref.hub_angle, rtol=0, atol=1e-9 * np.max(np.abs(ref.hub_angle))
    )


def test_field_is_consistent_with_the_tip_and_hub_outputs():
    r = fd.simulate(_torque(3000), DT, n_segments=10, return_field=True)
    assert r.field.shape == (3000, 11)
    np.testing.assert_array_equal(r.field[:, 0], 0.0)  # pinned at the hub
    np.testing.assert_allclose(r.field[:, -1], r.tip_displacement, rtol=1e-12, atol=1e-15)
    np.testing.assert_allclose(r.tip_deflection, r.tip_displacement - 0.96 * r.hub_angle, atol=1e-15)
    assert fd.simulate(_torque(3000), DT, n_segments=10).field is None


def _q(r):
    """Generalised coordinates [theta, w_1..w_n] from a result with the field."""
    return np.column_stack([r.hub_angle, r.field[:, 1:]])


def test_discrete_energy_is_conserved_once_the_torque_stops():
    p = ArmParameters(payload=0.02)
    tau = _torque()
    r = fd.simulate(tau, DT, p, 16, return_field=True)
    sys_ = fd.assemble(p, 16)
    q = _q(r)
    v = np.diff(q, axis=0) / DT
    # leapfrog conserves E_k = 1/2 v_k' M v_k + 1/2 q_k+1' K q_k exactly in exact arithmetic
    energy = 0.5 * np.einsum("ki,i,ki->k", v, sys_.mass, v) + 0.5 * np.einsum(
        "ki,ij,kj->k", q[1:], sys_.stiffness, q[:-1]
    )
    free = energy[r.t[:-1] > 0.22]
    assert free.max() > 0
    assert np.ptp(free) / free.mean() < 1e-9


def test_angular_momentum_equals_the_applied_impulse():
    """r' K = 0 for the rigid rotation r = [1, x_i], so r' M dq/dt changes only by tau dt."""
    p = ArmParameters(payload=0.01)
    tau = _torque()
    r = fd.simulate(tau, DT, p, 16, return_field=True)
    sys_ = fd.assemble(p, 16)
    rigid = np.concatenate([[1.0], sys_.x[1:]])
    momentum = (np.diff(_q(r), axis=0) / DT) @ (sys_.mass * rigid)
    impulse = np.cumsum(tau)[:-1] * DT
    np.testing.assert_allclose(momentum, impulse, rtol=0, atol=1e-9 * np.max(np.abs(impulse)))


def test_rest_to_rest_angle_matches_rigid_body_theory():
    """After equal and opposite pulses the rigid part stops at tau0 T^2 / J."""
    p = ArmParameters()
    t = signals.time_vector(40_000, DT)
    r = fd.simulate(signals.bang_bang(t, 0.3, 0.0, 0.3, 0.6), DT, p, 40, return_field=True)
    sys_ = fd.assemble(p, 40)
    rigid = np.concatenate([[1.0], sys_.x[1:]])
    inertia_fd = sys_.mass @ rigid**2  # the discrete (trapezoidal) rigid inertia
    mean_angle = (_q(r) @ (sys_.mass * rigid))[-1] / inertia_fd  # rigid-mode coordinate
    assert mean_angle == pytest.approx(0.3 * 0.3**2 / inertia_fd, rel=1e-6)
    assert inertia_fd == pytest.approx(p.total_inertia, rel=2e-3)


@pytest.mark.parametrize("payload", [0.0, 0.01, 0.02, 0.05])
def test_fd_resonances_agree_with_the_exact_ones_at_20_segments(payload):
    p = ArmParameters(payload=payload)
    exact = modes.natural_frequencies(p, 3)
    approx = fd.natural_frequencies(p, 20, 3, fd_step=DT)
    err = np.abs(approx - exact) / exact
    assert np.all(err < [0.01, 0.015, 0.03]), err


def test_fd_resonances_converge_at_second_order():
    p = ArmParameters(payload=0.02)
    exact = modes.natural_frequencies(p, 3)
    errors = [np.abs(fd.natural_frequencies(p, n, 3) - exact) for n in (10, 20, 40, 80)]
    orders = np.log2(np.array(errors[:-1]) / np.array(errors[1:]))
    np.testing.assert_allclose(orders[-1], 2.0, atol=0.05)
    assert np.all(orders > 1.85)


def test_simulated_spectrum_peaks_at_the_scheme_resonances():
    """Time domain against eigenvalues: the free vibration rings at fd.natural_frequencies."""
    p = ArmParameters()
    n = 60_000
    tau = np.zeros(n)
    tau[:25] = 1.0  # a short pulse excites every mode
    r = fd.simulate(tau, DT, p, 12)
    x = r.tip_deflection[100:] * np.hanning(n - 100)
    spec = np.abs(np.fft.rfft(x, 8 * len(x)))
    freq = np.fft.rfftfreq(8 * len(x), DT)
    for f in fd.natural_frequencies(p, 12, 2, fd_step=DT):
        near = np.abs(freq - f) < 2.0
        assert freq[near][np.argmax(spec[near])] == pytest.approx(f, abs=0.05)


def test_stability_limit_matches_the_interior_stencil_estimate():
    p = ArmParameters()
    for n in (20, 40):
        dx = p.length / n
        classical = dx**2 / 2 * np.sqrt(p.mass_per_length / p.flexural_rigidity)
        assert fd.max_stable_fd_step(p, n) == pytest.approx(classical, rel=0.02)


def test_time_step_at_the_limit_is_refused_and_below_it_stays_bounded():
    p = ArmParameters()
    limit = fd.max_stable_fd_step(p, 8)
    for dt in (limit, limit * 1.001):  # at the limit the scheme is only marginal: refused too
        with pytest.raises(
            ValueError, match=rf"fd_step must be below the stability limit {limit:.6g} s .*n_segments=8"
        ):
            fd.simulate(np.zeros(10), dt, p, 8)
    rng = np.random.default_rng(1)
    tau = rng.standard_normal(20_000) * (np.arange(20_000) < 50)
    r = fd.simulate_stepwise(tau, 0.99 * limit, p, 8)
    assert np.all(np.isfinite(r.tip_deflection))
    assert np.max(np.abs(r.tip_deflection[-5000:])) < 10 * np.max(np.abs(r.tip_deflection[:5000]))


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"torque": [0.0, np.nan, 1.0]}, r"torque must be finite, got nan at index 1"),
        ({"torque": [0.0, np.inf]}, r"torque must be finite, got inf at index 1"),
        ({"torque": np.zeros((3, 2))}, r"torque must be 1-D"),
        ({"fd_step": 0.0}, r"fd_step must be finite and in \(0, inf\), got 0.0"),
        ({"fd_step": -1e-5}, r"fd_step must be finite and in \(0, inf\), got -1e-05"),
        ({"n_segments": 3}, r"n_segments must be an integer in \[4, inf\], got 3"),
        ({"n_segments": 20.0}, r"n_segments must be an integer, got 20.0"),
        ({"params": "arm"}, r"params must be an ArmParameters, got str"),
    ],
)
def test_bad_input_is_refused(kwargs, message):
    args = {"torque": np.zeros(10), "fd_step": DT, "params": ArmParameters(), "n_segments": 20} | kwargs
    with pytest.raises(ValueError, match=message):
        fd.simulate(**args)


def test_arm_plant_equals_fd_simulation():
    """The arm as a state-space plant (for the PID loops) reproduces simulate, in normalised
    units and for the deflection output too."""
    import control

    def _forced(sys_, u):
        return control.forced_response(sys_, np.arange(len(u)) * sys_.dt, u).outputs

    params = ArmParameters(payload=0.02)
    t = np.arange(6000) * DT
    tau = 0.3 * np.where(t < 0.1, 1.0, -1.0)
    ref = fd.simulate(tau, DT, params)
    plant = fd.arm_plant(params, DT, u_scale=0.3, y_scale=0.5)
    y = _forced(plant, tau / 0.3)
    scale = np.abs(ref.tip_displacement).max()
    np.testing.assert_allclose(y * 0.5, ref.tip_displacement, rtol=0, atol=1e-9 * scale)
    defl = _forced(fd.arm_plant(params, DT, output="tip_deflection"), tau)
    scale = np.abs(ref.tip_deflection).max()
    np.testing.assert_allclose(defl, ref.tip_deflection, rtol=0, atol=1e-9 * scale)


def test_arm_plant_errors():
    with pytest.raises(ValueError) as info:
        fd.arm_plant(output="hub_angle")
    assert str(info.value) == "output must be 'tip_displacement' or 'tip_deflection', got 'hub_angle'"
    with pytest.raises(ValueError, match=r"y_scale must be finite and in \(0, inf\), got 0.0"):
        fd.arm_plant(y_scale=0.0)


# --- structural damping ------------------------------------------------------------------


def _free_decay(zeta, payload=0.0, n=60_000, h=1e-4):
    """Tip deflection after a short torque pulse, with modal damping ``zeta``."""
    p = ArmParameters(payload=payload, damping_ratio=zeta)
    tau = np.zeros(n)
    tau[:200] = 0.3  # 20 ms: mostly mode 1 (period about 85 ms)
    return fd.simulate(tau, h, p, 20), p


@pytest.mark.parametrize(("zeta", "payload"), [(0.01, 0.0), (0.02, 0.05)])
def test_mode_1_decays_at_zeta_omega_1(zeta, payload):
    """Log decrement of the free tip deflection, once the faster-decaying modes have died out."""
    r, p = _free_decay(zeta, payload)
    omega1 = 2 * np.pi * fd.natural_frequencies(p, 20, 1)[0]
    y = r.tip_deflection
    start = int(1.5 / (zeta * omega1) / r.fd_step)  # mode 2 then below 1e-4 of mode 1
    seg = y[start:]
    # positive peaks: local maxima above zero
    i = np.flatnonzero((seg[1:-1] > seg[:-2]) & (seg[1:-1] >= seg[2:]) & (seg[1:-1] > 0)) + 1
    assert len(i) > 20
    # refine each peak by a parabola through three samples
    a, b, c = seg[i - 1], seg[i], seg[i + 1]
    t_pk = (i + 0.5 * (a - c) / (a - 2 * b + c)) * r.fd_step
    v_pk = b - 0.25 * (a - c) ** 2 / (a - 2 * b + c) / 2
    rate = -np.polyfit(t_pk, np.log(v_pk), 1)[0]
    assert rate == pytest.approx(zeta * omega1, rel=0.02)


def test_zero_damping_is_the_undamped_scheme_and_damping_removes_energy():
    undamped, _ = _free_decay(0.0, n=20_000)
    tiny, _ = _free_decay(1e-9, n=20_000)
    damped, _ = _free_decay(0.01, n=20_000)
    scale = np.max(np.abs(undamped.tip_deflection))
    np.testing.assert_allclose(tiny.tip_deflection, undamped.tip_deflection, atol=1e-6 * scale)
    late = slice(15_000, None)
    assert np.max(np.abs(damped.tip_deflection[late])) < 0.9 * np.max(np.abs(undamped.tip_deflection[late]))


@pytest.mark.parametrize("payload", [0.0, 0.05])
def test_damped_modal_path_equals_the_damped_stepwise_loop(payload):
    p = ArmParameters(payload=payload, damping_ratio=0.03)
    tau = _torque()
    fast = fd.simulate(tau, DT, p, 12)
    ref = fd.simulate_stepwise(tau, DT, p, 12)
    scale = np.max(np.abs(ref.tip_displacement))
    np.testing.assert_allclose(fast.tip_displacement, ref.tip_displacement, rtol=0, atol=1e-9 * scale)
    hub_scale = np.max(np.abs(ref.hub_angle))
    np.testing.assert_allclose(fast.hub_angle, ref.hub_angle, rtol=0, atol=1e-9 * hub_scale)


def test_damping_leaves_the_rigid_body_mode_free():
    """Modal damping does not act on the rigid rotation: angular momentum is still the impulse."""
    p = ArmParameters(payload=0.01, damping_ratio=0.05)
    tau = _torque()
    r = fd.simulate(tau, DT, p, 16, return_field=True)
    sys_ = fd.assemble(p, 16)
    rigid = np.concatenate([[1.0], sys_.x[1:]])
    momentum = (np.diff(_q(r), axis=0) / DT) @ (sys_.mass * rigid)
    impulse = np.cumsum(tau)[:-1] * DT
    np.testing.assert_allclose(momentum, impulse, rtol=0, atol=1e-9 * np.max(np.abs(impulse)))
    assert sys_.modal_damping[0] == 0.0


def test_damping_keeps_the_stability_limit():
    """Near the limit, with heavy damping, the free response still decays (no blow-up)."""
    p = ArmParameters(damping_ratio=0.5)
    h = 0.99 * fd.max_stable_fd_step(p, 10)
    tau = np.zeros(5000)
    tau[:5] = 1.0
    r = fd.simulate(tau, h, p, 10)
    assert np.all(np.isfinite(r.tip_deflection))
    assert np.max(np.abs(r.tip_deflection[-500:])) < np.max(np.abs(r.tip_deflection))


def test_arm_plant_carries_the_modal_damping():
    """With damping the arm plant still reproduces simulate (it once built the undamped arm:
    12.5 mm apart at zeta = 0.05 on a 0.53 m slew)."""
    import control

    params = ArmParameters(payload=0.02, damping_ratio=0.05)
    t = np.arange(15000) * DT
    tau = 0.3 * np.where(t < 0.3, 1.0, -1.0) * (t < 0.6)
    ref = fd.simulate(tau, DT, params)
    plant = fd.arm_plant(params, DT)
    y = control.forced_response(plant, t, tau).outputs
    scale = np.abs(ref.tip_displacement).max()
    np.testing.assert_allclose(y, ref.tip_displacement, rtol=0, atol=1e-9 * scale)
