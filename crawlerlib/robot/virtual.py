"""A virtual crawler robot: the firmware's behaviour on a serial device, a TCP port or in-process.

A class without a robot uses it as "the real robot": the same driver, the
same bytes, a real pseudo-terminal or socket. Start one in a terminal::

    python -m crawlerlib.robot.virtual                 # prints e.g. /dev/pts/5
    python -m crawlerlib.robot.virtual --tcp 5000      # socket://127.0.0.1:5000
    python -m crawlerlib.robot.virtual --sim my_robot.json   # a teacher's fitted robot

or in Python (notebooks, tests)::

    with VirtualRobot() as robot:                   # a pty on Linux/macOS, else TCP
        env = cl.CrawlerRobot(robot.url)

By default it behaves like the paper's hardware: the recorded robot's reward
table plus Gaussian encoder noise (σ 1.5 ticks), and 0.1 s per action for the
servos' move. ``noise``, ``move_time``, ``sim`` (a saved ``CrawlerSim``),
``surface`` and ``surface_change_at`` change that, or pass any grid world. The
robot answers the protocol byte for byte (:mod:`crawlerlib.robot.protocol`).
Faults can be injected to test a driver, or to show a class why robust code
matters: a dropped reply, a corrupted byte, a delay, garbage, a torn frame, a
late reply, a disconnect.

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
import sys
import time

from crawlerlib._validate import check_choice, check_int, check_number
from crawlerlib.robot import protocol
from crawlerlib.robot.core import (
    FAULTS,
    LOG_SIZE,
    Fault,
    Firmware,
    LogEntry,
    RobotCore,
    grass_rewards,
)
from crawlerlib.robot.serving import InProcess, PtyServer, TcpServer
from crawlerlib.worlds.gridworld import GridWorld
from crawlerlib.worlds.recorded import recorded_robot

__all__ = ["FAULTS", "TRANSPORTS", "Fault", "Firmware", "LogEntry", "RecordedCrawler",
           "VirtualRobot", "default_world", "main"]

TRANSPORTS = ("pty", "tcp", "crawler")


#: The encoder noise of the default virtual robot, in ticks (σ of a Gaussian).
DEFAULT_NOISE = 1.5
#: Seconds one action takes on the default virtual robot (the paper: 300 actions in 30 s).
DEFAULT_MOVE_TIME = 0.1


def default_world(*, noise: float = DEFAULT_NOISE, seed: int | None = None,
                  sim: str | os.PathLike | None = None, surface: str | None = None):
    """The virtual robot's body: the paper's robot as recorded, with encoder noise.

    Args:
        noise: σ of the Gaussian noise on every reward, in ticks (the firmware
            then rounds to whole ticks and clips to a signed byte).
        seed: seed of the noise.
        sim: a simulator saved with ``CrawlerSim.save`` (a teacher's own
            robot, e.g. fitted with ``cl.fit_crawler``) instead of the recorded table.
        surface: ``"grass"`` to start on grass (``None`` or ``"tar"``: the
            world's own ground; the recorded robot's is the lab floor).
    """
    noise = check_number("noise", noise, 0, 100)
    if surface is not None:
        check_choice("surface", surface, ("tar", "grass"))
    if sim is not None:
        from crawlerlib.worlds.crawler import CrawlerSim

        world = CrawlerSim.load(sim, noise=noise, seed=seed)
        if surface is not None:
            world.set_surface(surface)
        return world
    world = RecordedCrawler(noise=noise, seed=seed)
    if surface is not None:
        world.set_surface(surface)
    return world


class RecordedCrawler(GridWorld):
    """The recorded robot's table with a ground to change, like ``CrawlerSim.set_surface``.

    On ``"tar"`` (the lab floor of the recording) it is ``cl.recorded_robot()``;
    on ``"grass"`` the default simulator's table on grass stands in for it.
    """

    def __init__(self, *, noise: float = DEFAULT_NOISE, seed: int | None = None) -> None:
        recorded = recorded_robot(noise=noise)
        super().__init__(recorded.rows, recorded.cols, recorded.rewards, walls=recorded.walls,
                         start=recorded.start, max_steps=None,
                         reward_noise=recorded.reward_noise)
        self._tables = {"tar": recorded.rewards.copy(),
                        "grass": grass_rewards(recorded.rows, recorded.cols)}
        self._surface = "tar"
        if seed is not None:
            self.reset(seed=check_int("seed", seed, 0))

    @property
    def surface(self) -> str:
        """The ground now: ``"tar"`` or ``"grass"``."""
        return self._surface

    def set_surface(self, surface: str) -> None:
        """Change the ground now (the reward table the robot walks on)."""
        self._surface = check_choice("surface", surface, tuple(self._tables))
        self.rewards[...] = self._tables[self._surface]


class VirtualRobot:
    """A firmware-like robot served on a pseudo-terminal, a TCP port or in-process.

    By default it is the paper's robot as recorded, behaving like the hardware:
    the recorded reward table plus Gaussian encoder noise (σ ``noise`` = 1.5
    ticks, rounded to whole ticks and clipped to a signed byte) and a servo
    move time of 0.1 s per action, so 300 actions take the paper's 30 s.
    Tests that need exact rewards pass ``noise=0`` (or a noise-free world) and
    ``move_time=0``.

    Args:
        world: the body, any grid environment (e.g. ``cl.recorded_robot()``);
            default: :func:`default_world` from ``noise``, ``seed``, ``sim`` and ``surface``.
        transport: ``"pty"`` (a real serial device such as /dev/pts/5; Linux and
            macOS), ``"tcp"`` (``socket://host:port``, one client at a time) or
            ``"crawler"`` (``crawler://NAME``: in this Python process, no
            thread; for tests); default: a pty where there are ptys, else TCP.
        host, port: where to listen for ``"tcp"`` (port 0: any free port).
        move_time: seconds a walk takes (default 0.1, like the paper's servos; tests: 0).
        noise: σ of the encoder noise in ticks for the default body (default 1.5).
        surface: ``"grass"``: start the default body on grass.
        invert_encoder: the paper's DIP switch: the firmware negates the ticks.
        seed: seed of the world's noise.
        sim: a file saved with ``CrawlerSim.save`` to serve instead of the recorded table.
        surface_change_at: after this many walks the ground turns to grass
            (``None``: never; the recorded table becomes the simulator's on grass).
        start: the joints' position at power-on.
        boot_time: seconds the firmware ignores commands after starting, after
            a client connects, or after :meth:`reboot` (an Arduino restarting
            when its port opens).
        banner: bytes sent once the boot is over (e.g. ``b"crawler ready\\r\\n"``).
        link: for ``"pty"``: also make this symlink to the device, so the name
            stays the same when a ``disconnect`` fault replaces the pty.
        frame_timeout: seconds after which a half-received command is forgotten.
        v1_only: speak only protocol v1, like the paper's robot (no HELLO reply,
            v2 frames are noise): to test a driver's fallback.
        log_size: how many entries :attr:`log` keeps (the newest).
        name: for ``"crawler"``: the URL's name (default: robot1, robot2, ...).
    """

    def __init__(self, world=None, *, transport: str | None = None, host: str = "127.0.0.1",
                 port: int = 0, move_time: float = DEFAULT_MOVE_TIME,
                 noise: float = DEFAULT_NOISE, surface: str | None = None,
                 invert_encoder: bool = False, seed: int | None = None,
                 start: object = None, boot_time: float = 0.0, banner: bytes = b"",
                 link: str | os.PathLike | None = None, frame_timeout: float = 0.1,
                 v1_only: bool = False, log_size: int = LOG_SIZE,
                 name: str | None = None, sim: str | os.PathLike | None = None,
                 surface_change_at: int | None = None) -> None:
        if transport is None:
            transport = "pty" if os.name == "posix" else "tcp"
        self.transport = check_choice("transport", transport, TRANSPORTS)
        if transport == "pty" and os.name != "posix":
            raise ValueError("transport='pty' needs Linux or macOS; use transport='tcp' here")
        port = check_int("port", port, 0, 65535)
        if world is None:
            world = default_world(noise=noise, seed=seed, sim=sim, surface=surface)
        elif sim is not None:
            raise ValueError("give either a world or sim=FILE, not both")
        firmware = Firmware(world, start=start, seed=seed, invert_encoder=invert_encoder,
                            surface_change_at=surface_change_at)
        self.core = RobotCore(firmware, move_time=move_time,
                              frame_timeout=frame_timeout, boot_time=boot_time, banner=banner,
                              v1_only=v1_only, log_size=log_size)
        self.error: BaseException | None = None
        if transport == "pty":
            self.server = PtyServer(self.core, self._failed,
                                    link=None if link is None else os.fspath(link))
        elif transport == "tcp":
            self.server = TcpServer(self.core, self._failed, host=host, port=port)
        else:
            self.server = InProcess(self.core, name=name)
        self._running = False

    def _failed(self, error: BaseException) -> None:
        self.error = error

    # --- what tests and the command line look at --------------------------------------------

    @property
    def firmware(self) -> Firmware:
        return self.core.firmware

    @property
    def world(self):
        return self.core.firmware.world

    @property
    def log(self):
        """What the robot did, one :class:`LogEntry` per request, the newest ``log_size`` kept."""
        return self.core.log

    @property
    def move_time(self) -> float:
        return self.core.move_time

    @property
    def connections(self) -> int:
        """How many times a driver connected (a pty counts once per device)."""
        return self.server.connections

    @property
    def ignored_bytes(self) -> int:
        return self.core.ignored_bytes

    @property
    def host(self) -> str:
        return self.server.host

    @property
    def port(self) -> int:
        return self.server.port

    @property
    def device(self) -> str | None:
        return getattr(self.server, "device", None)

    @property
    def url(self) -> str:
        """What to give the driver: the device path, the link, ``socket://host:port`` or
        ``crawler://NAME``."""
        return self.server.url

    # --- starting and stopping ------------------------------------------------------------

    @property
    def running(self) -> bool:
        """Started and not stopped."""
        return self._running

    @property
    def _thread(self):
        """The server thread (``None`` in-process or when stopped); ``running`` is the public way."""
        return getattr(self.server, "_thread", None) if self._running else None

    def start(self) -> VirtualRobot:
        """Open the device, port or name and start answering."""
        if not self._running:
            self.server.start()
            self.core.boot()
            self._running = True
        return self

    def stop(self) -> None:
        """Stop answering and close everything (safe to call twice)."""
        if self._running:
            self._running = False
            self.server.stop()

    def __enter__(self) -> VirtualRobot:
        return self.start()

    def __exit__(self, *exc) -> None:
        self.stop()

    def reboot(self) -> None:
        """Restart the firmware: it ignores commands for ``boot_time``, then sends the banner."""
        self.core.boot()
        self.server.wake()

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
        return self.core.inject(kind, count=count, command=command, **options)

    def clear_faults(self) -> None:
        self.core.clear_faults()

    def send_raw(self, data: bytes) -> None:
        """Put bytes on the line now, unasked (noise, a boot message)."""
        self.core.send_raw(bytes(data))
        self.server.wake()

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
    parser.add_argument("--move-time", type=float, default=DEFAULT_MOVE_TIME,
                        help=f"seconds one move takes (default {DEFAULT_MOVE_TIME:g}, like the "
                             f"paper's servos: 300 actions in 30 s)")
    parser.add_argument("--noise", type=float, default=DEFAULT_NOISE,
                        help=f"σ of the encoder noise in ticks (default {DEFAULT_NOISE:g}; "
                             f"0 gives the exact table)")
    parser.add_argument("--sim", metavar="FILE",
                        help="serve a simulator saved with CrawlerSim.save (e.g. fitted to your "
                             "robot with: python -m crawlerlib fit TABLE --save FILE) instead of "
                             "the recorded robot")
    parser.add_argument("--surface", choices=("tar", "grass"),
                        help="start on this ground (default: the world's own)")
    parser.add_argument("--surface-change-at", type=int, metavar="N",
                        help="after N moves the ground turns to grass, as in the paper's lab")
    parser.add_argument("--invert-encoder", action="store_true",
                        help="negate the rewards (the paper's DIP switch: it walks backward)")
    parser.add_argument("--recorded", action="store_true",
                        help="the recorded robot (the default; kept for old scripts)")
    parser.add_argument("--start", help="the joints' cell at power-on, e.g. A0")
    parser.add_argument("--seed", type=int, help="seed of the reward noise")
    parser.add_argument("--boot-time", type=float, default=0.0,
                        help="seconds to ignore commands after a start or connect (an Arduino)")
    parser.add_argument("--v1-only", action="store_true",
                        help="speak only protocol v1, like the paper's robot (no hello reply)")
    parser.add_argument("--verbose", action="store_true", help="print every command")
    args = parser.parse_args(argv)
    if args.recorded and args.sim:
        parser.error("--recorded and --sim name two different robots: choose one")
    transport = "tcp" if args.tcp is not None or os.name != "posix" else "pty"
    try:
        robot = VirtualRobot(transport=transport, host=args.host, port=args.tcp or 0,
                             move_time=args.move_time, noise=args.noise, surface=args.surface,
                             invert_encoder=args.invert_encoder, seed=args.seed,
                             start=args.start, boot_time=args.boot_time, link=args.link,
                             v1_only=args.v1_only, sim=args.sim,
                             surface_change_at=args.surface_change_at)
    except ValueError as error:
        parser.error(str(error))
    except OSError as error:
        parser.error(f"cannot read --sim {args.sim}: {error}")
    with robot:
        shown = 0
        try:  # Ctrl+C may come as soon as the first line is out, even during the second
            print(f"Virtual crawler robot on {robot.url}  (Ctrl+C stops)", flush=True)
            print(f"  in Python: env = cl.CrawlerRobot({robot.url!r})", flush=True)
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
