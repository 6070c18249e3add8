"""The background runner: speed limit, redraw throttle, errors, pause, stop and the registry."""

import threading
import time

import pytest

from crawlerlib.ui.runner import Runner, Throttle

pytestmark = pytest.mark.timeout(30)


def wait_for(condition, timeout=5.0):
    end = time.monotonic() + timeout
    while not condition():
        if time.monotonic() > end:
            raise AssertionError("timed out")
        time.sleep(0.005)


def test_throttle_says_yes_at_most_fps_times_a_second():
    throttle = Throttle(20)
    answers = [throttle.ready(now=t / 1000) for t in range(0, 1000)]  # every millisecond for 1 s
    assert sum(answers) == 20
    with pytest.raises(ValueError, match="fps"):
        Throttle(0)


def test_steps_run_in_the_background_and_frames_are_throttled():
    steps, frames = [], []
    runner = Runner(lambda: steps.append(1), lambda: frames.append(time.monotonic()), fps=20)
    runner.start()
    time.sleep(0.5)
    runner.pause()
    taken = len(steps)
    assert taken > 100  # fast steps ...
    assert len(frames) <= 0.5 * 20 + 3  # ... but at most 20 frames a second (+ the pause's frame)
    time.sleep(0.1)
    assert len(steps) == taken  # paused means paused
    runner.stop()
    assert runner.stopped and not runner.running


def test_speed_limit():
    steps = []
    runner = Runner(lambda: steps.append(time.monotonic()), speed=20)
    runner.start()
    time.sleep(0.5)
    runner.stop()
    assert 5 <= len(steps) <= 13
    runner = Runner(lambda: None, speed=5)
    runner.speed = None
    assert runner.speed is None
    with pytest.raises(ValueError, match="speed"):
        runner.speed = -1


def test_an_error_pauses_and_is_reported_not_lost():
    errors, states = [], []

    def step():
        raise ZeroDivisionError("boom")

    runner = Runner(step, on_error=errors.append, on_state=states.append)
    runner.start()
    wait_for(lambda: errors)
    assert isinstance(errors[0], ZeroDivisionError) and runner.error is errors[0]
    wait_for(lambda: not runner.running)
    assert states[:2] == ["running", "paused"]
    runner.start()  # it may run again once the cause is fixed
    wait_for(lambda: len(errors) == 2)
    runner.stop()


def test_a_broken_redraw_does_not_stop_learning():
    steps, errors = [], []

    def frame():
        raise RuntimeError("bad drawing")

    runner = Runner(lambda: steps.append(1), frame, on_error=errors.append)
    runner.start()
    wait_for(lambda: errors and len(steps) > 10)
    assert runner.running
    runner.stop()


def test_returning_false_means_finished():
    count = []

    def step():
        count.append(1)
        return len(count) < 5 or False

    runner = Runner(step)
    runner.start()
    wait_for(lambda: not runner.running)
    assert len(count) == 5
    runner.stop()


def test_pause_waits_for_the_step_in_progress():
    inside = threading.Event()
    release = threading.Event()
    finished = []

    def step():
        inside.set()
        release.wait(2)
        finished.append(1)

    runner = Runner(step)
    runner.start()
    inside.wait(2)
    threading.Timer(0.1, release.set).start()
    runner.pause()  # returns only after the step has ended
    assert finished == [1]
    runner.stop()


def test_a_new_runner_with_the_same_name_stops_the_old_one():
    old = Runner(lambda: time.sleep(0.001), name="cell-7")
    old.start()
    new = Runner(lambda: None, name="cell-7")
    assert old.stopped and not new.stopped
    with pytest.raises(RuntimeError, match="stopped"):
        old.start()
    other = Runner(lambda: None, name="another")
    assert not new.stopped
    Runner.stop_all()
    assert new.stopped and other.stopped


def test_stop_ends_the_thread():
    runner = Runner(lambda: time.sleep(0.001))
    runner.start()
    thread = runner._thread
    runner.stop()
    assert not thread.is_alive()
    runner.stop()  # twice is fine
