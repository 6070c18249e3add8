"""Saving and loading a CrawlerSim: versioned JSON, validated on load, written atomically.

A fitted simulator is a teacher's model of their own robot; it travels as a
small JSON file (``sim.json``) that says which grid, geometry and ground it has::

    {"format": "crawlerlib.crawler_sim", "version": 1, "rows": 5, "cols": 5,
     "geometry": {...}, "surface": {...}, "noise": 0.0, "start": "A0",
     "invert_encoder": false}

Every field is checked on load by the same validation as the constructors, so a
damaged or foreign file is refused with a message that says what is wrong.

This module does not import the simulator: :meth:`CrawlerSim.load` passes itself
in as ``build``, so imports run one way (``crawler`` → ``crawler_files``).
"""

from __future__ import annotations

import json
import math
import os
from dataclasses import asdict, fields
from pathlib import Path

from crawlerlib._files import atomic_write_text, header_problem
from crawlerlib._reading import MAX_TEXT_BYTES, FileProblem, parse_json, read_limited
from crawlerlib.worlds.crawler_physics import CrawlerGeometry, Surface

FORMAT, VERSION = "crawlerlib.crawler_sim", 1
_KEYS = {"format", "version", "rows", "cols", "geometry", "surface", "noise", "start",
         "invert_encoder"}


class CrawlerSimFileError(ValueError):
    """A simulator file that cannot be read: damaged, of another kind, or of another version."""


def sim_to_dict(sim) -> dict:
    """The JSON-ready description of a CrawlerSim (on its base ground, before any change)."""
    geometry = asdict(sim.geometry)
    if geometry["hold_reach"] == math.inf:
        geometry["hold_reach"] = None  # JSON has no infinity: null means "always holds"
    return {"format": FORMAT, "version": VERSION, "rows": sim.rows, "cols": sim.cols,
            "geometry": geometry, "surface": asdict(sim._base_surface),
            "noise": sim.noise, "start": sim.label(sim.state_index(sim.start)),
            "invert_encoder": sim.invert_encoder}


def save_sim(sim, path: str | os.PathLike) -> Path:
    """Write ``sim`` to ``path`` as JSON, atomically (a crash never leaves half a file)."""
    return atomic_write_text(path, json.dumps(sim_to_dict(sim), indent=1) + "\n")


def load_sim(path: str | os.PathLike, build, **overrides):
    """Read a simulator written by :func:`save_sim`; ``overrides`` replace saved arguments.

    ``build(rows, cols, **arguments)`` makes the simulator (``CrawlerSim``).

    Only a regular file of at most ``MAX_TEXT_BYTES`` is read (a link to a device or a FIFO
    is refused before any byte is read), and its JSON is parsed strictly.
    """
    try:
        data = parse_json(read_limited(path, MAX_TEXT_BYTES).decode("utf-8"))
    except FileProblem as problem:
        raise CrawlerSimFileError(f"{str(path)!r} is not a simulator file: {problem}") from None
    except (OSError, UnicodeDecodeError) as error:
        raise CrawlerSimFileError(f"cannot read simulator file {str(path)!r}: {error}") from None
    try:
        return sim_from_dict(data, build, **overrides)
    except CrawlerSimFileError as error:
        raise CrawlerSimFileError(f"{str(path)!r}: {error}") from None


def sim_from_dict(data: object, build, **overrides):
    """Build a CrawlerSim with ``build`` from :func:`sim_to_dict`'s output, checking every field."""
    problem = header_problem(data, FORMAT, VERSION, "simulator")
    if problem:
        raise CrawlerSimFileError(problem)
    unknown = set(data) - _KEYS
    missing = _KEYS - set(data)
    if unknown or missing:
        raise CrawlerSimFileError(f"unexpected fields {sorted(unknown)} / missing fields "
                                  f"{sorted(missing)} in a simulator file")
    try:
        values = _fields_of(CrawlerGeometry, data["geometry"], "geometry")
        if values["hold_reach"] is None:
            values["hold_reach"] = math.inf
        geometry = CrawlerGeometry(**values)
        surface = Surface(**_fields_of(Surface, data["surface"], "surface"))
        kwargs = dict(geometry=geometry, surface=surface, noise=data["noise"], start=data["start"],
                      invert_encoder=data["invert_encoder"]) | overrides
        return build(data["rows"], data["cols"], **kwargs)
    except (TypeError, ValueError) as error:
        raise CrawlerSimFileError(f"invalid simulator file: {error}") from None


def _fields_of(cls, value: object, what: str) -> dict:
    """The dataclass fields of ``cls`` from a JSON object (lists become tuples)."""
    names = {f.name for f in fields(cls)}
    if not isinstance(value, dict) or set(value) != names:
        raise CrawlerSimFileError(f"{what} must be an object with the fields {sorted(names)}, "
                                  f"got {value!r}")
    return {k: tuple(v) if isinstance(v, list) else v for k, v in value.items()}
