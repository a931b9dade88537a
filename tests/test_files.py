"""Result files and figures: atomic, reproducible, and written where the current run says."""

import matplotlib.pyplot as plt
import numpy as np
import pytest

from flexarm import files, paths, plotting


def test_savefig_is_byte_for_byte_reproducible(tmp_path):
    def draw():
        fig, ax = plt.subplots()
        ax.plot(np.sin(np.linspace(0, 6, 50)))
        return fig

    a = plotting.savefig(draw(), "a", tmp_path)
    b = plotting.savefig(draw(), "b", tmp_path)
    assert a.read_bytes() == b.read_bytes()
    assert b"Software" not in a.read_bytes() and b"matplotlib" not in a.read_bytes()


def test_results_round_trip_with_stable_rounding(tmp_path):
    files.save_results(
        "r", {"mse": np.float64(1 / 3), "freqs": np.array([1.0, 2.5]), "n": 3, "x": np.inf}, tmp_path
    )
    assert files.load_results("r", tmp_path) == {"mse": 0.333333, "freqs": [1.0, 2.5], "n": 3, "x": "inf"}


def test_output_folder_follows_the_runner_and_refuses_a_vanished_stage(tmp_path, monkeypatch):
    monkeypatch.delenv(files.OUTPUT_ENV, raising=False)
    assert files.output_folder("fig04_input_torque") == paths.FIGURES  # no runner, no IPython kernel
    monkeypatch.setenv(files.OUTPUT_ENV, str(tmp_path))
    assert files.output_folder("anything") == tmp_path
    assert files.save_results("r", {"a": 1}) == tmp_path / "r.json"
    monkeypatch.setenv(files.OUTPUT_ENV, str(tmp_path / "gone"))
    with pytest.raises(FileNotFoundError, match="the staging folder of this run is gone"):
        files.save_results("r", {"a": 1})
    with pytest.raises(FileNotFoundError, match="the staging folder of this run is gone"):
        plotting.savefig(plt.figure(), "f")
    assert not (tmp_path / "gone").exists()  # not recreated under a killed run's kernel


def test_under_the_runner_the_savers_return_where_the_file_is_swapped_in(tmp_path, monkeypatch):
    staged, target = tmp_path / "stage", tmp_path / "figures"
    staged.mkdir()
    monkeypatch.setenv(files.OUTPUT_ENV, str(staged))
    monkeypatch.setenv(files.TARGET_ENV, str(target))
    assert files.save_results("r", {"a": 1}) == target / "r.json"  # stable from run to run
    assert plotting.savefig(plt.figure(), "f") == target / "f.png"
    assert sorted(p.name for p in staged.iterdir()) == ["f.png", "r.json"] and not target.exists()
    assert files.save_results("r", {"a": 1}, tmp_path) == tmp_path / "r.json"  # an explicit folder
