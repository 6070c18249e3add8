"""lessons.authoring reads the lesson sources with jupytext: the same notebooks as the old
hand-written parser, a lesson edited as a notebook builds the same, and the metadata is
what Jupyter writes on open."""

from __future__ import annotations

import ast
import re
import sys
from pathlib import Path

import jupytext
import nbformat
import pytest

from crawlerlib.lessons import authoring

SOURCES = sorted((authoring.notebooks_dir() / "src").glob("[0-9][0-9]_*.py"))

_CELL = re.compile(r"^# %%(?P<md> \[markdown\])?(?:\s+tags=(?P<tags>\[.*\]))?\s*$")


def old_parse_source(text: str) -> list[tuple[str, str, list[str]]]:
    """The hand-written percent-format parser that jupytext replaced (kept as the oracle)."""
    cells: list[tuple[str, list[str], list[str]]] = []
    for line in text.splitlines():
        match = _CELL.match(line)
        if match:
            tags = ast.literal_eval(match.group("tags")) if match.group("tags") else []
            cells.append(("markdown" if match.group("md") else "code", [], list(tags)))
        elif cells:
            cells[-1][1].append(line)
    out = []
    for kind, lines, tags in cells:
        if kind == "markdown":
            lines = [re.sub(r"^# ?", "", line) for line in lines]
        source = "\n".join(lines).strip("\n")
        if source:
            out.append((kind, source, tags))
    return out


def cells(nb) -> list[tuple]:
    return [(c.id, c.cell_type, c.source, dict(c.metadata)) for c in nb.cells]


@pytest.mark.parametrize("source", SOURCES, ids=[s.stem for s in SOURCES])
def test_jupytext_builds_the_same_cells_as_the_old_parser(source):
    text = source.read_text("utf-8")
    assert authoring.parse_source(text) == old_parse_source(text)
    built = authoring.build_notebook(source)
    expected = [(f"{source.stem[:2]}-{i:03d}", kind, src, {"tags": tags} if tags else {})
                for i, (kind, src, tags) in enumerate(old_parse_source(text))]
    assert cells(built) == expected
    nbformat.validate(built)


@pytest.mark.parametrize("source", SOURCES, ids=[s.stem for s in SOURCES])
def test_a_lesson_saved_from_its_paired_notebook_builds_the_same(source, tmp_path):
    """An author opens the .py as a notebook, saves it: jupytext writes its header and
    markers back, and the lesson built from that file is the same."""
    original = authoring.build_notebook(source)
    as_notebook = jupytext.read(source, fmt="py:percent")
    saved = tmp_path / source.name
    jupytext.write(as_notebook, saved, fmt="py:percent")
    rebuilt = authoring.build_notebook(saved)
    assert cells(rebuilt) == cells(original)
    # And once more through an .ipynb (the paired file an author keeps open in JupyterLab).
    paired = tmp_path / (source.stem + ".ipynb")
    jupytext.write(jupytext.read(saved), paired)
    jupytext.write(jupytext.read(paired), saved, fmt="py:percent")
    assert cells(authoring.build_notebook(saved)) == cells(original)


def test_the_docstring_and_empty_cells_are_not_part_of_the_lesson():
    text = ('"""Lesson 99 source."""\n\n# %% [markdown]\n# # Title\n#\n\n# %%\n\n'
            '# %% tags=["exercise"]\nx = 1\n### BEGIN SOLUTION\nx = 2\n### END SOLUTION\n\n'
            '# %%\n"""a string as code is kept after the first cell"""\n')
    assert authoring.parse_source(text) == [
        ("markdown", "# Title", []),
        ("code", "x = 1\n### BEGIN SOLUTION\nx = 2\n### END SOLUTION", ["exercise"]),
        ("code", '"""a string as code is kept after the first cell"""', []),
    ]


def test_built_notebooks_carry_what_jupyter_writes_on_open(tmp_path):
    """The kernelspec and language_info of this environment's ipykernel, exactly."""
    from ipykernel.ipkernel import IPythonKernel
    from jupyter_client.kernelspec import KernelSpecManager

    source = tmp_path / "99_x.py"
    source.write_text("# %%\nprint(1)\n", "utf-8")
    nb = authoring.build_notebook(source)
    assert nb.metadata["language_info"] == IPythonKernel.language_info
    assert nb.metadata["language_info"]["version"] == sys.version.split()[0]
    spec = KernelSpecManager().get_kernel_spec("python3")
    assert nb.metadata["kernelspec"] == {"name": "python3", "display_name": spec.display_name,
                                         "language": spec.language}


def test_the_student_version_keeps_nbgraders_markers_convention():
    nb = nbformat.v4.new_notebook()
    nb.cells = [nbformat.v4.new_code_cell("a = 1\n    ### BEGIN SOLUTION: a = ...\n    a = 2\n"
                                          "    ### END SOLUTION"),
                nbformat.v4.new_code_cell("answer = 42", metadata={"tags": [authoring.SOLUTION]})]
    nb.cells[0].metadata["tags"] = [authoring.EXERCISE]
    student = authoring.student_notebook(nb)
    assert [c.source for c in student.cells] == ["a = 1\n    a = ..."]


def test_notebooks_dir_is_beside_the_package():
    assert authoring.notebooks_dir() == Path(authoring.__file__).resolve().parents[2] / "notebooks"


def test_an_executed_notebook_carries_the_kernelspec_jupyter_writes(tmp_path):
    """Re-executing an old lesson (kernelspec "Python 3") fixes its metadata too."""
    nb = nbformat.v4.new_notebook()
    nb.metadata = {"kernelspec": {"display_name": "Python 3", "language": "python", "name": "python3"},
                   "language_info": {"name": "python"}}
    nb.cells = [nbformat.v4.new_code_cell("print(1)")]
    path = tmp_path / "old.ipynb"
    nbformat.write(nb, path)
    _, executed = authoring.execute_notebook(path)
    assert executed.metadata["kernelspec"] == authoring.KERNELSPEC
    assert executed.metadata["language_info"] == authoring.language_info()
    assert nbformat.read(path, as_version=4).metadata == executed.metadata


NOTEBOOKS = sorted(authoring.notebooks_dir().glob("*.ipynb")) + sorted(
    (authoring.notebooks_dir() / "solutions").glob("*.ipynb"))


@pytest.mark.parametrize("path", NOTEBOOKS, ids=[p.relative_to(authoring.notebooks_dir()).as_posix()
                                                 for p in NOTEBOOKS])
def test_committed_notebooks_open_unmodified(path):
    """Jupyter rewrites a kernelspec or language_info that differs from its kernel's, which
    marks the notebook modified on open (re-execute: python scripts/execute_notebooks.py)."""
    metadata = nbformat.read(path, as_version=4).metadata
    fix = "re-execute it: python scripts/execute_notebooks.py"
    assert metadata.get("kernelspec") == authoring.KERNELSPEC, fix
    assert dict(metadata.get("language_info", {}), version=None) == dict(authoring.language_info(),
                                                                         version=None), fix
