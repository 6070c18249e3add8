"""The robot: the serial protocol (pure bytes), the driver, the robot environment, a virtual robot."""
