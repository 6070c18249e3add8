"""The widgets' drawing speed and what drawing costs the learner.

    python benchmarks/bench_ui.py        # this file alone
    python benchmarks/run.py ui          # as part of the table

Rows:

- an SVG frame of the reward editor (Q-values view with the learned and best
  gait, the heaviest view) for the 5 × 5 crawler and a 20 × 20 world, against
  the same picture drawn with matplotlib (Agg: ``imshow`` and the numbers),
  the alternative the apps do not use;
- the dashboard's learning throughput while it redraws every picture at 20
  frames per second, against the same background runner not drawing at all;
- a step through the widget-free ``LearningSession`` against the same experiment
  stepped bare (the session's own cost).

Widgets here have no front end (no kernel), so the frame's trip to the browser
is not counted; the throttle keeps that to at most 20 messages per picture a
second.
"""

from __future__ import annotations

import statistics
import sys
import time

import numpy as np

import crawlerlib as cl


def _per_call(function, repeat: int, batches_count: int = 5) -> float:
    """Median seconds per call over a few batches."""
    batches = []
    for _ in range(batches_count):
        start = time.perf_counter()
        for _ in range(repeat):
            function()
        batches.append((time.perf_counter() - start) / repeat)
    return statistics.median(batches)


def _editor(size: int):
    from crawlerlib.ui.editor import RewardEditor

    rng = np.random.default_rng(0)
    if size == 5:
        world = cl.recorded_robot()
    else:
        world = cl.GridWorld(size, size, rng.integers(-30, 30, (size, size, 4)))
    Q = cl.QTable(world)
    Q.values[...] = np.where(world.valid, rng.normal(size=Q.values.shape), 0.0)
    editor = RewardEditor(world, Q=Q)
    editor.show_q(Q)
    editor.best_box.value = True
    editor.select(world.n_states // 2)
    editor.current = 1
    return editor, world, Q


def _matplotlib_frame(world, Q):
    """The same grid with matplotlib: a heat map and four numbers per cell, drawn to pixels."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6, 6))

    def draw():
        ax.clear()
        ax.imshow(Q.values.max(axis=1).reshape(world.rows, world.cols), cmap="RdYlGn")
        for s in range(world.n_states):
            r, c = divmod(s, world.cols)
            for a, (dx, dy) in enumerate(((0, -0.3), (0, 0.3), (-0.3, 0), (0.3, 0))):
                ax.text(c + dx, r + dy, f"{Q.values[s, a]:.1f}", ha="center", va="center", fontsize=5)
        fig.canvas.draw()

    return draw, lambda: plt.close(fig)


def frame_rows() -> list[dict]:
    rows = []
    for size, goal_ms in ((5, 5.0), (20, 50.0)):
        editor, world, Q = _editor(size)
        svg_time = _per_call(editor.frame, 200 if size == 5 else 20)
        draw, close = _matplotlib_frame(world, Q)
        mpl_time = _per_call(draw, 2, 3) if size == 5 else _per_call(draw, 1, 2)
        close()
        rows.append({
            "name": f"SVG frame, {size} × {size} editor (Q-values + gaits), ms",
            "value": svg_time * 1000, "baseline": mpl_time * 1000, "ratio": svg_time / mpl_time,
            "goal": f"value ≤ {goal_ms:g} ms",
            "notes": f"baseline: the same grid with matplotlib imshow + text (Agg); "
                     f"{len(editor.frame()) // 1024} KiB",
        })
    return rows


def _throughput(runner, seconds: float, counter) -> float:
    before = counter()
    start = time.perf_counter()
    runner.start()
    time.sleep(seconds)
    runner.pause()
    return (counter() - before) / (time.perf_counter() - start)


def throughput_row(seconds: float = 1.5, rounds: int = 3) -> dict:
    from crawlerlib.ui.dashboard import LearningDashboard
    from crawlerlib.ui.runner import Runner

    dashboard = LearningDashboard(cl.CrawlerSim(noise=1.0, seed=0), seed=0, speed=None, name="bench")
    plain = Runner(dashboard._step_once, name="bench-plain")  # the same steps, no drawing
    frames = []
    drawing = dashboard.runner
    redraw = drawing._frame
    drawing._frame = lambda: (frames.append(1), redraw())

    def counter():
        return dashboard.experiment.total_steps

    with_drawing, without = [], []
    for _ in range(rounds):  # alternate, so a busy moment hurts both
        without.append(_throughput(plain, seconds, counter))
        frames.clear()
        with_drawing.append(_throughput(drawing, seconds, counter))
    fps = len(frames) / seconds
    plain.stop()
    dashboard.close()
    value, baseline = statistics.median(with_drawing), statistics.median(without)
    return {
        "name": "dashboard learning while drawing at 20 fps, steps/s",
        "value": value, "baseline": baseline, "ratio": value / baseline, "goal": "ratio ≥ 0.5",
        "notes": f"CrawlerSim, Q-learning, ε-greedy; baseline: the same runner without drawing; "
                 f"{fps:.0f} frames/s drawn (robot, reward plot, gait bars, 5 × 5 editor)",
    }


def session_row(steps: int = 5000, rounds: int = 5) -> dict:
    """A step through the widget-free LearningSession (what the dashboard's runner calls) against
    the same experiment stepped bare: what the session's checks and observers cost."""
    from crawlerlib.ui.session import LearningSession

    session = LearningSession(cl.CrawlerSim(noise=1.0, seed=0), algorithm="Q-learning", seed=0)
    env = cl.CrawlerSim(noise=1.0, seed=0)
    Q = cl.QTable(env, session.initial)
    agent = cl.Agent(cl.EpsilonGreedy(Q, session.epsilon, seed=0))
    agent.add_observer(cl.QLearning(Q, session.alpha, session.gamma))
    bare = cl.Experiment(agent, env, episodes=10**9, steps=session.steps, seed=0, history_limit=50_000)
    bare.add_step_observer(lambda experiment, record: None)  # the dashboard's views, drawing nothing
    through, plain = [], []
    for _ in range(rounds):  # alternate, so a busy moment hurts both
        plain.append(steps / _seconds(bare.step, steps))
        through.append(steps / _seconds(session.step, steps))
    value, baseline = statistics.median(through), statistics.median(plain)
    return {
        "name": "LearningSession.step, steps/s",
        "value": value, "baseline": baseline, "ratio": value / baseline, "goal": "ratio ≥ 0.9",
        "notes": "CrawlerSim, Q-learning, ε-greedy; baseline: the same Experiment stepped bare",
    }


def _seconds(function, repeat: int) -> float:
    start = time.perf_counter()
    for _ in range(repeat):
        function()
    return time.perf_counter() - start


def measure() -> list[dict]:
    return frame_rows() + [throughput_row(), session_row()]


if __name__ == "__main__":
    for row in measure():
        print(f"{row['name']}: {row['value']:.3g} (baseline {row['baseline']:.3g}, "
              f"ratio {row['ratio']:.3g}; goal {row['goal']}) — {row['notes']}", file=sys.stdout)
