"""The README's promises: two set-up commands, CI runs the second verbatim, the example runs."""

import re
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
README = (ROOT / "README.md").read_text(encoding="utf-8")


def quick_start_commands() -> list[str]:
    section = README.split("## Quick start", 1)[1].split("\n## ", 1)[0]
    blocks = re.findall(r"```[a-z]*\n(.*?)```", section, flags=re.S)
    assert len(blocks) == 1, "the Quick start section must hold exactly one code block"
    return [line.strip() for line in blocks[0].splitlines() if line.strip()]


def test_quick_start_has_two_commands_lessons_then_tests():
    commands = quick_start_commands()
    assert len(commands) == 2
    assert "lessons" in commands[0] and "test" in commands[1]


def test_ci_runs_the_readme_test_command_verbatim():
    ci = (ROOT / ".ci" / "run").read_text(encoding="utf-8").splitlines()
    assert quick_start_commands()[1] in [line.strip() for line in ci]


def test_the_readme_example_runs_and_prints_a_gait():
    example = re.search(r"```python\n(.*?)```", README, flags=re.S).group(1)
    assert "cl.CrawlerSim()" in example and "cl.greedy_cycle(Q, env)" in example
    result = subprocess.run([sys.executable, "-c", example], capture_output=True, text=True,
                            cwd=ROOT, timeout=120)
    assert result.returncode == 0, result.stderr
    assert re.search(r"per step", result.stdout), result.stdout


def test_import_needs_no_widgets_serial_or_pyplot():
    code = ("import sys, crawlerlib as cl; "
            "heavy = [m for m in ('ipywidgets', 'serial', 'matplotlib', 'tqdm') if m in sys.modules]; "
            "print(heavy)")
    result = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert result.returncode == 0, result.stderr
    assert result.stdout.strip() == "[]"


def test_the_readme_odds_hold_over_seeds():
    """The sentence under the example: after 300 steps about four runs in five walk
    forward; the best gait after 2000 steps in about two runs in three."""
    import numpy as np

    import crawlerlib as cl

    env = cl.CrawlerSim()
    best = cl.best_gait(env).reward_per_step
    runs = cl.batch_run(env, seeds=100, steps=2000, alpha=0.3, gamma=0.9, epsilon=0.1,
                        initial=0.0, track_gait=True)
    forward_at_300 = np.mean(runs.gait_rewards[:, 299] > 0)
    best_at_2000 = np.mean(np.isclose(runs.gait_rewards[:, -1], best))
    assert forward_at_300 >= 0.7, forward_at_300
    assert 0.5 <= best_at_2000 <= 0.85, best_at_2000
