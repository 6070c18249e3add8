"""The robot driver's own time per step, against the time a step's bytes take on the wire.

A step sends 3 bytes and receives 5: at 19,200 baud (8N1, 10 bits a byte) that
is 4.17 ms on the wire, before the servos even move. The goal is that the
driver's own work stays under 10 % of it, so the link, not the software, is
the limit.

The virtual robot runs in a separate process on a pseudo-terminal with zero
move time (a pty has no wire delay), so it does not share this process's
interpreter. "Own time" is this thread's CPU time (``time.thread_time``):
what the driver spends working, not waiting for the reply.

    python benchmarks/bench_robot.py
"""

from __future__ import annotations

import os
import subprocess
import sys
import time

STEPS = 2000
GAIT = (3, 1, 2, 0)  # RIGHT, DOWN, LEFT, UP: the recorded robot's best gait from A3


def _start_virtual_robot() -> tuple[subprocess.Popen, str]:
    command = [sys.executable, "-m", "crawlerlib.robot.virtual", "--recorded", "--start", "A3",
               "--move-time", "0"]
    process = subprocess.Popen(command, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    line = process.stdout.readline()
    if not line.startswith("Virtual crawler robot on "):
        process.kill()
        raise RuntimeError(f"the virtual robot did not start: {process.stderr.read()}")
    return process, line.split(" on ", 1)[1].split()[0]


def _time(step, n: int) -> tuple[float, float]:
    """(CPU seconds of this thread, wall seconds) per call of ``step(i)``."""
    for i in range(50):  # warm up
        step(i)
    cpu, wall = time.thread_time(), time.perf_counter()
    for i in range(n):
        step(i)
    return (time.thread_time() - cpu) / n, (time.perf_counter() - wall) / n


def measure(steps: int = STEPS) -> list[dict]:
    """Rows for benchmarks/run.py: name, value, baseline, ratio, goal, notes."""
    from crawlerlib.robot import protocol
    from crawlerlib.robot.driver import RobotLink
    from crawlerlib.robot.environment import CrawlerRobot

    wire = protocol.wire_time(len(protocol.walk_frame(0)) + protocol.REPLY_SIZE)
    if os.name != "posix":
        return [{"name": "robot driver", "notes": "needs a pty (Linux or macOS): skipped"}]
    process, url = _start_virtual_robot()
    try:
        with RobotLink(url, timeout=1.0) as link:
            link_cpu, link_wall = _time(lambda i: link.walk(GAIT[i % 4]), steps)
        with CrawlerRobot(url, timeout=1.0) as env:
            env.reset()
            env_cpu, env_wall = _time(lambda i: env.step(GAIT[i % 4]), steps)
            assert env.stats.timeouts == env.stats.protocol_errors == 0
    finally:
        process.terminate()
        process.wait(timeout=10)

    def row(name, value, goal, notes):
        return {"name": name, "value": f"{value * 1e3:.3f} ms", "baseline": f"{wire * 1e3:.2f} ms",
                "ratio": value / wire, "goal": goal, "notes": notes}

    where = "pty, virtual robot in another process, zero move time"
    return [
        row("robot driver: own time per walk (RobotLink.walk)", link_cpu, "≤ 0.1",
            f"this thread's CPU time per step vs the 8 bytes' wire time at 19,200 baud; {where}"),
        row("robot env: own time per step (CrawlerRobot.step)", env_cpu, "≤ 0.1",
            f"as above, with the Gymnasium step around it; {where}"),
        row("robot round trip per walk (wall clock)", link_wall, "",
            f"includes the virtual robot's own work and two process switches; {where}"),
        row("robot env round trip per step (wall clock)", env_wall, "", where),
    ]


if __name__ == "__main__":
    for r in measure():
        print(f"{r['name']}: {r.get('value', '')} vs {r.get('baseline', '')} "
              f"→ ratio {r.get('ratio', float('nan')):.3f} (goal {r.get('goal', '')}) "
              f"— {r.get('notes', '')}")
