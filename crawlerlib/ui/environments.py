"""The dashboard's environment switch: Simulation | Virtual robot | Serial robot.

:class:`Environments` holds the simulation and at most one robot connection,
and hands out the environment to learn in. Switching never touches the agent:
the dashboard keeps its Q-table and calls ``experiment.set_env(env)``, so a
policy learned in simulation is tried on the robot and learning goes on there
(the paper's experiment). No widgets here: the dashboard's buttons call these
methods, and tests and notebooks can call them too.

:func:`robot_poses` gives the poses to draw for any environment: the
simulator's own, or — for a grid world or a real robot, which have no body to
measure — the simulated crawler's pose in the same cell.
"""

from __future__ import annotations

import numpy as np

from crawlerlib.worlds.crawler import CrawlerSim
from crawlerlib.worlds.crawler_physics import SURFACES, joint_angles, joint_path, poses_along

SIMULATION, VIRTUAL, SERIAL = "Simulation", "Virtual robot", "Serial robot"
KINDS = (SIMULATION, VIRTUAL, SERIAL)
#: The simulator fitted to what a robot measured (offered once there is one).
FITTED = "Fitted simulation"
BAUDRATES = (9600, 19200, 38400, 57600, 115200)
#: The grounds the Surface control offers (the simulator's and the virtual robot's).
GROUNDS = ("tar", "grass")


def serial_ports() -> list[str]:
    """The serial ports of this computer (device names), or ``[]`` if none or no pyserial."""
    try:
        from crawlerlib.robot.ports import list_ports

        return [port.device for port in list_ports()]
    except Exception:  # noqa: BLE001 - a port list is only a convenience
        return []


def open_robot(port: str, baudrate: int = 19200, **options):
    """A :class:`~crawlerlib.robot.environment.CrawlerRobot` on ``port`` (raises ``RobotError``)."""
    from crawlerlib.robot.environment import CrawlerRobot

    return CrawlerRobot(port, baudrate, **options)


def start_virtual_robot(world=None, *, move_time: float | None = None, noise: float | None = None,
                        seed: int | None = None, transport: str | None = None, **robot_options):
    """Start a virtual robot and connect a :class:`CrawlerRobot` to it.

    Args:
        world: the virtual robot's body (default: the recorded robot with encoder noise,
            as :class:`~crawlerlib.robot.virtual.VirtualRobot` serves it).
        move_time: seconds per move (default: the virtual robot's, the hardware's servo time).
        noise, seed: of the default body (default noise: the virtual robot's, σ in ticks).
        transport: ``"pty"`` (default on Linux and macOS) or ``"tcp"`` (default elsewhere).
        robot_options: for :class:`~crawlerlib.robot.environment.CrawlerRobot` (``timeout``, …).

    Returns:
        ``(virtual_robot, env)``: stop the first and close the second when done.
    """
    import os

    from crawlerlib.robot.virtual import DEFAULT_MOVE_TIME, DEFAULT_NOISE, VirtualRobot

    if transport is None:
        transport = "pty" if os.name == "posix" else "tcp"
    robot = VirtualRobot(world, transport=transport,
                         move_time=DEFAULT_MOVE_TIME if move_time is None else move_time,
                         noise=DEFAULT_NOISE if noise is None else noise, seed=seed)
    robot.start()
    try:
        env = open_robot(robot.url, 19200, **robot_options)
    except BaseException:
        robot.stop()
        raise
    return robot, env


class Environments:
    """The simulation, and at most one robot connection at a time.

    Args:
        simulation: the environment of the *Simulation* setting (CrawlerSim, GridWorld, ...).
        virtual_options: keyword arguments for :func:`start_virtual_robot`
            (e.g. ``move_time=0`` in tests).

    Attributes:
        kind: ``"Simulation"``, ``"Virtual robot"`` or ``"Serial robot"``.
        env: the environment of that kind.
    """

    def __init__(self, simulation, *, virtual_options: dict | None = None) -> None:
        self.simulation = simulation
        self.virtual_options = dict(virtual_options or {})
        self.kind = SIMULATION
        self.env = simulation
        self.virtual = None  # the VirtualRobot while one runs
        self.fitted = None  # a CrawlerSim fitted to a robot (cl.fit_crawler), once there is one
        self._tar_body = None  # the virtual robot's recorded table while it is on grass
        self.surface = getattr(simulation, "surface", "tar")
        if self.surface not in GROUNDS:
            self.surface = "tar"

    @staticmethod
    def has_surface(env) -> bool:
        """Whether ``env``'s ground can be switched between tar and grass."""
        return callable(getattr(env, "set_surface", None))

    def can_switch_surface(self) -> bool:
        """Whether the Surface control acts on the environment in use: the simulation (if it
        has a ground), or the virtual robot (a simulated body changes its ground; the recorded
        table is swapped for the simulator's table on grass, as the virtual robot's own
        ``surface_change_at`` does). Not a real robot, nor the fitted simulation."""
        if self.kind == SIMULATION:
            return self.has_surface(self.simulation)
        if self.kind == VIRTUAL and self.virtual is not None:
            return self.has_surface(self.virtual.world) or _grass_maker() is not None
        return False

    def set_surface(self, surface: str) -> None:
        """Put the simulated or the virtual robot on ``"tar"`` or ``"grass"`` (the paper's change
        of ground: the best gait changes, and learning goes on to find the new one)."""
        if surface not in GROUNDS:
            raise ValueError(f"surface must be one of {', '.join(GROUNDS)}, got {surface!r}")
        if not self.can_switch_surface():
            reasons = {SERIAL: ": move the real robot to another ground instead",
                       FITTED: ": it is on the ground fitted to the robot"}
            raise ValueError(f"the {self.kind.lower()} has no surface to switch"
                             + reasons.get(self.kind, ""))
        if self.kind == SIMULATION:
            self.simulation.set_surface(surface)
        else:
            self._virtual_surface(surface)
        self.surface = surface

    def _virtual_surface(self, surface: str) -> None:
        """The virtual robot's ground: its body's own, or the recorded table swapped for grass."""
        world = self.virtual.world
        if self.has_surface(world):
            world.set_surface(surface)
            return
        firmware = self.virtual.firmware
        if surface == "grass" and self._tar_body is None:
            self._tar_body = world
            firmware.world = _grass_maker()(world)
        elif surface == "tar" and self._tar_body is not None:
            tar, self._tar_body = self._tar_body, None
            tar.state = world.state  # the joints stay where they are
            firmware.world = tar

    @property
    def place(self) -> str:
        """Where the robot is reached: the virtual robot's port, the serial port, or ``""``."""
        if self.kind == VIRTUAL and self.virtual is not None:
            return str(self.virtual.url)
        if self.kind == SERIAL:
            link = getattr(self.env, "link", None)
            return str(getattr(link, "port", "") or "")
        return ""

    def use(self, kind: str, *, port: str | None = None, baudrate: int = 19200):
        """Switch to ``kind`` and return its environment (a robot is connected on the way)."""
        if kind == SIMULATION:
            self.disconnect()
            if self.has_surface(self.simulation):  # one Surface setting for every body
                self.simulation.set_surface(self.surface)
        elif kind == VIRTUAL:
            self.disconnect()
            self.virtual, self.env = start_virtual_robot(**self.virtual_options)
            self.kind = VIRTUAL
            self._tar_body = None
            if self.surface != "tar" or self.has_surface(self.virtual.world):
                self._virtual_surface(self.surface)  # one Surface setting for every body
        elif kind == FITTED:
            if self.fitted is None:
                raise ValueError("there is no fitted simulation yet: measure on a robot, then press "
                                 "Fit simulator in the Files tab")
            self.disconnect()
            self.env, self.kind = self.fitted, FITTED
        elif kind == SERIAL:
            if not port:
                raise ValueError("choose the robot's serial port first (e.g. /dev/ttyUSB0 or COM3)")
            robot = open_robot(port, int(baudrate))  # open first: a failure keeps the old environment
            self.disconnect()
            self.env, self.kind = robot, SERIAL
        else:
            raise ValueError(f"kind must be one of {', '.join(KINDS + (FITTED,))}, got {kind!r}")
        return self.env

    def disconnect(self):
        """Close the robot connection (if any) and go back to the simulation."""
        if self.env is not self.simulation:
            try:
                if self.kind in (VIRTUAL, SERIAL):
                    self.env.close()
            finally:
                self.env, self.kind = self.simulation, SIMULATION
        if self.virtual is not None:
            virtual, self.virtual = self.virtual, None
            virtual.stop()
        return self.env

    def close(self) -> None:
        self.disconnect()

    @property
    def connected(self) -> bool:
        """A robot (virtual or serial) is in use."""
        return self.kind in (VIRTUAL, SERIAL)

    def model_world(self):
        """The reward table to compare gaits on: the simulation's expected rewards, or
        for a robot the mean rewards it has reported so far."""
        env = self.env
        if hasattr(env, "observed_gridworld"):
            return env.observed_gridworld()
        if hasattr(env, "to_gridworld"):
            return env.to_gridworld()
        return None

    def __repr__(self) -> str:
        return f"Environments({self.kind}: {self.env!r})"


def _grass_maker():
    """The virtual robot's way to put a reward table on grass (``None`` in older versions)."""
    try:
        from crawlerlib.robot.core import on_grass
    except ImportError:
        return None
    return on_grass


class PoseDrawer:
    """Poses to draw for any grid environment: the simulator's own, or a stand-in crawler's.

    A grid world or a real robot has no body to measure, so its moves are shown
    on a simulated crawler of the same size, moved forward by the rewards (read
    as encoder ticks): call :meth:`advance` after every step.
    """

    def __init__(self, rows: int, cols: int) -> None:
        self.stand_in = CrawlerSim(rows, cols) if 2 <= rows <= 100 and 2 <= cols <= 100 else None
        self.body_x = 0.0
        self._moved = 0.0

    def begin_episode(self) -> None:
        self.body_x, self._moved = 0.0, 0.0

    def advance(self, reward: float) -> None:
        """The body moved by ``reward`` encoder ticks (for environments without a body)."""
        tick = self.stand_in.geometry.tick_length if self.stand_in is not None else 0.1
        self._moved = float(reward) * tick
        self.body_x += self._moved

    def tick_length(self, env) -> float:
        """Centimetres per encoder tick of the body drawn for ``env``."""
        if isinstance(env, CrawlerSim):
            return float(env.geometry.tick_length)
        return float(self.stand_in.geometry.tick_length) if self.stand_in is not None else 0.1

    def resting(self, env) -> list:
        """The pose before the first step of an episode: in the start cell (a robot: where it is),
        the body at 0 cm; ``[]`` if it cannot be drawn."""
        robot = hasattr(env, "observed_gridworld")
        cell = env.state if robot else env.state_index(env.start)
        if isinstance(env, CrawlerSim):
            return [env.pose(cell, body_x=0.0)]
        sim = self.stand_in
        if sim is None or (env.rows, env.cols) != (sim.rows, sim.cols):
            return []
        return [sim.pose(cell, body_x=0.0)]

    def poses(self, env, transition=None) -> list:
        """The poses of the last move (one pose when nothing moved); ``[]`` if it cannot be drawn."""
        if isinstance(env, CrawlerSim):
            return list(env.last_poses)
        sim = self.stand_in
        if sim is None or (env.rows, env.cols) != (sim.rows, sim.cols):
            return []
        shoulder, elbow = joint_angles(sim.geometry, sim.rows, sim.cols)
        surface = SURFACES["tar"]

        def angles(state):
            row, col = divmod(int(state), sim.cols)
            return np.array([shoulder[row], elbow[col]])

        if transition is None:
            return poses_along(sim.geometry, angles(env.state), self.body_x, surface)
        start = self.body_x - self._moved
        path = joint_path(angles(transition.state), angles(transition.next_state), 6)
        poses = poses_along(sim.geometry, path, start, surface)
        # The stand-in's own physics would move differently: spread the observed move over the path.
        shift = np.linspace(0.0, self._moved, len(poses)) - np.array([p.body_x - start for p in poses])
        return [_shifted(p, dx) for p, dx in zip(poses, shift)]


def _shifted(pose, dx: float):
    """A pose moved ``dx`` cm forward."""
    from dataclasses import replace

    def move(point):
        return (point[0] + dx, point[1])

    return replace(pose, body_x=pose.body_x + dx, rear_wheel=move(pose.rear_wheel),
                   front_wheel=move(pose.front_wheel), shoulder=move(pose.shoulder),
                   elbow=move(pose.elbow), tip=move(pose.tip))
