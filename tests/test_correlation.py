"""Billings-Voon correlation tests (flexarm.validation.correlation_tests)."""

import re

import numpy as np
import pytest

from flexarm.validation import CORRELATION_TESTS, correlation_tests


def _brute(a, b, tau):
    """sum_t a'(t - tau) b'(t) / sqrt(sum a'^2 sum b'^2), by a loop over t."""
    a = a - a.mean()
    b = b - b.mean()
    n = len(a)
    s = sum(a[t - tau] * b[t] for t in range(n) if 0 <= t - tau < n)
    return s / np.sqrt(np.dot(a, a) * np.dot(b, b))


def _white(n=5000, seed=0):
    rng = np.random.default_rng(seed)
    return rng.standard_normal(n), rng.standard_normal(n)


def test_agrees_with_brute_force():
    rng = np.random.default_rng(1)
    u = rng.uniform(-1, 2, 300)  # not zero-mean: the means must be removed
    e = rng.standard_normal(300) + 0.3
    c = correlation_tests(u, e, max_lag=7)
    np.testing.assert_array_equal(c.lags, np.arange(-7, 8))
    for k, tau in enumerate(c.lags):
        tau = int(tau)
        assert c.phi_ee[k] == pytest.approx(_brute(e, e, tau), abs=1e-12)
        assert c.phi_ue[k] == pytest.approx(_brute(u, e, tau), abs=1e-12)
        # E[e(t) e(t-1-tau) u(t-1-tau)]: the product e u, lagged by 1 + tau
        assert c.phi_e_eu[k] == pytest.approx(_brute(e * u, e, tau + 1), abs=1e-12)
        assert c.phi_u2_e[k] == pytest.approx(_brute(u**2, e, tau), abs=1e-12)
        assert c.phi_u2_e2[k] == pytest.approx(_brute(u**2, e**2, tau), abs=1e-12)


def test_normalised_and_band():
    u, e = _white(2500)
    c = correlation_tests(u, e, max_lag=30)
    assert c.phi_ee[c.lags == 0][0] == pytest.approx(1.0)
    for name in CORRELATION_TESTS:
        assert np.all(np.abs(getattr(c, name)) <= 1.0)
    assert c.band == pytest.approx(1.96 / 50)
    assert c.tested == {"phi_ee": 30, "phi_ue": 61, "phi_e_eu": 31, "phi_u2_e": 61, "phi_u2_e2": 61}


def test_white_residual_independent_of_input_passes_all_five():
    u, e = _white()
    c = correlation_tests(u, e, max_lag=20)
    assert c.passed == dict.fromkeys(CORRELATION_TESTS, True)
    assert c.table()["passed"].all()


def test_unmodelled_square_term_fails_phi_u2_e():
    u, w = _white()
    e = w + 0.5 * (np.r_[0.0, u[:-1]] ** 2 - 1.0)  # a missed u(t-1)^2 term
    c = correlation_tests(u, e, max_lag=20)
    assert not c.passed["phi_u2_e"]
    assert c.phi_u2_e[c.lags == 1][0] > 0.5
    assert c.passed["phi_ue"]  # the linear test is blind to it (E[u^3] = 0)


def test_unmodelled_linear_term_fails_phi_ue():
    u, w = _white()
    e = w + 0.3 * np.r_[0.0, 0.0, u[:-2]]
    c = correlation_tests(u, e, max_lag=20)
    assert not c.passed["phi_ue"] and c.table().loc["phi_ue", "at_lag"] == 2


def test_coloured_residual_fails_phi_ee():
    _, w = _white()
    e = w + 0.6 * np.r_[0.0, w[:-1]]
    assert not correlation_tests(np.sin(np.arange(5000.0)), e).passed["phi_ee"]


def test_unmodelled_cross_term_fails_phi_e_eu():
    u, w = _white()
    e = w + 0.5 * np.r_[0.0, w[:-1] * u[:-1]]  # e(t) depends on e(t-1) u(t-1)
    c = correlation_tests(u, e, max_lag=20)
    assert not c.passed["phi_e_eu"]
    assert c.table().loc["phi_e_eu", "at_lag"] == 0


@pytest.mark.parametrize(
    ("args", "message"),
    [
        ((np.zeros(10), np.ones(10), 3), "u must not be constant"),
        ((np.arange(10.0), np.ones(10), 3), "e must not be constant"),
        ((np.arange(10.0), np.arange(9.0)), "u and e must have the same length: u has 10, e has 9"),
        ((np.arange(10.0), np.arange(10.0), 9), "max_lag must be an integer in [1, 8], got 9"),
        ((np.arange(10.0), np.r_[np.arange(9.0), np.inf]), "e must be finite, got inf at index 9"),
    ],
)
def test_bad_input(args, message):
    with pytest.raises(ValueError, match=re.escape(message)):
        correlation_tests(*args)
