"""House rules for every committed notebook, checked without running them.

The rules (the project's notebook conventions, kept outside this repository, stated here):
the series is numbered 01, 02, ... without gaps; each notebook uses the ``python3`` kernel,
opens with a markdown title, has one cell tagged ``parameters`` holding literals only, one
cell starting ``# NBVAL_CHECK_OUTPUT`` and a "Paper vs this workbook" table; it is committed
as run top to bottom in a fresh kernel (execution counts 1, 2, ..., no empty code cell, no
error output); it never installs packages, sets the matplotlib backend, changes directory or
spells out the repository's absolute path (paths come from ``flexarm.paths``); and it is valid
nbformat.

nbval (``make test-notebooks``) re-runs them and compares the ``# NBVAL_CHECK_OUTPUT`` cells.
"""

import ast
import json
import re

import pytest

from flexarm import paths, workbook

NOTEBOOKS = workbook.discover()


def _code(nb):
    return [c for c in nb["cells"] if c["cell_type"] == "code"]


def _src(cell):
    return "".join(cell["source"])


def test_the_series_exists_and_is_numbered_without_gaps():
    numbers = [int(nb.number) for nb in NOTEBOOKS]
    assert numbers and numbers == list(range(1, len(numbers) + 1))


@pytest.fixture(params=NOTEBOOKS, ids=[nb.path.name for nb in NOTEBOOKS])
def nb(request):
    return json.loads(request.param.path.read_text())


def test_kernel_and_title(nb):
    assert nb["metadata"]["kernelspec"]["name"] == "python3"
    first = nb["cells"][0]
    assert first["cell_type"] == "markdown" and _src(first).startswith("# ")


def test_one_parameters_cell_of_literals_only(nb):
    cells = [c for c in _code(nb) if "parameters" in c["metadata"].get("tags", [])]
    assert len(cells) == 1
    for stmt in ast.parse(_src(cells[0])).body:
        assert isinstance(stmt, ast.Assign) and all(isinstance(t, ast.Name) for t in stmt.targets)
        ast.literal_eval(stmt.value)  # raises unless a literal


def test_prose_numbers_are_said_to_be_the_default_runs(nb):
    """The markdown quotes numbers of the committed run: the first cell says so, since a run
    with other parameters (written to runs/) does not rewrite the prose."""
    assert "default run" in _src(nb["cells"][0])


def test_every_styled_table_has_a_fixed_id(nb):
    """pandas gives a Styler a random id on every run unless set_uuid fixes it: without one a
    re-run changes the committed notebook (git diff not quiet after make figures)."""
    for c in _code(nb):
        s = _src(c)
        assert s.count(".style.") <= s.count(".set_uuid("), f"a Styler without set_uuid in: {s[:80]!r}"


def test_checked_output_and_paper_comparison(nb):
    assert any(_src(c).lstrip().startswith("# NBVAL_CHECK_OUTPUT") for c in _code(nb))
    assert any("Paper vs this workbook" in _src(c) for c in nb["cells"] if c["cell_type"] == "markdown")


def test_committed_as_run_top_to_bottom_without_errors(nb):
    code = _code(nb)
    assert all(_src(c).strip() for c in code), "empty code cell"
    assert [c["execution_count"] for c in code] == list(range(1, len(code) + 1))
    for c in code:
        assert not [o for o in c["outputs"] if o["output_type"] == "error"]


#: The package's computations that show a progress bar (tests/test_progress.py lists them).
_BARS = ("grid_search", "train_lm", "trained_model", "arm_bla", "coverage", "payload_study", "evaluate",
         "scheduled_family")


def test_no_progress_bar_is_committed_or_compared(nb):
    """A bar's timings differ every run: the runner strips it (a stderr stream of bar lines
    only), and no ``# NBVAL_CHECK_OUTPUT`` cell runs a computation that shows one, so that nbval,
    which compares every output of those cells, never sees a bar."""
    for i, c in enumerate(_code(nb)):
        assert not [o for o in c["outputs"] if o.get("name") == "stderr"], f"code cell {i} keeps stderr"
        if _src(c).lstrip().startswith("# NBVAL_CHECK_OUTPUT"):
            called = {name for name in _BARS if re.search(rf"\b{name}\(", _src(c))}
            assert not called, f"code cell {i}, checked by nbval, runs {sorted(called)}"


def test_no_installs_backends_or_working_directory_paths(nb):
    for c in _code(nb):
        s = _src(c)
        assert "!pip" not in s and "%pip" not in s
        assert "MPLBACKEND" not in s and "matplotlib.use(" not in s
        assert "os.chdir" not in s and str(paths.ROOT) not in s


def test_committed_notebooks_are_valid_nbformat(nb):
    import nbformat

    nbformat.validate(nbformat.from_dict(nb))


# an absolute path of a checkout, a home folder or a temporary folder, as a notebook might print it
_ABSOLUTE_PATH = re.compile(r"/(work|home|root|tmp|Users)/")
_BINARY_MIME = ("image/png", "image/jpeg", "image/gif")  # base64, not text a path could hide in


def _output_texts(out):
    """Every text a cell output holds: its stream text, traceback, and each text mime bundle."""
    if "text" in out:
        yield "stream", "".join(out["text"])
    if "traceback" in out:
        yield "traceback", "\n".join(out["traceback"])
    for mime, value in out.get("data", {}).items():
        if mime in _BINARY_MIME:
            continue
        if isinstance(value, list):
            value = "".join(value)
        yield mime, value if isinstance(value, str) else json.dumps(value)


def test_no_absolute_path_in_any_output(nb):
    root = str(paths.ROOT)
    leaks = []
    for i, cell in enumerate(nb["cells"]):
        for out in cell.get("outputs", []):
            for kind, text in _output_texts(out):
                m = _ABSOLUTE_PATH.search(text)
                if root in text or m:
                    at = text.find(root) if root in text else m.start()
                    leaks.append(f"cell {i} ({kind}): ...{text[max(0, at - 20) : at + 60]!r}")
    assert not leaks, "absolute paths in committed outputs:\n" + "\n".join(leaks)
