"""The lesson notebooks: one source of truth, student versions up to date, checks that
pass on the solutions and say "not done yet" (without crashing) on the stubs.

nbval runs the solution notebooks themselves (see run.py's TEST_ARGS); these tests
cover what nbval cannot see.
"""

from __future__ import annotations

import re

import nbformat
import pytest

from crawlerlib.lessons import authoring
from crawlerlib.lessons.checks import PASS, TODO, VERDICT_MIMETYPE

NOTEBOOKS = authoring.notebooks_dir()
SOURCES = sorted((NOTEBOOKS / "src").glob("[0-9][0-9]_*.py"))
SOLUTIONS = sorted((NOTEBOOKS / "solutions").glob("[0-9][0-9]_*.ipynb"))


def ids(paths):
    return [p.stem for p in paths]


def read(path):
    return nbformat.read(path, as_version=4)


def output_text(cell) -> str:
    """What a cell showed as text: printed streams and displayed verdicts (their text/plain)."""
    parts = []
    for o in cell.outputs:
        if o.get("output_type") == "stream":
            parts.append(o.get("text", ""))
        elif "data" in o:
            parts.append(o["data"].get("text/plain", ""))
    return "".join(parts)


def verdicts(cell) -> list[dict]:
    """The verdict records (the grading mimetype) a check cell displayed."""
    return [o["data"][VERDICT_MIMETYPE] for o in cell.outputs if VERDICT_MIMETYPE in o.get("data", {})]


def test_every_lesson_has_source_solution_and_student_version():
    assert SOURCES, "no lesson sources in notebooks/src"
    assert [s.stem for s in SOURCES] == [s.stem for s in SOLUTIONS]
    for solution in SOLUTIONS:
        assert authoring.student_path(solution).exists(), "run scripts/make_student_notebooks.py"


def test_the_first_lesson_is_the_one_run_py_opens():
    assert (NOTEBOOKS / "00_meet_the_crawler.ipynb").exists()


@pytest.mark.parametrize("source", SOURCES, ids=ids(SOURCES))
def test_solution_is_built_from_its_source(source):
    """Edit notebooks/src, then run scripts/build_notebooks.py — never the .ipynb by hand."""
    built = authoring.build_notebook(source)
    committed = read(NOTEBOOKS / "solutions" / (source.stem + ".ipynb"))
    assert [(c.cell_type, c.source, c.metadata.get("tags", [])) for c in committed.cells] == \
           [(c.cell_type, c.source, c.metadata.get("tags", [])) for c in built.cells]


@pytest.mark.parametrize("solution", SOLUTIONS, ids=ids(SOLUTIONS))
def test_student_version_is_up_to_date(solution):
    wanted = nbformat.writes(authoring.student_notebook(read(solution))) + "\n"
    assert authoring.student_path(solution).read_text("utf-8") == wanted, \
        "run scripts/make_student_notebooks.py"


@pytest.mark.parametrize("solution", SOLUTIONS, ids=ids(SOLUTIONS))
def test_solution_is_executed_and_every_check_passes(solution):
    nb = read(solution)
    code = [c for c in nb.cells if c.cell_type == "code"]
    assert all(c.execution_count is not None for c in code), "execute it: scripts/execute_notebooks.py"
    checks = [code[i + 1] for i, c in enumerate(code) if authoring.EXERCISE in c.metadata.get("tags", [])]
    assert checks, "a lesson has at least one exercise"
    for cell in checks:
        text = output_text(cell)
        assert text.startswith(PASS), f"the check after an exercise did not pass:\n{cell.source}\n{text}"
        records = verdicts(cell)
        assert records and all(r["passed"] for r in records), "a check displays a verdict record"
        assert re.fullmatch(r"\d\d\.[a-z0-9_'.()-]+", records[0]["exercise"]) \
            and records[0]["exercise"][:2] == solution.name[:2], records[0]["exercise"]


@pytest.mark.parametrize("solution", SOLUTIONS, ids=ids(SOLUTIONS))
def test_lesson_shape(solution):
    """Goals and a time at the top, one import line, no uncapped loops."""
    nb = read(solution)
    intro = nb.cells[0]
    assert intro.cell_type == "markdown" and re.search(r"\*\*Time:\*\* about \d+ minutes", intro.source)
    assert "**You will**" in intro.source
    code = [c.source for c in nb.cells if c.cell_type == "code"]
    assert code[0].startswith("import crawlerlib as cl")
    others = [c.source for c in nb.cells if c.cell_type == "code"
              and authoring.EXERCISE not in c.metadata.get("tags", [])]  # exercises may use numpy
    imports = [line for src in others for line in src.splitlines()
               if re.match(r"\s*(import|from) ", line)]
    assert all(line.startswith(("import crawlerlib", "from crawlerlib")) for line in imports), imports
    assert not any(re.search(r"while\s+True", src) for src in code)


@pytest.mark.parametrize("solution", SOLUTIONS, ids=ids(SOLUTIONS))
def test_student_version_hides_the_solutions(solution):
    student = read(authoring.student_path(solution))
    for cell in student.cells:
        assert authoring.SOLUTION not in cell.metadata.get("tags", [])
        assert authoring.BEGIN not in cell.source and authoring.END not in cell.source
        if cell.cell_type == "code":
            assert cell.outputs == [] and cell.execution_count is None


def verdict_text(cell) -> str:
    """The text of the verdicts a check cell displayed (not the cell's other output, such as a
    warning a kernel thread wrote to stderr while the cell ran)."""
    return "".join(o["data"].get("text/plain", "") for o in cell.outputs
                   if VERDICT_MIMETYPE in o.get("data", {}))


@pytest.mark.parametrize("solution", SOLUTIONS, ids=ids(SOLUTIONS))
def test_student_version_runs_and_every_check_says_not_done(solution, tmp_path, monkeypatch):
    """A student who runs the notebook before writing anything gets "not done yet", no traceback.

    The kernel gets an IPython folder of its own (IPYTHONDIR), so it shares no history
    database with kernels that other tests or programs run at the same time.
    """
    import shutil

    monkeypatch.setenv("IPYTHONDIR", str(tmp_path / "ipython"))
    student = authoring.student_path(solution)
    copy = tmp_path / student.name
    shutil.copy(student, copy)
    _, nb = authoring.execute_notebook(copy, timeout=120, write=False)
    code = [c for c in nb.cells if c.cell_type == "code"]
    for i, cell in enumerate(code):
        assert not any(o.get("output_type") == "error" for o in cell.outputs), cell.source
        if i and authoring.EXERCISE in code[i - 1].metadata.get("tags", []):
            assert [r["passed"] for r in verdicts(cell)] == [False], f"{cell.source}\n{output_text(cell)}"
            text = verdict_text(cell)
            assert text.startswith(TODO) and "not done yet" in text, f"{cell.source}\n{output_text(cell)}"


# --- the generator itself ------------------------------------------------------------------


def test_stub_solutions():
    source = "def f(x):\n    ### BEGIN SOLUTION\n    return x + 1\n    ### END SOLUTION\n\nf(1)"
    assert authoring.stub_solutions(source) == \
        'def f(x):\n    raise NotImplementedError("your code here")\n\nf(1)'
    custom = "a = 1\n### BEGIN SOLUTION: answer = ...\nanswer = 42\n### END SOLUTION"
    assert authoring.stub_solutions(custom) == "a = 1\nanswer = ..."
    assert authoring.strip_markers(custom) == "a = 1\nanswer = 42"
    for broken in ("### BEGIN SOLUTION\nx", "### END SOLUTION", "### BEGIN SOLUTION\n### BEGIN SOLUTION"):
        with pytest.raises(ValueError):
            authoring.stub_solutions(broken)


def test_parse_source():
    text = ('"""doc"""\n# %% [markdown]\n# # Title\n#\n# text\n\n# %%\nx = 1\n\n'
            '# %% tags=["exercise"]\ny = 2\n# %%\n\n')
    assert authoring.parse_source(text) == [("markdown", "# Title\n\ntext", []), ("code", "x = 1", []),
                                            ("code", "y = 2", ["exercise"])]


def test_student_notebook_drops_solution_cells_and_outputs():
    nb = nbformat.v4.new_notebook()
    nb.cells = [nbformat.v4.new_code_cell("def f():\n    ### BEGIN SOLUTION\n    return 1\n"
                                          "    ### END SOLUTION", metadata={"tags": ["exercise"]}),
                nbformat.v4.new_markdown_cell("the answer is 1", metadata={"tags": ["solution"]}),
                nbformat.v4.new_code_cell("f()", execution_count=3,
                                          outputs=[nbformat.v4.new_output("stream", text="1")])]
    student = authoring.student_notebook(nb)
    assert [c.source for c in student.cells] == \
        ['def f():\n    raise NotImplementedError("your code here")', "f()"]
    assert student.cells[1].outputs == [] and student.cells[1].execution_count is None
    assert nb.cells[2].outputs  # the solution notebook itself is untouched
