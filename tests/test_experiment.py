"""The laboratory identification record: stabilised loop, causal sensors, noise, excitations."""

import math

import numpy as np
import pytest
from scipy import signal

from flexarm import fd, ident, modes
from flexarm.params import ArmParameters


def _rec(kind="prbs", duration=6.0, **kw):
    return ident.identification_record(kind, duration, **kw)


def test_applied_torque_is_the_digital_pd_loop_on_the_fd_arm():
    """Replaying u at the fine step gives the hub angle from which the PD computed u."""
    rec = _rec(snr_db=math.inf)
    m = round(rec.dt / rec.fd_step)
    theta = fd.simulate(np.repeat(rec.u, m), rec.fd_step, rec.params, rec.n_segments).hub_angle[::m]
    alpha = np.exp(-2 * np.pi * 100.0 * rec.dt)  # the rate through a 100 Hz first-order low-pass
    rate = signal.lfilter([1 - alpha, alpha - 1], [1.0, -alpha], theta) / rec.dt
    pd = rec.r - rec.kp * theta - rec.kd * rate
    # (the loop's matrix products and fd's lfilter round differently in the integrating mode)
    np.testing.assert_allclose(rec.u, pd, rtol=0, atol=1e-8 * np.max(np.abs(rec.u)))
    # the gains place the rigid mode at 0.5 Hz, damping 0.7
    j = rec.params.total_inertia
    assert rec.kp == pytest.approx(j * np.pi**2)
    assert rec.kd == pytest.approx(1.4 * j * np.pi)


@pytest.mark.parametrize("payload", [0.0, 0.05, 0.1])
def test_the_pd_loop_is_stable_and_its_record_does_not_ring_up(payload):
    rec = _rec(duration=20.0, payload=payload, snr_db=math.inf)
    a, *_ = ident.closed_loop_matrices(rec.params, rec.n_segments, rec.dt, rec.kp, rec.kd)
    assert np.max(np.abs(np.linalg.eigvals(a))) < 1.0
    # no high bending mode rings up: next to no deflection power above 150 Hz (mode 5 and up)
    f, p = signal.welch(rec.y, fs=1 / rec.dt, nperseg=2048)
    assert p[f > 150.0].sum() < 0.01 * p.sum()


def test_a_stiffer_pd_would_destabilise_a_bending_mode():
    """Why the PD is weak: placing the rigid mode at 1 Hz instead of 0.5 Hz, the 100 g arm's
    loop at 1 ms goes unstable (the sampled derivative lags at the bending modes)."""
    p = ArmParameters(payload=0.1, damping_ratio=0.01)
    j, w = p.total_inertia, 2 * np.pi * 1.0
    a, *_ = ident.closed_loop_matrices(p, 20, 1e-3, j * w**2, 1.4 * j * w)
    assert np.max(np.abs(np.linalg.eigvals(a))) > 1.0
    with pytest.raises(ValueError, match=r"leaves the stabilising PD loop unstable"):
        _rec(duration=1.0, payload=0.1, damping_ratio=0.0, dt=2e-3)


def test_the_pd_keeps_the_arm_near_home_and_open_loop_it_wanders_off():
    closed = _rec(output="hub_angle", snr_db=math.inf)
    opened = _rec(output="hub_angle", snr_db=math.inf, stabilizer=None)
    assert np.max(np.abs(closed.y)) < 0.3  # rad
    assert np.max(np.abs(opened.y)) > 1.0
    np.testing.assert_array_equal(opened.u, opened.r)
    assert opened.kp == opened.kd == 0.0


def test_the_whole_chain_is_causal():
    """A shorter record of the same (duration-independent) excitation is a prefix of a longer one."""
    short = _rec("bang_bang", 3.0, snr_db=math.inf)
    long = _rec("bang_bang", 6.0, snr_db=math.inf)
    np.testing.assert_array_equal(short.u, long.u[: short.n])
    np.testing.assert_allclose(short.y, long.y[: short.n], rtol=0, atol=1e-12 * np.max(np.abs(long.y)))


def test_sampled_output_is_the_causally_filtered_fine_output():
    rec = _rec(snr_db=math.inf, output="tip_displacement")
    m = round(rec.dt / rec.fd_step)
    fine = fd.simulate(np.repeat(rec.u, m), rec.fd_step, rec.params, rec.n_segments)
    sos = signal.butter(4, 400.0, fs=1 / rec.fd_step, output="sos")
    np.testing.assert_allclose(rec.y, signal.sosfilt(sos, fine.tip_displacement)[::m], rtol=1e-12, atol=0)


def test_outputs_are_consistent_in_si_units():
    kw = dict(snr_db=math.inf)  # a band-limited excitation, so that 1 kHz differences hold
    outputs = ("hub_angle", "tip_deflection", "tip_displacement")
    hub, defl, disp = (_rec("chirp", output=o, **kw) for o in outputs)
    np.testing.assert_allclose(defl.y, disp.y - 0.96 * hub.y, rtol=0, atol=1e-12 * np.max(np.abs(disp.y)))
    vel = _rec("chirp", output="hub_velocity", **kw)
    err = np.linalg.norm(vel.y - np.gradient(hub.y, hub.dt)) / np.linalg.norm(vel.y)
    assert err < 0.05
    # the gap is the central difference's, of second order in the sampling period
    kw["dt"] = 5e-4
    hub2, vel2 = (_rec("chirp", output=o, **kw) for o in ("hub_angle", "hub_velocity"))
    err2 = np.linalg.norm(vel2.y - np.gradient(hub2.y, hub2.dt)) / np.linalg.norm(vel2.y)
    assert err2 < 0.3 * err
    assert (hub.unit, vel.unit, defl.unit) == ("rad", "rad/s", "m")
    acc = _rec("chirp", output="tip_acceleration", snr_db=math.inf)
    d2 = np.zeros(disp.n)
    d2[1:-1] = np.diff(disp.y, 2) / disp.dt**2
    assert np.linalg.norm(acc.y - d2) < 0.1 * np.linalg.norm(acc.y)
    assert acc.unit == "m/s^2"


def test_noise_is_seeded_at_the_requested_snr():
    a, b, c = _rec(seed=3), _rec(seed=3), _rec(seed=4)
    np.testing.assert_array_equal(a.y, b.y)
    assert not np.array_equal(a.u, c.u)  # the seed also draws the PRBS
    noise = a.y - a.y_clean
    assert 20 * np.log10(np.std(a.y_clean) / np.std(noise)) == pytest.approx(40.0, abs=0.2)
    assert np.std(noise) == pytest.approx(a.noise_std, rel=0.03)
    with pytest.raises(ValueError, match="read-only"):
        a.y[0] = 0.0


def test_fine_step_divides_the_sample_time_and_respects_the_limit():
    rec = _rec(duration=1.0)
    assert rec.fd_step == pytest.approx(1e-4) and rec.n == 1000
    fast = _rec(duration=0.2, dt=4e-5)
    assert fast.fd_step == 4e-5
    assert fast.n == 5000
    assert rec.params == ArmParameters(damping_ratio=0.01)


def test_band_reaches_past_the_third_mode():
    rec = _rec(duration=1.0, payload=0.05)
    f3 = modes.natural_frequencies(ArmParameters(payload=0.05), 3)[-1]
    assert rec.band_hz == pytest.approx(1.5 * f3)


def _band_power(x, ts, lo, hi):
    f, p = signal.welch(x, fs=1 / ts, nperseg=2048)
    return p[(f >= lo) & (f <= hi)].mean()


@pytest.mark.parametrize("kind", ["prbs", "multisine", "chirp"])
def test_broadband_excitations_cover_the_band(kind):
    ts, fb = 1e-3, 90.0
    x = ident.excitation(kind, 40_000, ts, amplitude=0.3, band_hz=fb, seed=1)
    assert np.max(np.abs(x)) == pytest.approx(0.3)
    low, edge = _band_power(x, ts, 2.0, 10.0), _band_power(x, ts, 0.8 * fb, fb)
    assert edge > 0.25 * low  # within 6 dB up to the band edge
    if kind != "prbs":  # the two band-limited ones put next to nothing above it
        assert _band_power(x, ts, 1.3 * fb, 400.0) < 1e-3 * low


def test_prbs_is_binary_and_bang_bang_is_the_paper_manoeuvre():
    x = ident.excitation("prbs", 5000, 1e-3, amplitude=0.2, band_hz=90.0)
    np.testing.assert_array_equal(np.unique(x), [-0.2, 0.2])
    bb = ident.excitation("bang_bang", 4000, 1e-3, amplitude=0.3)
    t = np.arange(4000) * 1e-3
    assert np.all(bb[(t >= 0.1) & (t < 0.4)] == 0.3) and np.all(bb[(t >= 0.4) & (t < 0.7)] == -0.3)
    assert np.all(bb[(t >= 2.1) & (t < 2.4)] == -0.3)  # the next one, the other way
    assert bb.sum() == 0.0


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        (dict(excitation="noise"), r"^excitation must be one of \('prbs', 'multisine', .*\), got 'noise'"),
        (dict(output="strain"), r"^output must be one of \('hub_angle', .*\), got 'strain'"),
        (dict(stabilizer="pid"), r"^stabilizer must be one of \('pd', None\), got 'pid'"),
        (dict(duration=-1.0), r"^duration must be finite and in \(0, inf\), got -1.0"),
        (dict(duration=1e-3), r"^duration must hold at least 2 samples of 0.001 s, got 0.001 s"),
        (dict(dt=0.0), r"^dt must be finite and in \(0, inf\), got 0.0"),
        (dict(dt=0.01), r"^dt must be below 1 / \(2 band_hz\) = 0.00569.* s"),
        (dict(amplitude=0.0), r"^amplitude must be finite and in \(0, inf\), got 0.0"),
        (dict(snr_db=np.nan), r"^snr_db must be in \(-inf, inf\], got nan"),
        (dict(payload=-0.1), r"^payload must be finite and in \[0, inf\), got -0.1"),
        (dict(damping_ratio=1.0), r"^damping_ratio must be in \[0.0, 1.0\), got 1.0"),
        (dict(seed=-1), r"^seed must be an integer in \[0, inf\], got -1"),
    ],
)
def test_bad_arguments_are_refused(kwargs, message):
    args = dict(excitation="prbs", duration=1.0) | kwargs
    with pytest.raises(ValueError, match=message):
        ident.identification_record(args.pop("excitation"), args.pop("duration"), **args)



def test_weak_pd_puts_the_rigid_hubs_poles_at_its_bandwidth_and_damping():
    """On the rigid body of the inertia the hub drives (the arm's and the motor's), the weak PD
    closes a loop whose dominant poles have the natural frequency PD_BANDWIDTH_HZ and the
    damping PD_DAMPING, to 0.5 % (the lag of the 100 Hz rate filter and the sampling; leaving out
    the motor's inertia of LAB_DRIVE would put them 1.2 % off)."""
    import control

    from flexarm.params import LAB_DRIVE

    dt = 1e-3
    for params in (ArmParameters(), ArmParameters(payload=0.1, **LAB_DRIVE)):
        inertia = params.total_inertia + params.motor_inertia
        rigid = control.c2d(control.ss([[0, 1], [0, 0]], [[0], [1 / inertia]], [[1, 0]], 0), dt)
        pd = ident.weak_pd(params, dt)  # inputs (reference, hub_angle)
        loop = control.feedback(rigid, pd[0, 1], sign=+1)  # tau = r - Kp theta - Kd v: the sign is in pd
        z = loop.poles().astype(complex)
        s = np.log(z[np.abs(z) > 0.5]) / dt  # the delay state's pole sits at z = 0
        dominant = s[np.argsort(np.abs(s))[:2]]
        wn = np.abs(dominant)
        assert np.allclose(wn / (2 * np.pi), ident.PD_BANDWIDTH_HZ, rtol=0.006), wn
        assert np.allclose(-dominant.real / wn, ident.PD_DAMPING, rtol=0.006), dominant
    with pytest.raises(ValueError, match="params must be an ArmParameters"):
        ident.weak_pd("arm", dt)
