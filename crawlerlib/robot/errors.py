"""What can go wrong with a robot on a serial line, as a small family of exceptions.

Catch :class:`RobotError` to handle every robot fault in one place; catch one
of its subclasses to handle one kind. Every message says what happened and
what to do next. None of them is ever turned into made-up data: the original
Java driver turned a lost reply into "state (0, 0), reward 0", which silently
taught the learner nonsense.

::

    RobotError
    ├── PortError          the port could not be opened (busy, no permission, no such port)
    ├── RobotTimeout       no (complete) reply in time            (also a TimeoutError)
    ├── ProtocolError      a reply that breaks the protocol (garbage, corrupt, torn)
    │   └── CommandRefused a v2 robot answered with a NAK and did not carry the command out
    └── RobotDisconnected  the line went away (cable, radio, server)   (also a ConnectionError)
"""

from __future__ import annotations


class RobotError(Exception):
    """Base class of every fault of the robot, its port or its serial link."""


class PortError(RobotError):
    """The serial port could not be opened; the message says why and what to try."""


class RobotTimeout(RobotError, TimeoutError):
    """The robot did not answer (completely) within the time allowed."""


class ProtocolError(RobotError):
    """The robot's answer does not follow the protocol (wrong length, values out of range, ...).

    Attributes:
        state: where the robot said it is after the fault (a
            :class:`~crawlerlib.robot.protocol.Reply`), when the driver could ask; else ``None``.
    """

    state = None


class CommandRefused(ProtocolError):
    """A v2 robot refused the command with a NAK and did not carry it out.

    The exchange itself was complete (the NAK had the request's seq and a good
    CRC), so the line is clean: the next command needs no wait for a quiet line.

    Attributes:
        code: the NAK's error code (see :data:`crawlerlib.robot.protocol.NAK_MEANINGS`).
    """

    code: int | None = None


class RobotDisconnected(RobotError, ConnectionError):
    """The connection to the robot is gone; reconnect before the next command."""
