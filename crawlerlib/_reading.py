"""Reading files that may be hostile: bounded, strict, and never a raw exception.

Every loader (Q-tables, learned models, grid worlds) reads through this module,
so one set of rules holds for all of them:

- Only a regular file is read. A device (a link to ``/dev/zero``), a FIFO or a
  folder is refused before a byte is read, and opening never blocks.
- Sizes are capped: a text file at :data:`MAX_TEXT_BYTES`, an ``.npz`` archive
  at :data:`MAX_NPZ_BYTES`, a JSON header inside an archive at
  :data:`MAX_HEADER_CHARS`. An ``.npz`` member's ``.npy`` header (its dtype and
  shape) is checked against what the loader expects *before* its data is read,
  so a small file that declares a huge array costs nothing.
- JSON is parsed strictly: a key given twice, ``NaN``/``Infinity``, an integer
  of more than :data:`MAX_INT_DIGITS` digits and nesting too deep for the parser
  are refused.

Problems are raised as :class:`FileProblem` (a ValueError) without the path;
each loader adds the path and raises its own ``*FileError``.
"""

from __future__ import annotations

import difflib
import json
import os
import stat
import zipfile
from collections.abc import Iterable
from math import prod

import numpy as np
from numpy.lib import format as npy_format

from crawlerlib._validate import short_repr

#: The largest text file (grid-world JSON or XML) a loader reads, in bytes.
MAX_TEXT_BYTES = 16 * 2**20
#: The largest ``.npz`` archive (a Q-table or a learned model) a loader opens, in bytes.
MAX_NPZ_BYTES = 256 * 2**20
#: The longest JSON header stored inside an ``.npz`` archive, in characters.
MAX_HEADER_CHARS = 65536
#: The most digits an integer in a JSON file may have.
MAX_INT_DIGITS = 18
#: The most members an ``.npz`` archive may have.
MAX_MEMBERS = 16


class FileProblem(ValueError):
    """What is wrong with a file's content, in words for a student (without the path)."""


class ShapeMismatch(FileProblem):
    """An array whose declared shape is not the one the loader expects."""


class DamagedArchive(FileProblem):
    """An ``.npz`` file that zipfile or numpy cannot read at all (not one of ours)."""


# --- regular files, bounded -------------------------------------------------------------


def open_regular(path: str | os.PathLike, limit: int):
    """Open ``path`` for reading if it is a regular file of at most ``limit`` bytes.

    Opening uses ``O_NONBLOCK``, so a FIFO never blocks; the check is made on the
    opened file (``fstat``), so a file swapped after a check is still caught.

    Returns:
        A binary file object (the caller closes it).

    Raises:
        FileNotFoundError, PermissionError: as ``open`` does.
        FileProblem: not a regular file, or too big.
    """
    flags = os.O_RDONLY | getattr(os, "O_NONBLOCK", 0) | getattr(os, "O_NOCTTY", 0) \
        | getattr(os, "O_CLOEXEC", 0)
    fd = os.open(path, flags)
    try:
        info = os.fstat(fd)
        if not stat.S_ISREG(info.st_mode):
            kind = "a folder" if stat.S_ISDIR(info.st_mode) else \
                "a FIFO (named pipe)" if stat.S_ISFIFO(info.st_mode) else \
                "a device" if stat.S_ISCHR(info.st_mode) or stat.S_ISBLK(info.st_mode) else "not a file"
            raise FileProblem(f"it is {kind}, not a regular file: give the path of a saved file")
        if info.st_size > limit:
            raise FileProblem(f"it is {info.st_size:,} bytes; files of this kind are at most "
                              f"{limit:,} bytes")
        return os.fdopen(fd, "rb")
    except BaseException:
        os.close(fd)
        raise


def read_limited(path: str | os.PathLike, limit: int = MAX_TEXT_BYTES) -> bytes:
    """The bytes of the regular file ``path``, at most ``limit`` of them (see :func:`open_regular`)."""
    chunks, total = [], 0
    with open_regular(path, limit) as handle:
        # In chunks, not read(limit): that would reserve the whole limit for a small file.
        while chunk := handle.read(min(2**20, limit + 1 - total)):
            chunks.append(chunk)
            total += len(chunk)
            if total > limit:  # it grew while we read
                raise FileProblem(f"it is more than {limit:,} bytes; files of this kind are at most "
                                  f"{limit:,} bytes")
    return b"".join(chunks)


# --- strict JSON --------------------------------------------------------------------------


def parse_json(text: str) -> object:
    """Parse JSON strictly (see the module docstring); a FileProblem says what is wrong."""
    try:
        return json.loads(text, object_pairs_hook=_unique_keys, parse_int=_short_int,
                          parse_constant=_no_constant)
    except json.JSONDecodeError as error:
        raise FileProblem(f"not valid JSON ({error})") from None
    except RecursionError:
        raise FileProblem("not a file we wrote: its JSON is nested too deeply") from None


def _unique_keys(pairs: list[tuple[str, object]]) -> dict:
    document: dict = {}
    for key, value in pairs:
        if key in document:
            raise FileProblem(f"the key {short_repr(key)} appears twice in one JSON object; "
                              "each key may appear once")
        document[key] = value
    return document


def _short_int(digits: str) -> int:
    if len(digits.lstrip("-")) > MAX_INT_DIGITS:
        raise FileProblem(f"a whole number with {len(digits.lstrip('-'))} digits; "
                          f"numbers in these files have at most {MAX_INT_DIGITS}")
    return int(digits)


def _no_constant(name: str) -> float:
    raise FileProblem(f"{name} is not a number JSON allows (values must be finite numbers)")



def unknown_key_problem(keys: Iterable[str], allowed: Iterable[str], where: str) -> str | None:
    """``"<where>: unknown key 'rigth' (did you mean 'right'?); allowed: ..."``, or ``None``."""
    allowed = list(allowed)
    for key in keys:
        if key not in allowed:
            return f"{where}: unknown {_key_word(where)} {short_repr(key)}{suggest(key, allowed)}; " \
                   f"allowed: {', '.join(allowed)}"
    return None


def _key_word(where: str) -> str:
    return "element" if where.startswith("<") else "key"


def suggest(name: object, allowed: Iterable[str]) -> str:
    """`` (did you mean 'right'?)`` for the nearest allowed name (case aside), or ``""``."""
    if not isinstance(name, str) or len(name) > 100:
        return ""
    allowed = list(allowed)
    lower = {a.lower(): a for a in allowed}
    if name.lower() in lower:
        return f" (did you mean {lower[name.lower()]!r}?)"
    close = difflib.get_close_matches(name.lower(), list(lower), n=1, cutoff=0.6)
    return f" (did you mean {lower[close[0]]!r}?)" if close else ""


# --- .npz archives, header first ----------------------------------------------------------


class NpzReader:
    """The members of an ``.npz`` archive, each read only after its header is checked.

    Use as a context manager::

        with NpzReader(path) as archive:
            header = parse_json(archive.text("header"))
            values = archive.array("values", "fiu", (rows * cols, 4))
    """

    def __init__(self, path: str | os.PathLike, limit: int = MAX_NPZ_BYTES) -> None:
        self._file = open_regular(path, limit)
        try:
            self._zip = _guarded(lambda: zipfile.ZipFile(self._file))
            infos = self._zip.infolist()
            if len(infos) > MAX_MEMBERS:
                raise FileProblem(f"its archive has {len(infos)} members; ours have at most {MAX_MEMBERS}")
            names = [info.filename for info in infos]
            if len(set(names)) != len(names):
                raise FileProblem("its archive holds two members of the same name")
            self.names = {n[: -len(".npy")] if n.endswith(".npy") else n for n in names}
        except BaseException:
            self._file.close()
            raise

    def __enter__(self) -> NpzReader:
        return self

    def __exit__(self, *exc) -> None:
        self._zip.close()
        self._file.close()

    def require(self, expected: Iterable[str]) -> None:
        """Refuse an archive whose members are not exactly ``expected``."""
        expected = list(expected)
        missing = [n for n in expected if n not in self.names]
        if missing:
            raise FileProblem(f"it has no {missing[0]} array")
        extra = sorted(self.names - set(expected))
        if extra:
            raise FileProblem(f"it holds an array {short_repr(extra[0])} that ours never hold"
                              f"{suggest(extra[0], expected)}; allowed: {', '.join(expected)}")

    def header(self, members: Iterable[str], fmt: str, version: int, kind: str,
               keys: Iterable[str], hint: str) -> dict:
        """The checked JSON header of one of our files: exactly ``members``, our ``fmt`` and
        ``version``, only known ``keys``. ``kind`` names the file ("Q-table") and ``hint``
        says how to make one, for a file that is not ours."""
        from crawlerlib._files import header_problem

        try:
            self.require(members)
            header = parse_json(self.text("header"))
        except DamagedArchive:
            raise
        except FileProblem as problem:
            raise FileProblem(f"not a crawlerlib {kind} file: {problem} ({hint})") from None
        problem = header_problem(header, fmt, version, kind) \
            or unknown_key_problem(header, keys, "its header")
        if problem:
            raise FileProblem(problem)
        return header

    def text(self, name: str, limit: int = MAX_HEADER_CHARS) -> str:
        """A 0-d string member (our JSON header), at most ``limit`` characters."""
        array = self.array(name, "U", (), itemsize=4 * limit)
        return str(array[()])

    def array(self, name: str, kinds: str, shape: tuple[int, ...], *, itemsize: int = 8) -> np.ndarray:
        """Member ``name`` if its dtype kind is in ``kinds`` (numpy's letters: ``"f"`` float,
        ``"i"``/``"u"`` integers, ``"b"`` bool, ``"U"`` text), its items are at most
        ``itemsize`` bytes and its shape is ``shape``; read only then."""
        return _guarded(lambda: self._read(name, kinds, shape, itemsize))

    def _read(self, name: str, kinds: str, shape: tuple[int, ...], itemsize: int) -> np.ndarray:
        with self._zip.open(name + ".npy") as member:
            version = npy_format.read_magic(member)
            if version == (1, 0):
                found, fortran, dtype = npy_format.read_array_header_1_0(member)
            elif version == (2, 0):
                found, fortran, dtype = npy_format.read_array_header_2_0(member)
            else:
                raise FileProblem(f"its {name} array is in .npy format {version}, not 1.0 or 2.0")
            if dtype.hasobject or dtype.fields is not None or dtype.subdtype is not None \
                    or dtype.kind not in kinds:
                raise FileProblem(f"its {name} array holds {_describe(dtype)}, "
                                  f"not {_describe_kinds(kinds)}")
            if dtype.itemsize > itemsize:
                raise FileProblem(f"its {name} array has items of {dtype.itemsize} bytes; "
                                  f"at most {itemsize} are allowed")
            if tuple(found) != tuple(shape):
                raise ShapeMismatch(f"its {name} array has shape {short_repr(tuple(found), 60)}, "
                                  f"not {tuple(shape)}")
            size = prod(shape) * dtype.itemsize
            data = member.read(size)
            if len(data) != size:
                raise FileProblem(f"its {name} array is cut short")
        array = np.frombuffer(data, dtype=dtype).reshape(shape, order="F" if fortran else "C")
        return array.astype(dtype.newbyteorder("="))  # a writable copy in this machine's byte order


def _guarded(read):
    """Run ``read``; any failure of the archive or numpy's parser becomes a FileProblem.

    The bytes are hostile, so anything may go wrong inside zipfile, zlib and
    numpy's header parser (BadZipFile, zlib.error, EOFError, RecursionError from a
    nested header, NotImplementedError for an unknown compression, ...); none of
    their own messages is shown (numpy's may tell a student to allow pickle).
    """
    try:
        return read()
    except FileProblem:
        raise
    except Exception as error:  # noqa: BLE001 - see the docstring
        raise DamagedArchive(f"its archive is damaged or not one we wrote ({type(error).__name__})") \
            from None


_KIND_WORDS = {"f": "real numbers", "i": "whole numbers", "u": "whole numbers", "b": "true/false values",
               "U": "text", "S": "bytes", "c": "complex numbers", "M": "dates", "m": "time spans",
               "O": "Python objects", "V": "raw records"}


def _describe(dtype: np.dtype) -> str:
    if dtype.fields is not None:
        return "records of several fields (a structured dtype)"
    if dtype.subdtype is not None:
        return "sub-arrays"
    return f"{_KIND_WORDS.get(dtype.kind, 'values')} ({dtype.str})"


def _describe_kinds(kinds: str) -> str:
    words = dict.fromkeys(_KIND_WORDS[k] for k in kinds)
    return " or ".join(words)
