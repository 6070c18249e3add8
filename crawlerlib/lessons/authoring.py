"""Building the lesson notebooks: sources → solution notebooks → student notebooks.

For authors, not students. One source of truth per lesson:

* ``notebooks/src/NN_name.py`` — the lesson as a Python file in jupytext's
  "percent" format (``# %%`` starts a code cell, ``# %% [markdown]`` a text cell
  whose lines start with ``#``; ``# %% tags=["exercise"]`` gives the cell tags), so
  a change to a lesson reads as a normal diff. jupytext reads it, so an author can
  also edit a lesson as a notebook: in JupyterLab, right-click the ``.py`` → Open
  With → Jupytext Notebook (saving writes the ``.py``), or pair it with a scratch
  notebook (``jupytext --set-formats ipynb,py:percent notebooks/src/NN_name.py``)
  and keep that ``.ipynb`` out of git. The file's docstring (a first cell that is
  only a string) is not part of the lesson.
* ``notebooks/solutions/NN_name.ipynb`` — built from the source and executed,
  outputs committed; nbval runs these.
* ``notebooks/NN_name.ipynb`` — the student version, generated from the
  solution: cells tagged ``solution`` are dropped, and in cells tagged
  ``exercise`` every block between ``### BEGIN SOLUTION`` and ``### END
  SOLUTION`` becomes a stub (``raise NotImplementedError("your code here")``,
  or the code written after ``### BEGIN SOLUTION:``). Outputs are cleared, so
  students see their own results, not the answers.

The built notebooks carry the kernelspec and ``language_info`` that Jupyter
writes when it opens a notebook with this environment's Python kernel, so
opening a lesson does not mark it modified.

jupytext, nbformat and nbclient are imported inside the functions that need
them, so ``import crawlerlib`` stays light.
"""

from __future__ import annotations

import ast
import sys
import time
from pathlib import Path

BEGIN = "### BEGIN SOLUTION"
END = "### END SOLUTION"
STUB = 'raise NotImplementedError("your code here")'
EXERCISE, SOLUTION = "exercise", "solution"
#: The kernelspec Jupyter writes for ipykernel's own "python3" kernel (what it shows).
KERNELSPEC = {"display_name": "Python 3 (ipykernel)", "language": "python", "name": "python3"}


def notebooks_dir() -> Path:
    """The repository's ``notebooks/`` folder (beside the package)."""
    return Path(__file__).resolve().parents[2] / "notebooks"


# --- source → notebook ----------------------------------------------------------------------


def parse_source(text: str) -> list[tuple[str, str, list[str]]]:
    """Split a percent-format source into ``(cell_type, source, tags)`` (read by jupytext).

    The file's docstring (text before the first ``# %%``) is not part of the
    notebook, nor are empty cells; blank lines at a cell's start and end are
    dropped, and of the cell metadata only the tags are kept.
    """
    import jupytext

    notebook = jupytext.reads(text, fmt="py:percent")
    out = []
    for i, cell in enumerate(notebook.cells):
        source = cell.source.strip("\n")
        if not source or (i == 0 and cell.cell_type == "code" and _is_docstring(source)):
            continue
        out.append((cell.cell_type, source, list(cell.metadata.get("tags", []))))
    return out


def _is_docstring(source: str) -> bool:
    """True if the code is nothing but one string literal (a module docstring)."""
    try:
        body = ast.parse(source).body
    except SyntaxError:
        return False
    return (len(body) == 1 and isinstance(body[0], ast.Expr)
            and isinstance(body[0].value, ast.Constant) and isinstance(body[0].value.value, str))


def language_info() -> dict:
    """The ``language_info`` this environment's Python kernel reports (Jupyter stores it on open)."""
    return {
        "codemirror_mode": {"name": "ipython", "version": sys.version_info[0]},
        "file_extension": ".py",
        "mimetype": "text/x-python",
        "name": "python",
        "nbconvert_exporter": "python",
        "pygments_lexer": f"ipython{sys.version_info[0]}",
        "version": sys.version.split()[0],
    }


def build_notebook(source_path: Path):
    """A fresh (unexecuted) notebook from a lesson source."""
    import nbformat

    stem = source_path.stem
    nb = nbformat.v4.new_notebook()
    nb.metadata = {"kernelspec": dict(KERNELSPEC), "language_info": language_info()}
    for i, (kind, source, tags) in enumerate(parse_source(source_path.read_text("utf-8"))):
        make = nbformat.v4.new_markdown_cell if kind == "markdown" else nbformat.v4.new_code_cell
        cell = make(source)
        cell.id = f"{stem[:2]}-{i:03d}"
        if tags:
            cell.metadata["tags"] = tags
        nb.cells.append(cell)
    return nb


# --- solution → student ---------------------------------------------------------------------


def stub_solutions(source: str) -> str:
    """Replace every ``### BEGIN SOLUTION`` … ``### END SOLUTION`` block by a stub.

    The stub keeps the indentation of the ``BEGIN`` line. ``### BEGIN SOLUTION:
    x = ...`` gives the stub ``x = ...`` instead of ``raise NotImplementedError``.
    """
    out, inside = [], False
    for line in source.splitlines():
        stripped = line.strip()
        if stripped.startswith(BEGIN):
            if inside:
                raise ValueError(f"nested {BEGIN!r} in:\n{source}")
            inside = True
            indent = line[: len(line) - len(line.lstrip())]
            custom = stripped[len(BEGIN):].lstrip()
            stub = custom[1:].strip() if custom.startswith(":") else STUB
            out.append(f"{indent}{stub}")
        elif stripped.startswith(END):
            if not inside:
                raise ValueError(f"{END!r} without {BEGIN!r} in:\n{source}")
            inside = False
        elif not inside:
            out.append(line)
    if inside:
        raise ValueError(f"{BEGIN!r} without {END!r} in:\n{source}")
    return "\n".join(out)


def strip_markers(source: str) -> str:
    """The solution code without the marker lines (what the check tests run as the solution)."""
    return "\n".join(line for line in source.splitlines()
                     if not line.strip().startswith((BEGIN, END)))


def student_notebook(solution_nb):
    """The student version of an executed solution notebook (a new notebook object)."""
    import copy

    nb = copy.deepcopy(solution_nb)
    nb.metadata.pop("widgets", None)
    cells = []
    for cell in nb.cells:
        tags = cell.get("metadata", {}).get("tags", [])
        if SOLUTION in tags:
            continue
        if cell.cell_type == "code":
            if EXERCISE in tags:
                cell.source = stub_solutions(cell.source)
            cell.outputs = []
            cell.execution_count = None
            cell.metadata.pop("execution", None)
        cells.append(cell)
    nb.cells = cells
    return nb


def student_path(solution_path: Path) -> Path:
    return solution_path.parent.parent / solution_path.name


def write_notebook(nb, path: Path) -> bool:
    """Write ``nb`` to ``path`` if its text differs; True when the file changed."""
    import nbformat

    from crawlerlib._files import atomic_write_text

    text = nbformat.writes(nb) + "\n"
    if path.exists() and path.read_text("utf-8") == text:
        return False
    atomic_write_text(path, text)
    path.chmod(0o644)  # a temporary file is private; a notebook is not
    return True


def make_student_notebooks(folder: Path | None = None) -> list[Path]:
    """Regenerate every student notebook from ``folder/solutions``; returns the changed files."""
    import nbformat

    folder = notebooks_dir() if folder is None else Path(folder)
    changed = []
    for solution in sorted((folder / "solutions").glob("[0-9][0-9]_*.ipynb")):
        nb = student_notebook(nbformat.read(solution, as_version=4))
        target = student_path(solution)
        if write_notebook(nb, target):
            changed.append(target)
    return changed


def exercise_pairs(nb) -> list[tuple[str, str]]:
    """``(exercise cell, check cell)`` sources: each exercise and the code cell after it."""
    code = [c for c in nb.cells if c.cell_type == "code"]
    pairs = []
    for i, cell in enumerate(code):
        if EXERCISE in cell.get("metadata", {}).get("tags", []):
            if i + 1 == len(code):
                raise ValueError(f"exercise cell without a check cell after it:\n{cell.source}")
            pairs.append((cell.source, code[i + 1].source))
    return pairs


# --- executing ------------------------------------------------------------------------------


def execute_notebook(path: Path, *, timeout: int = 120, write: bool = True,
                     kernel_name: str = "python3"):
    """Execute a notebook headless (nbclient) in its own folder.

    Returns ``(seconds, notebook)``; with ``write`` the executed notebook
    replaces the file. Widget state is not stored (it would bloat the files;
    the widgets come alive when the notebook is run). The kernel's
    ``language_info`` (nbclient stores it) and :data:`KERNELSPEC` go into the
    metadata, so opening the notebook in Jupyter does not mark it modified.
    """
    import nbclient
    import nbformat

    path = Path(path)
    nb = nbformat.read(path, as_version=4)
    client = nbclient.NotebookClient(nb, timeout=timeout, kernel_name=kernel_name,
                                     resources={"metadata": {"path": str(path.parent)}},
                                     store_widget_state=False)
    started = time.perf_counter()
    client.execute()
    seconds = time.perf_counter() - started
    for cell in nb.cells:
        cell.metadata.pop("execution", None)
    if kernel_name == KERNELSPEC["name"]:
        nb.metadata["kernelspec"] = dict(KERNELSPEC)  # as Jupyter writes it on open
    if write:
        write_notebook(nb, path)
    return seconds, nb


def execute_and_regenerate(paths, root: Path, timeout: int = 120, execute: bool = True) -> float:
    """Execute solution notebooks in place (printing each one's time), then rewrite
    the student versions from them; returns the total seconds. Used by
    ``scripts/build_notebooks.py`` and ``scripts/execute_notebooks.py``."""
    total = 0.0
    for path in paths if execute else ():
        seconds, _ = execute_notebook(path, timeout=timeout)
        total += seconds
        print(f"{seconds:6.1f} s  {path.relative_to(root)}", flush=True)
    if execute:
        print(f"{total:6.1f} s  in all")
    for path in make_student_notebooks(root / "notebooks"):
        print(f"wrote   {path.relative_to(root)}")
    return total
