"""The background runner: speed limit, redraw throttle, errors, pause, stop and the registry."""

import threading
import time

import pytest
from ui_helpers import wait_for

from crawlerlib.ui.runner import Runner, Throttle

pytestmark = pytest.mark.timeout(30)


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


class SlowStartThread(threading.Thread):
    """A thread that takes a moment to start: it widens the window between "no thread yet" and
    "a thread runs", where an unguarded start() let a second caller make a second loop."""

    def start(self):
        time.sleep(0.05)
        super().start()


class Watch:
    """A step that records who calls it and how many calls overlap."""

    def __init__(self, pause=0.0):
        self.lock = threading.Lock()
        self.active = 0
        self.most = 0
        self.threads = set()
        self.pause = pause

    def __call__(self):
        with self.lock:
            self.active += 1
            self.most = max(self.most, self.active)
            self.threads.add(threading.get_ident())
        time.sleep(self.pause)
        with self.lock:
            self.active -= 1


def test_four_threads_starting_together_start_one_loop(monkeypatch):
    import crawlerlib.ui.runner as runner_module

    monkeypatch.setattr(runner_module.threading, "Thread", SlowStartThread)
    watch = Watch(pause=0.001)
    runner = Runner(watch)
    barrier = threading.Barrier(4)

    def start():
        barrier.wait()
        runner.start()

    callers = [threading.Thread.__mro__[1](target=start) for _ in range(4)]
    for caller in callers:
        caller.start()
    for caller in callers:
        caller.join()
    wait_for(lambda: runner.steps >= 20)
    assert len(watch.threads) == 1 and watch.most == 1
    assert runner.stop() is True


def test_stop_reports_whether_the_loop_ended():
    inside, release = threading.Event(), threading.Event()
    states = []

    def step():
        inside.set()
        release.wait(5)

    runner = Runner(step, on_state=states.append)
    runner.start()
    assert inside.wait(2)
    assert runner.stop(timeout=0.1) is False  # a step still runs: not stopped yet
    assert runner.state == "stopping" and not runner.stopped and states[-1] == "stopping"
    release.set()
    wait_for(lambda: runner.stopped)
    assert runner.state == "stopped" and states[-1] == "stopped"
    assert runner.stop() is True  # and now it says so


def test_pause_reports_whether_the_step_has_ended():
    inside, release = threading.Event(), threading.Event()
    states = []

    def step():
        inside.set()
        release.wait(5)

    runner = Runner(step, on_state=states.append)
    runner.start()
    assert inside.wait(2)
    assert runner.pause(timeout=0.1) is False
    assert runner.state == "pausing" and states[-1] == "pausing"
    release.set()
    wait_for(lambda: runner.state == "paused")
    assert states[-1] == "paused"
    assert runner.pause() is True
    assert runner.stop() is True


@pytest.mark.parametrize("seed", range(3))
def test_any_interleaving_of_start_pause_and_stop_runs_one_loop(seed):
    import random

    watch = Watch(pause=0.0005)
    runner = Runner(watch)
    errors = []

    def click(k):
        rng = random.Random(seed * 100 + k)
        for _ in range(60):
            choice = rng.random()
            try:
                if choice < 0.5:
                    runner.start()
                elif choice < 0.9:
                    assert runner.pause(wait=rng.random() < 0.5, timeout=1.0) in (True, False)
                elif choice < 0.93:
                    runner.stop()
            except RuntimeError as error:  # start after a stop
                if "stopped" not in str(error):
                    errors.append(error)
            except BaseException as error:  # noqa: BLE001
                errors.append(error)
            time.sleep(rng.random() * 0.002)

    callers = [threading.Thread(target=click, args=(k,)) for k in range(6)]
    for caller in callers:
        caller.start()
    for caller in callers:
        caller.join()
    # At most one loop: never two steps at once, never two stepping threads. (Whether any
    # step ran at all depends on how the clicks fell; on a busy machine maybe none did.)
    assert errors == [] and watch.most <= 1 and len(watch.threads) <= 1
    assert runner.stop() is True
