"""How a check shows its verdict: HTML in a notebook, plain text elsewhere, and a record for grading.

A check's feedback is one display bundle with three forms of the same verdict:

- ``text/plain``: what a terminal, nbval and a plain ``python`` session show;
- ``text/html``: a coloured box in a notebook (green ✓, red ✗, amber …), the
  first line in bold, long lines wrapped between words;
- ``application/vnd.crawlerlib.verdict+json``: ``{"exercise", "passed",
  "message"}``, which the teacher's grading report reads from an executed
  notebook (:mod:`crawlerlib.lessons.grading`).

Checks give hints before answers: the expected answer of an exercise is shown
only after :data:`REVEAL_AFTER` wrong tries of that exercise in this session
(never for design tasks, which have many right answers). The tries are counted
per exercise in :data:`TRIES`.
"""

from __future__ import annotations

import html
from collections import Counter

PASS, FAIL, TODO = "✓", "✗", "…"

#: The display mimetype of a verdict (read by the grading report).
VERDICT_MIMETYPE = "application/vnd.crawlerlib.verdict+json"

#: Wrong tries of an exercise before its check shows the expected answer.
REVEAL_AFTER = 3

#: Wrong tries per exercise in this session ("01.reward_model": 2, ...).
TRIES: Counter = Counter()

_COLOURS = {PASS: ("#1b5e20", "#e8f5e9", "#2e7d32"), FAIL: ("#b71c1c", "#ffebee", "#c62828"),
            TODO: ("#6d4c00", "#fff8e1", "#f9a825")}


def forget_tries() -> None:
    """Start counting wrong tries afresh (for tests, or a new class)."""
    TRIES.clear()


def reveal_note(exercise: str) -> str:
    """The line that tells a student when the answer will be shown."""
    left = REVEAL_AFTER - TRIES[exercise]
    return (f"(wrong tries so far: {TRIES[exercise]}; the expected answer is shown after "
            f"{left} more)" if left > 0 else "")


class Verdict:
    """What a check returns: true when the exercise is right.

    It behaves like ``True``/``False`` (``if check(...)``, ``bool(...)``, ``== True``)
    and shows nothing when it is a cell's last value, because the check has already
    displayed it. ``str(verdict)`` is the plain-text feedback.

    Attributes:
        exercise: ``"<lesson>.<name>"``, e.g. ``"03.q_update"``.
        passed: whether the exercise is right.
        message: the feedback as plain text (its first line starts with ✓, ✗ or …).
    """

    __slots__ = ("exercise", "passed", "message")

    def __init__(self, passed: bool, exercise: str = "", message: str = "") -> None:
        self.passed = bool(passed)
        self.exercise = exercise
        self.message = message

    def __bool__(self) -> bool:
        return self.passed

    def __eq__(self, other) -> bool:
        return self.passed == bool(other) if isinstance(other, (bool, Verdict)) else NotImplemented

    def __hash__(self) -> int:
        return hash(self.passed)

    def __repr__(self) -> str:
        return f"Verdict(passed={self.passed}, exercise={self.exercise!r})"

    def __str__(self) -> str:
        return self.message

    def _ipython_display_(self) -> None:
        """Nothing to show: the check has displayed the verdict already."""

    def bundle(self) -> dict:
        """The display bundle: plain text, HTML and the grading record."""
        return {"text/plain": self.message, "text/html": to_html(self.message),
                VERDICT_MIMETYPE: {"exercise": self.exercise, "passed": self.passed,
                                   "message": self.message}}


def to_html(message: str) -> str:
    """The verdict as a coloured box: bold first line, the rest wrapped between words."""
    lines = message.splitlines() or [""]
    mark = lines[0][:1] if lines[0][:1] in _COLOURS else TODO
    ink, paper, edge = _COLOURS[mark]
    head = f'<div style="font-weight:bold;color:{ink}">{html.escape(lines[0])}</div>'
    body = "".join(f'<div style="padding-left:1.2em;text-indent:-0.6em">{html.escape(x.strip()) or "&nbsp;"}'
                   "</div>" for x in lines[1:])
    return (f'<div class="cl-verdict" style="border-left:4px solid {edge};background:{paper};'
            'padding:6px 10px;margin:4px 0;font-family:system-ui,-apple-system,Segoe UI,sans-serif;'
            'line-height:1.4;white-space:normal;overflow-wrap:normal;word-break:normal;'
            f'max-width:60em">{head}{body}</div>')


def show(verdict: Verdict) -> Verdict:
    """Display ``verdict`` (HTML in a notebook, text elsewhere) and return it."""
    try:
        from IPython import get_ipython
        shell = get_ipython()
    except ImportError:  # pragma: no cover - IPython comes with Jupyter
        shell = None
    if shell is None or not hasattr(shell, "kernel"):
        print(verdict.message)
    else:
        from IPython.display import display

        display(verdict.bundle(), raw=True)
    return verdict
