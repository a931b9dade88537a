"""The notebook runner: in place, atomic, failing loudly, stripping volatile metadata."""

import contextlib
import json
import os
import re
import subprocess
import sys
from pathlib import Path

import nbformat
import numpy as np
import pytest
from nbformat.v4 import new_code_cell, new_markdown_cell, new_notebook

from flexarm import workbook
from flexarm.files import atomic_path


def _leftovers(root):
    """Hidden files or folders a run left in ``root`` (the state folder's lock file aside)."""
    found = [p for p in root.rglob(".*") if p.name != ".workbook" and p.parent.name != ".workbook"]
    found += list((root / ".workbook").glob("run-*"))
    return sorted(p.relative_to(root).as_posix() for p in found)


def _write(folder, name, sources, params=None):
    nb = new_notebook()
    nb.metadata = {"kernelspec": {"name": "python3", "display_name": "Python 3", "language": "python"}}
    cells = [new_markdown_cell("# title")]
    if params is not None:
        cell = new_code_cell(params)
        cell.metadata["tags"] = ["parameters"]
        cells.append(cell)
    cells += [new_code_cell(s) for s in sources]
    nb.cells = cells
    path = folder / name
    nbformat.write(nb, path)
    return workbook.Notebook(name[:2], path)


def test_runs_in_place_with_parameters_and_strips_timings(tmp_path):
    nb = _write(tmp_path, "01_ok.ipynb", ["print(2 * x)"], params="x = 1")
    run = workbook.run_notebook(nb, {"x": 1, "unused": 3}, root=tmp_path)  # x = 1: the default
    assert run.seconds > 0 and run.notebook == nb.path and run.outputs == tmp_path / "figures"
    out = json.loads(nb.path.read_text())
    assert "papermill" not in out["metadata"]
    nbformat.validate(nbformat.reads(json.dumps(out), as_version=4))  # still a valid notebook
    assert "outputs" not in out["cells"][0]  # the markdown title
    assert all("execution" not in c["metadata"] and "papermill" not in c["metadata"] for c in out["cells"])
    printed = [
        "".join(o["text"]) for c in out["cells"] for o in c.get("outputs", []) if o.get("name") == "stdout"
    ]
    assert printed == ["2\n"]
    assert _leftovers(tmp_path) == []


def test_a_failing_cell_is_named_and_the_notebook_is_left_untouched(tmp_path):
    nb = _write(tmp_path, "02_bad.ipynb", ["a = 1", "1 / 0"])
    before = nb.path.read_bytes()
    with pytest.raises(
        workbook.NotebookFailed, match=r"02_bad.ipynb: cell 2, line 1 \('1 / 0'\) raised ZeroDivisionError"
    ):
        workbook.run_notebook(nb, root=tmp_path)
    assert nb.path.read_bytes() == before
    assert _leftovers(tmp_path) == []


def test_a_warning_fails_the_run(tmp_path):
    nb = _write(tmp_path, "03_warn.ipynb", ["import warnings\nwarnings.warn('careful', RuntimeWarning)"])
    with pytest.raises(workbook.NotebookFailed, match=r"cell 1 .* warned: RuntimeWarning: careful"):
        workbook.run_notebook(nb, root=tmp_path)


def test_discover_and_figures_written(tmp_path):
    src = 'fa.plotting.savefig(fig, \'fig07_x\')\nfa.files.save_table(df.set_index(["a (g)"]), "tab01_y")'
    _write(tmp_path, "02_b.ipynb", [src])
    _write(tmp_path, "01_a.ipynb", ["pass"])
    (tmp_path / "notes.ipynb").write_text("{}")
    found = workbook.discover(tmp_path)
    assert [nb.number for nb in found] == ["01", "02"]
    assert workbook.figures_written(found[1].path) == ["fig07_x", "tab01_y"]


def test_atomic_path_keeps_the_old_file_when_writing_fails(tmp_path):
    target = tmp_path / "fig.png"
    target.write_bytes(b"old")
    with pytest.raises(RuntimeError), atomic_path(target) as tmp:
        tmp.write_bytes(b"half")
        raise RuntimeError("interrupted")
    assert target.read_bytes() == b"old"
    assert list(tmp_path.iterdir()) == [target]


def test_cli_refuses_unknown_numbers_and_parameters(capsys):
    with pytest.raises(SystemExit):
        workbook.main(["99"])
    assert "no notebook numbered 99" in capsys.readouterr().err
    with pytest.raises(SystemExit):
        workbook.main(["01", "-p", "no_such_parameter", "1"])
    assert (
        "parameter no_such_parameter is declared by none of the selected notebooks" in capsys.readouterr().err
    )


def test_cli_list(capsys):
    assert workbook.main(["--list", "01"]) == 0
    out = capsys.readouterr().out
    assert "01_flexible_manipulator.ipynb" in out and "fig04_input_torque" in out


def test_a_failed_run_leaves_the_figures_of_the_last_good_run(tmp_path):
    figures = tmp_path / "figures"
    figures.mkdir()
    (figures / "fig98_kept.png").write_bytes(b"last good run")
    src = [
        "import flexarm as fa\nfa.files.save_results('fig98_kept', {'new': 1})\n"
        "fa.files.save_results('fig99_new', {'new': 1})",
        "raise RuntimeError('boom')",
    ]
    nb = _write(tmp_path, "04_half.ipynb", src)
    with pytest.raises(workbook.NotebookFailed, match=r"cell 2, line 1 .*raised RuntimeError: boom"):
        workbook.run_notebook(nb, root=tmp_path)
    assert sorted(p.name for p in figures.iterdir()) == ["fig98_kept.png"]
    assert (figures / "fig98_kept.png").read_bytes() == b"last good run"
    assert _leftovers(tmp_path) == []


def test_address_reprs_beside_html_are_stripped_and_real_text_is_kept():
    nb = {
        "cells": [
            {
                "cell_type": "code",
                "metadata": {},
                "outputs": [
                    {
                        "data": {
                            "text/html": "<table/>",
                            "text/plain": "<pandas.io.formats.style.Styler at 0x7f4fc9ac0610>",
                        }
                    },
                    {"data": {"text/html": "<table/>", "text/plain": "   a\n0  1"}},
                    {"data": {"text/plain": "<object at 0x1234>"}},
                    {
                        "data": {
                            "text/plain": "VBox()",
                            "application/vnd.jupyter.widget-view+json": {"model_id": "ab"},
                        }
                    },
                ],
            }
        ]
    }
    outs = workbook.strip_volatile(nb)["cells"][0]["outputs"]
    assert [sorted(o["data"]) for o in outs] == [
        ["text/html"],
        ["text/html", "text/plain"],
        ["text/plain"],
        ["text/plain"],
    ]


def test_progress_bars_are_stripped_but_other_stderr_is_kept():
    bar = (
        "NARX grid:   4%|▍         | 2/50 [00:07<02:47,  3.49s/it]\r"
        "NARX grid: 100%|██| 50/50 [01:10<00:00,  1.4s/it]\n"
    )
    nb = {
        "cells": [
            {
                "cell_type": "code",
                "metadata": {},
                "outputs": [
                    {"output_type": "stream", "name": "stderr", "text": bar},
                    {"output_type": "stream", "name": "stdout", "text": "1/2 done\n"},
                    {"output_type": "stream", "name": "stderr", "text": "\n"},  # a bar's last line end
                    {"output_type": "stream", "name": "stderr", "text": "RuntimeWarning: careful\n"},
                    {"output_type": "stream", "name": "stdout", "text": "\n"},
                ],
            }
        ]
    }
    outs = workbook.strip_volatile(nb)["cells"][0]["outputs"]
    assert [o["text"] for o in outs] == ["1/2 done\n", "RuntimeWarning: careful\n", "\n"]


# --- parameter runs, the reported cell, and runs killed at any point -----------------------


def _params_notebook(root, sources, params="x = 1"):
    (root / "notebooks").mkdir(exist_ok=True)
    return _write(root / "notebooks", "01_p.ipynb", sources, params=params)


def test_a_run_with_other_parameters_goes_to_runs_and_leaves_figures_alone(tmp_path):
    nb = _params_notebook(tmp_path, ["import flexarm as fa\n_ = fa.files.save_results('nb01_p', {'x': x})"])
    before = nb.path.read_bytes()
    run = workbook.run_notebook(nb, {"x": 3}, root=tmp_path)
    folder = tmp_path / "runs" / workbook.run_name("01", {"x": 3})
    assert folder.name.startswith("01_x-3_")
    assert run.outputs == folder and run.notebook == folder / "01_p.ipynb"
    assert sorted(p.name for p in folder.iterdir()) == ["01_p.ipynb", "nb01_p.json"]
    assert json.loads((folder / "nb01_p.json").read_text()) == {"x": 3}
    assert nb.path.read_bytes() == before and not (tmp_path / "figures").exists()
    run = workbook.run_notebook(nb, {"x": 3}, root=tmp_path, in_place=True)
    assert run.outputs == tmp_path / "figures" and run.notebook == nb.path
    assert json.loads((tmp_path / "figures" / "nb01_p.json").read_text()) == {"x": 3}
    assert nb.path.read_bytes() != before  # executed, with x = 3 injected
    assert _leftovers(tmp_path) == []
    # the next default run is the default again, although the notebook holds the injected cell
    run = workbook.run_notebook(nb, root=tmp_path)
    assert run.outputs == tmp_path / "figures"
    assert json.loads((tmp_path / "figures" / "nb01_p.json").read_text()) == {"x": 1}
    tags = [c["metadata"].get("tags", []) for c in json.loads(nb.path.read_text())["cells"]]
    assert not any("injected-parameters" in t for t in tags)
    assert _leftovers(tmp_path) == []


def test_a_relative_root_runs(tmp_path, monkeypatch):
    nb = _params_notebook(tmp_path, ["import flexarm as fa\n_ = fa.files.save_results('nb01_p', {'x': x})"])
    monkeypatch.chdir(tmp_path.parent)
    run = workbook.run_notebook(nb, root=tmp_path.name)
    assert json.loads((tmp_path / "figures" / "nb01_p.json").read_text()) == {"x": 1}
    assert run.outputs == (tmp_path / "figures").resolve()


def test_run_names_are_readable_bounded_and_tell_every_value_apart():
    name = workbook.run_name("05", {"phase_margin": 45})
    assert re.fullmatch(r"05_phase_margin-45_[0-9a-f]{10}", name)
    assert workbook.run_name("05", {"form": "P I/", "b": [1, 2]}).startswith("05_b-1-2_form-P-I_")
    long = workbook.run_name("03", {"neurons_grid": list(range(100))})
    assert len(long) <= 71 and long.startswith("03_neurons_grid-0-1-2") and "/" not in long
    # values that read alike once cleaned: each pair was one folder, so one run replaced the other's
    for a, b in [(-0.3, 0.3), ([-1], [1]), ("P/I", "P-I"), (45, "45"), ("..", "/"), (1, 1.0), (1, True)]:
        assert workbook.run_name("05", {"p": a}) != workbook.run_name("05", {"p": b}), (a, b)
    # the same values, the same folder, whatever the order of the names or of a set's items
    one, two = {"a": 1, "b": {"x", "y"}}, {"b": {"y", "x"}, "a": 1}
    assert workbook.run_name("05", one) == workbook.run_name("05", two)
    # ... and in every process: string hashing, which orders a set's items, is seeded per process
    code = "from flexarm import runs; print(runs.run_name('05', {'b': [{'x', 'y', 'z', 'w'}], 'c': {'u'}}))"
    names = {
        subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True,
                       env={**os.environ, "PYTHONHASHSEED": str(seed)}).stdout  # fmt: skip
        for seed in range(6)
    }
    assert len(names) == 1, names
    defaults = {"q": False, "n": 1, "a": [1]}
    changed = workbook.changed_parameters(defaults, {"q": 0, "n": 1.0, "a": [1], "z": 0})
    assert changed == {"q": 0, "z": 0}


def test_a_thousand_random_parameter_sets_give_a_thousand_folders(tmp_path):
    rng = np.random.default_rng(20)
    pieces = ["", "-", "/", "..", ".", " ", "P", "I", "P/I", "P-I", "0", "45", "a b", "_", "é"]

    def value():
        kind = rng.integers(6)
        if kind == 0:
            return float(rng.choice([-1, 1]) * rng.choice([0.3, 0.1, 1.0, 45.0, 1e-6, 0.30000000000000004]))
        if kind == 1:
            return int(rng.integers(-50, 50))
        if kind == 2:
            return "".join(rng.choice(pieces, size=rng.integers(1, 4)))
        if kind == 3:
            return bool(rng.integers(2))
        if kind == 4:
            return [int(v) for v in rng.integers(-2, 3, size=rng.integers(0, 3))]
        return None

    sets = {}
    while len(sets) < 1000:
        changed = {str(rng.choice(["x", "form", "phase_margin"])): value() for _ in range(rng.integers(1, 3))}
        sets.setdefault(repr(sorted(changed.items())), changed)
    names = [workbook.run_name("05", changed) for changed in sets.values()]
    for name in names:
        (tmp_path / name).mkdir()  # a valid folder name on this filesystem, and a new one
        assert re.fullmatch(r"[A-Za-z0-9.+_-]+", name) and len(name) <= 71
    assert len(list(tmp_path.iterdir())) == 1000


def test_with_parameters_the_failing_cell_is_the_one_of_the_notebook_as_stored(tmp_path, capsys):
    # cells: 0 title, 1 parameters, 2 "a = x", 3 the failing one; papermill injects a cell after 1
    _params_notebook(tmp_path, ["a = x", "b = 2\n1 / (a - a)\nc = 3"])
    assert workbook.main(["--root", str(tmp_path), "01", "-p", "x", "2"]) == 1
    err = capsys.readouterr().err
    assert "01_p.ipynb: cell 3, line 2 ('1 / (a - a)') raised ZeroDivisionError" in err
    assert _leftovers(tmp_path) == [] and not (tmp_path / "runs").exists()


def test_in_a_live_kernel_changed_parameters_send_the_outputs_to_runs(tmp_path, monkeypatch):
    """What Jupyter does: no runner; the kernel's variables against the committed defaults."""
    from nbclient import NotebookClient

    from flexarm import files, paths

    monkeypatch.delenv(files.OUTPUT_ENV, raising=False)
    committed = (paths.NOTEBOOKS / "01_flexible_manipulator.ipynb").read_text()
    n = workbook.notebook_defaults(committed)["n_segments"]
    src = (
        "import flexarm as fa\n"
        f"n_segments = {n}  # notebook 01's default\n"
        "a = fa.files.output_folder('fig04_input_torque')\n"
        f"n_segments = {n + 1}\n"
        "b = fa.files.output_folder('fig04_input_torque')\n"
        "c = fa.files.output_folder('not_a_notebook_output')\n"
        "print(repr(str(a)), repr(str(b)), repr(str(c)))"
    )
    nb = nbformat.read(_write(tmp_path, "01_live.ipynb", [src]).path, as_version=4)
    NotebookClient(nb, kernel_name="python3", resources={"metadata": {"path": str(tmp_path)}}).execute()
    text = "".join(o.get("text", "") for o in nb.cells[1].outputs)
    name = workbook.run_name("01", {"n_segments": n + 1})
    assert f"parameters differ from the defaults (n_segments={n + 1}): outputs go to runs/{name}/" in text
    figures, run = str(paths.FIGURES), str(paths.ROOT / "runs" / name)
    assert text.strip().splitlines()[-1] == f"{figures!r} {run!r} {figures!r}"


KILL_NOTEBOOK = [
    "import time\nimport matplotlib.pyplot as plt\nimport flexarm as fa",
    "for i in range(4):\n    fa.files.save_results(f'nb01_r{i}', {'set': 'new'})\n    time.sleep(0.3)",
    "fig, ax = plt.subplots()\nax.plot([0, 1])\n_ = fa.plotting.savefig(fig, 'fig01_k')",
]
OUTPUTS = [f"figures/nb01_r{i}.json" for i in range(4)] + ["figures/fig01_k.png", "notebooks/01_k.ipynb"]


def _kill_workbook(root):
    """A workbook whose notebook 01 writes six outputs, with the old set of all six in place."""
    (root / "notebooks").mkdir()
    (root / "figures").mkdir()
    nb = _write(root / "notebooks", "01_k.ipynb", KILL_NOTEBOOK)
    for i in range(4):
        (root / f"figures/nb01_r{i}.json").write_text('{"set": "old"}')
    (root / "figures/fig01_k.png").write_bytes(b"old")
    return nb


def _which_set(root):
    """'old' or 'new' for each of the six outputs."""
    out = [json.loads((root / p).read_text())["set"] for p in OUTPUTS[:4]]
    out.append("new" if (root / OUTPUTS[4]).read_bytes().startswith(b"\x89PNG") else "old")
    executed = any(c.get("execution_count") for c in json.loads((root / OUTPUTS[5]).read_text())["cells"])
    out.append("new" if executed else "old")
    return out


def _spawn(root, pause=0.0):
    import os
    import subprocess
    import sys

    from flexarm import paths

    env = dict(os.environ, PYTHONPATH=str(paths.ROOT), **{workbook.SWAP_PAUSE_ENV: str(pause)})
    env.pop("FLEXARM_OUTPUT_DIR", None)
    cmd = [sys.executable, "-m", "flexarm.workbook", "--root", str(root), "01"]
    return subprocess.Popen(cmd, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE)


def _wait_for(predicate, proc, timeout=60.0):
    import time

    end = time.monotonic() + timeout
    while not predicate():
        assert proc.poll() is None, "the run ended before the kill point"
        assert time.monotonic() < end, "kill point not reached"
        time.sleep(0.01)


# kill point -> (swap pause (s), what to wait for, then how long to wait)
KILL_POINTS = {
    "starting": (0.0, lambda root: True, 0.5),
    "staged": (0.0, lambda root: list(root.glob(".workbook/run-*/outputs")), 0.0),
    "half_staged": (0.0, lambda root: len(list(root.glob(".workbook/run-*/outputs/*.json"))) >= 2, 0.0),
    "all_staged": (0.0, lambda root: list(root.glob(".workbook/run-*/outputs/fig01_k.png")), 0.0),
    "swap_begun": (0.25, lambda root: list(root.glob(".workbook/run-*/journal.json")), 0.0),
    "mid_swap": (0.25, lambda root: list(root.glob(".workbook/run-*/journal.json")), 0.6),
}


@pytest.mark.parametrize("sig", ["SIGTERM", "SIGKILL"])
@pytest.mark.parametrize("point", list(KILL_POINTS))
def test_a_real_run_killed_at_any_point_leaves_the_old_set_or_the_new(tmp_path, point, sig):
    import signal
    import time

    import psutil

    _kill_workbook(tmp_path)
    pause, ready, delay = KILL_POINTS[point]
    proc = _spawn(tmp_path, pause)
    try:
        _wait_for(lambda: ready(tmp_path), proc)
        time.sleep(delay)
        kernels = []
        with contextlib.suppress(psutil.NoSuchProcess):  # the runner may be done already
            kernels = psutil.Process(proc.pid).children(recursive=True)
        proc.send_signal(getattr(signal, sig))
        _, err = proc.communicate(timeout=60)
    finally:
        proc.kill()
    psutil.wait_procs(kernels, timeout=30)  # a kernel outliving its runner stops within ~1 s
    if sig == "SIGTERM" and proc.returncode == -signal.SIGTERM:  # before main() set its handler
        assert point == "starting" and not (tmp_path / ".workbook").exists()
    elif sig == "SIGTERM":  # handled like SIGINT: the runner cleans up after itself
        assert proc.returncode == 143, err.decode()
        assert b"terminated: every notebook keeps its last complete set of outputs" in err
        assert _leftovers(tmp_path) == []
    else:
        assert proc.returncode == -signal.SIGKILL
    done = workbook.recover(tmp_path)  # what the next start does first
    sets = _which_set(tmp_path)
    assert sets in (["old"] * 6, ["new"] * 6), sets
    if point in ("swap_begun", "mid_swap"):  # past the journal, the new set wins
        assert sets == ["new"] * 6
        if sig == "SIGKILL":
            assert any("completed the interrupted swap" in d for d in done)
    elif point != "starting" and point != "all_staged":  # at all_staged the journal may be written
        assert sets == ["old"] * 6
    assert _leftovers(tmp_path) == []
    assert workbook.recover(tmp_path) == []  # nothing left to do


def test_the_next_start_cleans_up_what_a_killed_run_left(tmp_path):
    nb = _kill_workbook(tmp_path)
    stage = tmp_path / ".workbook" / "run-01-dead"
    (stage / "outputs").mkdir(parents=True)
    (stage / "outputs" / "nb01_r0.json").write_text('{"set": "half"}')
    (tmp_path / ".figures-backup-x").mkdir()
    (tmp_path / "notebooks" / ".01_k.abc.tmp.ipynb").write_text("{")
    (tmp_path / "figures" / ".fig01_k.abc.tmp.png").write_bytes(b"")
    run = workbook.run_notebook(nb, root=tmp_path)
    assert run.outputs == tmp_path / "figures"
    assert _which_set(tmp_path) == ["new"] * 6
    assert _leftovers(tmp_path) == []


def test_a_second_runner_on_the_same_workbook_is_refused(tmp_path):
    import fcntl

    nb = _kill_workbook(tmp_path)
    (tmp_path / ".workbook").mkdir()
    with open(tmp_path / ".workbook" / "lock", "a") as f:
        fcntl.flock(f, fcntl.LOCK_EX)
        with pytest.raises(workbook.RunLocked, match="another run of this workbook is in progress"):
            workbook.run_notebook(nb, root=tmp_path)
    assert _which_set(tmp_path) == ["old"] * 6


def test_a_swap_cut_short_is_completed_by_the_next_start(tmp_path):
    """Half the renames done, by the killed run or by a next start killed while replaying."""
    _kill_workbook(tmp_path)
    stage = tmp_path / ".workbook" / "run-01-cut"
    (stage / "outputs").mkdir(parents=True)
    moves = []
    for rel in OUTPUTS:
        src = stage / "outputs" / Path(rel).name
        if rel.endswith(".json"):
            src.write_text('{"set": "new"}')
        elif rel.endswith(".png"):
            src.write_bytes(b"\x89PNG new")
        else:
            src.write_text(json.dumps({"cells": [{"execution_count": 1}]}))
        moves.append([src.relative_to(tmp_path).as_posix(), rel])
    (stage / "journal.json").write_text(json.dumps({"moves": moves}))
    for src, dst in moves[:2]:  # the first run's swap got this far
        (tmp_path / src).replace(tmp_path / dst)
    assert _which_set(tmp_path) == ["new", "new", "old", "old", "old", "old"]  # mixed, until...
    assert workbook.recover(tmp_path) == ["completed the interrupted swap of run-01-cut"]
    assert _which_set(tmp_path) == ["new"] * 6
    assert _leftovers(tmp_path) == []


# --- parameters checked against the defaults; default runs; --root; --list; --help ------------


def test_a_parameter_takes_the_type_of_its_default():
    from flexarm import runs

    defaults = {"quick": False, "n": 2, "pm": 60.0, "form": "PID", "grid": [2, 4], "chunk": None}
    assert runs.check_parameters(defaults, {"pm": 45, "n": 3, "quick": True, "chunk": 200}) == {
        "pm": 45.0, "n": 3, "quick": True, "chunk": 200,
    }
    assert isinstance(runs.check_parameters(defaults, {"pm": 45})["pm"], float)
    BOOL = "parameter quick of nb must be a bool (true or false), as its default False is"  # noqa: N806
    cases = [
        ("quick", "no", f"{BOOL}; got 'no' (str)"),
        ("quick", 1, f"{BOOL}; got 1 (int)"),
        ("n", 2.5, "parameter n of nb must be an int, as its default 2 is; got 2.5 (float)"),
        ("n", True, "parameter n of nb must be an int, as its default 2 is; got True (bool)"),
        ("pm", "45", "parameter pm of nb must be a number, as its default 60.0 is; got '45' (str)"),
        ("form", 3, "parameter form of nb must be a str, as its default 'PID' is; got 3 (int)"),
        ("grid", [2, "4"], "parameter grid of nb must be a list of numbers, as its default [2, 4] is; got"),
        ("grid", 4, "parameter grid of nb must be a list, as its default [2, 4] is; got 4 (int)"),
    ]
    for name, value, message in cases:
        with pytest.raises(ValueError, match=re.escape(message)):
            runs.check_parameters(defaults, {name: value}, "nb")
    assert [runs.parse_value(t, False) for t in ("true", "False", "1", "0")] == [True, False, True, False]
    with pytest.raises(ValueError, match=re.escape("a bool parameter takes true or false, got 'no'")):
        runs.parse_value("no", False)
    assert runs.parse_value("[1, -2]") == [1, -2] and runs.parse_value("P/I") == "P/I"


def test_the_command_line_refuses_a_value_of_another_type(capsys):
    with pytest.raises(SystemExit):
        workbook.main(["03", "-p", "quick", "no"])
    assert "-p quick no: a bool parameter takes true or false, got 'no'" in capsys.readouterr().err
    with pytest.raises(SystemExit):
        workbook.main(["05", "-p", "form", "3"])
    err = capsys.readouterr().err
    assert "-p form 3: parameter form of 05_pid_linear.ipynb must be a str, as its default 'PID' is" in err
    assert err.rstrip().endswith("; got 3 (int)")


def test_a_run_with_the_default_values_is_a_default_run(tmp_path):
    src = ["import flexarm as fa\n_ = fa.files.save_results('nb01_p', {'c': cols})"]
    nb = _params_notebook(tmp_path, src, params='cols = ["item", "paper"]')
    run = workbook.run_notebook(nb, {"cols": ["item", "paper"]}, root=tmp_path)  # the defaults, given
    assert run.outputs == tmp_path / "figures" and run.notebook == nb.path
    assert not (tmp_path / "runs").exists()
    tags = [c["metadata"].get("tags", []) for c in json.loads(nb.path.read_text())["cells"]]
    assert not any("injected-parameters" in t for t in tags)  # nothing injected into the committed notebook
    assert json.loads((tmp_path / "figures" / "nb01_p.json").read_text()) == {"c": ["item", "paper"]}


def test_a_root_that_does_not_exist_is_refused(tmp_path, capsys):
    with pytest.raises(SystemExit) as exit_:
        workbook.main(["--root", str(tmp_path / "nonexistent"), "01"])
    assert exit_.value.code == 2
    assert f"--root {tmp_path / 'nonexistent'}: no such folder" in capsys.readouterr().err
    with pytest.raises(SystemExit):
        workbook.main(["--root", str(tmp_path), "--list"])
    assert f"--root {tmp_path}: not a workbook (it has no notebooks/ folder)" in capsys.readouterr().err
    nb = _params_notebook(tmp_path, ["pass"])
    message = f"root must be an existing workbook folder, got {str(tmp_path / 'gone')!r} (no such folder)"
    with pytest.raises(ValueError, match=re.escape(message)):
        workbook.run_notebook(nb, root=tmp_path / "gone")


def test_the_kernel_sees_the_workbook_of_the_root(tmp_path):
    from flexarm import paths

    src = [
        "import flexarm as fa\n"
        "_ = fa.files.save_results('nb01_p', {'root': str(fa.paths.ROOT), 'figures': str(fa.paths.FIGURES),"
        " 'cache': str(fa.paths.CACHE)})"
    ]
    nb = _params_notebook(tmp_path, src)
    workbook.run_notebook(nb, root=tmp_path)
    seen = json.loads((tmp_path / "figures" / "nb01_p.json").read_text())
    root = tmp_path.resolve()
    assert seen == {"root": str(root), "figures": str(root / "figures"), "cache": str(root / ".cache")}
    assert paths.ROOT != root  # the runner's own workbook is this checkout
    # a root with a flexarm package of its own: the kernel imports that one, not the runner's
    (tmp_path / "flexarm").mkdir()
    (tmp_path / "flexarm" / "__init__.py").write_text("")
    (tmp_path / "flexarm" / "files.py").write_text(
        "import json, os, pathlib\n"
        "def save_results(name, d):\n"
        "    p = pathlib.Path(os.environ['FLEXARM_OUTPUT_DIR']) / f'{name}.json'\n"
        "    p.write_text(json.dumps(d))\n"
    )
    nb = _params_notebook(tmp_path, ["import flexarm\nimport flexarm.files\n"
                                     "flexarm.files.save_results('nb01_p', {'package': flexarm.__file__})"])
    workbook.run_notebook(nb, root=tmp_path)
    seen = json.loads((tmp_path / "figures" / "nb01_p.json").read_text())
    assert seen == {"package": str(root / "flexarm" / "__init__.py")}


def test_list_shows_each_notebooks_parameters_with_defaults_and_types(capsys):
    assert workbook.main(["--list", "03", "05"]) == 0
    out = capsys.readouterr().out
    assert "03_narx_neural_network.ipynb\n  parameters:\n" in out
    assert re.search(r"\n    quick += False  \(bool\)\n", out)
    assert re.search(r"\n    neurons_grid += \[2, 4, 6, 8, 10\]  \(list\)\n", out)
    assert re.search(r"\n    phase_margin += 60.0  \(float\)\n", out)
    assert re.search(r"\n    form += 'PID'  \(str\)\n", out)
    assert "  writes:\n    fig09_narx_structure\n" in out


def test_help_says_where_runs_go(capsys):
    with pytest.raises(SystemExit):
        workbook.main(["--help"])
    out = " ".join(capsys.readouterr().out.split())
    assert "in place: make figures" not in out
    assert "A run with the default parameters writes notebooks/ and figures/;" in out
    assert "one with other parameters writes runs/<name>/ (the name is printed), unless --in-place" in out


def test_the_readme_names_every_option_of_the_runner(capsys):
    from flexarm import paths

    with pytest.raises(SystemExit):
        workbook.main(["--help"])
    usage = capsys.readouterr().out.split("\n\n")[0]  # each option once, as the usage line spells it
    options = set(re.findall(r"\[(-[a-z]|--[a-z][\w-]*)\b", usage)) - {"-h"}
    assert {"--recover", "--root", "--list", "--in-place", "-p"} <= options
    readme = (paths.ROOT / "README.md").read_text()
    assert not [o for o in sorted(options) if f"`{o}" not in readme]


def test_a_run_shows_progress_per_cell_prints_its_folder_and_no_tcp_warning(tmp_path, capfd):
    _params_notebook(tmp_path, ["y = 2 * x", "print(y)"])
    assert workbook.main(["--root", str(tmp_path), "01", "-p", "x", "3"]) == 0
    out, err = capfd.readouterr()
    name = workbook.run_name("01", {"x": 3})
    assert f"01_p.ipynb: parameters x=3  -> runs/{name}/\n" in out
    assert re.search(rf"01_p\.ipynb +\d+\.\d s  -> runs/{name}/\n", out)
    # papermill's bar, over the 5 cells (title, parameters, the injected ones, two of code)
    assert re.search(r"01_p cells: +\d+%\|.*\| [1-5]/5 \[", err), err
    assert "without encryption" not in err and "TCP" not in err  # the kernel talks over IPC sockets


# --- the journal: readers refuse a set mid-swap; a journal is checked, not trusted -----------


def _mid_swap(root, done=2):
    """The kill workbook with a swap of its six outputs cut short after ``done`` renames."""
    _kill_workbook(root)
    stage = root / ".workbook" / "run-01-cut"
    (stage / "outputs").mkdir(parents=True)
    moves = []
    for rel in OUTPUTS:
        src = stage / "outputs" / Path(rel).name
        src.write_text('{"set": "new"}' if rel.endswith(".json") else json.dumps({"cells": []}))
        moves.append([src.relative_to(root).as_posix(), rel])
    (stage / "journal.json").write_text(json.dumps({"moves": moves}))
    for src, dst in moves[:done]:
        (root / src).replace(root / dst)
    return stage / "journal.json"


def test_every_reader_refuses_a_set_mid_swap_naming_the_journal(tmp_path, capsys):
    from flexarm import files, plotting, report, runs

    journal = _mid_swap(tmp_path)
    figures = tmp_path / "figures"
    message = re.escape(f"{figures} is being swapped: the journal {journal} lists renames not done yet")
    with pytest.raises(runs.SwapInProgress, match=message):
        report.build_report(figures)
    with pytest.raises(runs.SwapInProgress, match=message):
        files.load_results("nb01_r0", figures)
    with pytest.raises(runs.SwapInProgress, match=message):
        files.save_results("nb01_r0", {"set": "other"}, figures)
    with pytest.raises(runs.SwapInProgress, match=message):
        plotting.savefig(plt_figure(), "fig01_k", figures)
    assert workbook.main(["--root", str(tmp_path), "--list"]) == 1  # the runner reads notebooks/ too
    err = capsys.readouterr().err
    assert f"error: {tmp_path / 'notebooks'} is being swapped: the journal {journal}" in err
    assert "run `python -m flexarm.workbook --recover` to complete them" in err
    # the way out named in the message
    assert workbook.main(["--root", str(tmp_path), "--recover"]) == 0
    assert capsys.readouterr().out == "completed the interrupted swap of run-01-cut\n"
    assert files.load_results("nb01_r3", figures) == {"set": "new"}
    assert workbook.main(["--root", str(tmp_path), "--recover"]) == 0
    assert capsys.readouterr().out == "nothing to recover\n"


def plt_figure():
    import matplotlib.pyplot as plt

    return plt.figure()


@pytest.mark.parametrize(
    ("entry", "message"),
    [
        (["outputs/nb01_r0.json", "../ESCAPED.txt"], "moves a file to '../ESCAPED.txt', outside the"),
        (["outputs/nb01_r0.json", "/flexarm-no-such-dir/E.txt"],
         "moves a file to '/flexarm-no-such-dir/E.txt', outside the"),
        (["outputs/nb01_r0.json", ".workbook/lock"], "moves a file to '.workbook/lock', outside the"),
        (["outputs/nb01_r0.json", "flexarm/cache.py"],
         "moves a file to 'flexarm/cache.py', which is no output"),
        (["outputs/nb01_r0.json", ".git/hooks/post-checkout"],
         "moves a file to '.git/hooks/post-checkout', which is no output"),
        (["outputs/nb01_r0.json", "flexarm/x.json"], "moves a file to 'flexarm/x.json', which is no output"),
        (["../../outside.txt", "figures/x.json"], "moves '../../outside.txt', which is not in its staging"),
    ],
)
def test_a_journal_entry_outside_the_workbook_is_refused_and_nothing_moves(tmp_path, entry, message):
    from flexarm import runs

    journal = _mid_swap(tmp_path, done=0)
    stage = journal.parent
    moves = json.loads(journal.read_text())["moves"]
    src, dst = entry
    if src.startswith("outputs/"):
        src = (stage / src).relative_to(tmp_path).as_posix()
    else:
        (tmp_path.parent / "outside.txt").write_text("not ours")
    moves.insert(3, [src, dst])  # after three good entries: none of them may be done either
    journal.write_text(json.dumps({"moves": moves}))
    before = _which_set(tmp_path)
    with pytest.raises(runs.JournalDamaged, match=re.escape(f"the journal {journal} {message}")) as err:
        workbook.recover(tmp_path)
    assert "refused, nothing moved" in str(err.value)
    assert f"remove the folder {stage} and run notebook 01 again (python -m flexarm.workbook 01)" in (
        str(err.value)
    )
    assert _which_set(tmp_path) == before == ["old"] * 6
    assert not (tmp_path.parent / "ESCAPED.txt").exists() and not Path("/flexarm-no-such-dir").exists()


def test_a_truncated_journal_gives_a_clear_error_and_the_way_out_works(tmp_path, capsys):
    from flexarm import runs

    journal = _mid_swap(tmp_path, done=2)
    text = journal.read_text()
    journal.write_text(text[: len(text) // 2])
    way_out = (f"its swap cannot be completed; to rebuild the set, remove the folder {journal.parent} "
               "and run notebook 01 again (python -m flexarm.workbook 01)")
    damaged = re.escape(f"the journal {journal} is damaged (not JSON: ")
    with pytest.raises(runs.JournalDamaged, match=damaged) as err:
        workbook.recover(tmp_path)
    assert str(err.value).endswith(way_out)
    assert workbook.main(["--root", str(tmp_path), "01"]) == 1  # every later start says the same
    assert capsys.readouterr().err.strip().endswith(way_out)
    journal.write_text('{"moves": [["a"]]}')
    not_renames = re.escape(f"the journal {journal} is not a list of renames")
    with pytest.raises(runs.JournalDamaged, match=not_renames):
        workbook.recover(tmp_path)
    import shutil

    shutil.rmtree(journal.parent)  # the way out
    assert workbook.main(["--root", str(tmp_path), "01"]) == 0
    assert _which_set(tmp_path) == ["new"] * 6 and _leftovers(tmp_path) == []


def test_the_lock_is_held_for_the_whole_run_not_per_notebook(tmp_path):
    """A second runner probing all through a two-notebook run never gets the lock between the
    two; once it has the lock (the run is over) the first runner has nothing left to do."""
    import fcntl
    import time

    (tmp_path / "notebooks").mkdir()
    for n in ("01", "02"):
        _write(tmp_path / "notebooks", f"{n}_s.ipynb", ["import time\ntime.sleep(0.5)"])
    proc = _spawn_cmd(tmp_path, ["01", "02"])
    # probe only once the runner holds the lock (it stages notebook 01 under it): a probe that
    # held the lock at the moment of the runner's one attempt would make it refuse to start
    _wait_for(lambda: list(tmp_path.glob(".workbook/run-01-*")), proc)
    taken = False
    with open(tmp_path / ".workbook" / "lock", "a") as f:
        while proc.poll() is None:
            try:
                fcntl.flock(f, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except BlockingIOError:
                taken = True
            else:
                if taken:  # the runner let it go: hold it, and see whether it wants it back
                    proc.wait(timeout=60)
                fcntl.flock(f, fcntl.LOCK_UN)
            time.sleep(0.005)
    out, err = proc.communicate()
    assert taken, "the runner never held the lock"
    assert proc.returncode == 0, err.decode()
    assert b"01_s.ipynb" in out and b"02_s.ipynb" in out and b"total" in out


def _spawn_cmd(root, numbers):
    import os
    import subprocess
    import sys

    from flexarm import paths

    env = dict(os.environ, PYTHONPATH=str(paths.ROOT))
    env.pop("FLEXARM_OUTPUT_DIR", None)
    cmd = [sys.executable, "-m", "flexarm.workbook", "--root", str(root), *numbers]
    return subprocess.Popen(cmd, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE)


# --- running the notebook check, or viewing the explorer, writes nothing in the repository ----


def _snapshot():
    """git's view of the checkout, and the size and time of every file under figures/ and
    notebooks/ (a rewrite with the same bytes shows in the time only)."""
    import subprocess

    from flexarm import paths

    status = subprocess.run(["git", "-C", str(paths.ROOT), "status", "--porcelain", "--", "."],
                            capture_output=True, text=True, check=True).stdout
    files = {p.relative_to(paths.ROOT).as_posix(): (p.stat().st_size, p.stat().st_mtime_ns)
             for d in (paths.FIGURES, paths.NOTEBOOKS) for p in d.rglob("*") if p.is_file()}
    return status, files


def test_make_test_notebooks_writes_nothing_under_figures_or_notebooks(tmp_path):
    """The Makefile's own target, on the fastest notebook that saves a file (08: its table)."""
    import os
    import shutil
    import subprocess
    import sys

    from flexarm import paths

    if shutil.which("make") is None or not (paths.ROOT / ".git").exists():
        pytest.skip("needs make and a git checkout")
    stamp = tmp_path / "stamp"  # the venv is this interpreter's: no bootstrap
    stamp.touch()
    before = _snapshot()
    env = dict(os.environ, PYTHONPATH=str(paths.ROOT))
    done = subprocess.run(
        ["make", "-s", "-C", str(paths.ROOT), "test-notebooks", f"BIN={Path(sys.executable).parent}",
         f"STAMP={stamp}", "NOTEBOOKS=notebooks/08_reproduction_report.ipynb", "OTHER_CPU_NOTEBOOKS=08"],
        capture_output=True, text=True, env=env, timeout=600,
    )
    assert done.returncode == 0, done.stdout[-3000:] + done.stderr[-3000:]
    assert re.search(r"\b\d+ passed\b", done.stdout), done.stdout[-2000:]
    assert _snapshot() == before


def _ci(tmp_path, effect, *args, dirty=False):
    """.ci/run in a fresh git repository (with a committed file edited first, if ``dirty``), with
    a ``make`` that logs its target and then runs ``effect`` (shell) in place of the real one:
    (exit code, stderr, the targets made)."""
    import shutil

    from flexarm import paths

    if shutil.which("git") is None or shutil.which("bash") is None:
        pytest.skip("needs git and bash")
    repo, bin_ = tmp_path / "repo", tmp_path / "bin"
    (repo / ".ci").mkdir(parents=True)
    bin_.mkdir()
    shutil.copy(paths.ROOT / ".ci" / "run", repo / ".ci" / "run")
    (repo / "kept.txt").write_text("committed\n")
    git = ["git", "-C", str(repo), "-c", "user.name=t", "-c", "user.email=t@t"]
    subprocess.run([*git, "init", "-q"], check=True)
    subprocess.run([*git, "add", "."], check=True)
    subprocess.run([*git, "commit", "-q", "-m", "c"], check=True)
    if dirty:
        (repo / "kept.txt").write_text("edited before the run\n")
    make = bin_ / "make"
    make.write_text(f'#!/bin/sh\necho "$1" >> {tmp_path / "made"}\n{effect}\n')
    make.chmod(0o755)
    env = dict(os.environ, PATH=f"{bin_}{os.pathsep}{os.environ['PATH']}")
    done = subprocess.run(["bash", str(repo / ".ci" / "run"), *args], cwd=tmp_path, env=env,
                          capture_output=True, text=True, timeout=60)
    made = (tmp_path / "made").read_text().split() if (tmp_path / "made").exists() else []
    return done.returncode, done.stderr, made


def test_ci_fails_when_make_test_changes_the_repository(tmp_path):
    assert _ci(tmp_path / "a", "true") == (0, "", ["test"])
    assert _ci(tmp_path / "b", "true", "--figures") == (0, "", ["figures", "test"])
    code, err, _ = _ci(tmp_path / "c", "echo rewritten > kept.txt")  # a committed file rewritten
    assert code == 1 and "make test changed the repository" in err and ">  M kept.txt" in err
    code, err, _ = _ci(tmp_path / "d", "touch new.png")  # a file left behind
    assert code == 1 and "> ?? new.png" in err
    assert _ci(tmp_path / "g", "true", dirty=True) == (0, "", ["test"])  # as before the run: passes
    code, err, _ = _ci(tmp_path / "h", "echo again > kept.txt", dirty=True)  # modified, then rewritten
    assert code == 1 and "rewrote files that were already modified or untracked" in err
    assert "M kept.txt" in err
    code, err, made = _ci(tmp_path / "e", "exit 3")  # make's own failure is the exit code
    assert (code, made) == (3, ["test"])
    code, err, made = _ci(tmp_path / "f", "true", "--all")
    assert (code, made) == (2, []) and "unknown argument '--all' (valid: --figures, or none)" in err
    code, err, made = _ci(tmp_path / "i", "true", "--figures", "junk")
    assert (code, made) == (2, []) and "at most one argument, got 2 (--figures junk)" in err


def test_viewing_the_explorer_as_voila_does_writes_nothing(tmp_path):
    """Notebook 07 executed top to bottom in a kernel whose environment is the one Voila gives
    its kernels (``VOILA_BASE_URL``), with no runner around it."""
    import os
    import subprocess
    import sys

    from flexarm import files, paths

    before = _snapshot()
    env = dict(os.environ, PYTHONPATH=str(paths.ROOT), VOILA_BASE_URL="/")
    env.pop(files.OUTPUT_ENV, None)
    cmd = [sys.executable, "-m", "pytest", "-p", "no:cacheprovider", "--nbval-lax", "--nbval-kernel-name",
           "python3", "--nbval-sanitize-with", "tests/nbval_sanitize.cfg", "notebooks/07_explorer.ipynb"]
    done = subprocess.run(cmd, cwd=paths.ROOT, capture_output=True, text=True, env=env, timeout=600)
    assert done.returncode == 0, done.stdout[-3000:]
    assert _snapshot() == before


def test_a_damaged_journal_blocks_the_sets_it_may_move_not_the_cache(tmp_path):
    from flexarm import files, runs

    journal = _mid_swap(tmp_path, done=0)
    journal.write_text('{"moves": [["outp')
    for folder in (tmp_path / "figures", tmp_path / "notebooks", tmp_path / "runs" / "05_x"):
        message = re.escape(f"{folder} is being swapped: the journal {journal}")
        with pytest.raises(runs.SwapInProgress, match=message):
            runs.refuse_mid_swap(folder)
    with files.atomic_path(tmp_path / ".cache" / "model.npz") as tmp:  # the cache is no set of outputs
        tmp.write_bytes(b"cached")
    assert (tmp_path / ".cache" / "model.npz").read_bytes() == b"cached"
