"""A teacher's grading report: run each submitted notebook headless, collect the checks' verdicts.

    report = grade_folder("submissions/", timeout=300)
    print(report)                  # a table: one line per student notebook
    report.write_csv("grades.csv") # the same, for a spreadsheet

or, from a terminal, ``python -m crawlerlib grade submissions/ --csv grades.csv``.

**Grading runs the students' code.** Every notebook is executed from top to bottom
with nbclient, in a fresh Python kernel of its own (never the teacher's kernel or its
state), with the permissions of the account that grades: a notebook can read and
write whatever that account can. Grade in an account or a container that holds
nothing else of value.

What is collected: every lesson check displays its verdict as a bundle with the
mimetype :data:`VERDICT_MIMETYPE` (``{"exercise", "passed", "message"}``, see
:mod:`crawlerlib.lessons.verdicts`). An exercise counts as passed when each verdict
shown for it passed; one whose check never ran is "not reached". Grading trusts
those records: a student who knows the format can display a fake one, so read a
surprising notebook yourself.

What is not fatal: a cell that raises (grading goes on with the next cell, so later
exercises still count), a notebook that runs longer than ``timeout`` seconds in all
(its kernel is stopped; verdicts shown before count), a kernel that dies, a file
that is not a notebook. Each is reported in that student's row.
"""

from __future__ import annotations

import csv
import io
import json
import math
import time
from dataclasses import dataclass, field
from pathlib import Path

#: The display mimetype of a check's verdict (crawlerlib.lessons.verdicts shows it).
VERDICT_MIMETYPE = "application/vnd.crawlerlib.verdict+json"

#: A submission's status: what happened when it ran.
OK, ERRORS, TIMED_OUT, KERNEL_DIED, UNREADABLE, FAILED = (
    "ok", "cells raised", "timed out", "kernel died", "not a notebook", "could not run")

#: How an exercise is shown in ``str(report)``; "…" is a check's "not done yet" (a stub left).
_MARKS = {True: "✓", False: "✗", None: "–"}
TODO_MARK = "…"


@dataclass
class Submission:
    """One student notebook and what grading found in it.

    Attributes:
        student: the notebook's path inside the folder, without ``.ipynb``.
        path: the notebook file.
        status: one of ``ok``, ``cells raised``, ``timed out``, ``kernel died``,
            ``not a notebook``, ``could not run``.
        verdicts: exercise → passed (True only if every verdict shown for it passed).
        messages: exercise → the last verdict's feedback text (it starts with ✓, ✗ or
            … — the check's "not done yet" for a stub the student left).
        problem: what went wrong, in one line ("" when the status is ok).
        seconds: how long it ran.
    """

    student: str
    path: Path
    status: str = OK
    verdicts: dict[str, bool] = field(default_factory=dict)
    messages: dict[str, str] = field(default_factory=dict)
    problem: str = ""
    seconds: float = 0.0


class GradeReport:
    """The verdicts of every submitted notebook: one row per student notebook.

    Attributes:
        submissions: the :class:`Submission` of each notebook, sorted by student.
        exercises: every exercise that any notebook's checks reported, sorted.
        timeout: the time limit per notebook, in seconds.
    """

    def __init__(self, submissions: list[Submission], timeout: float) -> None:
        self.submissions = sorted(submissions, key=lambda s: s.student)
        self.exercises = sorted({e for s in self.submissions for e in s.verdicts})
        self.timeout = timeout

    @property
    def rows(self) -> list[dict]:
        """One dict per student notebook: student, status, passed, exercises, one column per
        exercise (1 passed, 0 not passed, "" not reached), problem, seconds."""
        rows = []
        for s in self.submissions:
            row = {"student": s.student, "status": s.status,
                   "passed": sum(s.verdicts.get(e, False) for e in self.exercises),
                   "exercises": len(self.exercises)}
            for exercise in self.exercises:
                row[exercise] = "" if exercise not in s.verdicts else int(s.verdicts[exercise])
            row["problem"] = s.problem
            row["seconds"] = round(s.seconds, 1)
            rows.append(row)
        return rows

    def write_csv(self, path) -> Path:
        """Write :attr:`rows` as CSV (UTF-8, a header line, written atomically); returns the path."""
        from crawlerlib._files import atomic_write_text

        columns = ["student", "status", "passed", "exercises", *self.exercises, "problem", "seconds"]
        buffer = io.StringIO()
        writer = csv.DictWriter(buffer, fieldnames=columns, lineterminator="\n")
        writer.writeheader()
        writer.writerows(self.rows)
        return atomic_write_text(path, buffer.getvalue())

    def __str__(self) -> str:
        if not self.submissions:
            return "no notebooks graded"
        width = max(len("student"), *(len(s.student) for s in self.submissions))
        head = f"{'student':<{width}}  {'passed':>7}  " + " ".join(
            f"{i + 1:>2}" for i in range(len(self.exercises))) + "  status"
        lines = [head]
        for s, row in zip(self.submissions, self.rows):
            marks = " ".join(f"{_mark(s, e):>2}" for e in self.exercises)
            status = s.status + (f": {s.problem}" if s.problem else "")
            score = f"{row['passed']:>3}/{len(self.exercises):<3}"
            lines.append(f"{s.student:<{width}}  {score}  {marks}  {status}")
        if self.exercises:
            lines.append("exercises: " + ", ".join(f"{i + 1} = {e}" for i, e in enumerate(self.exercises)))
        lines.append(f"✓ passed, ✗ not passed, … not done yet, – not reached; "
                     f"time limit {self.timeout:g} s per notebook")
        return "\n".join(lines)

    def __repr__(self) -> str:
        return f"GradeReport({len(self.submissions)} notebooks, {len(self.exercises)} exercises)"


def _mark(submission: Submission, exercise: str) -> str:
    passed = submission.verdicts.get(exercise)
    if passed is False and submission.messages.get(exercise, "").startswith(TODO_MARK):
        return TODO_MARK
    return _MARKS[passed]


def grade_folder(folder, *, timeout: float = 300.0, kernel_name: str = "python3") -> GradeReport:
    """Execute every notebook in ``folder`` (and its subfolders) and collect the checks' verdicts.

    **This runs the students' code** with your permissions (see the module's docstring).
    Each notebook runs in a fresh kernel, in the notebook's folder; grading does not
    rewrite the notebooks (their code may write files, though).

    Args:
        folder: the folder of submitted notebooks (``.ipynb_checkpoints`` are skipped).
        timeout: the time limit per notebook, in seconds (all its cells together).
        kernel_name: the Jupyter kernel to run them in (this environment's Python).

    Returns:
        A :class:`GradeReport` with one row per notebook.

    Raises:
        ValueError: ``folder`` is not a folder or holds no notebook, ``timeout`` is not
            a positive number of seconds, or there is no kernel called ``kernel_name``.
    """
    folder = Path(folder)
    if not folder.is_dir():
        raise ValueError(f"folder must be a folder of submitted notebooks, got {str(folder)!r} "
                         "(no such folder)")
    if isinstance(timeout, bool) or not isinstance(timeout, (int, float)) or not math.isfinite(timeout) \
            or timeout <= 0:
        raise ValueError(f"timeout must be a positive number of seconds (per notebook), got {timeout!r}")
    _check_kernel(kernel_name)
    notebooks = sorted(p for p in folder.rglob("*.ipynb")
                       if ".ipynb_checkpoints" not in p.relative_to(folder).parts and p.is_file())
    if not notebooks:
        raise ValueError(f"folder {str(folder)!r} holds no notebooks (.ipynb files) to grade")
    return GradeReport([grade_notebook(p, folder, timeout=timeout, kernel_name=kernel_name)
                        for p in notebooks], timeout)


def _check_kernel(kernel_name: str) -> None:
    from jupyter_client.kernelspec import KernelSpecManager, NoSuchKernel

    try:
        KernelSpecManager().get_kernel_spec(kernel_name)
    except (NoSuchKernel, TypeError, ValueError):
        names = ", ".join(sorted(KernelSpecManager().find_kernel_specs())) or "none"
        raise ValueError(f"kernel_name must be an installed Jupyter kernel, got {kernel_name!r} "
                         f"(installed: {names})") from None


def grade_notebook(path: Path, folder: Path, *, timeout: float, kernel_name: str = "python3") -> Submission:
    """Run one notebook (a fresh kernel, at most ``timeout`` seconds) and read its verdicts."""
    import nbformat

    path = Path(path)
    submission = Submission(student=path.relative_to(folder).with_suffix("").as_posix(), path=path)
    try:
        nb = nbformat.read(path, as_version=4)
    except Exception as exc:  # any unreadable file is one student's problem, not the report's
        submission.status, submission.problem = UNREADABLE, _one_line(exc)
        return submission
    started = time.monotonic()
    try:
        _execute(nb, path, timeout, kernel_name)
    except Exception as exc:
        submission.status, submission.problem = _failure(exc, timeout)
    submission.seconds = time.monotonic() - started
    _collect(nb, submission)
    if submission.status == OK:
        errors = _cell_errors(nb)
        if errors:
            submission.status = ERRORS
            submission.problem = f"{len(errors)} cell{'s' if len(errors) > 1 else ''} raised: " + \
                                 "; ".join(errors[:3]) + (" …" if len(errors) > 3 else "")
    return submission


def _execute(nb, path: Path, timeout: float, kernel_name: str) -> None:
    """Run every cell; errors stay in the outputs; the whole run has ``timeout`` seconds."""
    import nbclient

    deadline = time.monotonic() + timeout

    def time_left(cell) -> int:
        return max(1, math.ceil(deadline - time.monotonic()))

    client = nbclient.NotebookClient(
        nb, timeout_func=time_left, kernel_name=kernel_name, allow_errors=True,
        interrupt_on_timeout=False, shutdown_kernel="immediate", store_widget_state=False,
        record_timing=False, resources={"metadata": {"path": str(path.parent)}})
    client.execute()


def _failure(exc: Exception, timeout: float) -> tuple[str, str]:
    import nbclient.exceptions as errors

    if isinstance(exc, errors.CellTimeoutError):
        return TIMED_OUT, f"still running after {timeout:g} s (the time limit per notebook)"
    if isinstance(exc, errors.DeadKernelError):
        return KERNEL_DIED, "the kernel died (a crash, or it ran out of memory)"
    return FAILED, _one_line(exc)


def _collect(nb, submission: Submission) -> None:
    """Read every verdict record the notebook's outputs hold."""
    for cell in nb.cells:
        for output in cell.get("outputs", []) if cell.cell_type == "code" else []:
            record = output.get("data", {}).get(VERDICT_MIMETYPE)
            if isinstance(record, str):
                try:
                    record = json.loads(record)
                except ValueError:
                    record = None
            if not (isinstance(record, dict) and isinstance(record.get("exercise"), str)
                    and record["exercise"] and isinstance(record.get("passed"), bool)):
                continue
            exercise = record["exercise"]
            submission.verdicts[exercise] = submission.verdicts.get(exercise, True) and record["passed"]
            submission.messages[exercise] = str(record.get("message", ""))


def _cell_errors(nb) -> list[str]:
    """``cell N: ErrorName: message`` for every cell whose output is an error."""
    found = []
    for number, cell in enumerate(nb.cells, start=1):
        for output in cell.get("outputs", []) if cell.cell_type == "code" else []:
            if output.get("output_type") == "error":
                found.append(_one_line(f"cell {number}: {output.get('ename')}: {output.get('evalue')}"))
    return found


def _one_line(text, limit: int = 160) -> str:
    line = " ".join(str(text).split())
    return line if len(line) <= limit else line[:limit - 1] + "…"
