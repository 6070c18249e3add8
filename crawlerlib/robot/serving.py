"""How a virtual robot reaches a driver: a pseudo-terminal, a TCP port, or in-process.

Each transport is one class around the same :class:`~crawlerlib.robot.core.RobotCore`
(the firmware with its clock), so no code switches on the kind of line:

* :class:`PtyServer`: a real serial device (``/dev/pts/5``), served by a thread;
* :class:`TcpServer`: ``socket://host:port``, one client at a time, served by a thread;
* :class:`InProcess`: ``crawler://NAME``, no thread, no file descriptor: the
  driver's own reads run the firmware (pyserial URL handler in
  :mod:`crawlerlib.robot.urlhandler`). For fast, steady unit tests.
"""

from __future__ import annotations

import itertools
import os
import select
import socket
import threading
import time
import weakref

from crawlerlib.robot.core import RobotCore
from crawlerlib.robot.protocol import BUSY_NOTICE

#: The most a server thread sleeps without looking at its line.
_POLL = 0.05
#: The longest a refused TCP client stays connected.
_LINGER = 2.0


class _ThreadServer:
    """A server thread that moves bytes between one line and the core."""

    def __init__(self, core: RobotCore, on_error) -> None:
        self.core = core
        self._on_error = on_error
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        self._write_lock = threading.RLock()
        self.connections = 0

    def start(self) -> None:
        # A socket pair wakes the thread (stop, bytes to send); select() takes sockets everywhere.
        self._stop.clear()
        self._wake_r, self._wake_w = socket.socketpair()
        self._open()
        self._thread = threading.Thread(target=self._serve_forever, name="virtual-robot",
                                        daemon=True)
        self._thread.start()

    def stop(self) -> None:
        if self._thread is None:
            return
        self._stop.set()
        self.wake()
        self._thread.join(timeout=5)
        self._thread = None
        self._close()
        self._wake_r.close()
        self._wake_w.close()

    def wake(self) -> None:
        try:
            self._wake_w.send(b"x")
        except OSError:  # stopped already
            pass

    def _serve_forever(self) -> None:
        try:
            while not self._stop.is_set():
                self._serve_once()
        except Exception as error:  # keep it visible to tests and the command line
            self._on_error(error)
            raise

    def _serve_once(self) -> None:
        now = time.monotonic()
        wait = _POLL
        due = self.core.next_event(now)
        if due is not None:
            wait = min(wait, max(0.0, due - now))
        readable, _, _ = select.select([self._wake_r, *self._readables()], [], [], wait)
        if self._wake_r in readable:
            self._wake_r.recv(64)
        if self._stop.is_set():
            return
        self._handle(readable)
        data, drop = self.core.pull()
        if data:
            self._send(data)
        if drop:
            self._drop_line()

    # implemented by each transport
    def _open(self) -> None: ...
    def _close(self) -> None: ...
    def _readables(self) -> list: ...
    def _handle(self, readable: list) -> None: ...
    def _send(self, data: bytes) -> None: ...
    def _drop_line(self) -> None: ...


class PtyServer(_ThreadServer):
    """A pseudo-terminal: the driver opens ``device`` (or ``link``) like a USB adapter."""

    def __init__(self, core: RobotCore, on_error, *, link: str | None = None) -> None:
        super().__init__(core, on_error)
        self.link = link
        self.device: str | None = None
        self._master: int | None = None
        self._slave: int | None = None

    @property
    def url(self) -> str:
        return self.link or self.device

    def _open(self) -> None:
        import tty

        master, slave = os.openpty()
        tty.setraw(master)
        # Keeping our own slave fd open means the master never sees a hang-up when
        # the driver closes the port, so the same device can be opened again.
        self._master, self._slave = master, slave
        self.device = os.ttyname(slave)
        self.connections += 1
        if self.link:
            tmp = f"{self.link}.{os.getpid()}.tmp"
            os.symlink(self.device, tmp)
            os.replace(tmp, self.link)

    def _close(self) -> None:
        with self._write_lock:
            for fd in (self._master, self._slave):
                if fd is not None:
                    os.close(fd)
            self._master = self._slave = None
        if self.link and os.path.islink(self.link):
            os.unlink(self.link)

    def _readables(self) -> list:
        return [self._master]

    def _handle(self, readable: list) -> None:
        if self._master in readable:
            try:
                data = os.read(self._master, 4096)
            except OSError:
                return
            self.core.feed(data)

    def _send(self, data: bytes) -> None:
        with self._write_lock:
            view = memoryview(data)
            try:
                while view:
                    view = view[os.write(self._master, view):]
            except OSError:
                pass

    def _drop_line(self) -> None:
        """As if the USB adapter were re-plugged at once: a new pty (and link) before the old closes."""
        with self._write_lock:
            old = self._master, self._slave
            self._open()
            self.core.boot()
            for fd in old:
                os.close(fd)


class TcpServer(_ThreadServer):
    """``socket://host:port``: one client at a time; a second one is told the robot is busy.

    A client that leaves is noticed (end of stream) before the next is taken,
    and a new client finds a freshly booted firmware with nothing left over
    from the last one.
    """

    def __init__(self, core: RobotCore, on_error, *, host: str = "127.0.0.1",
                 port: int = 0) -> None:
        super().__init__(core, on_error)
        self.host, self.port = host, port
        self.refused = 0
        self._listener: socket.socket | None = None
        self._conn: socket.socket | None = None
        # A refused client gets the busy notice as the answer to whatever it sends first (pyserial
        # throws away what arrives while a port opens) and stays connected until it hangs up, at
        # most _LINGER s (pyserial drops the data of a read that meets the end of the stream).
        self._refused: dict[socket.socket, float] = {}

    @property
    def url(self) -> str:
        return f"socket://{self.host}:{self.port}"

    def _open(self) -> None:
        self._listener = socket.create_server((self.host, self.port))
        self.port = self._listener.getsockname()[1]

    def _close(self) -> None:
        self._close_client()
        for conn in self._refused:
            conn.close()
        self._refused.clear()
        if self._listener is not None:
            self._listener.close()
            self._listener = None

    def _readables(self) -> list:
        return ([self._listener] + ([self._conn] if self._conn is not None else [])
                + list(self._refused))

    def _handle(self, readable: list) -> None:
        now = time.monotonic()
        for conn, until in list(self._refused.items()):
            if conn in readable:
                try:
                    asked = conn.recv(4096)
                    if asked:  # its first request is answered with the notice
                        conn.sendall(BUSY_NOTICE)
                except OSError:
                    asked = b""
                if not asked:
                    until = now  # it hung up
            if now >= until:
                del self._refused[conn]
                conn.close()
        # The client first: a client that has just left is noticed before the next is taken.
        if self._conn is not None and self._conn in readable:
            try:
                data = self._conn.recv(4096)
            except OSError:
                data = b""
            if data:
                self.core.feed(data)
            else:
                self._close_client()
        if self._listener in readable:
            self._accept()

    def _accept(self) -> None:
        try:
            conn, _ = self._listener.accept()
        except OSError:
            return
        if self._conn is not None:
            self.refused += 1
            self._refused[conn] = time.monotonic() + _LINGER
            return
        conn.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
        self._conn = conn
        self.connections += 1
        self.core.boot()  # a fresh connection: nothing left over from the last client

    def _send(self, data: bytes) -> None:
        with self._write_lock:
            if self._conn is None:
                return
            try:
                self._conn.sendall(data)
            except OSError:
                self._close_client()

    def _drop_line(self) -> None:
        self._close_client()

    def _close_client(self) -> None:
        with self._write_lock:
            if self._conn is None:
                return
            try:
                self._conn.shutdown(socket.SHUT_RDWR)
            except OSError:
                pass
            self._conn.close()
            self._conn = None
            self.core.line_dropped()


#: The robots that ``crawler://NAME`` can reach, by name (only while they run).
_REGISTRY: weakref.WeakValueDictionary[str, RobotCore] = weakref.WeakValueDictionary()
_NAMES = itertools.count(1)


class InProcess:
    """``crawler://NAME``: the core is reached through pyserial in this Python process.

    No thread and no file descriptor: each read of the driver runs the
    firmware up to now (see :mod:`crawlerlib.robot.urlhandler`).
    """

    def __init__(self, core: RobotCore, on_error=None, *, name: str | None = None) -> None:
        self.core = core
        self.name = name or f"robot{next(_NAMES)}"
        self.connections = 0
        core.on_attach = self._attached

    @property
    def url(self) -> str:
        return f"crawler://{self.name}"

    def _attached(self) -> None:
        self.connections += 1

    def start(self) -> None:
        if self.name in _REGISTRY:
            raise ValueError(f"a virtual robot named {self.name!r} runs already in this process; "
                             f"choose another name")
        _REGISTRY[self.name] = self.core

    def stop(self) -> None:
        if _REGISTRY.get(self.name) is self.core:
            del _REGISTRY[self.name]
        self.core.detach_all()

    def wake(self) -> None:
        """Nothing to wake: the driver's next read runs the firmware."""


def find_robot(name: str) -> RobotCore | None:
    """The running in-process robot called ``name`` (``crawler://name``), or ``None``."""
    return _REGISTRY.get(name)
