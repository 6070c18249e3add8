"""Serial ports: list them, open one, and explain in plain words why one did not open.

Opening goes through pyserial's ``serial_for_url``, so one name works for every
kind of link: ``/dev/ttyUSB0`` (Linux), ``/dev/cu.usbserial-…`` (macOS),
``COM3`` (Windows), ``socket://host:port`` and ``rfc2217://host:port`` (a robot
or virtual robot shared over the network), ``loop://`` (a loop-back for
experiments) and ``crawler://`` (a virtual robot in this Python process, see
:mod:`crawlerlib.robot.urlhandler`). pyserial is imported inside the functions, so ``import
crawlerlib`` works without it.
"""

from __future__ import annotations

import errno
import os
import sys
from dataclasses import dataclass

from crawlerlib.robot.errors import PortError

_INSTALL_HINT = "the robot needs pyserial: pip install pyserial"


def _serial():
    try:
        import serial
    except ImportError:  # pragma: no cover - pyserial is in the project's dependencies
        raise PortError(_INSTALL_HINT) from None
    from crawlerlib.robot.urlhandler import register

    register()  # crawler://, the in-process virtual robot
    return serial


@dataclass(frozen=True)
class PortInfo:
    """One serial port of this computer."""

    device: str
    description: str
    hwid: str

    def __str__(self) -> str:
        extra = f"  {self.description}" if self.description and self.description != "n/a" else ""
        return f"{self.device}{extra}"


def list_ports() -> list[PortInfo]:
    """The serial ports this computer has now (USB adapters, radio modules, built-in ports)."""
    _serial()
    from serial.tools import list_ports as lp

    ports = [PortInfo(p.device, p.description or "", p.hwid or "") for p in lp.comports()]
    return sorted(ports, key=lambda p: p.device)


def describe_ports(ports: list[PortInfo] | None = None) -> str:
    """The ports as text, one a line, or a hint when there are none."""
    ports = list_ports() if ports is None else ports
    if not ports:
        return ("No serial ports found. Plug in the robot's USB cable or radio module; "
                "without a robot, start one with: python -m crawlerlib.robot.virtual")
    return "\n".join(str(p) for p in ports)


def open_port(url: str, baudrate: int, *, timeout: float, write_timeout: float):
    """Open ``url`` once, 8N1, exclusively on POSIX; raise :class:`PortError` with advice.

    Args:
        url: a device name or a pyserial URL (see the module docstring).
        baudrate: bits per second (the paper's robot: 19,200).
        timeout: seconds a ``read`` waits at most.
        write_timeout: seconds a ``write`` may block.
    """
    serial = _serial()
    if not isinstance(url, str) or not url.strip():
        raise ValueError(f"port must be a device name or URL such as '/dev/ttyUSB0', 'COM3' or "
                         f"'socket://127.0.0.1:5000', got {url!r}")
    options = dict(baudrate=baudrate, bytesize=8, parity="N", stopbits=1, timeout=timeout,
                   write_timeout=write_timeout)
    if os.name == "posix":
        options["exclusive"] = True  # a second program cannot open the port and steal bytes
    if url.lower().startswith("rfc2217://"):
        del options["write_timeout"]  # pyserial's RFC 2217 client does not support it
    try:
        return serial.serial_for_url(url, **options)
    except ValueError as error:
        raise PortError(f"cannot open {url!r}: {error}. Use a device name such as "
                        f"'/dev/ttyUSB0' or 'COM3', or a URL such as 'socket://host:port'") from None
    except (serial.SerialException, OSError) as error:
        raise PortError(explain_open_error(url, error)) from error


def explain_open_error(url: str, error: BaseException, platform: str | None = None) -> str:
    """A message for a port that did not open: what happened and what to do next."""
    platform = sys.platform if platform is None else platform
    text = str(error)
    code = getattr(error, "errno", None)
    lower = text.lower()
    # Windows says "Access is denied" when another program holds the port.
    held_on_windows = platform == "win32" and ("access is denied" in lower
                                               or "permissionerror(13" in lower)
    if code in (errno.EAGAIN, errno.EBUSY) or "exclusively lock" in lower or held_on_windows:
        return (f"{url} is busy: another program holds it (an Arduino serial monitor, a terminal "
                f"program, another notebook or Python process). Close that program and try "
                f"again. ({text})")
    if code == errno.EACCES or "permission denied" in lower:
        if platform.startswith("linux"):
            return (f"Permission denied for {url}. On Linux, serial ports belong to the "
                    f"'dialout' group: run  sudo usermod -aG dialout $USER  then log out and "
                    f"in again (or reboot). ({text})")
        return f"Permission denied for {url}: you may not use this port. ({text})"
    if "connection refused" in lower or code == errno.ECONNREFUSED:
        return (f"Nothing answers at {url} (connection refused). Is the robot server or the "
                f"virtual robot (python -m crawlerlib.robot.virtual --tcp PORT) running? ({text})")
    if code == errno.ENOENT or "no such file" in lower or "filenotfounderror" in lower or (
            "cannot find the file" in lower):
        return f"There is no serial port {url}. {_available()} ({text})"
    return f"Could not open {url}: {text}. {_available()}"


def _available() -> str:
    try:
        ports = list_ports()
    except Exception:  # listing is only advice: never hide the real error behind another
        return ""
    if not ports:
        return ("This computer has no serial ports now: is the robot's USB cable or radio "
                "module plugged in?")
    return "Ports on this computer: " + ", ".join(str(p) for p in ports) + "."
