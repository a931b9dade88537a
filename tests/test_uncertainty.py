"""Error bars on OE models: the covariance sigma^2 (J^T J)^-1 against a finite-difference
Jacobian, the delta method against Monte Carlo draws, and the intervals against repeated noise."""

import control
import numpy as np
import pytest
from scipy.linalg import block_diag

from flexarm import ident

oe_uncertainty = ident.oe_uncertainty
DT = 1e-3
MODES = ((4.0, 0.02), (17.0, 0.03))


def _plant():
    blocks, b, c = [], [], []
    for k, (f, zeta) in enumerate(MODES):
        s = 2 * np.pi * f * (-zeta + 1j * np.sqrt(1 - zeta**2))
        p = np.exp(s * DT)
        blocks.append(np.array([[p.real, -p.imag], [p.imag, p.real]]))
        b += [[1.0], [0.0]]
        c += [1e-3 * (1 + k), 5e-4]
    return control.ss(block_diag(*blocks), np.array(b), np.array([c]), [[0.0]], DT)


def _record(seed, n=4000, snr_db=30.0):
    rng = np.random.default_rng(seed)
    u = np.random.default_rng(0).standard_normal(n)  # the same input: noise is what varies
    y0 = ident.free_run(_plant(), u)
    return u, y0 + np.std(y0) * 10 ** (-snr_db / 20) * rng.standard_normal(n)


def _fit(seed):
    u, y = _record(seed)
    model = ident.oe(u, y, DT, init=_plant(), max_nfev=50)
    return model, oe_uncertainty(model, u, y)


def test_covariance_is_sigma2_inverse_jtj_of_a_finite_difference_jacobian():
    model, unc = _fit(1)
    u, y = _record(1)
    th = unc.theta
    # the free run as a function of the parameters, through the public frequency-free route:
    # perturb one parameter, rebuild the model from the draws' layout, simulate
    cols = []
    for i in range(len(th)):
        h = 1e-6 * max(1.0, abs(th[i]))
        up, dn = th.copy(), th.copy()
        up[i] += h
        dn[i] -= h
        cols.append((_simulate_theta(unc, up, u) - _simulate_theta(unc, dn, u)) / (2 * h))
    jac = np.column_stack(cols)
    sy = np.std(y)
    e = (ident.free_run(model, u) - y) / sy
    sigma2 = e @ e / (len(y) - len(th))
    cov = sigma2 * np.linalg.inv(jac.T @ jac / sy**2)
    np.testing.assert_allclose(unc.covariance, cov, rtol=1e-4)
    assert unc.sigma == pytest.approx(np.sqrt(sigma2) * sy, rel=1e-12)


def _simulate_theta(unc, theta, u):
    """Free run of the parameter vector ``theta`` by the modal sum (independent of ident's
    section filters): y(k) = sum_j Re(...) built from the FRF layout's poles and residues."""
    n_real, n_pair, dt, _, su, sy = unc._layout
    i = 2 * n_real
    s = theta[i : i + n_pair] + 1j * theta[i + n_pair : i + 2 * n_pair]
    r = (theta[i + 2 * n_pair : i + 3 * n_pair] + 1j * theta[i + 3 * n_pair : i + 4 * n_pair]) * sy / su
    p = np.exp(s * dt)
    blocks, b, c = [], [], []
    for pj, rj in zip(p, r, strict=True):
        blocks.append(np.array([[pj.real, -pj.imag], [pj.imag, pj.real]]))
        b += [[1.0], [0.0]]
        c += [2 * rj.real, -2 * rj.imag]
    sys = control.ss(block_diag(*blocks), np.array(b), np.array([c]), [[0.0]], dt)
    return control.forced_response(sys, U=u).outputs


def test_delta_method_agrees_with_monte_carlo_draws():
    _, unc = _fit(2)
    f = np.array([2.0, 4.0, 10.0, 17.0, 40.0])
    mc = unc.monte_carlo(4000, f_hz=f, seed=3)
    modes = unc.modes()
    np.testing.assert_allclose(modes["f_n_std"], mc["f_n_std"], rtol=0.08)
    np.testing.assert_allclose(modes["zeta_std"], mc["zeta_std"], rtol=0.08)
    np.testing.assert_allclose(unc.frf(f)["mag_std"], mc["mag_std"], rtol=0.08)
    np.testing.assert_allclose(modes["f_n"], [m[0] for m in MODES], rtol=1e-3)


def test_intervals_match_the_scatter_over_noise_seeds():
    fits = [_fit(seed) for seed in range(10, 40)]
    fn = np.array([u.modes()["f_n"].to_numpy() for _, u in fits])
    std = np.array([u.modes()["f_n_std"].to_numpy() for _, u in fits])
    ratio = np.std(fn, axis=0, ddof=1) / np.mean(std, axis=0)
    assert np.all((ratio > 0.7) & (ratio < 1.3)), ratio  # 30 seeds: the std itself scatters ~13 %


def test_bad_level_is_refused():
    _, unc = _fit(1)
    with pytest.raises(ValueError, match=r"level must be in \(0.0, 1.0\), got 1.5"):
        unc.modes(level=1.5)


def test_coverage_shows_a_text_bar_over_its_seeds(capsys, progress_bar):
    from flexarm.studies import error_bars

    error_bars.coverage(n_seeds=2, duration=0.5, order=4, max_nfev=2, n_jobs=1, n_modes=1)
    progress_bar(capsys.readouterr().err, "coverage seeds", 2, 2)


@pytest.mark.slow
def test_intervals_cover_the_fd_arms_modes_over_noise_seeds():
    """40 noise seeds at 40 dB on the FD arm's PRBS record (OE of order 14, both cores): each
    95 % interval on the first three natural frequencies and damping ratios holds the FD arm's
    own value in 90-98 % of the seeds."""
    from flexarm.studies import error_bars

    study = error_bars.coverage(n_seeds=40, progress=False)
    cov = study.table["coverage"]
    assert ((cov >= 0.90) & (cov <= 0.98)).all(), study.table
    assert 0.95 < study.sigma_ratio < 1.05  # the residual is the noise: the order holds the arm
