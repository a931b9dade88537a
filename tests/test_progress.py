"""The package's progress bars (flexarm._progress) as a notebook shows them: text that the runner
strips from the committed notebook, so that a run's timings never reach a committed file."""

import importlib
import inspect
import pkgutil
import re

import nbformat
import pytest
from nbformat.v4 import new_code_cell, new_notebook

import flexarm as fa
from flexarm import workbook

#: The public computations that show a bar, and the default of their ``progress`` flag: on for
#: one long computation, off for a training, which is often one of many.
BARS = {
    "flexarm.narx.grid_search": True,
    "flexarm.narx.train_lm": False,
    "flexarm.narx.trained_model": True,
    "flexarm.studies.bla.arm_bla": True,
    "flexarm.studies.error_bars.coverage": True,
    "flexarm.studies.identification.payload_study": True,
    "flexarm.vibration.evaluate": True,
    "flexarm.vibration.scheduled_family": True,
}


def test_every_computation_with_a_bar_is_listed_with_its_default():
    modules = ["flexarm"] + [m.name for m in pkgutil.walk_packages(fa.__path__, "flexarm.")
                             if not any(part.startswith("_") for part in m.name.split("."))]
    found = {}
    for module_name in modules:
        mod = importlib.import_module(module_name)
        for name in mod.__all__:
            obj = getattr(mod, name)
            if inspect.isfunction(obj) and "progress" in inspect.signature(obj).parameters:
                found[f"{module_name}.{name}"] = inspect.signature(obj).parameters["progress"].default
    assert found == BARS
    from test_notebooks import _BARS  # the names the notebooks' check looks for

    assert sorted(_BARS) == sorted(name.rpartition(".")[2] for name in BARS)


#: A cell per bar: its name, its total, and the source (which prints the steps it made).
_CELLS = [
    ("LM training", 60,
     "import numpy as np\nimport flexarm as fa\n"
     "u = np.sin(np.linspace(0.0, 20.0, 400))\ny = np.r_[0.0, 0.5 * u[:-1]]\n"
     "h = fa.narx.train_lm(fa.narx.NARXModel(2, 1, seed=0), u, y, epochs=60, min_grad=0.0,\n"
     "                     val_fraction=0.0, progress=True)\n"
     "print(h.epochs)"),
    ("LM training (parallel)", 3,
     "h = fa.narx.train_lm(fa.narx.NARXModel(2, 1, seed=0), u, y, epochs=3, mode='parallel', progress=True)\n"
     "print(h.epochs)"),
    ("NARX grid", 2,
     "g = fa.narx.grid_search(u, y, neurons=(1,), delays=(1, 2), restarts=1, epochs=3, n_jobs=1)\n"
     "print(len(g.runs))"),
]


def test_a_bar_in_a_kernel_is_stripped_from_the_committed_notebook(tmp_path):
    """The bars' own text, as a kernel's stderr carries it (papermill, as the runner runs it):
    every stderr output of the cell is bar lines only, and the runner's strip removes them all
    and keeps what the cell printed."""
    import papermill as pm

    nb = new_notebook(cells=[new_code_cell(src) for _, _, src in _CELLS])
    nb.metadata = {"kernelspec": {"name": "python3", "display_name": "Python 3", "language": "python"}}
    nbformat.write(nb, tmp_path / "in.ipynb")
    out = pm.execute_notebook(str(tmp_path / "in.ipynb"), str(tmp_path / "out.ipynb"), kernel_name="python3",
                              cwd=str(tmp_path), progress_bar=False, log_output=False)
    printed = []
    for (desc, total, _), cell in zip(_CELLS, out["cells"], strict=True):
        stdout = "".join("".join(o["text"]) for o in cell["outputs"] if o.get("name") == "stdout")
        done = int(stdout)
        bars = "".join("".join(o["text"]) for o in cell["outputs"] if o.get("name") == "stderr")
        lines = [ln for ln in re.split(r"[\r\n]+", bars) if ln.strip()]
        assert lines and all(ln.startswith(f"{desc}: ") for ln in lines), lines
        assert f"| {done}/{total} [" in lines[-1], lines[-1]
        printed.append([stdout])
    assert [int(p[0]) for p in printed] == [60, 3, 2]  # each ran to its total
    stripped = workbook.strip_volatile(nbformat.from_dict(out))
    for cell, text in zip(stripped["cells"], printed, strict=True):
        assert ["".join(o["text"]) for o in cell["outputs"]] == text  # the bars gone, the prints kept


@pytest.mark.parametrize("progress", [True, False])
def test_the_bar_is_tqdms_text_bar_and_shows_nothing_when_off(progress, capsys, progress_bar):
    from flexarm import _progress

    with _progress.bar(progress, 3, "steps") as bar:
        assert type(bar).__module__ == "tqdm.std"  # not tqdm.auto's widget, in a notebook too
        for _ in range(3):
            bar.update()
    err = capsys.readouterr().err
    if progress:
        progress_bar(err, "steps", 3, 3)
    else:
        assert err == ""
