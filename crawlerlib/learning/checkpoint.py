"""Checkpoints: nothing learned is lost when a long run on the robot fails.

A run on the hardware can end any time: a battery runs flat, the radio drops
out, a cable is pulled. A :class:`Checkpoint` saves the Q-table every ``every``
steps and once more when the run ends, error or not, so at most the step that
failed is lost. :func:`resume_qtable` picks the saved table up again::

    Q = cl.resume_qtable("robot_q.npz", robot)        # the saved table, or a fresh one
    ...                                               # agent, learner, experiment with Q
    checkpoint = cl.Checkpoint(Q, "robot_q.npz", every=10)
    checkpoint.run(experiment)                        # saves every 10 steps and at the end

A :class:`~crawlerlib.learning.model_based.ModelBasedLearner` has learned a
model too; give it to the checkpoint and it saves the model next to the table
(``robot_q.model.npz``), and :func:`resume_model_based` picks both up::

    Q = cl.resume_qtable("robot_q.npz", robot)
    learner = resume_model_based("robot_q.model.npz", Q, gamma=0.9)
    checkpoint = cl.Checkpoint(Q, "robot_q.npz", every=10, learner=learner)

Files are written atomically (:meth:`QTable.save`): a crash during a save
leaves the previous checkpoint intact, never half a file.

If a save fails anyway (a full disk, a removed USB stick, a folder made
read-only), the checkpoint keeps the table in a rescue file in the user's home
folder (``~/crawlerlib-rescued/``, or the temporary folder if there is no
home), warns once with :class:`SaveRescued` naming that file, and the run goes
on, saving there.
"""

from __future__ import annotations

import os
import tempfile
import time
import warnings
from pathlib import Path

from crawlerlib._validate import check_int
from crawlerlib.learning.model_based import ModelBasedLearner
from crawlerlib.learning.qtable import QTable


class SaveRescued(UserWarning):
    """A checkpoint could not save where it was told and saved to a rescue file instead."""


class Checkpoint:
    """A step observer that saves a Q-table every ``every`` steps and when a run ends.

    Args:
        Q: the table being learned.
        path: the ``.npz`` file to write (overwritten each time).
        every: save after this many steps (≥ 1).
        learner: optionally a learner with ``save_model(path)`` (the
            :class:`~crawlerlib.learning.model_based.ModelBasedLearner`): its
            learned model is saved at the same times.
        model_path: where the model goes (default: ``path`` with the suffix
            ``.model.npz``, e.g. ``robot_q.model.npz``).
        rescue: when a save fails with an ``OSError``, save to a rescue file
            instead (see :attr:`rescued`) and warn once; ``False``: raise.

    Use it as an experiment's step observer *and* around the run, so the last
    steps are saved even when the run fails::

        experiment.add_step_observer(checkpoint)
        with checkpoint:
            experiment.run()

    or simply ``checkpoint.run(experiment)``, which does both.
    """

    def __init__(self, Q: QTable, path: str | os.PathLike, every: int = 10, learner=None,
                 model_path: str | os.PathLike | None = None, *, rescue: bool = True) -> None:
        if not callable(getattr(Q, "save", None)):
            raise ValueError(f"Q must be a QTable (something with save(path)), got {Q!r}")
        if learner is not None and not callable(getattr(learner, "save_model", None)):
            raise ValueError("learner must be one that learns a model (something with "
                             f"save_model(path), like cl.ModelBasedLearner), got {learner!r}")
        self.Q = Q
        self.path = Path(path)
        self.learner = learner
        self.model_path = Path(model_path) if model_path is not None else model_path_for(self.path)
        self.every = check_int("every", every, 1)
        self.rescue = bool(rescue)
        self.steps = 0
        self.saved_at: int | None = None
        self.saves = 0
        #: The rescue file the table went to after a save to ``path`` failed (else None).
        self.rescued: Path | None = None
        #: The error of the first save that failed (else None).
        self.save_error: OSError | None = None
        self._failing = False

    def __call__(self, experiment, record) -> None:
        """The step observer: count the step, save when ``every`` steps have passed."""
        self.steps += 1
        if self.steps % self.every == 0:
            self.save()

    def save(self) -> Path:
        """Write the table (and the learner's model, if any) now, atomically.

        Returns the file written: ``path``, or the rescue file once a save there failed.
        """
        if self.rescued is not None:
            return self._write(self.rescued, model_path_for(self.rescued))
        try:
            return self._write(self.path, self.model_path)
        except OSError as error:
            if not self.rescue:
                self._failing = True
                raise
            self.save_error = error
            rescued = rescue_path(self.path)
            try:
                self._write(rescued, model_path_for(rescued))
            except OSError:
                raise error from None  # nowhere to save: say why the first save failed
            self.rescued = rescued
            warnings.warn(f"could not save the Q-table to {self.path} ({error.strerror or error}); "
                          f"it is saved in {rescued} instead, and so are the next checkpoints",
                          SaveRescued, stacklevel=2)
            return rescued

    def _write(self, path: Path, model_path: Path) -> Path:
        if self.learner is not None:
            self.learner.save_model(model_path)
        written = self.Q.save(path)
        self.saved_at = self.steps
        self.saves += 1
        self._failing = False
        return written

    @property
    def written_to(self) -> Path:
        """Where the table is saved: ``path``, or the rescue file."""
        return self.rescued if self.rescued is not None else self.path

    @property
    def unsaved_steps(self) -> int:
        """Steps learned since the last save."""
        return self.steps - (self.saved_at or 0)

    def __enter__(self) -> Checkpoint:
        return self

    def __exit__(self, exc_type, exc, tb) -> None:
        if self._failing and exc_type is not None:
            return  # the save itself failed: trying again would only add a second traceback
        if self.steps != self.saved_at or exc_type is not None:
            self.save()

    def run(self, experiment, max_steps: int | None = None):
        """Run ``experiment`` with this checkpoint attached; save at the end, even on an error."""
        if self not in experiment.step_observers:
            experiment.add_step_observer(self)
        with self:
            return experiment.run(max_steps)

    def __repr__(self) -> str:
        return f"Checkpoint({str(self.path)!r}, every={self.every}, steps={self.steps})"


def rescue_folder() -> Path:
    """Where a checkpoint keeps a table it could not save: ``~/crawlerlib-rescued`` (made
    private to the user), or else a new private folder in the temporary folder."""
    try:
        folder = Path.home() / "crawlerlib-rescued"
        folder.mkdir(mode=0o700, parents=True, exist_ok=True)
        if folder.is_dir() and not folder.is_symlink() and os.access(folder, os.W_OK):
            return folder
    except (OSError, RuntimeError):  # RuntimeError: no home folder could be found
        pass
    # mkdtemp: a fresh folder only this user can enter, so nobody can plant a file in it
    return Path(tempfile.mkdtemp(prefix="crawlerlib-rescued-"))


def rescue_path(path: str | os.PathLike) -> Path:
    """A new rescue file for a table meant for ``path`` (its name, the date and time, a number)."""
    folder, stem = rescue_folder(), Path(path).name.removesuffix(".npz") or "q"
    stamp = time.strftime("%Y%m%d-%H%M%S")
    for number in range(1, 10_000):
        candidate = folder / f"{stem}-rescued-{stamp}-{number}.npz"
        if not candidate.exists() and not candidate.is_symlink():
            return candidate
    raise FileExistsError(f"no free rescue file name in {folder}")


def resume_qtable(path: str | os.PathLike, env, initial: float = 0.0) -> QTable:
    """The Q-table saved at ``path`` if there is one, else a new one for ``env``.

    Raises:
        QTableFileError: the file exists but is damaged or for another grid
            (a run must not silently start from scratch over a saved table).
    """
    if Path(path).exists():
        return QTable.load(path, env)
    return QTable(env, initial)


def model_path_for(path: str | os.PathLike) -> Path:
    """Where a checkpoint saves the model that goes with the Q-table at ``path``."""
    path = Path(path)
    return path.with_name(f"{path.name.removesuffix('.npz')}.model.npz")


def resume_model_based(path: str | os.PathLike, Q: QTable, **kwargs) -> ModelBasedLearner:
    """A :class:`~crawlerlib.learning.model_based.ModelBasedLearner` on ``Q`` that knows
    the model saved at ``path`` if there is one, else a new one (``kwargs`` as for it).

    Raises:
        ModelFileError: the file exists but is damaged or for another world.
    """
    if Path(path).exists():
        return ModelBasedLearner.load_model(path, Q, **kwargs)
    return ModelBasedLearner(Q, **kwargs)
