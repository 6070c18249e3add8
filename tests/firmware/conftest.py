"""Fixtures of the firmware tests: the firmware and its harness, built once, and a simulated
robot per test. Skipped with the list of missing Debian packages where they are missing."""

from __future__ import annotations

import pytest
from firmware_sim import TEST_BUILD, SimulatedRobot, build, missing_requirements

import crawlerlib as cl


@pytest.fixture(scope="session")
def firmware_build(tmp_path_factory):
    """(elf, harness, make's output) of the tests' build (short moves, see TEST_BUILD)."""
    missing = missing_requirements()
    if missing:
        pytest.skip("the firmware tests need the Debian packages " + ", ".join(missing)
                    + " (sudo apt-get install " + " ".join(missing) + "; .ci/run installs them)")
    return build(tmp_path_factory.mktemp("firmware-test-build"), EXTRA_CFLAGS="-Werror", **TEST_BUILD)


@pytest.fixture
def recorded_ticks():
    """The recorded robot's reward table: the body the simulated robot walks with."""
    return cl.recorded_robot().rewards


@pytest.fixture
def make_robot(firmware_build, tmp_path):
    """A factory of simulated robots (``rewards=``, ``invert=``), each closed after the test."""
    elf, harness, _ = firmware_build
    robots = []

    def make(rewards=None, **options):
        rewards = cl.recorded_robot().rewards if rewards is None else rewards
        robot = SimulatedRobot(elf, harness, tmp_path / f"robot{len(robots)}", rewards, **options)
        robots.append(robot)
        return robot

    yield make
    for robot in robots:
        robot.close()


@pytest.fixture
def sim(make_robot):
    """The firmware in simavr with the recorded robot's body."""
    return make_robot()


@pytest.fixture
def robot(sim):
    """The project's driver on the simulated robot's pty (protocol v1, the default)."""
    env = cl.CrawlerRobot(sim.link, baudrate=19200, timeout=5.0, startup_timeout=10.0)
    yield env
    env.close()
