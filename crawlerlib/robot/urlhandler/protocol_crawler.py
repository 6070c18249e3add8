"""``crawler://``: a pyserial port whose other end is a virtual robot in this Python process.

No thread, no pseudo-terminal, no socket: a ``write`` hands the bytes to the
robot's firmware (:class:`~crawlerlib.robot.core.RobotCore`), and a ``read``
runs it up to now, sleeping only while a reply is not due yet (a servo's move
time, an injected delay). The driver's unit tests run on it; ptys and sockets
are for the end-to-end tests. Like pyserial's own ``loop://``.

URLs:

* ``crawler://NAME``: the running ``VirtualRobot(transport="crawler")`` of
  that name (``robot.url``), so a test can inject faults and read its log.
  One connection at a time, like a serial device opened exclusively.
* ``crawler://`` or ``crawler://?option=value&...``: a new robot of its own for
  this connection, with :class:`~crawlerlib.robot.virtual.VirtualRobot`'s
  options ``move_time``, ``noise``, ``seed``, ``start``, ``sim`` (a file saved
  with ``CrawlerSim.save``), ``v1_only`` (``1``/``0``) and ``boot_time``.
"""

from __future__ import annotations

import errno
import time
from urllib.parse import parse_qs, urlsplit

from serial.serialutil import PortNotOpenError, SerialBase, SerialException

#: The longest one sleep inside ``read`` (so a fault injected meanwhile is seen soon).
_NAP = 0.01
_OPTIONS = {"move_time": float, "noise": float, "seed": int, "start": str, "sim": str,
            "v1_only": lambda text: text.strip().lower() in ("1", "true", "yes"),
            "boot_time": float}


class Serial(SerialBase):
    """A serial port to a virtual robot in this process (see the module docstring)."""

    def __init__(self, *args, **kwargs) -> None:
        self._core = None
        self._own_robot = None
        self._rx = bytearray()
        self._lost = False
        super().__init__(*args, **kwargs)

    # --- opening ----------------------------------------------------------------------------

    def open(self) -> None:
        if self.is_open:
            raise SerialException("Port is already open.")
        if self._port is None:
            raise SerialException("Port must be configured before it can be used.")
        self._core, self._own_robot = _resolve(self._port)
        if not self._core.attach(self):
            self._core = None
            raise SerialException(errno.EBUSY, f"could not exclusively lock port {self._port}: "
                                               f"another connection has it open")
        self._rx.clear()
        self._lost = False
        self.is_open = True

    def close(self) -> None:
        if self.is_open:
            self.is_open = False
            if self._core is not None:
                self._core.detach(self)
            if self._own_robot is not None:
                self._own_robot.stop()
        super().close()

    def _reconfigure_port(self) -> None:
        """The line's settings change nothing in-process (the robot is 19,200 baud 8N1 anyway)."""

    # --- bytes ------------------------------------------------------------------------------

    def _pull(self) -> None:
        data, drop = self._core.pull(time.monotonic())
        self._rx += data
        if drop:
            self._lost = True
            self._core.detach(self)

    def _check(self) -> None:
        if not self.is_open:
            raise PortNotOpenError()

    @property
    def in_waiting(self) -> int:
        self._check()
        self._pull()
        if self._lost and not self._rx:
            raise SerialException(f"{self._port}: the virtual robot dropped the line")
        return len(self._rx)

    def read(self, size: int = 1) -> bytes:
        self._check()
        timeout = self._timeout
        deadline = None if timeout is None else time.monotonic() + timeout
        while True:
            self._pull()
            now = time.monotonic()
            if len(self._rx) >= size or self._lost or (deadline is not None and now >= deadline):
                break
            due = self._core.next_event(now)
            until = deadline if due is None else (due if deadline is None else min(due, deadline))
            time.sleep(_NAP if until is None else min(_NAP, max(0.0, until - now)))
        data = bytes(self._rx[:size])
        del self._rx[:size]
        if not data and self._lost and size:
            raise SerialException(f"{self._port}: the virtual robot dropped the line")
        return data

    def write(self, data) -> int:
        self._check()
        if self._lost:
            raise SerialException(f"{self._port}: the virtual robot dropped the line")
        data = bytes(data)
        self._core.feed(data, time.monotonic())
        return len(data)

    def reset_input_buffer(self) -> None:
        self._check()
        self._pull()
        self._rx.clear()

    def reset_output_buffer(self) -> None:
        self._check()

    @property
    def out_waiting(self) -> int:
        return 0

    # modem lines: a virtual robot has none to set
    def _update_break_state(self) -> None: ...
    def _update_rts_state(self) -> None: ...
    def _update_dtr_state(self) -> None: ...

    @property
    def cts(self) -> bool:
        return True

    @property
    def dsr(self) -> bool:
        return True

    @property
    def ri(self) -> bool:
        return False

    @property
    def cd(self) -> bool:
        return True


def _resolve(url: str):
    """``(core, own_robot)``: the named robot's core, or a new robot's for this connection."""
    from crawlerlib.robot.serving import find_robot
    from crawlerlib.robot.virtual import VirtualRobot

    parts = urlsplit(url)
    if parts.scheme.lower() != "crawler":
        raise SerialException(f"expected a URL like crawler://NAME or crawler://?move_time=0, "
                              f"got {url!r}")
    if parts.netloc:
        if parts.query:
            raise SerialException(f"{url}: options go with a new robot (crawler://?...), not "
                                  f"with a running one (crawler://{parts.netloc})")
        core = find_robot(parts.netloc)
        if core is None:
            raise SerialException(errno.ENOENT, f"no such file: no virtual robot called "
                                                f"{parts.netloc!r} runs in this Python process "
                                                f"(start one with VirtualRobot(transport="
                                                f"'crawler'), whose .url to use)")
        return core, None
    options = {}
    for name, values in parse_qs(parts.query, keep_blank_values=True).items():
        if name not in _OPTIONS:
            raise SerialException(f"{url}: unknown option {name!r}; the options are "
                                  f"{', '.join(_OPTIONS)}")
        try:
            options[name] = _OPTIONS[name](values[-1])
        except ValueError:
            raise SerialException(f"{url}: {name}={values[-1]!r} is not a valid value") from None
    try:
        robot = VirtualRobot(transport="crawler", **options).start()
    except (ValueError, OSError) as error:
        raise SerialException(f"{url}: {error}") from None
    return robot.core, robot
