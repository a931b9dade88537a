"""Notebook 09's study: models that simulate the FD arm, a cache that gives the same study back,
and an exported entry that reproduces its model's free run."""

import control
import numpy as np
import pytest

from flexarm import files, ident, ident_study
from flexarm.validation import fit_percent

SMALL = ident_study.StudySettings(
    estimation=("prbs", 6.0, 0), validation=(("chirp", 3.0, 1), ("bang_bang", 3.0, 2)),
    orders=(8, 12), arx_orders=(2, 4), oe_max_nfev=5, narx_epochs=3,
)


@pytest.fixture(scope="module")
def studies(tmp_path_factory):
    folder = tmp_path_factory.mktemp("cache")
    cold = ident_study.payload_study(50, SMALL, cache_folder=folder)
    warm = ident_study.payload_study(50, SMALL, cache_folder=folder)
    return cold, warm, folder


def test_the_state_space_models_simulate_the_arm_and_find_its_resonances(studies):
    st, _, _ = studies
    assert set(st.models) == set(ident_study.MODELS)
    for name in ("n4sid", "oe"):
        for vname in ("chirp", "bang_bang"):
            assert st.fit[name][vname] > 95.0, (name, vname, st.fit[name][vname])
        np.testing.assert_allclose(st.resonances[name], st.fd_resonances, rtol=0.01)
    # the one-step verdict flatters ARX: high one step ahead, far lower in free run
    assert st.one_step_fit["arx"]["chirp"] > st.fit["arx"]["chirp"] + 20
    assert st.orders["n4sid"] in SMALL.orders and st.orders["arx"] in SMALL.arx_orders
    assert list(st.n4sid_selection.index) == list(SMALL.orders)


def test_the_narx_network_works_in_si_units(studies):
    st, _, _ = studies
    net, rec = st.models["narx"], st.validation["chirp"]
    # trained on the record normalised to [-1, 1], it predicts the deflection in metres
    assert net.y_range.abs().max().item() < 0.1  # metres, not the normalised [-1, 1]
    assert st.one_step_fit["narx"]["chirp"] == fit_percent(rec.y, net.predict(rec.u, rec.y)) > 80.0


def test_the_cache_gives_the_same_study_back_without_pickle(studies):
    cold, warm, folder = studies
    assert not cold.cached and warm.cached
    assert warm.fit == cold.fit and warm.orders == cold.orders
    for name in ("n4sid", "oe"):
        np.testing.assert_array_equal(warm.models[name].A, cold.models[name].A)
    np.testing.assert_array_equal(warm.models["narx"].get_flat(), cold.models["narx"].get_flat())
    (path,) = folder.glob("ident_study_*.npz")
    with np.load(path, allow_pickle=False) as f:
        assert "oe_A" in f.files
    # another setting, another key
    assert SMALL.key(50) != SMALL.key(0)


def test_an_exported_entry_reproduces_the_model_free_run(studies, tmp_path):
    st, _, _ = studies
    model = st.models["oe"]
    entry = ident.model_entry("oe", model, payload=st.payload_g / 1000, output=st.settings.output)
    files.save_results("entries", {"linear_models": [entry]}, folder=tmp_path)
    (back,) = files.load_results("entries", folder=tmp_path)["linear_models"]
    sys = control.ss(back["A"], back["B"], back["C"], back["D"], back["dt"])
    rec = st.validation["chirp"]
    y = control.forced_response(sys, U=rec.u).outputs
    # the file keeps 6 significant digits: the free run agrees to far better than the noise
    assert fit_percent(ident.simulate(model, rec.u), y) > 99.9
    assert back["payload"] == 0.05 and back["output"] == "tip_deflection"


def test_bad_arguments_name_themselves():
    with pytest.raises(ValueError, match=r"^payload_g must be finite and in \[0, inf\)"):
        ident_study.payload_study(-1.0, SMALL)
    with pytest.raises(ValueError, match=r"^estimation excitation must be one of"):
        ident_study.StudySettings(estimation=("noise", 1.0, 0)).validated()
    with pytest.raises(ValueError, match=r"^settings must be a StudySettings, got dict"):
        ident_study.payload_study(0.0, {})
