"""How long each lesson notebook takes to execute headless, against a notebook that only imports.

The goal (issue 5): every notebook in at most 20 s and the whole sequence in at most
90 s on a 2-core machine. The notebooks are executed exactly as nbval and
``scripts/execute_notebooks.py`` run them (nbclient, kernel ``python3``), from a
temporary copy so the committed outputs are not touched. The baseline is a
notebook with the single cell ``import crawlerlib as cl``, executed in the same
run: the kernel start and the import every lesson pays, so the ratio says how
much work the lesson itself adds. The absolute times are the ones the goals are
about; on a busy machine they are only an upper bound.

    python benchmarks/bench_lessons.py
"""

from __future__ import annotations

import shutil
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from crawlerlib.lessons import authoring  # noqa: E402

GOAL_EACH, GOAL_ALL = 20.0, 90.0


def _baseline(folder: Path) -> float:
    import nbformat

    nb = nbformat.v4.new_notebook()
    nb.metadata["kernelspec"] = {"display_name": "Python 3", "language": "python", "name": "python3"}
    nb.cells = [nbformat.v4.new_code_cell("import crawlerlib as cl")]
    path = folder / "baseline.ipynb"
    nbformat.write(nb, path)
    return authoring.execute_notebook(path, write=False)[0]


def time_lessons(folder: Path | None = None) -> tuple[float, dict[str, float]]:
    """``(baseline seconds, {lesson name: seconds})``, each solution notebook executed once."""
    solutions = sorted((authoring.notebooks_dir() / "solutions").glob("[0-9][0-9]_*.ipynb"))
    with tempfile.TemporaryDirectory() as tmp:
        work = Path(tmp) if folder is None else folder
        baseline = _baseline(work)
        times = {}
        for solution in solutions:
            copy = work / solution.name
            shutil.copy(solution, copy)
            times[solution.stem] = authoring.execute_notebook(copy, write=False)[0]
    return baseline, times


def measure() -> list[dict]:
    baseline, times = time_lessons()
    rows = []
    for name, seconds in times.items():
        rows.append({"name": f"lesson {name} (s)", "value": seconds, "baseline": baseline,
                     "ratio": seconds / baseline, "goal": f"≤ {GOAL_EACH:g} s",
                     "notes": "ok" if seconds <= GOAL_EACH else "OVER the goal"})
    total = sum(times.values())
    rows.append({"name": "all lessons (s)", "value": total, "baseline": baseline * len(times),
                 "ratio": total / (baseline * len(times)), "goal": f"≤ {GOAL_ALL:g} s",
                 "notes": ("ok" if total <= GOAL_ALL else "OVER the goal")
                 + "; baseline: an import-only notebook per lesson"})
    return rows


if __name__ == "__main__":
    for row in measure():
        print(f"{row['name']:<45} {row['value']:6.1f}  (baseline {row['baseline']:5.1f}, "
              f"×{row['ratio']:4.1f})  goal {row['goal']}  {row['notes']}")
