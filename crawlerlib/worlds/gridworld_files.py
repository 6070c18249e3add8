"""Reading and writing grid worlds: our JSON format and the Teachingbox ``.gridworld`` XML.

JSON (``.json``) is versioned and lists every cell by its label::

    {"format": "crawlerlib.gridworld", "version": 1, "rows": 5, "cols": 5,
     "start": "A0", "slip": 0.0, "max_steps": 100, "reward_noise": 0.0,
     "cells": {"A3": {"up": -5, "down": 19, "left": 0, "right": 17,
                      "walls": ["left"], "terminal": false}, ...}}

The Teachingbox grid-world editor's XML (``.gridworld``) is
``<GridWorld cols rows>`` holding ``<State col row isTerminalState>`` elements,
each with ``<Up>``, ``<Down>``, ``<Left>``, ``<Right>`` children holding
``<reward>`` and ``<wall>0|1</wall>``. Files are written atomically and checked
on load; a broken file gives a :class:`GridWorldFileError` that says what is wrong.
"""

from __future__ import annotations

import json
import math
import os
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np

from crawlerlib._files import atomic_write_text, header_problem
from crawlerlib.worlds.actions import Action
from crawlerlib.worlds.gridworld import GridWorld
from crawlerlib.worlds.labels import cell_label, parse_cell

FORMAT = "crawlerlib.gridworld"
VERSION = 1
_SIDES = [a.name.lower() for a in Action]          # up, down, left, right
_XML_SIDES = [a.name.capitalize() for a in Action]  # Up, Down, Left, Right


class GridWorldFileError(ValueError):
    """A grid-world file that cannot be read: corrupt, of another format, or inconsistent."""


def save_gridworld(world: GridWorld, path: str | os.PathLike) -> Path:
    """Save ``world`` as JSON, or as Teachingbox XML if ``path`` ends in ``.gridworld``."""
    path = Path(path)
    text = to_teachingbox_xml(world) if path.suffix == ".gridworld" else to_json(world)
    return atomic_write_text(path, text)


def load_gridworld(path: str | os.PathLike) -> GridWorld:
    """Load a grid world from ``.json`` or ``.gridworld`` (Teachingbox XML)."""
    path = Path(path)
    data = path.read_bytes()
    try:
        try:
            text = data.decode("utf-8")
        except UnicodeDecodeError:
            raise GridWorldFileError("not a text file: a grid world is JSON (.json) or "
                                     "Teachingbox XML (.gridworld)") from None
        return from_teachingbox_xml(text) if path.suffix == ".gridworld" else from_json(text)
    except GridWorldFileError as error:
        raise GridWorldFileError(f"{path}: {error}") from None


# --- JSON -------------------------------------------------------------------------------------

def to_json(world: GridWorld) -> str:
    """The world as a JSON document (see the module docstring)."""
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
                "start": cell_label(*world.start), "slip": world.slip,
                "max_steps": world.max_steps, "reward_noise": world.reward_noise,
                "cells": cells}
    return json.dumps(document, indent=1)


def from_json(text: str) -> GridWorld:
    """Build a world from :func:`to_json`'s text."""
    try:
        document = json.loads(text)
    except json.JSONDecodeError as error:
        raise GridWorldFileError(f"not valid JSON ({error})") from None
    problem = header_problem(document, FORMAT, VERSION, "grid-world")
    if problem:
        raise GridWorldFileError(problem)
    rows, cols = _size(document.get("rows"), document.get("cols"))
    world = _new_world(rows, cols, start=document.get("start", "A0"),
                       slip=document.get("slip", 0.0), max_steps=document.get("max_steps", 100),
                       reward_noise=document.get("reward_noise", 0.0))
    cells = document.get("cells", {})
    if not isinstance(cells, dict):
        raise GridWorldFileError("\"cells\" must be an object mapping labels like \"A3\" to cells")
    for label, entry in cells.items():
        row, col = _cell(label, rows, cols)
        if not isinstance(entry, dict):
            raise GridWorldFileError(f"cell {label} must be an object")
        for a, side in enumerate(_SIDES):
            world.rewards[row, col, a] = _reward(entry.get(side, 0.0), f"{label} {side}")
        walls = entry.get("walls", [])
        if not isinstance(walls, list):
            raise GridWorldFileError(f"cell {label}: \"walls\" must be a list of sides like "
                                     f"[\"left\", \"up\"], got {walls!r}")
        for side in walls:
            if side not in _SIDES:
                raise GridWorldFileError(f"cell {label}: wall side must be one of {_SIDES}, got {side!r}")
            world.walls[row, col, _SIDES.index(side)] = True
        terminal = entry.get("terminal", False)
        if not isinstance(terminal, bool):
            raise GridWorldFileError(f"cell {label}: \"terminal\" must be true or false, got {terminal!r}")
        world.terminal[row, col] = terminal
    return _checked_moves(world)


# --- Teachingbox XML --------------------------------------------------------------------------

def to_teachingbox_xml(world: GridWorld) -> str:
    """The world in the Teachingbox grid-world editor's XML format."""
    root = ET.Element("GridWorld", cols=str(world.cols), rows=str(world.rows))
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


def from_teachingbox_xml(text: str) -> GridWorld:
    """Build a world from a Teachingbox ``.gridworld`` XML document."""
    try:
        root = ET.fromstring(text)
    except ET.ParseError as error:
        raise GridWorldFileError(f"not valid XML ({error})") from None
    if root.tag != "GridWorld":
        raise GridWorldFileError(f"the root element must be <GridWorld>, got <{root.tag}>")
    rows, cols = _size(_int(root.get("rows"), "rows"), _int(root.get("cols"), "cols"))
    world = _new_world(rows, cols)
    for state in root.iter("State"):
        row, col = _int(state.get("row"), "row"), _int(state.get("col"), "col")
        label = cell_label(row, col) if row >= 0 and col >= 0 else f"({row}, {col})"
        if not (0 <= row < rows and 0 <= col < cols):
            raise GridWorldFileError(f"<State row={row} col={col}> is outside the {rows} × {cols} grid")
        world.terminal[row, col] = state.get("isTerminalState", "false").strip().lower() == "true"
        for a, name in enumerate(_XML_SIDES):
            side = state.find(name)
            if side is None:
                continue
            world.rewards[row, col, a] = _reward(side.findtext("reward", "0"), f"{label} {name}")
            world.walls[row, col, a] = side.findtext("wall", "0").strip() == "1"
    return _checked_moves(world)


# --- checks shared by both formats --------------------------------------------------------------

def _new_world(rows, cols, start="A0", slip=0.0, max_steps=100, reward_noise=0.0) -> GridWorld:
    try:
        return GridWorld(rows, cols, start=start, slip=slip, max_steps=max_steps,
                         reward_noise=reward_noise)
    except ValueError as error:
        raise GridWorldFileError(str(error)) from None


def _checked_moves(world: GridWorld) -> GridWorld:
    """Work out the possible moves; a cell the robot could never leave must be terminal."""
    world._update_moves()
    stuck = ~world.valid.any(axis=1) & ~world.terminal.reshape(-1)
    if stuck.any():
        label = world.label(int(np.flatnonzero(stuck)[0]))
        raise GridWorldFileError(f"cell {label} is not terminal, but every move from it is walled off "
                                 "or leaves the grid: remove a wall or mark it terminal")
    return world


def _size(rows, cols) -> tuple[int, int]:
    for name, value in (("rows", rows), ("cols", cols)):
        if not isinstance(value, int) or isinstance(value, bool) or not 1 <= value <= 1000:
            raise GridWorldFileError(f"{name} must be a whole number from 1 to 1000, got {value!r}")
    return rows, cols


def _int(text, name: str) -> int:
    try:
        return int(str(text).strip())
    except ValueError:
        raise GridWorldFileError(f"attribute {name} must be a whole number, got {text!r}") from None


def _cell(label, rows: int, cols: int) -> tuple[int, int]:
    try:
        return parse_cell(label, rows, cols)
    except ValueError as error:
        raise GridWorldFileError(str(error)) from None


def _reward(value, where: str) -> float:
    try:
        number = float(value)
    except (TypeError, ValueError):
        number = math.nan
    if isinstance(value, bool) or not math.isfinite(number):
        raise GridWorldFileError(f"the reward of {where} must be a finite number, got {value!r}")
    return number


def rewards_from_editor_table(table: str) -> np.ndarray:
    """Parse rewards written like the editor shows them: one line per row, one
    ``Up/Left/Right/Down`` group per cell (as in the paper's Fig. 5), into an
    array ``(rows, cols, 4)`` in ``Action`` order."""
    lines = [line.split() for line in table.strip().splitlines() if line.strip()]
    rewards = np.zeros((len(lines), len(lines[0]), 4))
    for row, cells in enumerate(lines):
        if len(cells) != len(lines[0]):
            raise ValueError(f"row {row} has {len(cells)} cells, row 0 has {len(lines[0])}")
        for col, cell in enumerate(cells):
            up, left, right, down = (float(v) for v in cell.split("/"))
            rewards[row, col] = (up, down, left, right)
    return rewards
