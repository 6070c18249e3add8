"""Copy the chosen browser-test screenshots into docs/img/ for the README.

The browser tests (tests/browser) save screenshots of the lessons' widgets, as a
student sees them in JupyterLab (and the presenter page, as Voilà shows it at
1024 × 768), to the git-ignored folder ``screenshots/``.
This script copies the ones the README shows into ``docs/img/``::

    python run.py test tests/browser -m browser   # take fresh screenshots
    python scripts/copy_screenshots.py      # copy the chosen ones
    python scripts/copy_screenshots.py --list

Only the files in CHOSEN are copied (failure screenshots and others stay out of git).
"""

from __future__ import annotations

import argparse
import shutil
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
SOURCE = ROOT / "screenshots"
TARGET = ROOT / "docs" / "img"
#: The screenshots the README shows: file name -> what it is.
CHOSEN = {
    "dashboard.png": "the learning dashboard of lesson 03, learning (ε moved to 0.6 mid-run)",
    "dashboard_q_values.png": "the same dashboard's Q-values view: greedy arrows, four values per cell",
    "reward_editor.png": "the reward editor of lesson 01, cell B2 picked and a reward typed",
    "value_iteration_stepper.png": "the value-iteration stepper of lesson 02 after a few sweeps",
    "presenter.png": "the presenter page (python run.py present) in Voilà on a 1024 × 768 screen, learning",
}


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--list", action="store_true", help="show what would be copied, copy nothing")
    args = parser.parse_args(argv)
    missing = [name for name in CHOSEN if not (SOURCE / name).is_file()]
    if missing:
        print(f"missing in {SOURCE}: {', '.join(missing)}\n"
              "take them first: python run.py test tests/browser  (needs /usr/bin/chromium)",
              file=sys.stderr)
        return 1
    TARGET.mkdir(parents=True, exist_ok=True)
    for name, what in CHOSEN.items():
        source, target = SOURCE / name, TARGET / name
        print(f"{source.relative_to(ROOT)} -> {target.relative_to(ROOT)}  ({what})")
        if not args.list:
            shutil.copyfile(source, target)
    return 0


if __name__ == "__main__":
    sys.exit(main())
