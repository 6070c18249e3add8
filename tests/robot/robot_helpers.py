"""Constants and helpers shared by the robot tests (the fixtures are in conftest.py)."""

from __future__ import annotations

TIMEOUT = 0.5
#: What a deadline may overrun by: one read poll plus scheduling on a busy machine.
SLACK = 0.25


def walks(virtual) -> list:
    """The virtual robot's log entries of executed walks."""
    return [e for e in virtual.log if e.command == "WALK_AND_RETURN"]


class RFC2217Bridge:
    """A robot shared over the network: an RFC 2217 server in front of a serial device.

    Built from pyserial's own server side (``serial.rfc2217.PortManager``), like
    pyserial's example ``rfc2217_server.py``: one client, bytes pumped both ways.
    """

    def __init__(self, device: str):
        import socket
        import threading

        import serial

        self.serial = serial.serial_for_url(device, baudrate=19200, timeout=0.05)
        self.listener = socket.create_server(("127.0.0.1", 0))
        self.url = f"rfc2217://127.0.0.1:{self.listener.getsockname()[1]}"
        self.stopped = threading.Event()
        self.lock = threading.Lock()
        self.thread = threading.Thread(target=self._serve, daemon=True)
        self.thread.start()

    def write(self, data: bytes) -> None:  # PortManager's connection interface
        with self.lock:
            self.client.sendall(data)

    def _serve(self) -> None:
        import threading

        import serial.rfc2217

        self.client, _ = self.listener.accept()
        self.manager = serial.rfc2217.PortManager(self.serial, self)
        threading.Thread(target=self._to_network, daemon=True).start()
        while not self.stopped.is_set():
            try:
                data = self.client.recv(1024)
            except OSError:
                return
            if not data:
                return
            self.serial.write(b"".join(self.manager.filter(data)))

    def _to_network(self) -> None:
        while not self.stopped.is_set():
            try:
                data = self.serial.read(self.serial.in_waiting or 1)
                if data:
                    self.write(b"".join(self.manager.escape(data)))
            except Exception:
                return

    def close(self) -> None:
        self.stopped.set()
        self.listener.close()
        try:
            self.client.close()
        except AttributeError:
            pass
        self.serial.close()


class ScriptedRobot:
    """A TCP robot whose replies a test rewrites: ``mangle(n, reply) -> bytes`` for the n-th reply.

    It keeps the state with the virtual robot's own firmware logic, so the robot's
    true position and the reward it meant are always known (``firmware.cell``, ``sent``).
    """

    def __init__(self, world, mangle, *, start=None):
        import socket
        import threading

        from crawlerlib.robot.protocol import CommandParser
        from crawlerlib.robot.virtual import Firmware

        self.firmware = Firmware(world, start=start)
        self.mangle = mangle
        self.parser = CommandParser()
        self.sent: list[bytes] = []  # the true replies, before mangling
        self.listener = socket.create_server(("127.0.0.1", 0))
        self.url = f"socket://127.0.0.1:{self.listener.getsockname()[1]}"
        self.thread = threading.Thread(target=self._serve, daemon=True)
        self.thread.start()

    def _serve(self) -> None:
        try:
            client, _ = self.listener.accept()
        except OSError:
            return
        with client:
            while True:
                try:
                    data = client.recv(4096)
                except OSError:
                    return
                if not data:
                    return
                for command in self.parser.feed(data):
                    reply, _ = self.firmware.execute(command)
                    self.sent.append(reply)
                    client.sendall(self.mangle(len(self.sent) - 1, reply))

    def close(self) -> None:
        self.listener.close()
        self.thread.join(timeout=5)


def random_steps(env, n: int, seed: int = 0) -> list[tuple]:
    """``n`` random possible steps: (cell before, action, reward as int, cell after) each."""
    import numpy as np

    rng = np.random.default_rng(seed)
    steps = []
    for _ in range(n):
        s = env.state
        a = int(rng.choice(np.flatnonzero(env.action_mask())))
        s2, r, *_ = env.step(a)
        steps.append((env.cell(s), a, int(r), env.cell(s2)))
    return steps


def assert_in_sync(env, virtual) -> None:
    """The driver's idea of the robot equals the robot's, and the next steps agree with its log."""
    env.reset()
    assert env.cell(env.state) == virtual.firmware.cell
    before = len(walks(virtual))
    steps = random_steps(env, 10, seed=1)
    log = [(e.before, e.action, e.reward, e.after) for e in walks(virtual)[before:]]
    assert steps == log
