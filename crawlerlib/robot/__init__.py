"""The robot: the serial protocol (pure bytes, v1 and v2), the driver, the robot environment,
and a virtual robot (its firmware logic in ``core``, served on a pty, a TCP port or in-process
through the ``crawler://`` URL handler)."""
