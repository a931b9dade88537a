"""The identification record of Section 3.1.2."""

import numpy as np
import pytest

import flexarm
from flexarm import ArmParameters, datasets, fd, signals


def test_paper_record_shape_scaling_and_physics():
    rec = datasets.paper_record()
    assert rec.n == 68_842 and rec.dt == 4e-5
    assert np.max(np.abs(rec.u)) == 1.0 and np.max(np.abs(rec.y)) == 1.0
    np.testing.assert_allclose(rec.u * rec.u_scale, rec.torque, rtol=1e-15)
    np.testing.assert_allclose(rec.y * rec.y_scale, rec.output, rtol=1e-15)
    sim = fd.simulate(signals.bang_bang(rec.t, **datasets.PAPER_TORQUE), rec.dt)
    np.testing.assert_array_equal(rec.output, sim.tip_displacement)
    assert rec.u_scale == datasets.PAPER_TORQUE["amplitude"]


def test_record_is_deterministic_and_read_only():
    a = datasets.paper_record(n_samples=5000)
    datasets.clear_caches()
    b = datasets.paper_record(n_samples=5000)
    assert a is not b
    np.testing.assert_array_equal(a.y, b.y)
    with pytest.raises(ValueError, match="read-only"):
        a.y[0] = 1.0


def test_the_package_clears_every_cache_the_record_sits_on():
    rec, sys_ = datasets.paper_record(n_samples=5000), fd.assemble()
    assert datasets.paper_record(n_samples=5000) is rec and fd.assemble() is sys_  # cached
    flexarm.clear_caches()
    assert datasets.paper_record(n_samples=5000) is not rec and fd.assemble() is not sys_
    np.testing.assert_array_equal(datasets.paper_record(n_samples=5000).y, rec.y)


def test_deflection_output_and_payload():
    defl = datasets.paper_record("tip_deflection", n_samples=5000)
    disp = datasets.paper_record(n_samples=5000)
    sim = fd.simulate(disp.torque, disp.dt)
    np.testing.assert_array_equal(defl.output, sim.tip_deflection[:5000])
    heavy = datasets.paper_record(params=ArmParameters(payload=0.05), n_samples=5000)
    assert heavy.y_scale < disp.y_scale  # more inertia, less motion in the same time


def test_bad_output_kind():
    with pytest.raises(
        ValueError, match=r"output must be one of \('tip_displacement', 'tip_deflection'\), got 'angle'"
    ):
        datasets.paper_record("angle")
