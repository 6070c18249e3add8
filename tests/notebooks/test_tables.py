"""The lessons' printed tables: every value sits under its header."""

from __future__ import annotations

import pytest

import crawlerlib as cl


def bars(line: str) -> list[int]:
    return [i for i, ch in enumerate(line) if ch == "|"]


@pytest.fixture(scope="module")
def runs():
    return cl.batch_run(cl.recorded_robot(), "q_learning", seeds=12, steps=300, epsilon=[0.0, 0.2],
                        initial=60.0, track_gait=True)


@pytest.mark.parametrize("by", [None, "epsilon"])
@pytest.mark.parametrize("show_gait", [False, True])
def test_sweep_table_columns_line_up_with_their_header(runs, by, show_gait):
    lines = cl.lessons.sweep_table(runs, by=by, show_gait=show_gait).splitlines()
    head, rule, *rows = lines
    assert set(rule) == {"-"} and len(rule) == len(head)
    rows = [r for r in rows if "most common gait" not in r]
    assert len(rows) == (1 if by is None else 2)
    for row in rows:
        assert bars(row) == bars(head), f"\n{head}\n{row}"
        assert len(row) == len(head)


def test_sweep_table_values_are_under_the_right_header(runs):
    """The share of runs with the best gait is printed under 'best gait' (it was two columns off)."""
    table = cl.lessons.sweep_table(runs, by="epsilon")
    head, _, *rows = table.splitlines()
    names = [c.strip() for c in head.split("|")]
    for row in rows:
        cells = dict(zip(names, (c.strip() for c in row.split("|"))))
        assert cells["runs"] == "12"
        assert cells["best gait"].endswith("%)") and cells["forward"].endswith("%")
        assert cells["steps at best"].endswith("%")
        float(cells["gait/step"]), float(cells["last 100 steps"])


def test_the_gait_line_is_indented_past_the_first_column(runs):
    lines = cl.lessons.sweep_table(runs, by="epsilon", show_gait=True).splitlines()
    first_bar = bars(lines[0])[0]
    gait_lines = [line for line in lines if "most common gait" in line]
    assert len(gait_lines) == 2
    assert all(line.index("most common gait") > first_bar for line in gait_lines)
