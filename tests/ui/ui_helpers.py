"""Helpers the dashboard and runner tests share."""

from __future__ import annotations

import time

#: The virtual robot of the dashboards under test: its default (noisy) recorded robot, no move
#: time, on a local socket, with short timeouts.
FAST_ROBOT = {"move_time": 0, "transport": "tcp", "timeout": 0.5, "startup_timeout": 1.0}


def wait_for(condition, timeout: float = 10.0, poll: float = 0.01) -> None:
    """Wait until ``condition()`` is true, or fail the test after ``timeout`` seconds."""
    end = time.monotonic() + timeout
    while not condition():
        if time.monotonic() > end:
            raise AssertionError("timed out")
        time.sleep(poll)
