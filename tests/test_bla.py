"""The robust-method BLA: a linear system's FRF and noise level, a static nonlinearity's BLA and
distortions, the arm at the linear and nonlinear drive."""

import numpy as np
import pytest
from scipy import signal

from flexarm import ident as bla
from flexarm.params import LAB_DRIVE, ArmParameters
from flexarm.studies import bla as bla_study

TS = 1e-3


def _run(system, m=8, p=3, n=1024, rms=1.0, noise=0.0, seed=0, transient=1):
    """Realisations x periods of an odd multisine through ``system`` (a function of the input)."""
    rng = np.random.default_rng(seed)
    u = np.empty((m, p, n))
    y = np.empty((m, p, n))
    for i in range(m):
        x, lines = bla.odd_multisine(n, TS, 200.0, rms, seed=int(rng.integers(2**31)))
        out = system(np.tile(x, p + transient))[transient * n :]
        u[i] = np.tile(x, p).reshape(p, n)
        y[i] = (out + noise * rng.standard_normal(out.shape)).reshape(p, n)
    return u, y, lines


def _filter(u):
    b, a = signal.butter(2, 80.0, fs=1 / TS)
    return signal.lfilter(b, a, u)


def test_odd_multisine_has_its_rms_and_only_odd_lines():
    x, lines = bla.odd_multisine(1000, TS, 100.0, 0.3, seed=4)
    assert np.isclose(np.sqrt(np.mean(x**2)), 0.3)
    assert np.all(lines % 2 == 1) and lines[-1] * 1.0 <= 100.0 and lines[-1] + 2 > 100.0
    spec = np.abs(np.fft.rfft(x))
    off = np.setdiff1d(np.arange(len(spec)), lines)
    assert spec[off].max() < 1e-10 * spec[lines].min()
    np.testing.assert_allclose(spec[lines], spec[lines][0], rtol=1e-10)  # flat amplitude


def test_linear_system_bla_is_its_frf_and_its_distortion_is_the_noise():
    u, y, lines = _run(_filter, noise=0.05)
    res = bla.robust_bla(u, y, lines, TS)
    b, a = signal.butter(2, 80.0, fs=1 / TS)
    exact = signal.freqz(b, a, worN=res.frequency, fs=1 / TS)[1]
    z = np.abs(res.bla - exact) / np.sqrt(res.var_noise)
    assert np.mean(z < 3.0) > 0.97  # within 3 sigma of the noise, line by line
    lv = res.levels_db()
    assert abs(lv["total"] - lv["noise"]) < 1.0
    # noise-free: exact to rounding
    u0, y0, _ = _run(_filter, noise=0.0)
    np.testing.assert_allclose(bla.robust_bla(u0, y0, lines, TS).bla, exact, rtol=1e-9)


def test_a_static_cubic_has_the_bla_of_bussgang_and_distortions_above_the_noise():
    # y = u + 0.5 u^3 with Gaussian-like u of variance s^2: BLA = 1 + 1.5 s^2 (Bussgang)
    s = 1.0
    u, y, lines = _run(lambda x: x + 0.5 * x**3, m=16, rms=s, noise=0.01)
    res = bla.robust_bla(u, y, lines, TS)
    assert abs(np.mean(res.bla.real) - (1 + 1.5 * s**2)) < 0.05
    lv = res.levels_db()
    assert lv["total"] - lv["noise"] > 20.0


def test_bad_input_names_the_argument():
    u, y, lines = _run(_filter, m=2, p=2, n=64)
    with pytest.raises(ValueError, match=r"u and y must have the same shape"):
        bla.robust_bla(u, y[:, :, :10], lines, TS)
    with pytest.raises(ValueError, match=r"at least 2 realisations and 2 periods, got M=1, P=2"):
        bla.robust_bla(u[:1], y[:1], lines, TS)
    with pytest.raises(ValueError, match=r"lines must be DFT lines in \[1, 31\]"):
        bla.robust_bla(u, y, [40], TS)
    with pytest.raises(ValueError, match=r"^lines must be integer DFT line numbers, got an array of dtype f"):
        bla.robust_bla(u, y, np.asarray(lines, dtype=float) + 0.5, TS)
    bad = y.copy()
    bad[1, 0, 3] = np.nan
    with pytest.raises(ValueError, match=r"^y must be finite, got nan at index \(1, 0, 3\)$"):
        bla.robust_bla(u, bad, lines, TS)
    with pytest.raises(ValueError, match=r"band_hz must be below the Nyquist frequency 500 Hz"):
        bla.odd_multisine(64, TS, 600.0, 1.0)
    with pytest.raises(ValueError, match=r"rms must be finite and in \(0, inf\)"):
        bla.odd_multisine(64, TS, 100.0, 0.0)
    with pytest.raises(ValueError, match=r"band_hz must be \(low, high\) with high > low"):
        bla_study.MultisineSettings(band_hz=(10.0, 5.0))


def test_the_arm_bla_sees_the_drive_and_not_the_linear_arm(capsys, progress_bar):
    s = bla_study.MultisineSettings(period_samples=1024, n_realisations=4, band_hz=(1.0, 60.0))
    linear = bla_study.arm_bla(ArmParameters(damping_ratio=0.01), 0.02, s).levels_db()
    progress_bar(capsys.readouterr().err, "BLA realisations at 0.02 N m", 4, 4)  # by default
    drive = bla_study.arm_bla(ArmParameters(**LAB_DRIVE, damping_ratio=0.01), 0.02, s, progress=False)
    assert capsys.readouterr().err == ""
    drive = drive.levels_db()
    assert abs(linear["total"] - linear["noise"]) < 3.0
    assert drive["total"] - linear["total"] > 10.0  # far above what the sensor noise gives


# --- a periodic multisine found in a record -------------------------------------------------


def _periodic_record(m=3, r=3, n=256, seed=0):
    """M realisations (new phases) of R periods of an odd multisine, back to back."""
    from flexarm import ident

    blocks, lines = [], None
    for k in range(m):
        x, lines = ident.odd_multisine(n, 1e-3, 100.0, 0.5, f_min_hz=5.0, seed=seed + k)
        blocks.append(np.tile(x, r))
    return np.concatenate(blocks), lines


def test_multisine_layout_finds_the_period_realisations_and_lines():
    from flexarm import ident

    u, lines = _periodic_record()
    lay = ident.multisine_layout(u)
    assert (lay.period, lay.n_realisations, lay.periods_per_realisation) == (256, 3, 3)
    np.testing.assert_array_equal(lay.lines, lines)
    assert lay.off_band_energy < 1e-20
    arranged = lay.arrange(u, n_transient=1)
    assert arranged.shape == (3, 2, 256)
    np.testing.assert_array_equal(arranged[1, 0], u[256 * 3 + 256 : 256 * 3 + 512])
    # a logged input, rounded to 5 significant digits, is still one
    assert ident.multisine_layout(np.round(u, 5)).period == 256
    # one realisation of 4 periods
    one = ident.multisine_layout(u[: 3 * 256])
    assert (one.n_realisations, one.periods_per_realisation) == (1, 3)
    with pytest.raises(ValueError, match=r"^n_transient must be an integer in \[0, 2\], got 3"):
        lay.arrange(u, n_transient=3)


def test_multisine_layout_refuses_what_is_not_periodic():
    from flexarm import ident

    rng = np.random.default_rng(1)
    prbs = np.repeat(np.sign(rng.standard_normal(300)), 10)
    assert ident.multisine_layout(prbs) is None
    u, _ = _periodic_record(m=1, r=3)
    noisy = u + 1e-3 * np.std(u) * rng.standard_normal(len(u))  # periodic only to 1e-3
    assert ident.multisine_layout(noisy) is None
    assert ident.multisine_layout(np.ones(512)) is None
    # the realisations must have equal numbers of periods
    x, _ = ident.odd_multisine(256, 1e-3, 100.0, 0.5, seed=0)
    y, _ = ident.odd_multisine(256, 1e-3, 100.0, 0.5, seed=1)
    assert ident.multisine_layout(np.r_[np.tile(x, 2), np.tile(y, 4)]) is None
    with pytest.raises(ValueError, match=r"^tolerance must be in \[0, 1\), got 1.0"):
        ident.multisine_layout(u, tolerance=1.0)


def test_the_layout_feeds_the_robust_bla_of_a_linear_system():
    import control

    from flexarm import ident

    u, _ = _periodic_record(m=4, r=4)
    sys = control.c2d(control.tf([1.0], [1e-4, 2e-3, 1.0]), 1e-3)
    y = ident.free_run(control.ss(sys), u)
    y = y + 1e-3 * np.std(y) * np.random.default_rng(2).standard_normal(len(y))
    lay = ident.multisine_layout(u)
    res = ident.robust_bla(lay.arrange(u), lay.arrange(y), lay.lines, 1e-3)
    z = np.exp(2j * np.pi * res.frequency * 1e-3)
    # the system itself at the lines, to within 5 of the BLA's own standard deviations
    assert np.all(np.abs(res.bla - sys(z).ravel()) < 5 * np.sqrt(res.var_total))
    lv = res.levels_db()
    assert abs(lv["total"] - lv["noise"]) < 3.0  # linear: no distortion above the noise
