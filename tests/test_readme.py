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
    assert "cl.LAB_SETTINGS" in example and "cl.greedy_cycle(Q, env)" in example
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
    """The sentence under the example: after 300 steps about 49 runs in 50 walk forward,
    fewer than one in ten the best gait; the paper's settings fewer than one in five.
    Measured over seeds 0–99: 0.98 forward, 0.08 best; the paper's settings 0.16 forward."""
    import numpy as np

    import crawlerlib as cl

    env = cl.recorded_robot(noise=1.5)
    truth = cl.recorded_robot()
    best = cl.best_gait(truth).reward_per_step
    s = cl.LAB_SETTINGS
    lab = cl.batch_run(env, s["algorithm"], seeds=100, steps=300, alpha=s["alpha"],
                       gamma=s["gamma"], epsilon=s["epsilon"], initial=s["initial"])
    gaits = np.array([g.reward_per_step for g in lab.greedy_gaits(truth)])
    assert np.mean(gaits > 0) >= 0.95, np.mean(gaits > 0)
    assert np.mean(np.isclose(gaits, best)) < 0.1
    paper = cl.batch_run(env, seeds=100, steps=300, alpha=0.3, gamma=0.9, epsilon=0.1,
                         initial=0.0)
    forward = np.mean([g.reward_per_step > 0 for g in paper.greedy_gaits(truth)])
    assert forward < 0.2, forward
