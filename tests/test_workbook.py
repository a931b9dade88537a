"""The notebook runner: in place, atomic, failing loudly, stripping volatile metadata."""

import json

import nbformat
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
