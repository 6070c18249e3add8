"""Measure the firmware's round trip per walk in simavr, through the project's driver.

    python firmware/sim/roundtrip.py [--walks N]

It builds the firmware twice (the default timing of a real robot, and the tests' short
moves), runs each in the harness at the speed of a real robot (``--speed 1``) and walks
it with ``cl.CrawlerRobot`` over protocol v1 and v2. It prints, per build and protocol,
the median wall-clock time of one ``step()`` and the firmware's own (simulated) time per
walk. Needs the Debian packages of docs/hardware.md ("The firmware in simavr").
"""

from __future__ import annotations

import argparse
import statistics
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT / "tests" / "firmware"))  # the harness's Python side lives there

from firmware_sim import TEST_BUILD, SimulatedRobot, build, missing_requirements  # noqa: E402

import crawlerlib as cl  # noqa: E402

#: A gait through the cells where the arm touches the ground (A3 → B3 → B4 → A4 → A3).
GAIT = [cl.Action.RIGHT, cl.Action.DOWN, cl.Action.LEFT, cl.Action.UP]


def measure(elf: Path, harness: Path, folder: Path, protocol: int, walks: int) -> tuple[float, float]:
    """(median wall seconds per step, simulated seconds per walk) for one build and protocol."""
    sim = SimulatedRobot(elf, harness, folder, cl.recorded_robot().rewards, speed=1.0)
    try:
        with cl.CrawlerRobot(sim.link, baudrate=19200, timeout=5.0, startup_timeout=10.0,
                             hello_timeout=5.0, protocol=protocol) as robot:
            robot.reset()
            for _ in range(3):
                robot.step(cl.Action.DOWN)  # to A3
            times = []
            start = sim.state().time_us
            for i in range(walks):
                began = time.perf_counter()
                robot.step(GAIT[i % len(GAIT)])
                times.append(time.perf_counter() - began)
            simulated = (sim.state().time_us - start) / walks / 1e6
    finally:
        sim.close()
    return statistics.median(times), simulated


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--walks", type=int, default=40, help="walks per measurement (default 40)")
    args = parser.parse_args(argv)
    if args.walks < 1:
        parser.error(f"--walks must be at least 1, got {args.walks}")
    if missing_requirements():
        print("needs the Debian packages " + ", ".join(missing_requirements()))
        return 2
    builds = {"default (20 ms frames, 5 + 1 + 2 frames a walk)": {},
              "tests (10 ms frames, 3 + 1 + 0 frames a walk)": TEST_BUILD}
    with tempfile.TemporaryDirectory() as scratch:
        print("| build | protocol | step() round trip (wall, median) | firmware time per walk |")
        print("|---|---|---|---|")
        for n, (name, settings) in enumerate(builds.items()):
            elf, harness, _ = build(Path(scratch) / f"build{n}", **settings)
            for protocol in (1, 2):
                wall, simulated = measure(elf, harness, Path(scratch) / f"run{n}{protocol}", protocol,
                                          args.walks)
                print(f"| {name} | v{protocol} | {wall * 1000:.1f} ms | {simulated * 1000:.1f} ms |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
