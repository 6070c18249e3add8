"""A virtual crawler robot: the firmware's behaviour on a real serial device or TCP port.

Classes without a robot still exercise the whole real path: the same driver,
the same bytes, a real pseudo-terminal or socket. Start one in a terminal::

    python -m crawlerlib.robot.virtual                 # prints e.g. /dev/pts/5
    python -m crawlerlib.robot.virtual --tcp 5000      # socket://127.0.0.1:5000

or in Python (tests, notebooks)::

    with VirtualRobot(move_time=0) as robot:        # a pty on Linux/macOS, else TCP
        env = cl.CrawlerRobot(robot.url)

The robot answers the protocol byte for byte (:mod:`crawlerlib.robot.protocol`),
backed by a world: by default a :class:`~crawlerlib.worlds.crawler.CrawlerSim`
(with its noise and surface options), or any grid environment you pass (for
example ``cl.recorded_robot()``). A walk takes ``move_time`` seconds, like the
servos of the paper's robot (about 0.1 s). Faults can be injected to test a
driver, or to show a class why robust code matters: a dropped reply, a
corrupted byte, a delay, garbage, a torn frame, a disconnect.

Firmware behaviour (also what docs/protocol.md asks of a new firmware):

* every complete command gets exactly one reply ``[type][3][x][y][reward]``
  whose type echoes the command;
* ``WALK_AND_RETURN`` moves one joint (a move past a limit, or an action byte
  above 3, moves nothing) and replies with the new position and the ticks
  counted during the move, clamped to −128..127;
* ``GET_CURRENT_STATE`` and ``SET_SERVO_POSITION`` reply with the position and reward 0;
* bytes that cannot start a command are dropped, and a command left
  incomplete for ``frame_timeout`` seconds is forgotten;
* protocol v2 too, frame by frame: a hello ``30 01 02`` is answered, an
  ``A5`` frame is checked (CRC, type, length) and answered in v2 with its seq,
  or with a NAK (``v1_only=True`` turns this off, like the paper's robot).
"""

from __future__ import annotations

import argparse
import os
import select
import socket
import sys
import threading
import time
from dataclasses import dataclass

from crawlerlib._validate import check_choice, check_int, check_number
from crawlerlib.robot import protocol
from crawlerlib.robot.protocol import BadFrame, Command, FrameParser, Hello

FAULTS = ("drop", "corrupt", "delay", "garbage", "torn", "disconnect", "late")
TRANSPORTS = ("pty", "tcp")


@dataclass
class LogEntry:
    """What the virtual robot did for one command (its own record, to check a driver against)."""

    time: float
    command: str
    action: int | None
    before: tuple[int, int]
    after: tuple[int, int]
    reward: int
    fault: str | None = None


@dataclass
class Fault:
    """A fault waiting for the next reply to ``command`` (``None``: to any command)."""

    kind: str
    count: int = 1
    command: int | None = None
    byte: int = 2
    value: int | None = None
    seconds: float = 0.5
    data: bytes = b"\x55\xaa\x03\x07\xfe\x00\x13"
    keep: int = 2
    before_move: bool = False
    fix_crc: bool = False

    def matches(self, kind: int) -> bool:
        return self.command is None or self.command == kind

    def damage(self, reply: bytes, previous: bytes) -> bytes:
        """The bytes sent instead of ``reply`` (``previous``: the reply sent before it).

        ``delay``, ``drop`` and ``disconnect`` are timing and transport matters
        for the server; here they send the reply unchanged (or nothing).
        """
        if self.kind == "drop" or self.kind == "disconnect":
            return b""
        if self.kind == "corrupt":
            damaged = bytearray(reply)
            if self.byte < len(damaged):
                damaged[self.byte] = damaged[self.byte] ^ 1 if self.value is None else self.value
            if self.fix_crc and damaged and damaged[0] == protocol.V2_SYNC:
                damaged[-1] = protocol.crc8(bytes(damaged[1:-1]))
            return bytes(damaged)
        if self.kind == "garbage":
            return self.data + reply
        if self.kind == "torn":
            return reply[:self.keep]
        if self.kind == "late":
            return previous + reply
        return reply


class Firmware:
    """The robot's firmware as pure logic: a command in, the reply bytes out.

    Args:
        world: the body: a grid environment with ``rows``, ``cols``, ``valid``,
            ``state``, ``reset`` and ``step`` (CrawlerSim, GridWorld, ...).
        start: the joints' position at power-on (default: the world's start cell).
        seed: seed for the world's noise.
    """

    def __init__(self, world, *, start: object = None, seed: int | None = None) -> None:
        self.world = world
        if world.rows > 255 or world.cols > 255:
            raise ValueError(f"a robot's grid must fit the protocol's bytes (at most 255 × 255), "
                             f"got {world.rows} × {world.cols}")
        world.reset(seed=seed, options=None if start is None else {"start": start})
        self.servos: tuple[int, ...] | None = None

    @property
    def cell(self) -> tuple[int, int]:
        """The joints' position ``(row, col)``."""
        return divmod(int(self.world.state), self.world.cols)

    def execute(self, command: Command | Hello | BadFrame) -> tuple[bytes, LogEntry | None]:
        """Carry out one request; return the reply frame (in the request's framing) and a log entry.

        A HELLO is answered with the version the robot speaks (no log entry); a
        damaged or unknown v2 frame with a NAK; an impossible move or an action
        byte above 3 moves nothing: v1 replies with the unchanged position and
        reward 0, v2 with NAK 0x04.
        """
        if isinstance(command, Hello):
            if command.version < 1:
                return b"", None
            return protocol.hello_frame(min(command.version, protocol.HIGHEST_VERSION)), None
        before = self.cell
        if isinstance(command, BadFrame):
            entry = LogEntry(time.monotonic(), f"NAK {protocol.NAK_MEANINGS[command.code]}", None,
                             before, before, 0)
            return protocol.nak_frame(command.seq, command.code), entry
        reward = 0
        action = None
        possible = True
        if command.type == protocol.WALK_AND_RETURN:
            action = command.action
            possible = action < 4 and bool(self.world.valid[self.world.state, action])
            if possible:
                reward = protocol.clamp_reward(self.world.step(action)[1])
        elif command.type == protocol.SET_SERVO_POSITION:
            self.servos = command.servos
        row, col = self.cell
        entry = LogEntry(time.monotonic(), command.name, action, before, (row, col), reward)
        if command.version == 1:
            return protocol.reply_frame(command.type, col, row, reward), entry
        if not possible:
            return protocol.nak_frame(command.seq, protocol.NAK_IMPOSSIBLE_MOVE), entry
        return protocol.v2_reply_frame(command.seq, command.type, col, row, reward), entry


def default_world(*, noise: float = 0.0, surface: str = "tar", seed: int | None = None,
                  invert_encoder: bool = False):
    """The virtual robot's default body: the simulated crawler (CrawlerSim)."""
    from crawlerlib.worlds.crawler import CrawlerSim

    return CrawlerSim(noise=noise, surface=surface, invert_encoder=invert_encoder, seed=seed)


class VirtualRobot:
    """A firmware-like robot served on a pseudo-terminal or a TCP port, in a background thread.

    Args:
        world: the body (default: ``CrawlerSim(noise=noise, surface=surface, seed=seed)``).
        transport: ``"pty"`` (a real serial device such as /dev/pts/5; Linux and
            macOS) or ``"tcp"`` (``socket://host:port``); default: a pty where
            there are ptys, else TCP.
        host, port: where to listen for ``"tcp"`` (port 0: any free port).
        move_time: seconds a walk takes (the hardware: about 0.1; tests: 0).
        noise, surface, invert_encoder: options of the default CrawlerSim.
        seed: seed of the world's noise.
        start: the joints' position at power-on.
        boot_time: seconds the firmware ignores commands after starting, after
            a TCP client connects, or after :meth:`reboot` (an Arduino restarting
            when its port opens).
        banner: bytes sent once the boot is over (e.g. ``b"crawler ready\\r\\n"``).
        link: for ``"pty"``: also make this symlink to the device, so the name
            stays the same when a ``disconnect`` fault replaces the pty.
        frame_timeout: seconds after which a half-received command is forgotten.
        v1_only: speak only protocol v1, like the paper's robot (no HELLO reply,
            v2 frames are noise): to test a driver's fallback.
    """

    def __init__(self, world=None, *, transport: str | None = None, host: str = "127.0.0.1",
                 port: int = 0, move_time: float = 0.1, noise: float = 0.0,
                 surface: str = "tar", invert_encoder: bool = False, seed: int | None = None,
                 start: object = None, boot_time: float = 0.0, banner: bytes = b"",
                 link: str | os.PathLike | None = None, frame_timeout: float = 0.1,
                 v1_only: bool = False) -> None:
        if transport is None:
            transport = "pty" if os.name == "posix" else "tcp"
        self.transport = check_choice("transport", transport, TRANSPORTS)
        if transport == "pty" and os.name != "posix":
            raise ValueError("transport='pty' needs Linux or macOS; use transport='tcp' here")
        self.move_time = check_number("move_time", move_time, 0, 60)
        self.boot_time = check_number("boot_time", boot_time, 0, 60)
        self.frame_timeout = check_number("frame_timeout", frame_timeout, 0, 60, low_open=True)
        self.banner = bytes(banner)
        self.host, self.port = host, check_int("port", port, 0, 65535)
        self.link = None if link is None else os.fspath(link)
        if world is None:
            world = default_world(noise=noise, surface=surface, seed=seed,
                                  invert_encoder=invert_encoder)
        self.firmware = Firmware(world, start=start, seed=seed)
        self.log: list[LogEntry] = []
        self.connections = 0
        self.ignored_bytes = 0
        self._faults: list[Fault] = []
        self._lock = threading.Lock()
        self._write_lock = threading.RLock()
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        self._parser = FrameParser(v1_only=v1_only)
        self._partial_since: float | None = None
        self._previous_reply = b""
        self._conn = None  # the pty master fd or the client socket
        self._listener: socket.socket | None = None
        self._slave: int | None = None
        self.device: str | None = None
        self.error: BaseException | None = None

    # --- starting and stopping ------------------------------------------------------------

    @property
    def world(self):
        return self.firmware.world

    @property
    def url(self) -> str:
        """What to give the driver: the device path, the link, or ``socket://host:port``."""
        if self.transport == "tcp":
            return f"socket://{self.host}:{self.port}"
        return self.link or self.device

    def start(self) -> VirtualRobot:
        """Open the device or port and start answering in a background thread."""
        if self._thread is not None:
            return self
        # A socket pair wakes the server thread on stop(); select() takes sockets everywhere.
        self._wake_r, self._wake_w = socket.socketpair()
        if self.transport == "pty":
            self._open_pty()
        else:
            self._listener = socket.create_server((self.host, self.port))
            self.port = self._listener.getsockname()[1]
        self._boot()
        self._thread = threading.Thread(target=self._serve_forever, name="virtual-robot",
                                        daemon=True)
        self._thread.start()
        return self

    def stop(self) -> None:
        """Stop answering and close everything (safe to call twice)."""
        if self._thread is None:
            return
        self._stop.set()
        self._wake_w.send(b"x")
        self._thread.join(timeout=5)
        self._thread = None
        self._close_conn()
        if self._listener is not None:
            self._listener.close()
        self._wake_r.close()
        self._wake_w.close()
        if self.link and os.path.islink(self.link):
            os.unlink(self.link)

    def __enter__(self) -> VirtualRobot:
        return self.start()

    def __exit__(self, *exc) -> None:
        self.stop()

    def reboot(self) -> None:
        """Restart the firmware: it ignores commands for ``boot_time``, then sends the banner."""
        with self._lock:
            self._boot()

    # --- faults and raw bytes -------------------------------------------------------------

    def inject(self, kind: str, *, count: int = 1, command: int | None = None, **options) -> Fault:
        """Make the next ``count`` replies (to ``command``, default any) go wrong.

        Args:
            kind: ``"drop"`` (no reply), ``"corrupt"`` (``byte`` 0–7 of the reply
                set to ``value``; default: its lowest bit flipped; a v1 reply
                has bytes 0–4; ``fix_crc=True`` recomputes a v2 reply's CRC, so
                the damage passes the CRC: a wrong seq, say), ``"delay"`` (reply
                ``seconds`` late), ``"garbage"`` (``data`` sent before the
                reply), ``"torn"`` (only the first ``keep`` bytes sent), ``"late"``
                (the previous reply sent again just before this one: a late,
                out-of-order reply) or ``"disconnect"`` (the connection drops
                instead of the reply; ``before_move=True``: before the robot moves).
            count: how many replies in a row.
            command: ``protocol.WALK_AND_RETURN``, ``protocol.GET_CURRENT_STATE``, ... or ``None``.
        """
        check_choice("kind", kind, FAULTS)
        allowed = ("byte", "value", "seconds", "data", "keep", "before_move", "fix_crc")
        unknown = sorted(set(options) - set(allowed))
        if unknown:
            raise ValueError(f"unknown fault option(s) {', '.join(unknown)}; "
                             f"the options are {', '.join(allowed)}")
        fault = Fault(kind, check_int("count", count, 1), command, **options)
        check_int("byte", fault.byte, 0, protocol.V2_REPLY_SIZE - 1)
        if fault.value is not None:
            check_int("value", fault.value, 0, 255)
        check_number("seconds", fault.seconds, 0, 60)
        check_int("keep", fault.keep, 0, protocol.V2_REPLY_SIZE - 1)
        with self._lock:
            self._faults.append(fault)
        return fault

    def clear_faults(self) -> None:
        with self._lock:
            self._faults.clear()

    def send_raw(self, data: bytes) -> None:
        """Put bytes on the line now, unasked (noise, a boot message)."""
        with self._lock:
            self._send(bytes(data))

    def _take_fault(self, kind: int) -> Fault | None:
        with self._lock:
            for fault in self._faults:
                if fault.matches(kind):
                    fault.count -= 1
                    if fault.count == 0:
                        self._faults.remove(fault)
                    return fault
        return None

    # --- the server loop ------------------------------------------------------------------

    def _serve_forever(self) -> None:
        try:
            while not self._stop.is_set():
                self._serve_once()
        except Exception as error:  # keep it visible to tests and the command line
            self.error = error
            raise

    def _serve_once(self) -> None:
        waiting = self._conn if self._conn is not None else self._listener
        readable, _, _ = select.select([waiting, self._wake_r], [], [], 0.02)
        if self._wake_r in readable:
            self._wake_r.recv(64)
        now = time.monotonic()
        with self._lock:
            if self._banner_due and now >= self._booted_at:
                self._banner_due = False
                self._send(self.banner)
        if self._partial_since is not None and now - self._partial_since > self.frame_timeout:
            self._parser.discard_partial()
            self._partial_since = None
        if waiting not in readable or self._stop.is_set():
            return
        if self._conn is None:
            self._conn, _ = self._listener.accept()
            self._conn.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
            self.connections += 1
            with self._lock:
                self._boot()
            return
        data = self._receive()
        if data is None:
            return
        if time.monotonic() < self._booted_at:
            self.ignored_bytes += len(data)
            return
        for command in self._parser.feed(data):
            self._execute(command)
            if self._conn is None:
                break
        self._partial_since = time.monotonic() if self._parser.buffer else None

    def _execute(self, command: Command | Hello | BadFrame) -> None:
        fault = self._take_fault(command.type) if isinstance(command, Command) else None
        if fault is not None and fault.kind == "disconnect" and fault.before_move:
            self.log.append(LogEntry(time.monotonic(), command.name, None, self.firmware.cell,
                                     self.firmware.cell, 0, "disconnect"))
            self._disconnect()
            return
        reply, entry = self.firmware.execute(command)
        if getattr(command, "type", None) == protocol.WALK_AND_RETURN and self.move_time:
            self._stop.wait(self.move_time)
        if entry is not None:
            entry.fault = None if fault is None else fault.kind
            self.log.append(entry)
        previous, self._previous_reply = self._previous_reply, reply
        if fault is not None and fault.kind == "delay":
            self._stop.wait(fault.seconds)
        if fault is not None and fault.kind == "disconnect":
            self._disconnect()
            return
        self._send(reply if fault is None else fault.damage(reply, previous))

    # --- the transport --------------------------------------------------------------------

    def _boot(self) -> None:
        self._booted_at = time.monotonic() + self.boot_time
        self._banner_due = bool(self.banner)
        self._parser.discard_partial()

    def _open_pty(self) -> None:
        import tty

        master, slave = os.openpty()
        tty.setraw(master)
        # Keeping our own slave fd open means the master never sees a hang-up when
        # the driver closes the port, so the same device can be opened again.
        self._conn, self._slave = master, slave
        self.device = os.ttyname(slave)
        self.connections += 1
        if self.link:
            tmp = f"{self.link}.{os.getpid()}.tmp"
            os.symlink(self.device, tmp)
            os.replace(tmp, self.link)

    def _receive(self) -> bytes | None:
        try:
            if self.transport == "pty":
                return os.read(self._conn, 4096)
            data = self._conn.recv(4096)
        except OSError:
            data = b""
        if not data:  # the TCP client went away: wait for the next one
            self._close_conn()
            return None
        return data

    def _send(self, data: bytes) -> None:
        with self._write_lock:
            if not data or self._conn is None:
                return
            try:
                if self.transport == "pty":
                    view = memoryview(data)
                    while view:
                        view = view[os.write(self._conn, view):]
                else:
                    self._conn.sendall(data)
            except OSError:
                self._close_conn()

    def _disconnect(self) -> None:
        """Drop the line: close the connection (a pty is replaced by a new one).

        The new pty (and the link to it) exists before the old one closes, as
        if the robot's USB adapter had been re-plugged at once.
        """
        with self._write_lock:
            if self.transport == "pty":
                old = self._conn, self._slave
                self._open_pty()
                self._boot()
                for fd in old:
                    os.close(fd)
            else:
                self._close_locked()

    def _close_conn(self) -> None:
        with self._write_lock:
            self._close_locked()

    def _close_locked(self) -> None:
        if self._conn is None:
            return
        if self.transport == "pty":
            os.close(self._conn)
            os.close(self._slave)
            self._slave = None
        else:
            try:
                self._conn.shutdown(socket.SHUT_RDWR)
            except OSError:
                pass
            self._conn.close()
        self._conn = None
        self._parser.discard_partial()

    def __repr__(self) -> str:
        return f"VirtualRobot({self.url!r}, move_time={self.move_time:g})"


# --- command line -----------------------------------------------------------------------------

def main(argv: list[str] | None = None) -> int:
    """``python -m crawlerlib.robot.virtual``: serve a virtual robot until Ctrl+C."""
    parser = argparse.ArgumentParser(
        prog="python -m crawlerlib.robot.virtual",
        description="A virtual crawler robot that answers the serial protocol on a "
                    "pseudo-terminal (default on Linux/macOS) or a TCP port.")
    parser.add_argument("--tcp", type=int, metavar="PORT",
                        help="serve on socket://HOST:PORT instead of a pty (0: any free port)")
    parser.add_argument("--host", default="127.0.0.1",
                        help="address to listen on with --tcp (0.0.0.0 shares it on the network)")
    parser.add_argument("--link", help="with a pty: also create this symlink to the device")
    parser.add_argument("--move-time", type=float, default=0.1,
                        help="seconds one move takes (default 0.1, like the servos)")
    parser.add_argument("--noise", type=float, default=0.0, help="reward noise in ticks")
    parser.add_argument("--surface", default="tar", help="tar or grass")
    parser.add_argument("--invert-encoder", action="store_true", help="negate the rewards")
    parser.add_argument("--recorded", action="store_true",
                        help="use the rewards recorded from the paper's robot instead of CrawlerSim")
    parser.add_argument("--start", help="the joints' cell at power-on, e.g. A0")
    parser.add_argument("--seed", type=int, help="seed of the reward noise")
    parser.add_argument("--boot-time", type=float, default=0.0,
                        help="seconds to ignore commands after a start or connect (an Arduino)")
    parser.add_argument("--v1-only", action="store_true",
                        help="speak only protocol v1, like the paper's robot (no hello reply)")
    parser.add_argument("--verbose", action="store_true", help="print every command")
    args = parser.parse_args(argv)
    if args.recorded:
        dropped = [flag for flag, given in (("--noise", args.noise != 0.0),
                                            ("--surface", args.surface != "tar"),
                                            ("--invert-encoder", args.invert_encoder)) if given]
        if dropped:
            parser.error(f"--recorded plays back the paper's recorded rewards, which have no "
                         f"noise, surface or encoder option: leave out {', '.join(dropped)}, or "
                         f"leave out --recorded to use CrawlerSim with them")
    transport = "tcp" if args.tcp is not None or os.name != "posix" else "pty"
    try:
        world = None
        if args.recorded:
            from crawlerlib.worlds.recorded import recorded_robot

            world = recorded_robot()
        robot = VirtualRobot(world, transport=transport, host=args.host, port=args.tcp or 0,
                             move_time=args.move_time, noise=args.noise, surface=args.surface,
                             invert_encoder=args.invert_encoder, seed=args.seed,
                             start=args.start, boot_time=args.boot_time, link=args.link,
                             v1_only=args.v1_only)
    except ValueError as error:
        parser.error(str(error))
    with robot:
        print(f"Virtual crawler robot on {robot.url}  (Ctrl+C stops)", flush=True)
        print(f"  in Python: env = cl.CrawlerRobot({robot.url!r})", flush=True)
        shown = 0
        try:
            while robot.error is None:
                time.sleep(0.2)
                if args.verbose:
                    for entry in robot.log[shown:]:
                        print(_describe(entry, robot.world), flush=True)
                    shown = len(robot.log)
        except KeyboardInterrupt:
            print("stopped", flush=True)
    if robot.error is not None:
        print(f"the virtual robot failed: {robot.error}", file=sys.stderr)
        return 1
    return 0


def _describe(entry: LogEntry, world) -> str:
    from crawlerlib.worlds.labels import cell_label

    move = "" if entry.action is None else f" {protocol.ACTION_NAMES.get(entry.action, entry.action)}"
    fault = f"  [{entry.fault}]" if entry.fault else ""
    return (f"{entry.command}{move}: {cell_label(*entry.before)} → {cell_label(*entry.after)}, "
            f"reward {entry.reward:+d}{fault}")


if __name__ == "__main__":
    sys.exit(main())
