"""Result files and figures: atomic and reproducible."""

import matplotlib.pyplot as plt
import numpy as np

from flexarm import files, plotting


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
