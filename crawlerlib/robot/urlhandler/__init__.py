"""pyserial URL handlers of crawlerlib: ``crawler://``, a virtual robot in this process.

pyserial finds a handler for ``scheme://`` in the packages listed in
``serial.protocol_handler_packages`` (its own ``loop://`` and ``socket://``
live in ``serial.urlhandler``). :func:`register` adds this package;
crawlerlib's driver calls it before it opens a port, and importing this
package calls it too, so plain pyserial works as well::

    import serial, crawlerlib.robot.urlhandler
    port = serial.serial_for_url("crawler://?move_time=0", timeout=0.1)

See :mod:`crawlerlib.robot.urlhandler.protocol_crawler` for the URL's form.
"""

from __future__ import annotations

PACKAGE = __name__


def register() -> None:
    """Make ``serial.serial_for_url`` know ``crawler://`` (safe to call often)."""
    import serial

    if PACKAGE not in serial.protocol_handler_packages:
        serial.protocol_handler_packages.append(PACKAGE)


register()
