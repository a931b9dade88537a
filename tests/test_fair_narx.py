"""The fair NARX of notebook 11 (flexarm.studies.fair_narx): series-parallel then parallel
training of a scaled record, and the free-run Table 1."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.signal

from flexarm import ident, validation
from flexarm.studies.fair_narx import FairSettings, fair_narx, table1_fair

#: The data-generating system: y(t) = 1.5 y(t-1) - 0.7 y(t-2) + 0.5 u(t-1) + 0.2 u(t-2),
#: poles 0.75 +- 0.37j (|p| = 0.84): a lightly damped mode, linear.
DEN = np.array([1.0, -1.5, 0.7])
NUM = np.array([0.0, 0.5, 0.2])


def _record(n, seed, noise=0.05):
    """Output-error data: white noise added to the system's output (std ``noise`` of its std)."""
    rng = np.random.default_rng(seed)
    u = np.repeat(rng.choice([-1.0, 1.0], n // 5 + 1), 5)[:n] * rng.uniform(0.3, 1.0, n)
    y_clean = scipy.signal.lfilter(NUM, DEN, u)
    y = y_clean + noise * np.std(y_clean) * rng.standard_normal(n)
    return u, y, y_clean


EST = _record(1500, 0)
HELD = _record(800, 1)
SETTINGS = FairSettings(series_parallel_epochs=60, parallel_epochs=25)


@pytest.fixture(scope="module")
def trained():
    u, y, _ = EST
    return fair_narx(u, y, neurons=3, delays=2, settings=SETTINGS)


def test_parallel_stage_improves_the_free_run(trained):
    # output-error noise biases the one-step (equation-error) fit; the free-run training removes it
    u, y, y_clean = HELD
    sp = ident.free_run_fits(trained.series_parallel, u, y, y_clean)["noise_free"]
    par = ident.free_run_fits(trained.model, u, y, y_clean)["noise_free"]
    assert par > sp + 5.0  # here about 89 % -> 98 %
    assert par > 97.0
    assert trained.parallel_history.mode == "parallel"
    assert trained.scales == (float(np.max(np.abs(EST[0]))), float(np.max(np.abs(EST[1]))))


def test_linear_data_reaches_the_noise_ceiling(trained):
    # the true system's own free run fits the measured held-out output at the noise ceiling;
    # the network, from the data alone, comes within half a point of it
    u, y, y_clean = HELD
    ceiling = validation.fit_percent(y, y_clean)
    fit = ident.free_run_fits(trained.model, u, y, y_clean)["measured"]
    assert fit == pytest.approx(ceiling, abs=0.5)
    # and the linear OE model of the right order fitted to the same record scores the same
    oe = ident.oe(EST[0], EST[1], 1.0, 2)
    assert fit == pytest.approx(ident.free_run_fits(oe, u, y, y_clean)["measured"], abs=0.5)


def test_bit_identical_twice(trained):
    u, y, _ = EST
    again = fair_narx(u, y, neurons=3, delays=2, settings=SETTINGS)
    assert np.array_equal(again.model.get_flat().numpy(), trained.model.get_flat().numpy())
    sp, sp_again = (r.series_parallel.get_flat().numpy() for r in (trained, again))
    assert np.array_equal(sp_again, sp)


def test_table1_fair_scores_every_cell_and_caches(tmp_path):
    u, y, _ = EST
    s = FairSettings(series_parallel_epochs=20, parallel_epochs=3)
    first = table1_fair(u, y, {"held": HELD}, neurons=[2], delays=[1, 2], settings=s, cache_folder=tmp_path)
    again = table1_fair(u, y, {"held": HELD}, neurons=[2], delays=[1, 2], settings=s, cache_folder=tmp_path)
    assert not first.cached and again.cached
    assert set(first.models) == {(2, 1), (2, 2)}
    assert again.fit_percent == first.fit_percent
    # a cell's fits are those of its network, recomputed by the independent free-run scorer
    direct = fair_narx(u, y, neurons=2, delays=2, settings=s)
    assert first.fit_percent[2, 2]["held"] == ident.free_run_fits(direct.model, *HELD)
    # a network with one lag cannot hold the two-pole mode: the second lag is the better cell
    assert first.fit_percent[2, 2]["held"]["noise_free"] > first.fit_percent[2, 1]["held"]["noise_free"]


@pytest.mark.parametrize(("call", "name"), [
    (lambda: fair_narx(EST[0], EST[1], neurons=0), "neurons"),
    (lambda: fair_narx(EST[0], EST[1], delays=-1), "delays"),
    (lambda: fair_narx(EST[0], EST[1][:-1]), "y"),
    (lambda: fair_narx(np.zeros(50), EST[1][:50]), "u"),
    (lambda: fair_narx(EST[0], EST[1], settings=object()), "settings"),
    (lambda: FairSettings(parallel_epochs=-1), "parallel_epochs"),
    (lambda: FairSettings(val_fraction=1.0), "val_fraction"),
    (lambda: FairSettings(chunk=0), "chunk"),
    (lambda: table1_fair(EST[0], EST[1], {}), "records"),
    (lambda: table1_fair(EST[0], EST[1], {"held": HELD[:2]}), "records"),
    (lambda: table1_fair(EST[0], EST[1], {"held": HELD}, neurons=[]), "neurons"),
])
def test_bad_input_names_the_argument(call, name):
    with pytest.raises(ValueError, match=name):
        call()
