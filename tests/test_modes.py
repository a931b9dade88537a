"""Exact resonances from the frequency equation: the classical limits and the FD limit."""

import numpy as np
import pytest

from flexarm import fd, modes
from flexarm.params import ArmParameters


def test_clamped_free_limit():
    np.testing.assert_allclose(modes.beta_l(np.inf, 0.0, 3), [1.8751, 4.6941, 7.8548], atol=1e-4)


def test_pinned_free_limit():
    np.testing.assert_allclose(modes.beta_l(0.0, 0.0, 3), [3.9266, 7.0686, 10.2102], atol=1e-4)


def test_very_heavy_hub_approaches_the_clamped_root():
    np.testing.assert_allclose(modes.beta_l(1e9, 0.0, 3), modes.beta_l(np.inf, 0.0, 3), rtol=1e-6)


def test_clamped_beam_with_tip_mass_equal_to_its_own():
    """Textbook value: clamped-free with M_p = rho L has beta L = 1.24792 (Blevins)."""
    assert modes.beta_l(np.inf, 1.0, 1)[0] == pytest.approx(1.24792, abs=1e-5)


def test_roots_are_roots_of_the_characteristic_equations():
    s = modes.beta_l(np.inf, 0.0, 4)
    np.testing.assert_allclose(np.cos(s) * np.cosh(s), -1.0, atol=1e-9)
    s = modes.beta_l(0.0, 0.0, 4)
    np.testing.assert_allclose(np.tan(s), np.tanh(s), atol=1e-9)


@pytest.mark.parametrize("payload", [0.0, 0.05])
def test_a_fine_fd_grid_agrees_with_the_exact_frequencies(payload):
    p = ArmParameters(payload=payload)
    np.testing.assert_allclose(fd.natural_frequencies(p, 160, 3), modes.natural_frequencies(p, 3), rtol=6e-4)


def test_payload_and_a_heavier_hub_lower_the_frequencies():
    base = modes.natural_frequencies(ArmParameters(), 3)
    assert np.all(modes.natural_frequencies(ArmParameters(payload=0.05), 3) < base)
    p = ArmParameters()
    heavy_hub = modes.natural_frequencies(p.replace(hub_inertia=5.86e-2), 3)
    # a heavier hub moves the root from pinned towards clamped, whose flexible modes are lower
    clamped = (
        modes.beta_l(np.inf, 0.0, 3) ** 2
        / (2 * np.pi * p.length**2)
        * np.sqrt(p.flexural_rigidity / p.mass_per_length)
    )
    assert np.all(clamped < heavy_hub) and np.all(heavy_hub < base)
    assert np.all(np.diff(base) > 0)


@pytest.mark.parametrize(
    ("args", "message"),
    [
        ((-1.0, 0.0), r"hub_ratio must be in \[0.0, inf\], got -1.0"),
        ((0.0, -0.1), r"payload_ratio must be in \[0.0, inf\], got -0.1"),
        ((0.0, np.inf), r"payload_ratio must be finite, got inf"),
        ((np.nan, 0.0), r"hub_ratio must be in \[0.0, inf\], got nan"),
    ],
)
def test_bad_ratios_are_refused(args, message):
    with pytest.raises(ValueError, match=message):
        modes.beta_l(*args)


def test_bad_mode_count_is_refused():
    with pytest.raises(ValueError, match=r"n_modes must be an integer in \[1, 200\], got 0"):
        modes.natural_frequencies(ArmParameters(), 0)
