"""What keeps a command-line run's work safe.

- :func:`save_problem` checks ``--save``'s destination before a robot is
  connected, so a run never learns for minutes and then fails at its first
  checkpoint.
- :class:`StopOnSignals` turns Ctrl+C (SIGINT), SIGTERM (a job scheduler, a
  ``kill``) and SIGHUP (a closed terminal) into "stop after this step", so the
  checkpoint saves everything and the command line can say where.
"""

from __future__ import annotations

import os
import signal
import tempfile
import threading
from pathlib import Path

#: The signals that end a run cleanly (those this operating system has).
STOP_SIGNALS = tuple(getattr(signal, name) for name in ("SIGINT", "SIGTERM", "SIGHUP")
                     if hasattr(signal, name))


def save_problem(path: str, flag: str = "--save", example: str = "q.npz") -> str | None:
    """Why a file could not be written to ``path``, in words; ``None`` if it can.

    Checks the name, that it is not a folder or a device, that the folders above
    it are folders, and writes (and removes) a probe file in the nearest one that
    exists, which catches missing permissions and read-only disks alike.

    Args:
        path: the file given on the command line.
        flag, example: the option's name and an example file name, for the message.
    """
    if not path:
        return f"{flag} needs a file name, e.g. {flag} {example}"
    target = Path(path)
    try:
        if target.is_dir():
            return (f"{flag} {path} is a folder: give a file in it, "
                    f"e.g. {flag} {target / example}")
        if target.exists() and not target.is_file():
            return f"{flag} {path} is not a regular file (a device or a pipe): give a file name"
        folder = target.absolute().parent
        while not folder.exists() and folder != folder.parent:
            folder = folder.parent  # the folders that are missing are made when saving
        if not folder.is_dir():
            return f"{flag} {path} cannot be made: {folder} is a file, not a folder"
    except OSError as error:
        return f"{flag} {path} cannot be checked ({error.strerror or error}): choose another {flag}"
    return _probe(folder, path, flag)


def _probe(folder: Path, path: str, flag: str) -> str | None:
    try:
        fd, probe = tempfile.mkstemp(prefix=".crawlerlib-probe-", dir=folder)
    except OSError as error:
        return (f"{flag} {path}: cannot write in the folder {folder} "
                f"({error.strerror or error}): choose another {flag}")
    os.close(fd)
    os.unlink(probe)
    return None


class StopOnSignals:
    """Within ``with``, a stop signal ends ``experiment``'s run after its current step.

    The handler only notes the signal; a step observer then calls
    ``experiment.stop()``, so no step is cut in half (a robot's reply is still
    read) and the run ends through the normal path, where checkpoints save. A
    second signal raises :class:`KeyboardInterrupt` at once. Signal handlers can
    only be installed in the main thread; elsewhere the run is not guarded.

    Attributes:
        signal: the signal that arrived (``None``: none did).
    """

    def __init__(self, experiment) -> None:
        self.experiment = experiment
        self.signal: int | None = None
        self._previous: dict[int, object] = {}

    @property
    def name(self) -> str:
        """The signal's name, e.g. ``"SIGTERM"``."""
        return signal.Signals(self.signal).name if self.signal is not None else ""

    def _handle(self, signum, frame) -> None:
        if self.signal is not None:
            raise KeyboardInterrupt
        self.signal = signum

    def _check(self, experiment, record) -> None:
        if self.signal is not None:
            experiment.stop()

    def __enter__(self) -> StopOnSignals:
        if threading.current_thread() is threading.main_thread():
            for signum in STOP_SIGNALS:
                self._previous[signum] = signal.signal(signum, self._handle)
        self.experiment.add_step_observer(self._check)
        return self

    def __exit__(self, exc_type, exc, tb) -> None:
        self.experiment.step_observers.remove(self._check)
        for signum, previous in self._previous.items():
            signal.signal(signum, previous)
        self._previous.clear()
