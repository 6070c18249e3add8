"""Atomic file writing: a crash or a full disk never leaves half a file behind.

We write to a temporary file in the same folder, flush it to disk and rename it
over the target; a rename is atomic on every operating system we support.
"""

from __future__ import annotations

import os
import tempfile
from pathlib import Path


def atomic_write_bytes(path: str | os.PathLike, data: bytes) -> Path:
    """Write ``data`` to ``path`` atomically and return the path."""
    target = Path(path)
    target.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{target.name}.", suffix=".tmp", dir=target.parent)
    try:
        with os.fdopen(fd, "wb") as handle:
            handle.write(data)
            handle.flush()
            os.fsync(handle.fileno())
        os.chmod(tmp, 0o666 & ~_umask())  # mkstemp makes owner-only files; keep the usual rights
        os.replace(tmp, target)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise
    return target


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def atomic_write_text(path: str | os.PathLike, text: str) -> Path:
    """Write ``text`` (UTF-8) to ``path`` atomically and return the path."""
    return atomic_write_bytes(path, text.encode("utf-8"))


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
