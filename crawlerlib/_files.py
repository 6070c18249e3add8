"""Atomic file writing: a crash or a full disk never leaves half a file behind.

We write to a hidden temporary file in the target's folder, flush it to disk
and rename it over the target; a rename is atomic on every operating system we
support. Saving also:

- never touches the process umask (other threads may be creating files): the
  temporary file is created with ``os.open(..., 0o666)`` and the kernel applies
  the umask itself;
- keeps the mode of a file it replaces (a private ``0600`` table stays private);
- follows symbolic links: saving to a link writes the file it points to and
  leaves the link in place;
- removes stale temporary files of the same target that a killed save left
  behind (their names carry the id of the process that wrote them).
"""

from __future__ import annotations

import errno
import os
import re
import secrets
import stat
import time
from pathlib import Path

#: A temporary file of an older crawlerlib (``tempfile.mkstemp``'s names carry no
#: process id) counts as stale once it is this old, in seconds.
STALE_AFTER = 3600.0
_TEMP = re.compile(r"\.(?P<name>.+)\.(?:(?P<pid>\d+)-[0-9a-f]+|[a-z0-9_]{8})\.tmp")


def atomic_write_bytes(path: str | os.PathLike, data: bytes) -> Path:
    """Write ``data`` to ``path`` atomically and return ``path`` (as a Path).

    Through a symbolic link, the file the link points to is written; the link stays.

    Raises:
        IsADirectoryError: ``path`` is a folder.
        OSError: ``path`` is a device, a FIFO or a socket (renaming over it would replace it).
        OSError: the folder cannot be created or written (the old file is untouched).
    """
    target = Path(os.path.realpath(path))
    target.parent.mkdir(parents=True, exist_ok=True)
    try:
        old = os.stat(target)
    except FileNotFoundError:
        old = None
    if old is not None and stat.S_ISDIR(old.st_mode):
        raise IsADirectoryError(errno.EISDIR, "is a folder, not a file: give a file name", str(path))
    if old is not None and not stat.S_ISREG(old.st_mode):
        # Renaming over it would replace a device (say /dev/null) or a FIFO with a plain file.
        raise OSError(errno.EINVAL, "is a device, FIFO or socket, not a file: give a file name",
                      str(path))
    tmp = target.parent / f".{target.name}.{os.getpid()}-{secrets.token_hex(4)}.tmp"
    fd = os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_EXCL | getattr(os, "O_CLOEXEC", 0), 0o666)
    try:
        with os.fdopen(fd, "wb") as handle:
            if old is not None and hasattr(os, "fchmod"):  # not on Windows: no mode bits there
                os.fchmod(handle.fileno(), stat.S_IMODE(old.st_mode))
            handle.write(data)
            handle.flush()
            os.fsync(handle.fileno())
        os.replace(tmp, target)
    except BaseException:
        _remove(tmp)
        raise
    _sync_folder(target.parent)
    remove_stale_temporaries(target)
    return Path(path)


def atomic_write_text(path: str | os.PathLike, text: str) -> Path:
    """Write ``text`` (UTF-8) to ``path`` atomically and return the path."""
    return atomic_write_bytes(path, text.encode("utf-8"))


def remove_stale_temporaries(target: Path) -> list[Path]:
    """Delete the temporary files a killed save of ``target`` left in its folder.

    A temporary file is stale when the process that wrote it has ended, or, for a
    name without a process id (an older crawlerlib) and on Windows (where we do not
    ask whether a process lives), when it is older than :data:`STALE_AFTER`. Only our
    own regular files are touched; returns them.
    """
    removed = []
    try:
        names = os.listdir(target.parent)
    except OSError:
        return removed
    for name in names:
        match = _TEMP.fullmatch(name)
        if not match or match["name"] != target.name:
            continue
        path = target.parent / name
        try:
            info = os.lstat(path)
        except OSError:
            continue
        if not stat.S_ISREG(info.st_mode) or info.st_uid != getattr(os, "getuid", lambda: 0)():
            continue
        pid = match["pid"]
        old = time.time() - info.st_mtime > STALE_AFTER
        stale = (not _running(int(pid))) if pid and os.name == "posix" else old
        if stale and _remove(path):
            removed.append(path)
    return removed


def _running(pid: int) -> bool:
    """Is process ``pid`` alive? (POSIX only: on Windows ``os.kill(pid, 0)`` sends Ctrl+C.)"""
    if pid == os.getpid():
        return True  # another thread of ours may be saving right now
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except (PermissionError, OverflowError):
        return True  # someone else's process: leave its file alone
    return True


def _remove(path: Path) -> bool:
    try:
        os.unlink(path)
    except OSError:
        return False
    return True


def _sync_folder(folder: Path) -> None:
    """Flush the rename to disk too (a power cut after a save keeps the new file)."""
    try:
        fd = os.open(folder, os.O_RDONLY)
    except OSError:
        return
    try:
        os.fsync(fd)
    except OSError:
        pass  # some file systems cannot sync a folder; the rename itself is still atomic
    finally:
        os.close(fd)


def header_problem(header: object, file_format: str, version: int, what: str) -> str | None:
    """What is wrong with a file's ``{"format": ..., "version": ...}`` header, or ``None``.

    Every file we write starts with such a header, so a loader can tell a file of
    another kind or of a newer crawlerlib from a damaged one.
    """
    if not isinstance(header, dict) or header.get("format") != file_format:
        return f"not a crawlerlib {what} file (no \"format\": \"{file_format}\")"
    if header.get("version") != version:
        return (f"{what} format version {header.get('version')!r}; "
                f"this crawlerlib reads version {version}")
    return None
