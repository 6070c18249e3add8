"""Verdicts: HTML in a notebook, plain text elsewhere, a record the grader reads, and hints
before answers (the expected answer only after repeated wrong tries, never for design tasks)."""

from __future__ import annotations

import numpy as np
import pytest

import crawlerlib as cl
from crawlerlib.lessons import checks, verdicts


def wrong_state_index(row, col, rows, cols):
    return col * cols + row


def test_plain_text_outside_a_notebook(capsys):
    verdict = checks.check_state_index(lambda r, c, rows, cols: r * cols + c)
    out = capsys.readouterr().out
    assert out.startswith(checks.PASS) and out.strip() == str(verdict)
    assert verdict.exercise == "00.state_index" and verdict.passed


def test_in_a_kernel_one_bundle_with_html_and_the_grading_record(monkeypatch, capsys):
    shown = []

    class Shell:
        kernel = object()

    import IPython
    import IPython.display

    monkeypatch.setattr(IPython, "get_ipython", lambda: Shell())
    monkeypatch.setattr(IPython.display, "display", lambda obj, raw=False: shown.append((obj, raw)))
    verdict = checks.check_state_index(wrong_state_index)
    assert capsys.readouterr().out == ""                         # nothing printed twice
    (bundle, raw), = shown
    assert raw and set(bundle) == {"text/plain", "text/html", checks.VERDICT_MIMETYPE}
    assert bundle[checks.VERDICT_MIMETYPE] == {"exercise": "00.state_index", "passed": False,
                                               "message": str(verdict)}
    assert bundle["text/plain"].startswith(checks.FAIL)
    html = bundle["text/html"]
    assert "font-weight:bold" in html and "#b71c1c" in html       # a bold, red first line
    assert "white-space:normal" in html and "word-break:normal" in html   # wraps between words
    assert "&lt;" not in checks.FAIL and "<script" not in html


def test_html_escapes_what_a_student_wrote():
    html = verdicts.to_html(f"{checks.FAIL} answer: not right yet.\n  got: <script>alert(1)</script>")
    assert "<script>" not in html and "&lt;script&gt;" in html


@pytest.mark.parametrize("mark, colour", [(checks.PASS, "#1b5e20"), (checks.TODO, "#6d4c00")])
def test_each_kind_has_its_colour(mark, colour):
    assert colour in verdicts.to_html(f"{mark} x: y")


def test_the_expected_answer_only_after_repeated_wrong_tries(capsys):
    outs = []
    for _ in range(checks.REVEAL_AFTER):
        assert not checks.check_state_index(wrong_state_index)
        outs.append(capsys.readouterr().out)
    for out in outs[:-1]:
        assert "expected:" not in out and "swapped row" in out and "shown after" in out
    assert "expected:" in outs[-1] and "shown after" not in outs[-1]
    assert checks.TRIES["00.state_index"] == checks.REVEAL_AFTER


def test_not_done_yet_is_not_a_wrong_try(capsys):
    def stub(*args):
        raise NotImplementedError

    for _ in range(5):
        checks.check_state_index(stub)
    assert checks.TRIES["00.state_index"] == 0


def test_a_short_answer_is_revealed_after_repeated_tries_too(capsys):
    for _ in range(checks.REVEAL_AFTER - 1):
        checks.check_answer("near", "far", lesson="02")
        assert "expected: far" not in capsys.readouterr().out
    checks.check_answer("near", "far", lesson="02")
    assert "expected: far" in capsys.readouterr().out


def test_a_design_task_never_reveals_an_answer(capsys):
    world = cl.recorded_robot()
    for _ in range(6):
        assert not checks.check_gait([cl.Action.UP, cl.Action.RIGHT, cl.Action.DOWN, cl.Action.LEFT], world)
    out = capsys.readouterr().out
    assert "expected:" not in out and checks.TRIES["00.gait"] == 6


def test_verdict_acts_as_a_bool():
    assert verdicts.Verdict(True) == True  # noqa: E712
    assert not verdicts.Verdict(False)
    assert np.asarray([bool(verdicts.Verdict(True))]).all()
