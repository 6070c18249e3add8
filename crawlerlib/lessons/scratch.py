"""The lessons' scratch folder: a private place for the files a lesson writes.

A folder in the shared temporary folder (``/tmp``) can be made by anyone first.
If another user had made ``crawlerlib-lessons-<you>`` writable for everyone,
they could swap the Q-table a lesson saves and later loads. So the folder is
used only when it is a real folder (not a symlink), owned by you and writable
by nobody else; otherwise the lesson gets a fresh private folder instead, and
a warning says why.
"""

from __future__ import annotations

import os
import stat
import tempfile
import warnings
from pathlib import Path

# The folder chosen for each wanted path in this session, so that later lessons in the
# same kernel read what earlier ones wrote even when a fresh folder had to be made.
_CHOSEN: dict[Path, Path] = {}


def scratch_folder(name: str | None = None) -> Path:
    """A private folder for the files a lesson writes (Q-tables, worlds), outside the course folder.

    It is in the system's temporary folder, so running a lesson never adds files
    to the notebooks' folder; the same folder is reused by later lessons. Each user
    gets their own (``crawlerlib-lessons-<user>``), made readable and writable by
    that user only. A folder of that name that is a symlink, belongs to someone
    else or can be written by others is never used: a fresh private folder is made
    instead (with a warning).

    Args:
        name: the folder's name in the temporary folder (default: per user, as above).
    """
    if name is not None and (not isinstance(name, str) or not name or Path(name).name != name):
        raise ValueError(f"name must be a plain folder name (no '/' or '..'), got {name!r}")
    wanted = Path(tempfile.gettempdir()) / (name or f"crawlerlib-lessons-{_user_tag()}")
    chosen = _CHOSEN.get(wanted)
    if chosen is not None and _is_private(chosen):
        return chosen
    try:
        wanted.mkdir(mode=0o700)
    except FileExistsError:
        pass
    problem = _why_not_private(wanted)
    if problem is None:
        chosen = wanted
    else:
        chosen = Path(tempfile.mkdtemp(prefix=wanted.name + "-"))   # mode 0700, ours
        warnings.warn(f"{wanted} {problem}, so it is not used: this session's lesson files go to "
                      f"{chosen} instead. Remove {wanted} (or ask whoever made it) to get it back.",
                      stacklevel=2)
    _CHOSEN[wanted] = chosen
    return chosen


def forget_scratch_folders() -> None:
    """Forget the folders chosen in this session (for tests)."""
    _CHOSEN.clear()


def _is_private(folder: Path) -> bool:
    return _why_not_private(folder) is None


def _why_not_private(folder: Path) -> str | None:
    """Why ``folder`` is not safe to use, or None when it is ours alone."""
    try:
        info = os.lstat(folder)
    except OSError as error:
        return f"cannot be read ({error.strerror})"
    if stat.S_ISLNK(info.st_mode):
        return "is a symbolic link"
    if not stat.S_ISDIR(info.st_mode):
        return "is not a folder"
    if not hasattr(os, "getuid"):   # Windows: the temporary folder is the user's own already
        return None
    if info.st_uid != os.getuid():
        return "belongs to another user"
    if info.st_mode & (stat.S_IWGRP | stat.S_IWOTH):
        return "can be written by other users"
    return None


def _user_tag() -> str:
    """The login name made safe for a folder name, or the user id if there is none."""
    import getpass
    import re

    try:
        user = getpass.getuser()
    except Exception:  # no login name (e.g. a container's uid without a passwd entry)
        user = ""
    user = re.sub(r"[^A-Za-z0-9._-]", "_", user).strip(".")
    if user:
        return user
    return f"uid{os.getuid()}" if hasattr(os, "getuid") else "user"
