"""Generate the student notebooks from the solution notebooks (the one source of truth).

    python scripts/make_student_notebooks.py          # write notebooks/NN_*.ipynb
    python scripts/make_student_notebooks.py --check  # exit 1 if any is out of date

Cells tagged ``solution`` are dropped; in cells tagged ``exercise`` the code
between ``### BEGIN SOLUTION`` and ``### END SOLUTION`` becomes a stub; all
outputs are cleared. See :mod:`crawlerlib.lessons.authoring`.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import nbformat

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from crawlerlib.lessons import authoring  # noqa: E402


def out_of_date(folder: Path) -> list[Path]:
    stale = []
    for solution in sorted((folder / "solutions").glob("[0-9][0-9]_*.ipynb")):
        wanted = nbformat.writes(authoring.student_notebook(nbformat.read(solution, as_version=4))) + "\n"
        target = authoring.student_path(solution)
        if not target.exists() or target.read_text("utf-8") != wanted:
            stale.append(target)
    return stale


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--check", action="store_true", help="only report out-of-date files")
    args = parser.parse_args()
    folder = ROOT / "notebooks"
    if args.check:
        stale = out_of_date(folder)
        for path in stale:
            print(f"out of date: {path.relative_to(ROOT)}")
        return 1 if stale else 0
    for path in authoring.make_student_notebooks(folder):
        print(f"wrote {path.relative_to(ROOT)}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
