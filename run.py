"""Set up crawlerlib and open the lessons, or run every test — on Linux, macOS and Windows.

    python run.py lessons    # install into .venv, then open the lessons in JupyterLab
    python run.py test       # install into .venv, then run the whole test suite
    python run.py present    # install into .venv, then serve the dashboard alone with Voilà

Everything is installed from environment.txt into a virtual environment in
``.venv`` beside this file (the first run takes a few minutes; later runs only
re-install when environment.txt or pyproject.toml changed). Extra arguments
after ``test`` go to pytest, e.g. ``python run.py test tests/learning -x``; after
``lessons`` to JupyterLab and after ``present`` to Voilà (e.g. ``--port=8867``).

``present`` serves ``notebooks/present.ipynb`` — one cell that opens the learning
dashboard — as a page of its own, for a lecture hall's projector.

Jupyter refuses to start as root ("Running as root is not recommended"); in a
container or on an admin account ``lessons`` therefore passes ``--allow-root``
and says so.
"""

from __future__ import annotations

import hashlib
import os
import subprocess
import sys
import venv
from pathlib import Path

ROOT = Path(__file__).resolve().parent
VENV = ROOT / ".venv"
STAMP = VENV / ".crawlerlib-installed"

#: The whole suite: the library's tests, then every lesson under nbval. nbval runs the
#: solution notebooks (the executed source of truth; the student versions are generated
#: from them and tests/notebooks runs those); the sanitizer blanks outputs that may vary.
TEST_ARGS = ["-p", "no:cacheprovider", "tests", "notebooks/solutions", "--nbval",
             "--nbval-current-env", "--nbval-sanitize-with", "notebooks/sanitize.cfg",
             "--nbval-cell-timeout", "120"]


def venv_python() -> Path:
    scripts = "Scripts" if os.name == "nt" else "bin"
    return VENV / scripts / ("python.exe" if os.name == "nt" else "python")


def install() -> Path:
    """Create .venv and install environment.txt into it, unless that is already done."""
    if sys.version_info < (3, 10):
        sys.exit(f"crawlerlib needs Python 3.10 or newer; this is {sys.version.split()[0]}")
    wanted = hashlib.sha256(b"".join((ROOT / name).read_bytes()
                                     for name in ("environment.txt", "pyproject.toml"))).hexdigest()
    python = venv_python()
    if python.exists() and STAMP.exists() and STAMP.read_text().strip() == wanted:
        return python
    if not python.exists():
        print(f"Creating a virtual environment in {VENV} ...", flush=True)
        venv.EnvBuilder(with_pip=True).create(VENV)
    print("Installing the lessons' packages from environment.txt (a few minutes the first time) ...",
          flush=True)
    subprocess.run([python, "-m", "pip", "install", "--disable-pip-version-check", "-q",
                    "-r", "environment.txt"], cwd=ROOT, check=True)
    STAMP.write_text(wanted)
    return python


COMMANDS = ("lessons", "test", "present")
FIRST_LESSON = "notebooks/00_meet_the_crawler.ipynb"
PRESENTER = "notebooks/present.ipynb"


def running_as_root() -> bool:
    """True for the superuser on POSIX (Windows has no ``os.geteuid``: never root there)."""
    geteuid = getattr(os, "geteuid", None)
    return geteuid is not None and geteuid() == 0


def command(name: str, python: Path, extra: list[str]) -> list:
    """The command line that ``python run.py <name> <extra...>`` runs."""
    if name == "lessons":
        root = []
        if running_as_root() and "--allow-root" not in extra:
            print("Running as root (a container or an admin account): "
                  "starting JupyterLab with --allow-root.", flush=True)
            root = ["--allow-root"]
        return [python, "-m", "jupyter", "lab", FIRST_LESSON, *root, *extra]
    if name == "present":
        return [python, "-m", "voila", PRESENTER, *extra]
    return [python, "-m", "pytest", *TEST_ARGS, *extra]


def main(argv: list[str]) -> int:
    if not argv or argv[0] not in COMMANDS:
        print(__doc__)
        return 2
    python = install()
    return subprocess.call(command(argv[0], python, argv[1:]), cwd=ROOT)


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
