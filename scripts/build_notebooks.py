"""Build the solution notebooks from their sources in notebooks/src, execute them, make student versions.

    python scripts/build_notebooks.py              # every lesson
    python scripts/build_notebooks.py 03 05        # only lessons 03 and 05
    python scripts/build_notebooks.py --no-execute # build only (outputs empty)

``notebooks/src/NN_name.py`` (percent format) → ``notebooks/solutions/NN_name.ipynb``
(executed in place, outputs committed) → ``notebooks/NN_name.ipynb`` (student
version). Prints how long each notebook took to execute.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from crawlerlib.lessons import authoring  # noqa: E402


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("lessons", nargs="*", help="lesson numbers (default: all)")
    parser.add_argument("--no-execute", action="store_true")
    parser.add_argument("--timeout", type=int, default=120, help="per-cell timeout in seconds")
    args = parser.parse_args()
    sources = sorted((ROOT / "notebooks" / "src").glob("[0-9][0-9]_*.py"))
    if args.lessons:
        sources = [s for s in sources if s.name[:2] in args.lessons]
    targets = []
    for source in sources:
        target = ROOT / "notebooks" / "solutions" / (source.stem + ".ipynb")
        target.parent.mkdir(parents=True, exist_ok=True)
        authoring.write_notebook(authoring.build_notebook(source), target)
        print(f"built   {target.relative_to(ROOT)}")
        targets.append(target)
    authoring.execute_and_regenerate(targets, ROOT, args.timeout, execute=not args.no_execute)
    return 0


if __name__ == "__main__":
    sys.exit(main())
