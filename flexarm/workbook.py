"""Run the numbered notebooks headless with papermill, in order, in place: ``make figures``.

Usage::

    python -m flexarm.workbook                 # every notebooks/NN_*.ipynb, in order
    python -m flexarm.workbook 03 05           # a subset, by number
    python -m flexarm.workbook 05 -p phase_margin 45   # parameters: into runs/05_phase_margin-45/
    python -m flexarm.workbook 05 -p phase_margin 45 --in-place   # ... over notebooks/ and figures/
    python -m flexarm.workbook --list          # the notebooks and the figures each one writes

Each notebook's executed copy, figures, tables and results are replaced as one set: they are
staged in ``.workbook/run-*/`` and swapped in by renames listed first in a journal, so a run
killed at any point (SIGINT, SIGTERM, even SIGKILL) leaves the old set or the new one, never a
mix; the next start completes an interrupted swap or removes an unfinished run. A run whose
parameters differ from the notebook's defaults goes to ``runs/<name>/`` (git-ignored) unless
``--in-place`` is given.
"""

from __future__ import annotations

import argparse
import ast
import contextlib
import hashlib
import json
import os
import re
import shutil
import signal
import sys
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

from . import paths
from .files import OUTPUT_ENV, TARGET_ENV

__all__ = [
    "SWAP_PAUSE_ENV",
    "NotebookFailed",
    "Run",
    "RunLocked",
    "changed_parameters",
    "discover",
    "figures_written",
    "main",
    "notebook_defaults",
    "recover",
    "run_name",
    "run_notebook",
    "strip_volatile",
]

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


def _path(name: str, value, default=None) -> Path:
    """``value`` as a Path (``default`` for None), or ``ValueError`` naming ``name``."""
    if value is None and default is not None:
        return default
    if not isinstance(value, str | os.PathLike):
        raise ValueError(f"{name} must be a str or os.PathLike path, got {type(value).__name__}")
    return Path(value)


def _dict(name: str, value) -> dict:
    if not isinstance(value, dict):
        raise ValueError(f"{name} must be a dict, got {type(value).__name__}")
    return value


def discover(folder: Path | None = None) -> list[Notebook]:
    """The notebooks ``NN_*.ipynb`` in ``folder`` (default: the workbook's), by number."""
    folder = _path("folder", folder, paths.NOTEBOOKS)
    found = []
    for p in sorted(folder.glob("[0-9][0-9]_*.ipynb")):
        found.append(Notebook(p.name[:2], p))
    return found


_SAVERS = {"savefig": 1, "save_table": 1, "save_results": 0}  # saver -> position of the name


def figures_written(path: Path) -> list[str]:
    """The figure, table and result names a notebook writes, read from its source (for
    ``--list`` and for restoring figures after a failed run)."""
    nb = json.loads(_path("path", path).read_text())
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
    _dict("nb", nb)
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


def notebook_defaults(text: str) -> dict:
    """The ``parameters`` cell's assignments ``{name: literal value}`` of a notebook's JSON text."""
    if not isinstance(text, str | bytes):
        raise ValueError(f"text must be a notebook's JSON text (str), got {type(text).__name__}")
    try:
        nb = json.loads(text)
    except json.JSONDecodeError as exc:
        raise ValueError(f"text must be a notebook's JSON text: {exc}") from None
    for cell in nb.get("cells", []):
        if cell.get("cell_type") == "code" and "parameters" in cell.get("metadata", {}).get("tags", []):
            out = {}
            for stmt in ast.parse("".join(cell.get("source", ""))).body:
                if isinstance(stmt, ast.Assign):
                    with contextlib.suppress(ValueError, SyntaxError):
                        value = ast.literal_eval(stmt.value)
                        out.update({t.id: value for t in stmt.targets if isinstance(t, ast.Name)})
            return out
    return {}


def changed_parameters(defaults: dict, values: dict) -> dict:
    """The entries of ``values`` that differ from ``defaults`` (a name without a default
    counts as changed; ``True`` differs from ``1``; an array differs from a list)."""
    _dict("defaults", defaults)
    _dict("values", values)

    def same(a, b) -> bool:
        if isinstance(a, bool) or isinstance(b, bool):
            return a is b
        try:
            return bool(a == b)
        except (TypeError, ValueError):  # an array against a list: not the literal default
            return False

    return {k: v for k, v in values.items() if k not in defaults or not same(v, defaults[k])}


def run_name(number: str, changed: dict) -> str:
    """The folder name under ``runs/`` of notebook ``number`` run with the ``changed`` parameters,
    e.g. ``"05_phase_margin-45"``: letters, digits, ``.+-_`` only; long names end in a hash."""

    if not isinstance(number, str) or not re.fullmatch(r"\d\d", number):
        raise ValueError(f"number must be a notebook number such as '05', got {number!r}")
    _dict("changed", changed)

    def clean(text: str) -> str:
        return re.sub(r"[^A-Za-z0-9.+_-]+", "-", text).strip("-.")

    values = {k: clean(v if isinstance(v, str) else repr(v)) for k, v in sorted(changed.items())}
    name = "_".join([number] + [f"{clean(k)}-{v}" for k, v in values.items()])
    if len(name) > 80:
        name = f"{name[:70]}-{hashlib.sha1(name.encode()).hexdigest()[:8]}"
    return name


@dataclass(frozen=True)
class Run:
    """What :func:`run_notebook` did."""

    seconds: float  # run time (s)
    notebook: Path  # where the executed notebook went
    outputs: Path  # the folder its figures, tables and results went to


class RunLocked(RuntimeError):
    """Another runner holds this workbook's lock."""


#: Test hook: seconds to sleep between the renames of a swap (to kill a run in the middle of one).
SWAP_PAUSE_ENV = "FLEXARM_TEST_SWAP_PAUSE"
_STATE = ".workbook"  # under the root: the lock and the staging folders of runs in progress
_JOURNAL = "journal.json"


def run_notebook(
    notebook: Notebook,
    parameters: dict | None = None,
    *,
    root: str | os.PathLike | None = None,
    in_place: bool = False,
) -> Run:
    """Execute one notebook; swap its notebook, figures, tables and results in as one set.

    The kernel's savers write into a staging folder (:data:`flexarm.files.OUTPUT_ENV`), and
    papermill writes the executed notebook there too. Only if every cell ran without an error
    or a warning is the set swapped in: a journal of the renames is written atomically first,
    so that a swap cut short (even by SIGKILL) is completed by :func:`recover` at the next
    start, and a run killed before the journal leaves the last good set untouched.

    Parameters
    ----------
    notebook : Notebook
        The notebook to run.
    parameters : dict, optional
        Papermill parameters; those the notebook does not declare are dropped.
    root : path, optional
        The workbook folder holding ``figures/``, ``runs/`` and the runner's state
        (default: this checkout). It must be on the notebook's filesystem.
    in_place : bool
        Write a run with non-default parameters over the notebook and ``figures/``, as a
        default run does, instead of into ``runs/<name>/`` (see :func:`run_name`).

    Returns
    -------
    Run
        The run time and where the notebook and its outputs went.

    Raises
    ------
    NotebookFailed
        Naming the notebook, the cell (index in the notebook as stored, and its source line)
        and the error.
    RunLocked
        If another runner is running on the same ``root``.
    """
    import papermill as pm

    if not isinstance(notebook, Notebook):
        raise ValueError(f"notebook must be a Notebook (from discover()), got {type(notebook).__name__}")
    if parameters is not None:
        _dict("parameters", parameters)
    root = _path("root", root, paths.ROOT).resolve()  # the kernel runs in the notebook's folder
    declared = pm.inspect_notebook(str(notebook.path))
    params = {k: v for k, v in dict(parameters or {}).items() if k in declared}
    defaults = notebook_defaults(notebook.path.read_text())
    changed = changed_parameters(defaults, params)
    if changed and not in_place:
        outputs = root / "runs" / run_name(notebook.number, changed)
        nb_target = outputs / notebook.path.name
    else:
        outputs, nb_target = root / "figures", notebook.path
    start = time.perf_counter()
    with _locked(root):
        recover(root, folders=[notebook.path.parent])
        stage = Path(tempfile.mkdtemp(prefix=f"run-{notebook.number}-", dir=root / _STATE))
        try:
            staged = stage / "outputs"
            staged.mkdir()
            executed = stage / notebook.path.name
            _execute(notebook, executed, staged, outputs, params)
            files = [f for f in sorted(staged.iterdir()) if f.is_file() and not f.name.startswith(".")]
            moves = [(executed, nb_target)] + [(f, outputs / f.name) for f in files]
            _commit(root, stage, moves)
        finally:
            if stage.exists() and not (stage / _JOURNAL).exists():
                _remove_tree(stage)  # a failed or interrupted run: nothing of it is kept
    return Run(time.perf_counter() - start, nb_target, outputs)


def _execute(notebook: Notebook, executed: Path, staged: Path, target: Path, params: dict) -> None:
    """Run ``notebook`` into ``executed`` with its savers writing to ``staged`` (bound for
    ``target``); check it."""
    import papermill as pm

    source = notebook.path
    stored = json.loads(source.read_text())
    injected = [c for c in stored["cells"] if "injected-parameters" in c.get("metadata", {}).get("tags", [])]
    if injected and not params:
        # an --in-place run with parameters left papermill's injected cell in the notebook;
        # papermill keeps it when given none, so a default run would rerun those values
        stored["cells"] = [c for c in stored["cells"] if c not in injected]
        source = executed.with_name(f"input-{notebook.path.name}")
        source.write_text(json.dumps(stored, indent=1, ensure_ascii=False) + "\n")
    saved_env = {k: os.environ.get(k) for k in (OUTPUT_ENV, TARGET_ENV)}
    os.environ[OUTPUT_ENV] = str(staged)  # the kernel inherits the runner's environment
    os.environ[TARGET_ENV] = str(target)
    try:
        pm.execute_notebook(
            str(source),
            str(executed),
            parameters=params,
            kernel_name="python3",
            cwd=str(notebook.path.parent),
            progress_bar=False,
            log_output=False,
        )
    except pm.PapermillExecutionError as exc:
        where = _where(executed, exc.cell_index, exc.traceback)
        raise NotebookFailed(f"{notebook.path.name}: {where} raised {exc.ename}: {exc.evalue}") from None
    finally:
        for k, v in saved_env.items():
            if v is None:
                os.environ.pop(k, None)
            else:
                os.environ[k] = v
    nb = json.loads(executed.read_text())
    hits = _warnings_in(nb)
    if hits:
        i, line = hits[0]
        raise NotebookFailed(f"{notebook.path.name}: {_where(executed, i)} warned: {line}")
    _write_synced(executed, json.dumps(strip_volatile(nb), indent=1, ensure_ascii=False) + "\n")


_ANSI = re.compile(r"\x1b\[[0-9;]*m")


def _where(executed: Path, index: int, traceback: list[str] | None = None) -> str:
    """``cell N, line L ('source')`` for cell ``index`` of the notebook as papermill ran it,
    numbered as in the notebook as stored: papermill's injected-parameters cell (and the
    error cells it adds to the file it writes) are not counted. The line is the one the
    traceback points at, or else the cell's first line."""
    try:
        cells = json.loads(executed.read_text())["cells"]
    except (OSError, ValueError, KeyError):
        return f"cell {index} (source unavailable)"
    ran = [c for c in cells if _ERROR_TAG not in c.get("metadata", {}).get("tags", [])]
    if not 0 <= index < len(ran):
        return f"cell {index} (source unavailable)"
    cell = ran[index]
    injected = sum("injected-parameters" in c.get("metadata", {}).get("tags", []) for c in ran[:index])
    lines = "".join(cell.get("source", "")).splitlines()
    text = _ANSI.sub("", "\n".join(traceback or []))
    m = re.search(r"Cell In\s*\[\d*\],\s*line (\d+)", text)
    if m and 1 <= int(m.group(1)) <= len(lines):
        n = int(m.group(1))
        return f"cell {index - injected}, line {n} ({lines[n - 1].strip()[:60]!r})"
    first = [ln for ln in lines if ln.strip()]
    shown = repr(first[0].strip()[:60]) if first else "empty"
    return f"cell {index - injected} ({shown})"


_ERROR_TAG = "papermill-error-cell-tag"  # the cells papermill adds to a failed run's notebook


def _write_synced(path: Path, text: str) -> None:
    with open(path, "w", encoding="utf-8") as f:
        f.write(text)
        f.flush()
        os.fsync(f.fileno())


@contextlib.contextmanager
def _locked(root: Path):
    """Hold the workbook's run lock (released by the kernel even if this process is killed)."""
    import fcntl

    state = root / _STATE
    state.mkdir(parents=True, exist_ok=True)
    with open(state / "lock", "a") as f:
        try:
            fcntl.flock(f, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            raise RunLocked(f"another run of this workbook is in progress (it holds {_STATE}/lock)") from None
        try:
            yield
        finally:
            fcntl.flock(f, fcntl.LOCK_UN)


@contextlib.contextmanager
def _signals_deferred():
    """Hold SIGINT and SIGTERM until the block ends, then act on them as usual.

    Python runs its signal handlers in the main thread whichever thread the kernel delivered
    the signal to, so a handler that records is what defers them (``pthread_sigmask`` on the
    main thread would not: papermill's helper threads would take the signal instead).
    """
    import threading

    if threading.current_thread() is not threading.main_thread():
        yield  # handlers can be set from the main thread only; there, signals do not interrupt
        return
    caught = []
    previous = {s: signal.signal(s, lambda signum, frame: caught.append(signum)) for s in _SIGNALS}
    try:
        yield
    finally:
        for s, handler in previous.items():
            signal.signal(s, handler)
    for s in dict.fromkeys(caught):
        handler = previous[s]
        if callable(handler):
            handler(s, None)
        elif handler == signal.SIG_DFL:
            signal.raise_signal(s)


_SIGNALS = (signal.SIGINT, signal.SIGTERM)


def _commit(root: Path, stage: Path, moves: list[tuple[Path, Path]]) -> None:
    """Write the journal of ``moves`` atomically (the commit point), then replay it.

    SIGINT and SIGTERM wait until the swap is complete; SIGKILL cannot wait, and
    :func:`recover` finishes the swap at the next start.
    """
    for src, _ in moves:
        with open(src, "rb") as f:
            os.fsync(f.fileno())
    journal = {"moves": [[os.path.relpath(s, root), os.path.relpath(d, root)] for s, d in moves]}
    tmp = stage / f"{_JOURNAL}.tmp"
    _write_synced(tmp, json.dumps(journal, indent=1) + "\n")
    with _signals_deferred():
        os.replace(tmp, stage / _JOURNAL)  # from here on, the new set wins
        _replay(root, stage)


def _replay(root: Path, stage: Path) -> None:
    """Do every rename of ``stage``'s journal not done yet (idempotent), then drop the stage."""
    moves = json.loads((stage / _JOURNAL).read_text())["moves"]
    pause = float(os.environ.get(SWAP_PAUSE_ENV) or 0)
    for src, dst in moves:
        src, dst = root / src, root / dst
        if src.exists():  # else renamed already, by the run that was cut short
            dst.parent.mkdir(parents=True, exist_ok=True)
            os.replace(src, dst)
            if pause:
                time.sleep(pause)
    (stage / _JOURNAL).unlink()  # the swap is complete: what is left of the stage is rubbish
    _remove_tree(stage)


def _remove_tree(folder: Path) -> None:
    """Remove ``folder``, retrying while a kernel that outlived its runner still writes in it."""
    for _ in range(50):
        shutil.rmtree(folder, ignore_errors=True)
        if not folder.exists():
            return
        time.sleep(0.1)
    shutil.rmtree(folder)  # raise


def recover(root: str | os.PathLike | None = None, *, folders=()) -> list[str]:
    """Finish or undo what killed runs left behind; return what was done, one line each.

    A staging folder with a journal was killed during its swap: the swap is completed. One
    without was killed before: it is removed, and the last good set stays. Temporary files of
    interrupted atomic writes (``.*.tmp.*``) in ``notebooks/``, ``figures/`` and ``runs/*/``,
    and the backup folders of earlier versions of the runner (``.figures-backup-*``), are
    removed, and so are those in ``folders`` (e.g. a notebook's folder outside ``notebooks/``).
    Called by :func:`run_notebook` under the run lock; call it yourself only when no run is in
    progress.

    Parameters
    ----------
    root : path, optional
        The workbook folder (default: this checkout).
    folders : iterable of paths
        More folders to clear of temporary files.

    Returns
    -------
    list of str
        What was done, e.g. ``"completed the interrupted swap of run-01-x1y2"``.
    """
    root = _path("root", root, paths.ROOT)
    done = []
    state = root / _STATE
    for stage in sorted(state.glob("run-*")) if state.is_dir() else []:
        if (stage / _JOURNAL).exists():
            _replay(root, stage)
            done.append(f"completed the interrupted swap of {stage.name}")
        else:
            _remove_tree(stage)
            done.append(f"removed the unfinished run {stage.name}")
    for folder in root.glob(".figures-backup-*"):
        _remove_tree(folder)
        done.append(f"removed {folder.name}")
    for folder in {root / "notebooks", root / "figures", *root.glob("runs/*/"), *map(Path, folders)}:
        for tmp in folder.glob(".*.tmp.*"):
            tmp.unlink(missing_ok=True)
            done.append(f"removed {tmp.name}")
    return done


class _Terminated(KeyboardInterrupt):
    """SIGTERM, handled as SIGINT is: the kernel is shut down and the unfinished run removed."""


def _on_sigterm(signum, frame):
    raise _Terminated


def main(argv: list[str] | None = None) -> int:
    """Command-line entry point; returns the exit status (130 after SIGINT, 143 after SIGTERM)."""
    previous = signal.signal(signal.SIGTERM, _on_sigterm)
    try:
        return _main(argv)
    except KeyboardInterrupt as exc:
        terminated = isinstance(exc, _Terminated)
        what = "terminated" if terminated else "interrupted"
        print(f"{what}: every notebook keeps its last complete set of outputs", file=sys.stderr)
        return 143 if terminated else 130
    finally:
        signal.signal(signal.SIGTERM, previous)


def _main(argv: list[str] | None) -> int:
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
    parser.add_argument(
        "--in-place",
        action="store_true",
        help="write a run with non-default parameters over notebooks/ and figures/, not into runs/<name>/",
    )
    parser.add_argument(
        "--root",
        type=Path,
        default=None,
        help="the workbook folder holding notebooks/ and figures/ (default: this checkout)",
    )
    parser.add_argument("--list", action="store_true", help="list notebooks and the figures they write")
    args = parser.parse_args(argv)
    root = args.root.resolve() if args.root is not None else paths.ROOT
    notebooks = discover(root / "notebooks")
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
    try:
        return _run_all(notebooks, params, root, args.in_place)
    except RunLocked as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 1


def _run_all(notebooks: list[Notebook], params: dict, root: Path, in_place: bool) -> int:
    total = 0.0
    for nb in notebooks:
        try:
            run = run_notebook(nb, params, root=root, in_place=in_place)
        except NotebookFailed as exc:
            print(f"{nb.path.name:40s}  FAILED", flush=True)
            print(f"error: {exc}", file=sys.stderr)
            return 1
        total += run.seconds
        where = "" if run.outputs == root / "figures" else f"  -> {os.path.relpath(run.outputs, root)}/"
        # whole, after the kernel's own log lines
        print(f"{nb.path.name:40s} {run.seconds:7.1f} s{where}", flush=True)
    print(f"{'total':40s} {total:7.1f} s")
    return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
