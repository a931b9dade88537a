"""Run the numbered notebooks headless with papermill, in order, in place: ``make figures``.

Usage::

    python -m flexarm.workbook                 # every notebooks/NN_*.ipynb, in order
    python -m flexarm.workbook 03 05           # a subset, by number
    python -m flexarm.workbook -p quick True   # papermill parameters (to the notebooks declaring them)
    python -m flexarm.workbook --list          # the notebooks and the figures each one writes
"""

from __future__ import annotations

import argparse
import ast
import contextlib
import json
import os
import re
import shutil
import sys
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

from . import paths
from .files import atomic_path

__all__ = ["NotebookFailed", "discover", "figures_written", "main", "run_notebook", "strip_volatile"]

# "file.py:2: RuntimeWarning: message", as the warnings module prints it
_WARNING = re.compile(r"\b(\w*Warning): (.*)$", re.MULTILINE)


_ADDRESS_REPR = re.compile(r"<[\w.]+ (object )?at 0x[0-9a-f]+>")
# a tqdm bar: "name:  4%|▍    | 2/50 [00:07<02:47,  3.49s/it]"
_PROGRESS = re.compile(r"\d+%\|.*\| *\d+/\d+ \[[\d:<?, .]+(it/s|s/it)?\]")


def _is_progress_bar(out: dict) -> bool:
    """A stderr stream holding only progress-bar lines (their timings differ every run), or
    only whitespace (the line ends a bar leaves behind, whose place among the outputs varies)."""
    if out.get("output_type") != "stream" or out.get("name") != "stderr":
        return False
    lines = [ln for ln in re.split(r"[\r\n]+", "".join(out.get("text", ""))) if ln.strip()]
    return all(_PROGRESS.search(ln) for ln in lines)


class NotebookFailed(RuntimeError):
    """A notebook raised, or printed a warning; names the notebook and the cell."""


@dataclass(frozen=True)
class Notebook:
    """A numbered notebook ``NN_topic.ipynb`` (what :func:`discover` lists).

    Attributes
    ----------
    number : str
        Its two-digit number, "01", "02", ...
    path : pathlib.Path
        Its file.
    """

    number: str
    path: Path


def discover(folder: Path | None = None) -> list[Notebook]:
    """The notebooks ``NN_*.ipynb`` in ``folder`` (default: the workbook's), by number."""
    folder = folder or paths.NOTEBOOKS
    found = []
    for p in sorted(folder.glob("[0-9][0-9]_*.ipynb")):
        found.append(Notebook(p.name[:2], p))
    return found


_SAVERS = {"savefig": 1, "save_table": 1, "save_results": 0}  # saver -> position of the name


def figures_written(path: Path) -> list[str]:
    """The figure, table and result names a notebook writes, read from its source (for
    ``--list`` and for restoring figures after a failed run)."""
    nb = json.loads(Path(path).read_text())
    names = []
    for cell in nb["cells"]:
        if cell["cell_type"] != "code":
            continue
        try:
            tree = ast.parse("".join(cell.get("source", "")))
        except SyntaxError:  # IPython magics: not Python, and they save nothing of ours
            continue
        for node in ast.walk(tree):
            if isinstance(node, ast.Call) and isinstance(node.func, ast.Attribute | ast.Name):
                fname = node.func.attr if isinstance(node.func, ast.Attribute) else node.func.id
                pos = _SAVERS.get(fname)
                if pos is not None and len(node.args) > pos and isinstance(node.args[pos], ast.Constant):
                    names.append(str(node.args[pos].value))
    return list(dict.fromkeys(names))


def strip_volatile(nb: dict) -> dict:
    """Drop what changes from run to run without meaning: papermill's timings and paths,
    execution timestamps, and ipywidgets' random model state."""
    nb.get("metadata", {}).pop("papermill", None)
    nb.get("metadata", {}).pop("widgets", None)
    for cell in nb.get("cells", []):
        md = cell.get("metadata", {})
        md.pop("papermill", None)
        md.pop("execution", None)
        if cell.get("cell_type") != "code":  # markdown and raw cells have no outputs
            cell.pop("outputs", None)
            continue
        cell["outputs"] = [o for o in cell["outputs"] if not _is_progress_bar(o)]
        for out in cell["outputs"]:
            data = out.get("data", {})
            plain = "".join(data.get("text/plain", ""))
            if "text/html" in data and _ADDRESS_REPR.fullmatch(plain.strip()):
                del data["text/plain"]  # "<Styler at 0x7f...>": an address, different every run
            # a widget view points at a random model id in the widget state stripped above: it
            # cannot render from the file, so keep only its text repr
            data.pop("application/vnd.jupyter.widget-view+json", None)
    return nb


def _parse_value(text: str):
    try:
        return ast.literal_eval(text)
    except (ValueError, SyntaxError):
        return text


def _warnings_in(nb: dict) -> list[tuple[int, str]]:
    """(cell index, first warning line) for every cell whose stderr shows a Python warning."""
    hits = []
    for i, cell in enumerate(nb.get("cells", [])):
        for out in cell.get("outputs", []):
            if out.get("output_type") == "stream" and out.get("name") == "stderr":
                text = "".join(out.get("text", ""))
                m = _WARNING.search(text)
                if m:
                    hits.append((i, f"{m.group(1)}: {m.group(2)}"))
    return hits


def run_notebook(notebook: Notebook, parameters: dict | None = None) -> float:
    """Execute one notebook in place; return its run time (s).

    The executed notebook is written to a temporary file and renamed over the original only
    if every cell ran without an error or a warning, so a failed run leaves the last good
    notebook in place.

    Raises
    ------
    NotebookFailed
        Naming the notebook, the cell (by index and first line) and the error.
    """
    import papermill as pm

    params = dict(parameters or {})
    declared = pm.inspect_notebook(str(notebook.path))
    params = {k: v for k, v in params.items() if k in declared}
    start = time.perf_counter()
    with _figures_restored_on_failure(notebook.path), atomic_path(notebook.path) as tmp:
        try:
            pm.execute_notebook(
                str(notebook.path),
                str(tmp),
                parameters=params,
                kernel_name="python3",
                cwd=str(paths.NOTEBOOKS),
                progress_bar=False,
                log_output=False,
            )
        except pm.PapermillExecutionError as exc:
            cell = _cell_source(notebook.path, exc.cell_index)
            raise NotebookFailed(
                f"{notebook.path.name}: cell {exc.cell_index} ({cell}) raised {exc.ename}: {exc.evalue}"
            ) from None
        nb = json.loads(tmp.read_text())
        hits = _warnings_in(nb)
        if hits:
            i, line = hits[0]
            raise NotebookFailed(
                f"{notebook.path.name}: cell {i} ({_cell_source(notebook.path, i)}) warned: {line}"
            )
        tmp.write_text(json.dumps(strip_volatile(nb), indent=1, ensure_ascii=False) + "\n")
    return time.perf_counter() - start


@contextlib.contextmanager
def _figures_restored_on_failure(path: Path):
    """Back up the files a notebook writes to ``figures/``; put them back if it fails.

    Each file is written atomically, but a notebook that fails half-way would otherwise leave
    some figures of the new run beside some of the last good one.
    """
    outputs = []
    for name in figures_written(path):
        outputs += sorted(paths.FIGURES.glob(f"{name}.*"))
    # the backup sits beside figures/, on the same filesystem, so that os.replace is atomic
    with tempfile.TemporaryDirectory(prefix=".figures-backup-", dir=paths.FIGURES.parent) as backup:
        for f in outputs:
            shutil.copy2(f, Path(backup) / f.name)
        try:
            yield
        except BaseException:
            for name in figures_written(path):
                for f in paths.FIGURES.glob(f"{name}.*"):
                    if not (Path(backup) / f.name).exists():
                        f.unlink()  # new in the failed run
            for f in Path(backup).iterdir():
                os.replace(f, paths.FIGURES / f.name)
            raise


def _cell_source(path: Path, index: int) -> str:
    try:
        cell = json.loads(Path(path).read_text())["cells"][index]
        first = "".join(cell.get("source", "")).strip().splitlines()
        return repr(first[0][:60]) if first else "empty"
    except (OSError, ValueError, IndexError, KeyError):
        return "source unavailable"


def main(argv: list[str] | None = None) -> int:
    """Command-line entry point; returns the exit status."""
    parser = argparse.ArgumentParser(prog="python -m flexarm.workbook", description=__doc__.split("\n")[0])
    parser.add_argument("numbers", nargs="*", help="notebook numbers to run (default: all)")
    parser.add_argument(
        "-p",
        "--parameter",
        nargs=2,
        action="append",
        default=[],
        metavar=("NAME", "VALUE"),
        help="papermill parameter (a Python literal)",
    )
    parser.add_argument("--list", action="store_true", help="list notebooks and the figures they write")
    args = parser.parse_args(argv)
    notebooks = discover()
    if args.numbers:
        wanted = {n.zfill(2) for n in args.numbers}
        unknown = wanted - {nb.number for nb in notebooks}
        if unknown:
            have = ", ".join(nb.number for nb in notebooks)
            parser.error(f"no notebook numbered {', '.join(sorted(unknown))} (have {have})")
        notebooks = [nb for nb in notebooks if nb.number in wanted]
    if args.list:
        for nb in notebooks:
            print(f"{nb.path.name}")
            for name in figures_written(nb.path):
                print(f"    {name}")
        return 0
    params = {name: _parse_value(value) for name, value in args.parameter}
    if params:
        import papermill as pm

        declared = set().union(*(pm.inspect_notebook(str(nb.path)) for nb in notebooks))
        unknown = sorted(set(params) - declared)
        if unknown:
            parser.error(
                f"parameter {', '.join(unknown)} is declared by none of the selected notebooks "
                f"(they declare: {', '.join(sorted(declared)) or 'nothing'})"
            )
    total = 0.0
    for nb in notebooks:
        try:
            seconds = run_notebook(nb, params)
        except NotebookFailed as exc:
            print(f"{nb.path.name:40s}  FAILED", flush=True)
            print(f"error: {exc}", file=sys.stderr)
            return 1
        total += seconds
        print(f"{nb.path.name:40s} {seconds:7.1f} s", flush=True)  # whole, after the kernel's own log lines
    print(f"{'total':40s} {total:7.1f} s")
    return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
