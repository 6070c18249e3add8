"""Constants and helpers shared by the robot tests (the fixtures are in conftest.py)."""

from __future__ import annotations

TIMEOUT = 0.2
#: What a deadline may overrun by: one read poll plus scheduling on a busy machine.
SLACK = 0.25


def walks(virtual) -> list:
    """The virtual robot's log entries of executed walks."""
    return [e for e in virtual.log if e.command == "WALK_AND_RETURN"]
