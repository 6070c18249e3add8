"""CrawlerRobot: the real robot (or a virtual one) as a Gymnasium environment.

It has the API of :class:`~crawlerlib.worlds.crawler.CrawlerSim` (a
:class:`~crawlerlib.worlds.grid_env.GridEnv`: ``Discrete(25)``, action mask,
labels), so a lesson moves from simulation to hardware by changing one line::

    env = cl.CrawlerSim(noise=1.0)           # simulation
    env = cl.CrawlerRobot("/dev/ttyUSB0")    # the robot: same experiment, same Q-table

Introduced in the last lesson: a policy learned in simulation is first run
greedily on the robot with learning switched off, then learning goes on there.
"""

from __future__ import annotations

import numpy as np

from crawlerlib._validate import check_number
from crawlerlib.robot import protocol
from crawlerlib.robot.driver import RobotLink
from crawlerlib.robot.errors import RobotError
from crawlerlib.worlds.actions import N_ACTIONS
from crawlerlib.worlds.grid_env import GridEnv
from crawlerlib.worlds.gridworld import GridWorld


class CrawlerRobot(GridEnv):
    """The crawling robot on a serial port, speaking the Teachingbox protocol.

    Description:
        The robot of the paper (or one built like it, or the virtual robot):
        two joints with ``rows × cols`` positions and an encoder that measures
        how far the body moved. Each step sends one ``WALK_AND_RETURN`` command
        and waits for the robot's reply. The robot's reply is the truth: if it
        reports a cell other than the one the move should reach (a servo that
        stalled, a joint pushed by hand), the environment goes there and sets
        ``info["unexpected_state"] = True``. Nothing is ever made up: a lost or
        damaged reply raises a :class:`~crawlerlib.robot.errors.RobotError`
        (see :mod:`crawlerlib.robot.errors`); after one, call :meth:`reset` (and
        :meth:`reconnect` after a ``RobotDisconnected``) before the next step.

    Action Space:
        ``Discrete(4)``: ``Action.UP=0, DOWN=1, LEFT=2, RIGHT=3`` (also the
        protocol's action byte). A move past a joint's limit is not possible:
        nothing is sent, the robot stays, reward 0, ``info["invalid_action"]``.

    Observation Space:
        ``Discrete(rows * cols)``: the cell ``row * cols + col`` the robot reports.

    Reward:
        The encoder ticks the robot reports for the move (a signed byte), negated
        if ``invert_encoder``, times ``reward_scale``. ``info["raw_reward"]`` is
        the number the robot sent.

    Episode End:
        Never terminated (crawling goes on); truncated after ``max_steps``. The
        robot cannot be teleported: :meth:`reset` asks it where it is and the
        episode starts there.

    Arguments:
        port: ``"/dev/ttyUSB0"``, ``"COM3"``, ``"socket://host:port"``,
            ``"rfc2217://host:port"``, ``"loop://"`` or a virtual robot's ``url``.
        baudrate: line speed (the paper's robot: 19,200).
        rows, cols: the joints' positions (5 × 5).
        timeout: seconds to wait for a reply (raises ``RobotTimeout``).
        retries: repeats of a state query after a fault (a walk is never repeated).
        startup_timeout: seconds to wait for the first answer after opening
            the port (an Arduino restarts when its port opens); 0: don't wait.
        strict: demand that replies echo the command's type byte.
        invert_encoder: negate the rewards (walk backward), on the host side.
        reward_scale: multiply the rewards (e.g. ticks → millimetres), > 0.
        max_steps: episode length limit (``None``: none).
        render_mode: ``None`` or ``"ansi"``.
        log_size: how many serial log records the link keeps (``env.log``).
        protocol: ``1`` (the Teachingbox's protocol, default), ``2`` (sequence
            numbers and CRC-8; the robot must answer the hello) or ``"auto"`` (2
            when the robot speaks it, else 1). ``protocol_version`` says which.
        hello_timeout: seconds to wait for the answer to the protocol hello.

    Example::

        with cl.CrawlerRobot("/dev/ttyUSB0") as robot:
            state, info = robot.reset()
            state, reward, terminated, truncated, info = robot.step(cl.Action.DOWN)
    """

    def __init__(self, port: str, baudrate: int = protocol.BAUDRATE, *, rows: int = 5,
                 cols: int = 5, timeout: float = 1.0, retries: int = 2,
                 startup_timeout: float = 3.0, strict: bool = False,
                 invert_encoder: bool = False, reward_scale: float = 1.0,
                 max_steps: int | None = None, render_mode: str | None = None,
                 log_size: int = 1000, protocol: int | str = 1,
                 hello_timeout: float = 0.3) -> None:
        super().__init__(rows, cols, max_steps=max_steps, render_mode=render_mode)
        self.invert_encoder = bool(invert_encoder)
        self.reward_scale = check_number("reward_scale", reward_scale, 0, None, low_open=True)
        self.reward_sums = np.zeros((self.n_states, N_ACTIONS))
        self.move_counts = np.zeros((self.n_states, N_ACTIONS), dtype=np.int64)
        self.state_known = False
        self.link = RobotLink(port, baudrate, rows=self.rows, cols=self.cols, timeout=timeout,
                              retries=retries, startup_timeout=startup_timeout, strict=strict,
                              log_size=log_size, protocol=protocol, hello_timeout=hello_timeout)
        if self.link.first_reply is not None:
            self.state = self._state_of(self.link.first_reply)

    # --- the robot ------------------------------------------------------------------------

    @property
    def log(self):
        """The serial log: ``(time, "tx" | "rx" | "junk", bytes)`` records, newest last."""
        return self.link.log

    @property
    def protocol_version(self) -> int:
        """1 or 2: the protocol version the link speaks (see ``protocol=``)."""
        return self.link.protocol_version

    @property
    def stats(self):
        """Counters of the serial link (commands, replies, retries, timeouts, ...)."""
        return self.link.stats

    def reconnect(self) -> None:
        """Open the port again after a disconnect; then :meth:`reset` before stepping."""
        self.state_known = False
        self.link.reconnect()

    def close(self) -> None:
        """Close the serial port."""
        self.link.close()
        super().close()

    def set_servo_position(self, x_id: int, x_min: int, x_max: int, y_id: int, y_min: int,
                           y_max: int, *, wait_reply: bool = True):
        """Tell the firmware which servos to use and their ranges (see the protocol)."""
        return self.link.set_servo_position(x_id, x_min, x_max, y_id, y_min, y_max,
                                            wait_reply=wait_reply)

    def observed_gridworld(self) -> GridWorld:
        """The rewards seen so far as a GridWorld: the mean per (cell, action), 0 where unseen.

        Like the Teachingbox, which wrote every reward the robot reported into
        the grid-world editor. Useful for ``cl.greedy_cycle(Q, robot.observed_gridworld())``.
        """
        counts = np.maximum(self.move_counts, 1)
        means = np.where(self.move_counts > 0, self.reward_sums / counts, 0.0)
        return GridWorld(self.rows, self.cols, means.reshape(self.rows, self.cols, N_ACTIONS),
                         start=self.cell(self.state), max_steps=None)

    # --- Gymnasium ------------------------------------------------------------------------

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        """Ask the robot where it is; the episode starts there (it cannot be teleported)."""
        if options and "start" in options:
            raise ValueError("the real robot cannot be teleported to a start cell: reset() "
                             "starts where the robot is; step it to the cell you want")
        return super().reset(seed=seed, options=options)

    def step(self, action):
        if not self.state_known:
            raise RobotError("the robot's position is not known (a new connection or the last "
                             "step failed): call reset() first, which asks the robot")
        return super().step(action)

    def _start_state(self, start: object) -> int:
        self.state_known = False
        state = self._state_of(self.link.query_state())
        self.state_known = True
        return state

    def _move(self, state: int, action: int):
        expected = int(self.successor[state, action])
        try:
            reply = self.link.walk(action, expected=self.cell(expected), start=self.cell(state))
        except RobotError:
            self.state_known = False
            raise
        next_state = self._state_of(reply)
        reward = reply.reward * (-self.reward_scale if self.invert_encoder else self.reward_scale)
        unexpected = next_state != expected
        if not unexpected:
            self.reward_sums[state, action] += reward
            self.move_counts[state, action] += 1
        return next_state, reward, False, {"unexpected_state": unexpected,
                                           "raw_reward": reply.reward}

    def _state_of(self, reply: protocol.Reply) -> int:
        return reply.y * self.cols + reply.x

    def __repr__(self) -> str:
        return f"CrawlerRobot({self.link.port!r}, {self.rows} × {self.cols})"
