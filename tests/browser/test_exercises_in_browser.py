"""A student's exercises in JupyterLab: the check says "not done yet", a solution turns it green.

Each test opens the STUDENT version of a lesson (``notebooks/NN_*.ipynb``, generated with
stubs), runs it up to an exercise's check and reads the check's verdict box in the page
(``.cl-verdict``, crawlerlib/lessons/verdicts.py: its first line starts with ``…`` for
"not done yet", ``✓`` for a pass). Then the exercise cell gets the solution notebook's
source of the same exercise (the n-th cell tagged ``exercise`` in both versions), the
exercise and its check are run again, and the box must turn to a pass.

How the solution gets into the cell: a multi-line solution is set through JupyterLab's
own model (``cell.model.sharedModel.setSource``, what the editor itself writes to), since
typing Python into CodeMirror auto-indents and closes brackets; a one-line answer is typed
with the keyboard and run with Shift+Enter, as a student does.

Cells are run through JupyterLab's commands (``notebook:run-all-above``,
``notebook:run-cell``) on the page's notebook, and every wait is for a condition in the
page. The drivers and fixtures are in browser_drivers.py and conftest.py.
"""

from __future__ import annotations

import re
from pathlib import Path

import nbformat

from crawlerlib.lessons.authoring import EXERCISE
from crawlerlib.lessons.verdicts import PASS, TODO

ROOT = Path(__file__).resolve().parents[2]

#: The panel of the open notebook (JupyterLab exposes ``jupyterapp`` in these tests' servers).
_PANEL = """(path) => [...window.jupyterapp.shell.widgets('main')]
                         .find(w => w.context && w.context.path === path)"""

#: Solution-marker lines of the solution notebooks (comments a student would not type).
_MARKER = re.compile(r"^\s*### (BEGIN|END) SOLUTION.*$\n?", re.MULTILINE)


def _exercise_cells(path: str) -> list[int]:
    """The indices of the cells tagged ``exercise``, in order."""
    nb = nbformat.read(ROOT / path, as_version=4)
    return [i for i, cell in enumerate(nb.cells) if EXERCISE in cell.metadata.get("tags", [])]


def _solution(lesson: str, nth: int) -> str:
    """The solution notebook's source of the lesson's nth exercise, without its markers."""
    path = f"notebooks/solutions/{lesson}"
    cell = nbformat.read(ROOT / path, as_version=4).cells[_exercise_cells(path)[nth]]
    return _MARKER.sub("", cell.source).strip("\n")


class Exercises:
    """The student version of a lesson open in JupyterLab, driven cell by cell."""

    def __init__(self, nb):
        self.nb, self.page, self.path = nb, nb.page, nb.path
        self.lesson = Path(nb.path).name
        self.exercises = _exercise_cells(nb.path)

    def _command(self, command: str, index: int) -> None:
        """Make cell ``index`` the active (and only selected) cell and run a notebook command."""
        self.page.evaluate(
            f"""([path, index, command]) => {{
                const panel = ({_PANEL})(path);
                window.jupyterapp.shell.activateById(panel.id);
                panel.content.activeCellIndex = index;
                panel.content.deselectAll();
                window.jupyterapp.commands.execute(command);  // not awaited: the waits follow
            }}""", [self.path, index, command])

    def run_up_to(self, index: int) -> None:
        """Run every cell from the first through ``index`` (Run All Above, then that cell)."""
        self._command("notebook:run-all-above", index)
        self._command("notebook:run-cell", index)

    def run(self, index: int) -> None:
        self._command("notebook:run-cell", index)

    def set_source(self, index: int, source: str) -> None:
        """Write a cell's text through JupyterLab's model (what the editor writes to)."""
        self.page.evaluate(
            f"""([path, index, source]) => {{
                ({_PANEL})(path).content.widgets[index].model.sharedModel.setSource(source);
            }}""", [self.path, index, source])
        assert self.source(index) == source

    def source(self, index: int) -> str:
        return self.page.evaluate(
            f"([path, index]) => ({_PANEL})(path).content.widgets[index].model.sharedModel.getSource()",
            [self.path, index])

    def editor(self, index: int):
        """The CodeMirror editor of cell ``index`` in the page."""
        return self.page.locator(".jp-NotebookPanel:not(.lm-mod-hidden) .jp-Notebook .jp-Cell") \
            .nth(index).locator(".cm-content")

    def count(self, index: int) -> int:
        """Cell ``index``'s execution count (-1 before it has run, or while it runs)."""
        return self.page.evaluate(
            f"([path, i]) => ({_PANEL})(path).content.widgets[i].model.executionCount ?? -1",
            [self.path, index])

    def verdict(self, index: int, mark: str, after: int = -1, timeout: float = 120_000) -> str:
        """The verdict box cell ``index`` shows once a run newer than execution count ``after``
        has finished; fails with its traceback, or if its first line does not start with ``mark``."""
        handle = self.page.wait_for_function(
            f"""([path, index, after]) => {{
                const cell = ({_PANEL})(path).content.widgets[index];
                const count = cell.model.executionCount;
                if (count === null || count <= after) return false;  // not (re)run yet, or running
                const error = cell.node.querySelector("[data-mime-type='application/vnd.jupyter.error']");
                if (error) return 'ERROR ' + error.textContent;
                const box = cell.node.querySelector('.jp-OutputArea-output .cl-verdict');
                return box ? box.innerText : 'NO VERDICT ' + cell.node.innerText;
            }}""", arg=[self.path, index, after], timeout=timeout)
        text = handle.json_value()
        assert text.startswith(mark), f"cell {index} of {self.path} should show {mark}:\n{text[-3000:]}"
        return text

    def check_cell(self, nth: int) -> int:
        """The check below the nth exercise: the next code cell."""
        return self.exercises[nth] + 1

    def solution(self, nth: int) -> str:
        return _solution(self.lesson, nth)


def _open_student(open_notebook, lesson: str) -> Exercises:
    return Exercises(open_notebook(f"notebooks/{lesson}"))


def _not_done_then_pass(ex: Exercises, nths: list[int], note) -> None:
    """Run up to the last of the exercises' checks: each says "not done yet"; then set the
    solutions, run them and their checks again: each verdict turns to a pass."""
    checks = [ex.check_cell(n) for n in nths]
    ex.run_up_to(checks[-1])
    for check in checks:
        before = ex.verdict(check, TODO)
        assert "not done yet" in before.splitlines()[0], before
        assert ex.page.evaluate(  # the amber box of "not done yet", not the red one of a wrong answer
            f"([path, i]) => getComputedStyle(({_PANEL})(path).content.widgets[i].node"
            ".querySelector('.cl-verdict')).borderLeftColor", [ex.path, check]) == "rgb(249, 168, 37)"
    counts = [ex.count(check) for check in checks]
    for n, check in zip(nths, checks):
        ex.set_source(ex.exercises[n], ex.solution(n))
        ex.run(ex.exercises[n])
        ex.run(check)
    for check, count in zip(checks, counts):
        after = ex.verdict(check, PASS, after=count)
        assert "not done yet" not in after
        assert ex.page.evaluate(
            f"([path, i]) => getComputedStyle(({_PANEL})(path).content.widgets[i].node"
            ".querySelector('.cl-verdict')).borderLeftColor", [ex.path, check]) == "rgb(46, 125, 50)"
        note(f"{ex.lesson}: cell {check}'s check turned from not done to {after.splitlines()[0]!r}")
    assert ex.nb.errors() == []


def test_lesson_01_reward_model_check_turns_green(open_notebook, note):
    """Lesson 01: the reward-model check below the editor, then the model built in the cell."""
    ex = _open_student(open_notebook, "01_model_the_rewards.ipynb")
    assert "your code" in ex.source(ex.exercises[0]), "not the student version"
    _not_done_then_pass(ex, [0], note)
    # The page's run built the model in the kernel (not only a box in the page).
    assert ex.nb.kernel("print(bool(cl.lessons.check_reward_model(my_model)))").strip() == "True"


def test_lesson_03_learning_loop_check_turns_green(open_notebook, note):
    """Lesson 03: the Q-update and the learning loop (learn, walk) the student writes."""
    ex = _open_student(open_notebook, "03_q_learning.ipynb")
    assert "NotImplementedError" in ex.source(ex.exercises[1]), "not the student version"
    _not_done_then_pass(ex, [0, 1], note)  # both exercises above the loop's check


def test_lesson_04_starting_value_typed_turns_green(open_notebook, note):
    """Lesson 04: the starting value (optimistic initial values), typed with the keyboard."""
    ex = _open_student(open_notebook, "04_exploration.ipynb")
    exercise = ex.exercises[1]
    check = ex.check_cell(1)
    assert ex.source(exercise) == "my_initial = ..."
    assert "check_initial_value" in ex.source(check)
    # The first code cell (the imports), then the exercise and its check: the cells between
    # (sweeps over 100 seeds) are not needed by this check.
    ex.run(1)
    ex.run(exercise)
    ex.run(check)
    before = ex.verdict(check, TODO)
    assert "not done yet" in before.splitlines()[0], before
    count = ex.count(check)
    answer = ex.solution(1)
    assert re.fullmatch(r"my_initial = \d+", answer), answer
    editor = ex.editor(exercise)
    editor.click()
    ex.page.keyboard.press("ControlOrMeta+a")
    ex.page.keyboard.type(answer)
    ex.page.wait_for_function(
        f"([path, i, want]) => ({_PANEL})(path).content.widgets[i].model.sharedModel.getSource() === want",
        arg=[ex.path, exercise, answer])
    ex.page.keyboard.press("Shift+Enter")  # runs the exercise, moves to the check
    ex.page.wait_for_function(f"([path, i]) => ({_PANEL})(path).content.activeCellIndex === i",
                              arg=[ex.path, check])
    ex.page.keyboard.press("Shift+Enter")  # runs the check
    after = ex.verdict(check, PASS, after=count)
    assert f"starting at {answer.split()[-1]}" in after, after
    note(f"{ex.lesson}: the typed starting value's check: {after.splitlines()[0]!r}")
    assert ex.nb.errors() == []


def test_lesson_04_epsilon_greedy_check_turns_green(open_notebook, note):
    """Lesson 04's first exercise: the ε-greedy choice the student writes."""
    ex = _open_student(open_notebook, "04_exploration.ipynb")
    assert "NotImplementedError" in ex.source(ex.exercises[0]), "not the student version"
    _not_done_then_pass(ex, [0], note)
