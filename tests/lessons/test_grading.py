"""lessons.grading with a real kernel: passing, failing, raising, hanging and broken notebooks."""

from __future__ import annotations

import csv
import json

import nbformat
import pytest

from crawlerlib.lessons import grading
from crawlerlib.lessons.grading import VERDICT_MIMETYPE, grade_folder

SHOW = '''\
from IPython.display import display
def verdict(exercise, passed, message=""):
    display({"text/plain": message or exercise,
             "application/vnd.crawlerlib.verdict+json":
                 {"exercise": exercise, "passed": passed, "message": message}}, raw=True)
'''


def write(path, *cells: str) -> None:
    nb = nbformat.v4.new_notebook()
    nb.metadata["kernelspec"] = {"name": "python3", "display_name": "Python 3", "language": "python"}
    nb.cells = [nbformat.v4.new_code_cell(src) for src in cells]
    path.parent.mkdir(parents=True, exist_ok=True)
    nbformat.write(nb, path)


@pytest.fixture(scope="module")
def graded(tmp_path_factory):
    """One class's submissions, graded once (each notebook starts a kernel)."""
    folder = tmp_path_factory.mktemp("submissions")
    write(folder / "ada.ipynb", SHOW, "secret = 42",
          'verdict("03.q_update", True, "✓ q_update: correct.")',
          'verdict("03.greedy", True, "✓ greedy: correct.")')
    write(folder / "bob.ipynb", SHOW,
          'verdict("03.q_update", False, "✗ q_update: not right yet.")',
          'verdict("03.greedy", True)', 'verdict("03.greedy", False, "✗ greedy: ran again, wrong")')
    # Raises in the middle: grading goes on, so the exercise after the error still counts,
    # and the kernel is fresh (ada's `secret` is not there).
    write(folder / "cleo" / "lesson03.ipynb", SHOW, 'verdict("03.q_update", True)',
          "1 / 0", 'verdict("03.greedy", "secret" not in globals())')
    (folder / "dan.ipynb").write_text("this is not a notebook", "utf-8")
    (folder / ".ipynb_checkpoints").mkdir()
    write(folder / ".ipynb_checkpoints" / "ada-checkpoint.ipynb", "raise SystemExit")
    before = {p: p.read_bytes() for p in folder.rglob("*") if p.is_file()}
    report = grade_folder(folder, timeout=120)
    return folder, report, before


def test_one_row_per_student_notebook_with_every_exercise(graded):
    _, report, _ = graded
    assert [r["student"] for r in report.rows] == ["ada", "bob", "cleo/lesson03", "dan"]
    assert report.exercises == ["03.greedy", "03.q_update"]
    rows = {r["student"]: r for r in report.rows}
    assert rows["ada"] | {"seconds": 0} == {"student": "ada", "status": "ok", "passed": 2, "exercises": 2,
                                            "03.greedy": 1, "03.q_update": 1, "problem": "", "seconds": 0}
    # A verdict shown twice for one exercise passes only if both passed.
    assert (rows["bob"]["03.q_update"], rows["bob"]["03.greedy"], rows["bob"]["passed"]) == (0, 0, 0)
    assert rows["bob"]["status"] == "ok"
    assert report.submissions[1].messages["03.greedy"] == "✗ greedy: ran again, wrong"


def test_a_raising_cell_is_reported_and_later_exercises_still_count(graded):
    _, report, _ = graded
    cleo = report.rows[2]
    assert cleo["status"] == grading.ERRORS
    assert cleo["problem"] == "1 cell raised: cell 3: ZeroDivisionError: division by zero"
    assert (cleo["03.q_update"], cleo["03.greedy"], cleo["passed"]) == (1, 1, 2), \
        "the exercise after the error counts, and the kernel did not keep ada's variables"


def test_a_file_that_is_not_a_notebook_is_a_row_not_a_crash(graded):
    _, report, _ = graded
    dan = report.rows[3]
    assert dan["status"] == grading.UNREADABLE and dan["problem"]
    assert (dan["03.q_update"], dan["03.greedy"], dan["passed"]) == ("", "", 0)


def test_grading_changes_no_submitted_file(graded):
    folder, _, before = graded
    after = {p: p.read_bytes() for p in folder.rglob("*") if p.is_file()}
    assert after == before


def test_csv_and_text_report(graded, tmp_path):
    _, report, _ = graded
    path = report.write_csv(tmp_path / "grades.csv")
    with open(path, newline="", encoding="utf-8") as f:
        table = list(csv.DictReader(f))
    assert list(table[0]) == ["student", "status", "passed", "exercises", "03.greedy", "03.q_update",
                              "problem", "seconds"]
    assert [(r["student"], r["passed"], r["03.greedy"], r["03.q_update"]) for r in table] == [
        ("ada", "2", "1", "1"), ("bob", "0", "0", "0"), ("cleo/lesson03", "2", "1", "1"),
        ("dan", "0", "", "")]
    text = str(report).splitlines()
    assert text[0].split() == ["student", "passed", "1", "2", "status"]
    assert text[1].split()[:4] == ["ada", "2/2", "✓", "✓"]
    assert text[2].split()[:4] == ["bob", "0/2", "✗", "✗"]
    assert text[4].split()[:4] == ["dan", "0/2", "–", "–"]
    assert "exercises: 1 = 03.greedy, 2 = 03.q_update" in text
    assert "120 s per notebook" in text[-1]


def test_a_stub_left_is_shown_as_not_done_yet(tmp_path):
    """The lesson check's own "not done yet" (…) for a stub: shown apart from a wrong answer."""
    write(tmp_path / "hal.ipynb", "import crawlerlib as cl",
          "def state_index(row, col, rows, cols):\n    raise NotImplementedError",
          "cl.lessons.check_state_index(state_index)")
    report = grade_folder(tmp_path, timeout=120)
    (row,) = report.rows
    assert row["status"] == "ok" and row["passed"] == 0 and list(row.values())[4] == 0
    assert str(report).splitlines()[1].split()[:3] == ["hal", "0/1", "…"]


def test_a_hanging_notebook_is_stopped_at_the_time_limit(tmp_path):
    write(tmp_path / "eve.ipynb", SHOW, 'verdict("03.q_update", True)',
          "import time\nwhile True:\n    time.sleep(0.1)", 'verdict("03.greedy", True)')
    report = grade_folder(tmp_path, timeout=30)
    (row,) = report.rows
    assert row["status"] == grading.TIMED_OUT
    assert "30 s" in row["problem"]
    assert row["03.q_update"] == 1 and "03.greedy" not in row, "verdicts before the hang count"
    assert 30 <= row["seconds"] < 120


def test_the_real_lesson_check_is_read(tmp_path):
    """The lessons' own check (its display bundle), not just a hand-made one."""
    write(tmp_path / "fay.ipynb", "import crawlerlib as cl",
          "cl.lessons.check_state_index(lambda row, col, rows, cols: row * cols + col)",
          "cl.lessons.check_state_index(lambda row, col, rows, cols: col * rows + row)")
    (row,) = grade_folder(tmp_path, timeout=120).rows
    assert row["status"] == "ok", row["problem"]
    assert row["exercises"] == 1 and row["passed"] == 0, "right once, then wrong: not passed"
    assert [key for key in row if key.startswith("00.")] == list(row)[4:5], "lesson 00's exercise"


def test_the_mimetype_is_the_one_the_checks_display():
    from crawlerlib.lessons import verdicts

    assert VERDICT_MIMETYPE == verdicts.VERDICT_MIMETYPE


@pytest.mark.parametrize("timeout", [0, -1, float("nan"), float("inf"), "300", True])
def test_a_wrong_timeout_is_named(tmp_path, timeout):
    write(tmp_path / "a.ipynb", "1")
    with pytest.raises(ValueError, match="timeout must be a positive number of seconds"):
        grade_folder(tmp_path, timeout=timeout)


def test_a_missing_kernel_is_named(tmp_path):
    write(tmp_path / "a.ipynb", "1")
    with pytest.raises(ValueError, match=r"kernel_name must be an installed Jupyter kernel, got 'nope' "
                                         r"\(installed: .*python3"):
        grade_folder(tmp_path, kernel_name="nope")


def test_a_wrong_folder_is_named(tmp_path):
    with pytest.raises(ValueError, match="folder must be a folder"):
        grade_folder(tmp_path / "missing")
    (tmp_path / "notes.txt").write_text("x")
    with pytest.raises(ValueError, match="holds no notebooks"):
        grade_folder(tmp_path)


def test_malformed_verdict_records_are_ignored(tmp_path):
    nb = nbformat.v4.new_notebook()
    outputs = [nbformat.v4.new_output("display_data", data={VERDICT_MIMETYPE: record})
               for record in ({"exercise": "x.a", "passed": "yes"}, {"passed": True}, [1],
                              json.dumps({"exercise": "x.b", "passed": True}))]
    nb.cells = [nbformat.v4.new_code_cell("", outputs=outputs)]
    submission = grading.Submission("s", tmp_path / "s.ipynb")
    grading._collect(nb, submission)
    assert submission.verdicts == {"x.b": True}


def test_a_notebook_that_kills_its_kernel_is_reported(tmp_path):
    write(tmp_path / "gus.ipynb", SHOW, 'verdict("03.q_update", True)', "import os\nos._exit(1)",
          'verdict("03.greedy", True)')
    (row,) = grade_folder(tmp_path, timeout=120).rows
    assert row["status"] == grading.KERNEL_DIED
    assert row["03.q_update"] == 1 and "03.greedy" not in row
