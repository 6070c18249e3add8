"""The grid-world file formats, over plain arrays: our JSON and the Teachingbox ``.gridworld`` XML.

This module knows files and nothing of :class:`~crawlerlib.worlds.gridworld.GridWorld`:
a loader reads a file into :class:`GridWorldParts` (the arrays and settings a
world is made of) and hands them to a ``build`` function (``GridWorld.from_parts``),
which checks them as for any world. Writers take any object with a world's
attributes (a GridWorld or its parts). So the imports run one way:
``gridworld_format`` ← ``gridworld`` ← ``gridworld_files`` (the public
``load_gridworld``/``save_gridworld``).

JSON (``.json``) is versioned and lists every cell by its label::

    {"format": "crawlerlib.gridworld", "version": 1, "rows": 5, "cols": 5,
     "start": "A0", "slip": 0.0, "max_steps": 100, "reward_noise": 0.0,
     "cells": {"A3": {"up": -5, "down": 19, "left": 0, "right": 17,
                      "walls": ["left"], "terminal": false}, ...}}

``start``, ``slip``, ``max_steps`` and ``reward_noise`` may be left out (the
defaults above); ``walls`` and ``terminal`` of a cell too. Every cell must be
listed once, with its four rewards.

The Teachingbox grid-world editor's XML (``.gridworld``) is
``<GridWorld cols rows>`` holding one ``<State col row isTerminalState>``
element per cell, each with ``<Up>``, ``<Down>``, ``<Left>``, ``<Right>``
children holding ``<reward>`` and ``<wall>0|1</wall>``. What that format has
no place for is kept as extra attributes of ``<GridWorld>``, written only when
they differ from the defaults: ``start="B0"``, ``slip="0.1"``,
``maxSteps="50"`` (or ``"none"``) and ``rewardNoise="0.5"``. The Teachingbox
reads the attributes it knows (``cols``, ``rows``) and ignores these.

Loading is strict, because a file read leniently loads wrong data silently:
unknown keys, elements and attributes are refused (with the nearest known
name), so are duplicates, rewards that are not numbers, walls other than 0 and
1, terminal flags other than true and false. Files are read through
:mod:`crawlerlib._reading` (regular files only, at most
:data:`~crawlerlib._reading.MAX_TEXT_BYTES` = 16 MiB) and, since every cell is
listed, a world's memory is proportional to its file. Every problem is a
:class:`GridWorldFileError` naming the file. Saving checks that the text it
writes loads back (the world is small enough and every value valid) before
writing, atomically.
"""

from __future__ import annotations

import json
import math
import os
import re
import xml.etree.ElementTree as ET
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any, TypeVar

import numpy as np

from crawlerlib._files import atomic_write_text, header_problem
from crawlerlib._reading import (
    MAX_TEXT_BYTES,
    FileProblem,
    parse_json,
    read_limited,
    suggest,
    unknown_key_problem,
)
from crawlerlib._validate import short_repr
from crawlerlib.worlds.actions import Action
from crawlerlib.worlds.labels import cell_label, parse_cell

FORMAT = "crawlerlib.gridworld"
VERSION = 1
MAX_SIDE = 1000  # rows and cols, as for every grid environment
_SIDES = [a.name.lower() for a in Action]          # up, down, left, right
_XML_SIDES = [a.name.capitalize() for a in Action]  # Up, Down, Left, Right
_KEYS = ("format", "version", "rows", "cols", "start", "slip", "max_steps", "reward_noise", "cells")
_CELL_KEYS = (*_SIDES, "walls", "terminal")
_ROOT_ATTRIBUTES = ("cols", "rows", "start", "slip", "maxSteps", "rewardNoise")
_STATE_ATTRIBUTES = ("col", "row", "isTerminalState")
_DEFAULTS = {"start": "A0", "slip": 0.0, "max_steps": 100, "reward_noise": 0.0}
_NUMBER = re.compile(r"[+-]?(?:[0-9]+\.?[0-9]*|\.[0-9]+)(?:[eE][+-]?[0-9]{1,4})?")
_WHOLE = re.compile(r"[0-9]{1,7}")

World = TypeVar("World")


class GridWorldFileError(ValueError):
    """A grid-world file that cannot be read: corrupt, of another format, or inconsistent."""


@dataclass(frozen=True)
class GridWorldParts:
    """What a grid-world file holds: the arrays and settings of a world, not yet checked
    as a world (``GridWorld.from_parts`` does that).

    Attributes:
        rewards: float array ``(rows, cols, 4)``.
        walls: bool array ``(rows, cols, 4)``.
        terminal: bool array ``(rows, cols)``.
        start: the start cell as the file gives it (``"A0"``).
        slip, max_steps, reward_noise: the world's settings.
    """

    rewards: np.ndarray
    walls: np.ndarray
    terminal: np.ndarray
    start: Any = _DEFAULTS["start"]
    slip: float = _DEFAULTS["slip"]
    max_steps: int | None = _DEFAULTS["max_steps"]
    reward_noise: float = _DEFAULTS["reward_noise"]

    @property
    def rows(self) -> int:
        return int(self.rewards.shape[0])

    @property
    def cols(self) -> int:
        return int(self.rewards.shape[1])


# --- files ----------------------------------------------------------------------------------

def write_world(world, path: str | os.PathLike, build: Callable[[GridWorldParts], Any]) -> Path:
    """Save ``world`` as JSON, or as Teachingbox XML if ``path`` ends in ``.gridworld``.

    The text is read back through ``build`` before anything is written, so a
    file that would not load is never written.

    Raises:
        ValueError: the world cannot be saved so that it loads again (too big for
            a file of at most 16 MiB, or a value edited into an invalid one).
    """
    path = Path(path)
    xml = path.suffix == ".gridworld"
    text = to_teachingbox_xml(world) if xml else to_json(world)
    if len(text.encode("utf-8")) > MAX_TEXT_BYTES:
        raise ValueError(f"this {world.rows} × {world.cols} world is too big to save: its file would "
                         f"be more than {MAX_TEXT_BYTES:,} bytes, the most a grid-world file may hold")
    try:
        built(parts_from_text(text, xml), build)
    except GridWorldFileError as error:
        raise ValueError(f"this world cannot be saved so that it loads again: {error}") from None
    return atomic_write_text(path, text)


def read_world(path: str | os.PathLike, build: Callable[[GridWorldParts], World]) -> World:
    """The world ``build`` makes of the ``.json`` or ``.gridworld`` (Teachingbox XML) file ``path``.

    Raises:
        FileNotFoundError: no such file.
        GridWorldFileError: naming the file and what is wrong with it.
    """
    path = Path(path)
    try:
        data = read_limited(path, MAX_TEXT_BYTES)
        try:
            text = data.decode("utf-8")
        except UnicodeDecodeError:
            raise GridWorldFileError("not a text file: a grid world is JSON (.json) or "
                                     "Teachingbox XML (.gridworld)") from None
        return built(parts_from_text(text, path.suffix == ".gridworld"), build)
    except (GridWorldFileError, FileProblem) as error:
        raise GridWorldFileError(f"{path}: {error}") from None


def built(parts: GridWorldParts, build: Callable[[GridWorldParts], World]) -> World:
    """``build(parts)``, its ValueError (a setting the world refuses) as a GridWorldFileError."""
    try:
        return build(parts)
    except ValueError as error:
        raise GridWorldFileError(str(error)) from None


def parts_from_text(text: str, xml: bool) -> GridWorldParts:
    """The parts of a Teachingbox XML (``xml=True``) or JSON document."""
    return parts_from_teachingbox_xml(text) if xml else parts_from_json(text)


# --- JSON -------------------------------------------------------------------------------------

def to_json(world) -> str:
    """The world (a GridWorld or its parts) as a JSON document (see the module docstring)."""
    cells = {}
    for row in range(world.rows):
        for col in range(world.cols):
            entry: dict = {side: float(world.rewards[row, col, a]) for a, side in enumerate(_SIDES)}
            walls = [side for a, side in enumerate(_SIDES) if world.walls[row, col, a]]
            if walls:
                entry["walls"] = walls
            if world.terminal[row, col]:
                entry["terminal"] = True
            cells[cell_label(row, col)] = entry
    document = {"format": FORMAT, "version": VERSION, "rows": world.rows, "cols": world.cols,
                "start": _start_label(world), "slip": world.slip,
                "max_steps": world.max_steps, "reward_noise": world.reward_noise,
                "cells": cells}
    return json.dumps(document, indent=1)


def parts_from_json(text: str) -> GridWorldParts:
    """The parts of :func:`to_json`'s text, read strictly (see the module docstring)."""
    try:
        document = parse_json(text)
    except FileProblem as problem:
        raise GridWorldFileError(str(problem)) from None
    problem = header_problem(document, FORMAT, VERSION, "grid-world") \
        or unknown_key_problem(document, _KEYS, "the file")
    if problem:
        raise GridWorldFileError(problem)
    rows, cols = _size(document.get("rows"), document.get("cols"))
    cells = document.get("cells")
    if not isinstance(cells, dict):
        raise GridWorldFileError("\"cells\" must be an object mapping labels like \"A3\" to cells")
    _all_listed(len(cells), rows, cols, "cells")
    rewards, walls, terminal = _arrays(rows, cols)
    seen = set()
    for label, entry in cells.items():
        row, col = _cell(label, rows, cols)
        if (row, col) in seen:
            raise GridWorldFileError(f"cell {cell_label(row, col)} is listed twice "
                                     f"(as {short_repr(label)} too)")
        seen.add((row, col))
        terminal[row, col] = _json_cell(entry, cell_label(row, col), rewards[row, col],
                                        walls[row, col])
    settings = {key: document.get(key, default) for key, default in _DEFAULTS.items()}
    return GridWorldParts(rewards, walls, terminal, **settings)


def _json_cell(entry: object, label: str, rewards: np.ndarray, walls: np.ndarray) -> bool:
    """Fill one cell's rewards and walls from its JSON object; return its terminal flag."""
    if not isinstance(entry, dict):
        raise GridWorldFileError(f"cell {label} must be an object")
    problem = unknown_key_problem(entry, _CELL_KEYS, f"cell {label}")
    if problem:
        raise GridWorldFileError(problem)
    for a, side in enumerate(_SIDES):
        if side not in entry:
            raise GridWorldFileError(f"cell {label} has no \"{side}\" reward; every cell gives all "
                                     f"four: {', '.join(_SIDES)}")
        value = entry[side]
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise GridWorldFileError(f"the reward of {label} {side} must be a number, "
                                     f"got {short_repr(value)}")
        rewards[a] = _finite(float(value), f"the reward of {label} {side}", value)
    sides = entry.get("walls", [])
    if not isinstance(sides, list):
        raise GridWorldFileError(f"cell {label}: \"walls\" must be a list of sides like "
                                 f"[\"left\", \"up\"], got {short_repr(sides)}")
    for side in sides:
        if side not in _SIDES:
            raise GridWorldFileError(f"cell {label}: wall side must be one of {_SIDES}, got "
                                     f"{short_repr(side)}{suggest(side, _SIDES)}")
        if walls[_SIDES.index(side)]:
            raise GridWorldFileError(f"cell {label}: the wall {side!r} is listed twice")
        walls[_SIDES.index(side)] = True
    flag = entry.get("terminal", False)
    if not isinstance(flag, bool):
        raise GridWorldFileError(f"cell {label}: \"terminal\" must be true or false, "
                                 f"got {short_repr(flag)}")
    return flag


# --- Teachingbox XML --------------------------------------------------------------------------

def to_teachingbox_xml(world) -> str:
    """The world (a GridWorld or its parts) in the Teachingbox grid-world editor's XML format
    (see the module docstring)."""
    root = ET.Element("GridWorld", cols=str(world.cols), rows=str(world.rows))
    if _start_label(world) != "A0":
        root.set("start", _start_label(world))
    if world.slip != _DEFAULTS["slip"]:
        root.set("slip", repr(world.slip))
    if world.max_steps != _DEFAULTS["max_steps"]:
        root.set("maxSteps", "none" if world.max_steps is None else str(world.max_steps))
    if world.reward_noise != _DEFAULTS["reward_noise"]:
        root.set("rewardNoise", repr(world.reward_noise))
    for row in range(world.rows):
        for col in range(world.cols):
            state = ET.SubElement(root, "State", col=str(col), row=str(row),
                                  isTerminalState=str(bool(world.terminal[row, col])).lower())
            for a, name in enumerate(_XML_SIDES):
                side = ET.SubElement(state, name)
                ET.SubElement(side, "reward").text = repr(float(world.rewards[row, col, a]))
                ET.SubElement(side, "wall").text = "1" if world.walls[row, col, a] else "0"
    ET.indent(root)
    return '<?xml version="1.0" encoding="UTF-8"?>\n' + ET.tostring(root, encoding="unicode") + "\n"


def parts_from_teachingbox_xml(text: str) -> GridWorldParts:
    """The parts of a Teachingbox ``.gridworld`` XML document, read strictly."""
    try:
        root = ET.fromstring(text)
    except ET.ParseError as error:
        raise GridWorldFileError(f"not valid XML ({error})") from None
    except RecursionError:
        raise GridWorldFileError("not a file we can read: its XML is nested too deeply") from None
    if root.tag != "GridWorld":
        raise GridWorldFileError(f"the root element must be <GridWorld>, got <{short_repr(root.tag)}>")
    _attributes(root, _ROOT_ATTRIBUTES, "<GridWorld>", required=("cols", "rows"))
    rows, cols = _size(_whole(root.get("rows"), "rows"), _whole(root.get("cols"), "cols"))
    _no_text(root, "<GridWorld>")
    states = list(root)
    for child in states:
        if child.tag != "State":
            raise GridWorldFileError(f"<GridWorld> may hold only <State> elements, got "
                                     f"<{short_repr(child.tag)}>{suggest(child.tag, ['State'])}")
    _all_listed(len(states), rows, cols, "<State> elements")
    rewards, walls, terminal = _arrays(rows, cols)
    seen = set()
    for state in states:
        _attributes(state, _STATE_ATTRIBUTES, "<State>", required=("col", "row"))
        row, col = _whole(state.get("row"), "row"), _whole(state.get("col"), "col")
        if not (0 <= row < rows and 0 <= col < cols):
            raise GridWorldFileError(f"<State row={row} col={col}> is outside the {rows} × {cols} grid")
        label = cell_label(row, col)
        if (row, col) in seen:
            raise GridWorldFileError(f"<State> of cell {label} (row={row} col={col}) appears twice")
        seen.add((row, col))
        terminal[row, col] = _flag(state.get("isTerminalState", "false"), label)
        _xml_state(state, label, rewards[row, col], walls[row, col])
    start = root.get("start", _DEFAULTS["start"])
    max_steps = root.get("maxSteps")
    settings = {"start": start,
                "slip": _number(root.get("slip"), "<GridWorld slip>", _DEFAULTS["slip"]),
                "max_steps": _DEFAULTS["max_steps"] if max_steps is None
                else None if max_steps.strip().lower() == "none" else _whole(max_steps, "maxSteps"),
                "reward_noise": _number(root.get("rewardNoise"), "<GridWorld rewardNoise>",
                                        _DEFAULTS["reward_noise"])}
    return GridWorldParts(rewards, walls, terminal, **settings)


def _xml_state(state: ET.Element, label: str, rewards: np.ndarray, walls: np.ndarray) -> None:
    _no_text(state, f"<State> of {label}")
    found: dict[str, ET.Element] = {}
    for side in state:
        if side.tag not in _XML_SIDES:
            raise GridWorldFileError(f"<State> of {label}: unknown element <{short_repr(side.tag)}>"
                                     f"{suggest(side.tag, _XML_SIDES)}; allowed: "
                                     f"{', '.join(_XML_SIDES)}")
        if side.tag in found:
            raise GridWorldFileError(f"<State> of {label} has two <{side.tag}> elements")
        found[side.tag] = side
    for a, name in enumerate(_XML_SIDES):
        if name not in found:
            raise GridWorldFileError(f"<State> of {label} has no <{name}>; every state gives all "
                                     f"four: {', '.join(_XML_SIDES)}")
        where = f"<{name}> of {label}"
        side = found[name]
        if side.attrib:
            raise GridWorldFileError(f"{where} takes no attributes, got {short_repr(sorted(side.attrib))}")
        _no_text(side, where)
        parts: dict[str, str] = {}
        for part in side:
            if part.tag not in ("reward", "wall"):
                raise GridWorldFileError(f"{where}: unknown element <{short_repr(part.tag)}>"
                                         f"{suggest(part.tag, ['reward', 'wall'])}; allowed: reward, wall")
            if part.tag in parts:
                raise GridWorldFileError(f"{where} has two <{part.tag}> elements")
            if len(part) or part.attrib:
                raise GridWorldFileError(f"{where}: <{part.tag}> must hold only text")
            parts[part.tag] = (part.text or "").strip()
        if "reward" not in parts:
            raise GridWorldFileError(f"{where} has no <reward>")
        rewards[a] = _number(parts["reward"], f"the reward of {label} {name}")
        wall = parts.get("wall", "0")
        if wall not in ("0", "1"):
            raise GridWorldFileError(f"<wall> of {label} {name} must be 0 or 1, got {short_repr(wall)}")
        walls[a] = wall == "1"


def _attributes(element: ET.Element, allowed: tuple[str, ...], where: str,
                required: tuple[str, ...]) -> None:
    for name in element.attrib:
        if name not in allowed:
            raise GridWorldFileError(f"{where}: unknown attribute {short_repr(name)}"
                                     f"{suggest(name, allowed)}; allowed: {', '.join(allowed)}")
    for name in required:
        if name not in element.attrib:
            raise GridWorldFileError(f"{where} has no {name} attribute")


def _no_text(element: ET.Element, where: str) -> None:
    if (element.text or "").strip():
        raise GridWorldFileError(f"{where} holds text {short_repr(element.text.strip())}; "
                                 "only elements belong there")


def _flag(text: str, label: str) -> bool:
    value = text.strip().lower()
    if value not in ("true", "false"):
        raise GridWorldFileError(f"isTerminalState of <State> {label} must be true or false, "
                                 f"got {short_repr(text)}")
    return value == "true"


def _whole(text, name: str) -> int:
    if text is None or not _WHOLE.fullmatch(str(text).strip()):
        raise GridWorldFileError(f"attribute {name} must be a whole number, got {short_repr(text)}")
    return int(str(text).strip())


def _number(text, where: str, default: float | None = None) -> float:
    if text is None and default is not None:
        return default
    if text is None or len(text) > 100 or not _NUMBER.fullmatch(text.strip()):
        raise GridWorldFileError(f"{where} must be a number like -5 or 17.25, got {short_repr(text)}")
    return _finite(float(text), where, text)


# --- checks shared by both formats --------------------------------------------------------------

def _arrays(rows: int, cols: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    return (np.zeros((rows, cols, 4)), np.zeros((rows, cols, 4), dtype=bool),
            np.zeros((rows, cols), dtype=bool))


def _start_label(world) -> str:
    """The start cell's label, of a world (``(row, col)``) or of parts (maybe a label already)."""
    start = world.start
    return start if isinstance(start, str) else cell_label(*start)


def _all_listed(count: int, rows: int, cols: int, what: str) -> None:
    """Every cell once: a file's world is never bigger than what the file holds."""
    if count != rows * cols:
        raise GridWorldFileError(f"a {rows} × {cols} world has {rows * cols:,} cells, but the file "
                                 f"lists {count:,} {what}; a grid-world file lists every cell once")


def _size(rows, cols) -> tuple[int, int]:
    for name, value in (("rows", rows), ("cols", cols)):
        if not isinstance(value, int) or isinstance(value, bool) or not 1 <= value <= MAX_SIDE:
            raise GridWorldFileError(f"{name} must be a whole number from 1 to {MAX_SIDE}, "
                                     f"got {short_repr(value)}")
    if rows * cols < 2:
        raise GridWorldFileError(f"a grid needs at least 2 cells, got {rows} × {cols}")
    return rows, cols


def _cell(label, rows: int, cols: int) -> tuple[int, int]:
    try:
        return parse_cell(label, rows, cols)
    except ValueError as error:
        raise GridWorldFileError(str(error)) from None


def _finite(number: float, where: str, given: object) -> float:
    if not math.isfinite(number):
        raise GridWorldFileError(f"{where} must be a finite number, got {short_repr(given)}")
    return number
