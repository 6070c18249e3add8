"""The background runner: learning in a thread, so the notebook stays responsive.

A blocking loop in a cell cannot see slider changes (the kernel handles widget
messages only between cells), so the dashboard learns in a background
``threading.Thread``: the kernel stays free, sliders and buttons act while the
robot learns. The runner

- calls ``step()`` in a loop, at most ``speed`` steps per second (``None``: as
  fast as possible);
- calls ``frame()`` (the redraw) at most ``fps`` times per second, driven by
  the clock and not by the steps, so a fast learner skips frames instead of
  flooding the front end (the Jupyter server drops messages beyond 1000/s);
- catches every error of a step, pauses and hands the error to ``on_error``
  (the dashboard's status line) instead of dying silently on stderr;
- registers itself under a ``name``: a new runner of the same name stops the
  old one, so re-running a notebook cell never leaves two learners running;
- runs one loop in one thread for its whole life, whatever threads call
  ``start``, ``pause`` and ``stop`` in whatever order; ``pause`` and ``stop``
  return whether they are done, and :attr:`Runner.state` says ``"pausing"`` or
  ``"stopping"`` while a slow step (a robot's move) still runs.

:class:`Throttle` is the small clock the runner uses to decide when to redraw;
the editor uses it too.
"""

from __future__ import annotations

import threading
import time
import traceback
import weakref
from collections.abc import Callable

from crawlerlib._validate import check_number

#: ``speed`` meaning "as fast as possible".
FASTEST = None


class Throttle:
    """Says "now" at most ``fps`` times a second.

    Example::

        throttle = Throttle(20)
        if throttle.ready():
            redraw()
    """

    def __init__(self, fps: float = 20.0) -> None:
        self.interval = 1.0 / check_number("fps", fps, 0, 60, low_open=True)
        self._last = -float("inf")

    def ready(self, now: float | None = None) -> bool:
        now = time.monotonic() if now is None else now
        if now - self._last >= self.interval:
            self._last = now
            return True
        return False

    def reset(self) -> None:
        """Make the next :meth:`ready` say yes."""
        self._last = -float("inf")


class Runner:
    """Runs ``step()`` in a background thread with a speed limit and a throttled redraw.

    Args:
        step: called once per step; returning ``False`` means "finished" (the runner pauses).
        frame: the redraw, called at most ``fps`` times a second while running, and
            once more whenever the runner pauses or stops.
        on_error: called with the exception when ``step`` or ``frame`` raises; the runner
            pauses (default: print the traceback).
        on_state: called with ``"running"``, ``"pausing"``, ``"paused"``, ``"stopping"`` or
            ``"stopped"`` when that changes (``"stopped"`` only once the loop has ended).
        speed: steps per second, or ``None`` for as fast as possible.
        fps: redraws per second at most (≤ 60; the apps use 20).
        name: a new runner with the same name stops this one (re-running a cell).
    """

    _registry: dict[str, weakref.ref] = {}
    _registry_lock = threading.Lock()

    def __init__(self, step: Callable[[], object], frame: Callable[[], None] | None = None, *,
                 on_error: Callable[[BaseException], None] | None = None,
                 on_state: Callable[[str], None] | None = None,
                 speed: float | None = FASTEST, fps: float = 20.0, name: str | None = None) -> None:
        self._step = step
        self._frame = frame or (lambda: None)
        self._on_error = on_error or (lambda error: traceback.print_exception(error))
        self._on_state = on_state or (lambda state: None)
        self.speed = speed
        self.throttle = Throttle(fps)
        self.steps = 0
        self.error: BaseException | None = None
        self._control = threading.RLock()  # start, pause and stop, one at a time
        self._go = threading.Event()      # set: run; clear: paused
        self._quit = threading.Event()    # set: the thread is to end
        self._thread: threading.Thread | None = None
        self._idle = threading.Event()    # set while no step is in progress
        self._idle.set()
        self._reported = "paused"
        self.name = name
        if name is not None:
            with Runner._registry_lock:
                previous = Runner._registry.get(name)
                Runner._registry[name] = weakref.ref(self)
            previous = previous() if previous is not None else None
            if previous is not None and previous is not self:
                previous.stop()

    # --- settings -------------------------------------------------------------------------

    @property
    def speed(self) -> float | None:
        """Steps per second (``None``: as fast as possible); may change while running."""
        return self._speed

    @speed.setter
    def speed(self, value: float | None) -> None:
        self._speed = None if value is None else check_number("speed", value, 0, None, low_open=True)

    @property
    def running(self) -> bool:
        return self._go.is_set() and not self._quit.is_set()

    @property
    def stopped(self) -> bool:
        """The loop has ended for good (not only been asked to)."""
        return self._quit.is_set() and (self._thread is None or not self._thread.is_alive())

    @property
    def state(self) -> str:
        """``"running"``, ``"pausing"`` (a step still runs), ``"paused"``, ``"stopping"`` or ``"stopped"``."""
        if self._quit.is_set():
            return "stopped" if self.stopped else "stopping"
        if self._go.is_set():
            return "running"
        return "paused" if self._idle.is_set() else "pausing"

    def _report(self, state: str) -> None:
        """Tell ``on_state`` about a new state (once per change)."""
        with self._control:
            if state == self._reported:
                return
            self._reported = state
        self._on_state(state)

    # --- control (safe from any thread) ---------------------------------------------------

    def start(self) -> None:
        """Start stepping in the background (or resume after a pause).

        Any number of threads may call it at once: there is only ever one loop.
        """
        with self._control:
            if self._quit.is_set():
                raise RuntimeError("this runner was stopped; make a new one")
            self.error = None
            if self._thread is None:  # one thread for the runner's whole life
                self._thread = threading.Thread(target=self._loop,
                                                name=f"crawlerlib-{self.name or 'runner'}", daemon=True)
                self._thread.start()
            self._go.set()
        self._report("running")

    def pause(self, wait: bool = True, timeout: float = 5.0) -> bool:
        """Stop stepping after the current step.

        Args:
            wait: wait (at most ``timeout`` seconds) for a step in progress to end.
            timeout: seconds to wait.

        Returns:
            Whether no step is in progress now. ``False`` means "pausing": the step
            still runs, and ``on_state("paused")`` follows when it ends.
        """
        with self._control:
            if self._quit.is_set():
                return self._idle.is_set()
            self._go.clear()
        idle = self._wait_idle(timeout) if wait else self._idle.is_set()
        if not self._quit.is_set() and not self._go.is_set():
            self._report("paused" if idle else "pausing")
        return idle

    def stop(self, timeout: float = 5.0) -> bool:
        """End the thread for good (a paused or running runner alike).

        Returns:
            Whether the loop has ended. ``False`` means "stopping": a step still runs
            (waited for ``timeout`` seconds), and ``on_state("stopped")`` follows when it ends.
        """
        with self._control:
            self._quit.set()
            self._go.set()  # wake a paused loop so it can end
            thread = self._thread
        if thread is not None and thread is not threading.current_thread():
            thread.join(timeout)
        ended = self.stopped or (thread is threading.current_thread())
        self._report("stopped" if ended else "stopping")
        return ended

    @classmethod
    def stop_all(cls) -> None:
        """Stop every registered runner (e.g. before the kernel shuts down)."""
        with cls._registry_lock:
            runners = [ref() for ref in cls._registry.values()]
            cls._registry.clear()
        for runner in runners:
            if runner is not None:
                runner.stop()

    # --- the loop ---------------------------------------------------------------------------

    def _wait_idle(self, timeout: float) -> bool:
        if self._thread is threading.current_thread():
            return True  # a step pausing its own runner: it ends when it returns
        return self._idle.wait(timeout)

    def _loop(self) -> None:
        next_time = time.monotonic()
        try:
            while not self._quit.is_set():
                if not self._go.wait(0.1):
                    continue
                if self._quit.is_set():
                    break
                self._idle.clear()
                try:
                    if not self._go.is_set():  # paused between the wait and here
                        continue
                    finished = self._step() is False
                    self.steps += 1
                    if finished:
                        self._go.clear()
                except BaseException as error:  # noqa: BLE001 - every error goes to the status line
                    self.error = error
                    self._go.clear()
                    self._safe(self._on_error, error)
                finally:
                    self._idle.set()
                if not self._go.is_set():
                    if not self._quit.is_set():
                        self._report("paused")
                    self._safe(self._frame)
                elif self.throttle.ready():
                    self._safe(self._frame)
                next_time = self._wait_for_next(next_time)
            self._safe(self._frame)
        finally:
            threading.Thread(target=self._report_stopped, daemon=True).start()

    def _report_stopped(self) -> None:
        """After the loop's thread has ended: say "stopped" (from another thread, so it is true)."""
        thread = self._thread
        if thread is not None:
            thread.join()
        self._report("stopped")

    def _wait_for_next(self, next_time: float) -> float:
        """Sleep until the next step is due; without a speed limit, don't sleep."""
        speed = self._speed
        if speed is None:
            return time.monotonic()
        now = time.monotonic()
        next_time = max(next_time + 1.0 / speed, now - 0.5)  # never catch up more than half a second
        while now < next_time and self._go.is_set() and not self._quit.is_set():
            time.sleep(min(next_time - now, 0.05))  # short naps so pause/stop act at once
            now = time.monotonic()
        return next_time

    def _safe(self, callback, *args) -> None:
        try:
            callback(*args)
        except Exception as error:  # noqa: BLE001 - a broken redraw must not kill the runner
            if callback is not self._on_error:
                self.error = error
                try:
                    self._on_error(error)
                except Exception:  # noqa: BLE001
                    traceback.print_exc()
            else:
                traceback.print_exc()

    def __repr__(self) -> str:
        return f"Runner({self.name!r}, {self.state}, {self.steps} steps)"
