"""The robot driver's own time per step against the time the step's bytes take on the wire.

A v1 step sends 3 bytes and receives 5: at 19,200 baud (8N1, 10 bits a byte)
that is 4.17 ms on the wire, before the servos even move; a v2 step sends 6
and receives 8 (7.29 ms). The goal is that the driver's own work stays under
10 % of it in both versions, so the link, not the software, is the limit.

The virtual robot runs in a separate process on a pseudo-terminal with zero
move time (a pty has no wire delay), so it does not share this process's
interpreter. "Own time" is this thread's CPU time (``time.thread_time``):
what the driver spends working, not waiting for the reply.

It also measures the virtual robot's default servo move time (0.1 s per
action, so 300 actions take the paper's 30 s) as wall time per step, and
measures the reference firmware's round trip in simavr (``firmware/sim/roundtrip.py``,
when the Debian packages of docs/hardware.md are installed).

    python benchmarks/bench_robot.py
"""

from __future__ import annotations

import os
import subprocess
import sys
import time

STEPS = 2000
MOVE_STEPS = 30
GAIT = (3, 1, 2, 0)  # RIGHT, DOWN, LEFT, UP: the recorded robot's best gait from A3
#: The reference firmware's round trip in simavr (firmware/sim/roundtrip.py).
FIRMWARE_ROW = "firmware: round trip per walk in simavr (wall clock)"


def _start_virtual_robot(*options: str) -> tuple[subprocess.Popen, str]:
    command = [sys.executable, "-m", "crawlerlib.robot.virtual", "--start", "A3", *options]
    process = subprocess.Popen(command, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    line = process.stdout.readline()
    if not line.startswith("Virtual crawler robot on "):
        process.kill()
        raise RuntimeError(f"the virtual robot did not start: {process.stderr.read()}")
    return process, line.split(" on ", 1)[1].split()[0]


def _time(step, n: int) -> tuple[float, float]:
    """(CPU seconds of this thread, wall seconds) per call of ``step(i)``."""
    for i in range(48):  # warm up (a whole number of gait cycles: back where it started)
        step(i)
    cpu, wall = time.thread_time(), time.perf_counter()
    for i in range(n):
        step(i)
    return (time.thread_time() - cpu) / n, (time.perf_counter() - wall) / n


def _driver_rows(url: str, version: int, steps: int) -> list[dict]:
    from crawlerlib.robot import protocol
    from crawlerlib.robot.driver import RobotLink
    from crawlerlib.robot.environment import CrawlerRobot

    if version == 1:
        wire = protocol.wire_time(len(protocol.walk_frame(0)) + protocol.REPLY_SIZE)
    else:
        wire = protocol.wire_time(len(protocol.v2_request(0, protocol.walk_frame(0)))
                                  + protocol.V2_REPLY_SIZE)
    with RobotLink(url, timeout=1.0, protocol=version) as link:
        assert link.protocol_version == version
        link_cpu, link_wall = _time(lambda i: link.walk(GAIT[i % 4]), steps)
    with CrawlerRobot(url, timeout=1.0, protocol=version) as env:
        env.reset()
        env_cpu, env_wall = _time(lambda i: env.step(GAIT[i % 4]), steps)
        assert env.stats.timeouts == env.stats.protocol_errors == 0

    def row(name, value, goal, notes):
        return {"name": f"robot v{version}: {name}", "value": f"{value * 1e3:.3f} ms",
                "baseline": f"{wire * 1e3:.2f} ms", "ratio": value / wire, "goal": goal,
                "notes": notes}

    where = "pty, virtual robot in another process, zero move time"
    size = "8" if version == 1 else "14"
    return [
        row("driver's own time per walk (RobotLink.walk)", link_cpu, "≤ 0.1",
            f"this thread's CPU time per step vs the {size} bytes' wire time at 19,200 baud; "
            f"{where}"),
        row("env's own time per step (CrawlerRobot.step)", env_cpu, "≤ 0.1",
            f"as above, with the Gymnasium step around it; {where}"),
        row("round trip per walk (wall clock)", link_wall, "",
            f"includes the virtual robot's own work and two process switches; {where}"),
        row("env round trip per step (wall clock)", env_wall, "", where),
    ]


def _move_time_row(url: str, move_time: float) -> dict:
    from crawlerlib.robot.environment import CrawlerRobot

    with CrawlerRobot(url, timeout=1.0) as env:
        env.reset()
        started = time.perf_counter()
        for i in range(MOVE_STEPS):
            env.step(GAIT[i % 4])
        per_step = (time.perf_counter() - started) / MOVE_STEPS
    return {"name": "virtual robot: wall time per step at the default move time",
            "value": f"{per_step * 1e3:.1f} ms", "baseline": f"{move_time * 1e3:.0f} ms",
            "ratio": per_step / move_time, "goal": "≈ 1 (300 actions ≈ 30 s)",
            "notes": f"{MOVE_STEPS} steps on `python -m crawlerlib.robot.virtual` with its "
                     f"defaults (recorded table, σ 1.5 noise, {move_time:g} s per move), pty"}


def measure(steps: int = STEPS) -> list[dict]:
    """Rows for benchmarks/run.py: name, value, baseline, ratio, goal, notes."""
    from crawlerlib.robot.virtual import DEFAULT_MOVE_TIME

    if os.name != "posix":
        return [{"name": "robot driver", "notes": "needs a pty (Linux or macOS): skipped"}]
    rows = []
    process, url = _start_virtual_robot("--move-time", "0", "--noise", "0")
    try:
        for version in (1, 2):  # one after the other, against the same robot process
            rows += _driver_rows(url, version, steps)
    finally:
        process.terminate()
        process.wait(timeout=10)
    process, url = _start_virtual_robot()  # the defaults, as a class uses it
    try:
        rows.append(_move_time_row(url, DEFAULT_MOVE_TIME))
    finally:
        process.terminate()
        process.wait(timeout=10)
    rows.append(_firmware_row())
    return rows


def _firmware_row(walks: int = 12) -> dict:
    """The reference firmware's round trip per walk in simavr, through the real driver (v1),
    with the default timing of a real robot (firmware/sim/roundtrip.py measures more)."""
    import tempfile
    from pathlib import Path

    sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "firmware" / "sim"))
    import roundtrip  # noqa: E402  (it puts the harness's Python side on the path)

    missing = roundtrip.missing_requirements()
    if missing:
        return {"name": FIRMWARE_ROW, "notes": "needs the Debian packages " + ", ".join(missing)}
    with tempfile.TemporaryDirectory() as scratch:
        elf, harness, _ = roundtrip.build(Path(scratch) / "build")
        wall, simulated = roundtrip.measure(elf, harness, Path(scratch) / "run", 1, walks)
    return {"name": FIRMWARE_ROW, "value": f"{wall * 1e3:.1f} ms",
            "notes": f"firmware time {simulated * 1e3:.1f} ms per walk (servo frames and "
                     f"settling); default timing, protocol v1, median of {walks} walks"}


if __name__ == "__main__":
    for r in measure():
        ratio = r.get("ratio")
        print(f"{r['name']}: {r.get('value', '')} vs {r.get('baseline', '')} "
              f"→ ratio {'' if ratio is None else f'{ratio:.3f}'} (goal {r.get('goal', '')}) "
              f"— {r.get('notes', '')}")
