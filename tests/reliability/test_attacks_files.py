"""Attacks on the file loaders (issue 13, items 4-6): hostile files fail small and in words.

Every loader -- ``QTable.load``, ``ModelBasedLearner.load_model`` and
``load_gridworld`` (JSON and Teachingbox XML) -- must raise its own
``*FileError`` naming the file, never a raw exception, never block, and never
use much more memory than the file it reads. These tests use only the public
loaders, so the same attacks run against any version of crawlerlib (that is
how docs/reliability.md counts the failures before the fixes).
"""

import io
import json
import os
import subprocess
import sys
import threading
import tracemalloc
import zipfile

import numpy as np
import pytest
from numpy.lib import format as npy_format

import crawlerlib as cl
from crawlerlib.learning.model_based import ModelBasedLearner, ModelFileError

WORLD = cl.GridWorld(3, 4)  # 12 states


def load_table(path):
    return cl.QTable.load(path)


def load_model(path):
    return ModelBasedLearner.load_model(path, cl.QTable(WORLD))


LOADERS = {
    "q-table": (load_table, cl.QTableFileError, "q.npz"),
    "model": (load_model, ModelFileError, "m.npz"),
    "json": (cl.load_gridworld, cl.GridWorldFileError, "w.json"),
    "xml": (cl.load_gridworld, cl.GridWorldFileError, "w.gridworld"),
}


def refused(kind, path, match=None):
    """Load ``path`` with the ``kind`` loader: it must raise its FileError naming the file."""
    load, error, _ = LOADERS[kind]
    with pytest.raises(error, match=match) as info:
        load(path)
    assert str(path) in str(info.value)
    assert "pickle" not in str(info.value).lower()
    return str(info.value)


def peak_megabytes(call) -> float:
    """Peak memory traced while ``call()`` runs (numpy's arrays included), in MB."""
    tracemalloc.start()
    try:
        call()
    finally:
        peak = tracemalloc.get_traced_memory()[1]
        tracemalloc.stop()
    return peak / 1e6


# --- building hostile .npz files ------------------------------------------------------------


def npy(array=None, *, descr="<f8", shape=(12, 4), data=None, header=None) -> bytes:
    """An .npy member: a real array, or a header declaring ``descr``/``shape`` with ``data``."""
    buffer = io.BytesIO()
    if array is not None:
        np.save(buffer, array, allow_pickle=False)
        return buffer.getvalue()
    if header is None:
        npy_format.write_array_header_1_0(buffer, {"descr": descr, "fortran_order": False,
                                                   "shape": shape})
    else:  # a raw header text, padded as numpy pads
        text = header.encode("latin1")
        pad = (-(len(text) + 11)) % 64
        buffer.write(b"\x93NUMPY\x01\x00" + (len(text) + pad + 1).to_bytes(2, "little")
                     + text + b" " * pad + b"\n")
    return buffer.getvalue() + (data if data is not None else b"")


def table_members(**changes) -> dict:
    header = {"format": "crawlerlib.qtable", "version": 1, "rows": 3, "cols": 4, "initial": 0.0}
    members = {"header": npy(np.array(json.dumps(header))), "values": npy(np.zeros((12, 4))),
               "valid": npy(np.ones((12, 4), bool))}
    members.update(changes)
    return members


def model_members(**changes) -> dict:
    header = {"format": "crawlerlib.model", "version": 1, "rows": 3, "cols": 4}
    visits = np.zeros((12, 4), np.int64)
    members = {"header": npy(np.array(json.dumps(header))), "visits": npy(visits),
               "mean_reward": npy(np.zeros((12, 4))), "counts": npy(np.zeros((12, 4, 12))),
               "terminal": npy(np.zeros(12, bool))}
    members.update(changes)
    return members


def write_zip(path, members: dict, compression=zipfile.ZIP_STORED):
    with zipfile.ZipFile(path, "w", compression) as archive:
        for name, data in members.items():
            archive.writestr(name + ".npy", data)
    return path


def header_member(text: str) -> bytes:
    return npy(np.array(text))


# --- group 1: what is not a regular file (item 4) -------------------------------------------


@pytest.mark.parametrize("kind", list(LOADERS))
def test_a_link_to_a_device_is_refused_without_reading(tmp_path, kind):
    path = tmp_path / LOADERS[kind][2]
    path.symlink_to("/dev/null")  # reads as empty: safe even if the check were gone
    assert peak_megabytes(lambda: refused(kind, path, "a device, not a regular file")) < 2


DEV_ZERO_SCRIPT = """
import resource, sys
resource.setrlimit(resource.RLIMIT_AS, (4 * 2**30, 4 * 2**30))  # a regression fails, not the machine
sys.path.insert(0, sys.argv.pop(1))  # the crawlerlib the test imported
import crawlerlib as cl
from crawlerlib.learning.model_based import ModelBasedLearner
loaders = [cl.QTable.load, lambda p: ModelBasedLearner.load_model(p, cl.QTable(cl.GridWorld(3, 4))),
           cl.load_gridworld, cl.load_gridworld]
for load, path in zip(loaders, sys.argv[1:]):
    try:
        load(path)
        print("loaded")
    except BaseException as error:
        print(type(error).__name__, "device" in str(error) and path in str(error))
"""


def test_links_to_dev_zero_are_refused_without_reading(tmp_path):
    """The review's attack: a .json linked to /dev/zero read until memory ran out. It runs in
    a child process under a 4 GB address-space limit, so a regression fails this test only."""
    paths = [tmp_path / LOADERS[kind][2] for kind in LOADERS]
    for path in paths:
        path.symlink_to("/dev/zero")
    root = os.path.dirname(os.path.dirname(cl.__file__))
    child = subprocess.run([sys.executable, "-c", DEV_ZERO_SCRIPT, root, *map(str, paths)],
                           capture_output=True, text=True, check=False)
    assert child.stdout.split("\n")[:4] == ["QTableFileError True", "ModelFileError True",
                                             "GridWorldFileError True", "GridWorldFileError True"], \
        child.stdout + child.stderr


@pytest.mark.parametrize("kind", list(LOADERS))
def test_a_fifo_is_refused_without_blocking(tmp_path, kind):
    path = tmp_path / LOADERS[kind][2]
    os.mkfifo(path)
    outcome = []
    reader = threading.Thread(target=lambda: outcome.append(refused(kind, path, "FIFO")), daemon=True)
    reader.start()
    reader.join(30)  # a guard against hanging the suite, not a speed test: it returns at once
    if reader.is_alive():  # the old behaviour: blocked in open(); let it go, then fail
        os.close(os.open(path, os.O_WRONLY | os.O_NONBLOCK))
        reader.join()
    assert outcome and "FIFO" in outcome[0]


@pytest.mark.parametrize("kind", list(LOADERS))
def test_a_folder_is_refused(tmp_path, kind):
    path = tmp_path / LOADERS[kind][2]
    path.mkdir()
    refused(kind, path, "a folder, not a regular file")


@pytest.mark.parametrize("kind", list(LOADERS))
def test_a_file_over_the_size_cap_is_refused_before_reading(tmp_path, kind):
    path = tmp_path / LOADERS[kind][2]
    with open(path, "wb") as handle:  # sparse: its size is 300 MB, its content nothing
        handle.truncate(300 * 2**20)
    assert peak_megabytes(lambda: refused(kind, path, "bytes; files of this kind are at most")) < 2


# --- group 2: small files that declare a lot (item 4) ---------------------------------------


@pytest.mark.parametrize("shape", [(10**11, 4), (2_000_000, 4), (12, 4, 10**6)])
def test_a_q_table_array_declared_too_big_costs_nothing(tmp_path, shape):
    path = write_zip(tmp_path / "q.npz", table_members(values=npy(shape=shape, data=b"\0" * 64)))
    assert peak_megabytes(lambda: refused("q-table", path, r"values array has shape")) < 2


def test_a_compressed_q_table_bomb_is_refused_by_its_header(tmp_path):
    """0.1 MB on disk, 105 MB of zeros inside, 420 MB declared: refused by the shape, unread."""
    data = b"\0" * (100 * 2**20)
    members = table_members(values=npy(shape=(13_107_200, 4), data=data))
    path = write_zip(tmp_path / "q.npz", members, zipfile.ZIP_DEFLATED)
    assert path.stat().st_size < 2**20
    del data, members
    assert peak_megabytes(lambda: refused("q-table", path, "values array has shape")) < 2


@pytest.mark.parametrize("member, shape", [("counts", (12, 4, 10**9)), ("visits", (10**11, 4)),
                                           ("terminal", (10**12,))])
def test_a_model_array_declared_too_big_costs_nothing(tmp_path, member, shape):
    descr = "|b1" if member == "terminal" else "<f8"
    path = write_zip(tmp_path / "m.npz",
                     model_members(**{member: npy(descr=descr, shape=shape, data=b"\0" * 64)}))
    assert peak_megabytes(lambda: refused("model", path, f"{member} array does not fit")) < 2


def test_an_80_byte_json_world_of_a_million_cells_is_refused_small(tmp_path):
    path = tmp_path / "w.json"
    path.write_text('{"format": "crawlerlib.gridworld", "version": 1, "rows": 1000, "cols": 1000, '
                    '"cells": {}}')
    assert peak_megabytes(lambda: refused("json", path, "lists 0 cells")) < 2


def test_a_tiny_xml_world_of_a_million_cells_is_refused_small(tmp_path):
    path = tmp_path / "w.gridworld"
    path.write_text('<GridWorld cols="1000" rows="1000"></GridWorld>')
    assert peak_megabytes(lambda: refused("xml", path, "lists 0 <State> elements")) < 2


@pytest.mark.parametrize("name", ["w.json", "w.gridworld"])
def test_a_loaded_worlds_memory_is_proportional_to_its_file(tmp_path, name):
    """Every cell is listed, so the file's size bounds the world: the peak while loading
    (parsing included) stays within 25 times the file's size (docs/reliability.md has the
    measured ratios)."""
    world = cl.GridWorld(30, 30, np.random.default_rng(0).normal(size=(30, 30, 4)))
    path = cl.save_gridworld(world, tmp_path / name)
    assert peak_megabytes(lambda: cl.load_gridworld(path)) * 1e6 < 25 * path.stat().st_size


def test_a_q_table_header_too_long_is_refused_before_reading(tmp_path):
    path = write_zip(tmp_path / "q.npz", table_members(header=npy(descr="<U100000000", shape=())))
    assert peak_megabytes(lambda: refused("q-table", path, "items of 400000000 bytes")) < 2


# --- group 3: no raw exception escapes (item 5) ---------------------------------------------


def deep(n):
    return "[" * n + "]" * n


@pytest.mark.parametrize("kind", ["q-table", "model"])
def test_a_deeply_nested_json_header_inside_an_npz(tmp_path, kind):
    members = (table_members if kind == "q-table" else model_members)(header=header_member(deep(20_000)))
    refused(kind, write_zip(tmp_path / "x.npz", members), "nested too deeply")


def test_a_deeply_nested_json_world(tmp_path):
    path = tmp_path / "w.json"
    path.write_text(deep(100_000))
    refused("json", path, "nested too deeply")


@pytest.mark.parametrize("header", [
    "{'descr': '<f8', 'fortran_order': False, 'shape': " + "(" * 150 + ")" * 150 + ", }",
    "{'descr': " + "[" * 5000 + "]" * 5000 + ", 'fortran_order': False, 'shape': (12, 4), }",
    "{'descr': [('a', " * 60 + "'<f8'" + ")]" * 60 + ", 'fortran_order': False, 'shape': (12, 4), }",
    "{'descr': '<f8', 'fortran_order': False, 'shape': (12, 4), 'x': __import__('os'), }",
    "not a dict at all",
])
def test_a_hostile_npy_header(tmp_path, header):
    path = write_zip(tmp_path / "q.npz", table_members(values=npy(header=header, data=b"\0" * 384)))
    refused("q-table", path)


def test_a_5000_digit_integer_in_a_json_world(tmp_path):
    path = tmp_path / "w.json"
    path.write_text('{"format": "crawlerlib.gridworld", "version": 1, "rows": ' + "9" * 5000 + ', "cols": 2}')
    refused("json", path, "5000 digits")


@pytest.mark.parametrize("field", ["version", "rows", "initial"])
def test_a_5000_digit_integer_in_a_q_table_header(tmp_path, field):
    text = json.dumps({"format": "crawlerlib.qtable", "version": 1, "rows": 3, "cols": 4, "initial": 0.0})
    text = text.replace(f'"{field}": ' + {"version": "1", "rows": "3", "initial": "0.0"}[field],
                        f'"{field}": ' + "7" * 5000)
    refused("q-table", write_zip(tmp_path / "q.npz", table_members(header=header_member(text))),
            "5000 digits")


def test_a_5000_digit_cell_label_and_row_attribute(tmp_path):
    path = tmp_path / "w.json"
    world = json.loads(open_json(cl.GridWorld(1, 2), tmp_path / "ok.json"))
    world["cells"]["A" + "9" * 5000] = world["cells"].pop("B0")
    path.write_text(json.dumps(world))
    message = refused("json", path, "cell must look like 'A3'")
    assert len(message) < 400
    xml = tmp_path / "w.gridworld"
    xml.write_text(f'<GridWorld cols="2" rows="{"1" * 5000}"></GridWorld>')
    assert len(refused("xml", xml, "rows must be a whole number")) < 400


def open_json(world, path):
    cl.save_gridworld(world, path)
    return path.read_text()


@pytest.mark.parametrize("visits", [1e300, float(2**64 - 1), 2**64 - 1, 2**53 + 2])
def test_absurd_visit_counts_in_a_model_file(tmp_path, visits):
    dtype = np.uint64 if isinstance(visits, int) else float
    counts = np.zeros((12, 4, 12), dtype=dtype)
    counts[0, 1, 4] = visits
    grid = np.zeros((12, 4), dtype=dtype)
    grid[0, 1] = visits
    members = model_members(visits=npy(grid), counts=npy(counts))
    refused("model", write_zip(tmp_path / "m.npz", members), "whole numbers from 0 to 2\\*\\*53")


def test_rewards_too_large_to_plan_on_leave_the_table_as_it_was(tmp_path):
    visits = np.zeros((12, 4), np.int64)
    visits[0, 1] = visits[4, 0] = 1
    counts = np.zeros((12, 4, 12))
    counts[0, 1, 4] = counts[4, 0, 0] = 1
    rewards = np.zeros((12, 4))
    rewards[0, 1] = rewards[4, 0] = 1e308
    path = write_zip(tmp_path / "m.npz", model_members(visits=npy(visits), counts=npy(counts),
                                                       mean_reward=npy(rewards)))
    Q = cl.QTable(WORLD, initial=0.5)
    with pytest.raises(ModelFileError, match="not finite"):
        ModelBasedLearner.load_model(path, Q)
    assert np.all(Q.values == 0.5)


@pytest.mark.parametrize("damage", ["encrypted", "bad deflate", "unknown compression", "member name"])
def test_a_damaged_zip_archive(tmp_path, damage):
    path = write_zip(tmp_path / "q.npz", table_members(), zipfile.ZIP_DEFLATED)
    data = bytearray(path.read_bytes())
    first = data.index(b"PK\x03\x04")
    central = data.index(b"PK\x01\x02")
    if damage == "encrypted":  # the "encrypted" flag bit, in the local and central headers
        data[first + 6] |= 1
        data[central + 8] |= 1
    elif damage == "bad deflate":
        start = first + 30 + int.from_bytes(data[first + 26:first + 28], "little")
        data[start:start + 8] = b"\xff" * 8
    elif damage == "unknown compression":
        data[first + 8] = data[central + 10] = 77
    else:
        data = bytearray(data.replace(b"values.npy", b"values.npz"))
    path.write_bytes(bytes(data))
    refused("q-table", path)
    model = tmp_path / "m.npz"
    model.write_bytes(bytes(data))
    refused("model", model)


# --- group 4: lenient parsing (item 6) ------------------------------------------------------


def xml_world(**changes) -> str:
    """A 1 × 2 Teachingbox file; ``changes`` replace bits of its text."""
    text = cl.worlds.gridworld_files.to_teachingbox_xml(cl.GridWorld(1, 2, np.ones((1, 2, 4))))
    for old, new in changes.values():
        assert old in text, old
        text = text.replace(old, new, 1)
    return text


@pytest.mark.parametrize("changes, message", [
    ({"w": ("<wall>0</wall>", "<wall>true</wall>")}, "must be 0 or 1, got 'true'"),
    ({"w": ("<wall>0</wall>", "<wall>2</wall>")}, "must be 0 or 1, got '2'"),
    ({"t": ('isTerminalState="false"', 'isTerminalState="1"')}, "must be true or false, got '1'"),
    ({"t": ('isTerminalState="false"', 'isTerminalState="yes"')}, "must be true or false, got 'yes'"),
    ({"u": ("<Up>", "<up>"), "v": ("</Up>", "</up>")}, r"unknown element <'up'> \(did you mean 'Up'\?\)"),
    ({"r": ("<reward>1.0</reward>", "<reward>one</reward>")}, "must be a number like -5"),
    ({"r": ("<reward>1.0</reward>", "<reward>nan</reward>")}, "must be a number like -5"),
    ({"r": ("<reward>1.0</reward>", "<reward>1e999</reward>")}, "must be a finite number"),
    ({"r": ("<reward>1.0</reward>", "<reward>1_0</reward>")}, "must be a number like -5"),
    ({"a": ('<State col="0"', '<State colour="red" col="0"')},
     r"unknown attribute 'colour' \(did you mean 'col'\?\)"),
    ({"a": ('<GridWorld cols="2"', '<GridWorld slipp="0.1" cols="2"')}, r"did you mean 'slip'\?"),
    ({"x": ("</GridWorld>", "<Stat col='0' row='0'/></GridWorld>")},
     r"only <State> elements, got <'Stat'> \(did you mean 'State'\?\)"),
    ({"s": ('<Up>', '<Up><reward>1.0</reward>')}, "two <reward> elements"),
])
def test_lenient_xml_is_refused(tmp_path, changes, message):
    path = tmp_path / "w.gridworld"
    path.write_text(xml_world(**changes))
    refused("xml", path, message)


def test_a_duplicated_xml_state_is_refused(tmp_path):
    text = xml_world()
    first = text[text.index("  <State"):text.index("</State>") + len("</State>")]
    path = tmp_path / "w.gridworld"
    path.write_text(text.replace(first, first + "\n" + first.replace("<reward>1.0", "<reward>9.0"), 1)
                    .replace('<State col="1"', '<State col="0"'))
    refused("xml", path, r"lists 3 <State> elements|appears twice")
    path.write_text(text.replace('<State col="1"', '<State col="0"'))
    refused("xml", path, "appears twice")


def json_world(tmp_path, edit) -> object:
    document = json.loads(open_json(cl.GridWorld(1, 2, np.ones((1, 2, 4))), tmp_path / "ok.json"))
    edit(document)
    return document


@pytest.mark.parametrize("edit, message", [
    (lambda d: d["cells"]["A0"].update(rigth=2.0), r"unknown key 'rigth' \(did you mean 'right'\?\)"),
    (lambda d: d.update(slipp=0.5), r"unknown key 'slipp' \(did you mean 'slip'\?\)"),
    (lambda d: d["cells"]["A0"].update(up="1.5"), "must be a number, got '1.5'"),
    (lambda d: d["cells"]["A0"].update(up=True), "must be a number, got True"),
    (lambda d: d["cells"]["A0"].pop("up"), 'has no "up" reward'),
    (lambda d: d["cells"]["A0"].update(walls=["left", "left"]), "listed twice"),
    (lambda d: d["cells"]["A0"].update(walls=["rigth"]), r"did you mean 'right'\?"),
    (lambda d: d["cells"].update(a0=d["cells"].pop("B0")), r"cell A0 is listed twice \(as 'a0' too\)"),
    (lambda d: d.update(slip="0.1"), "slip must be a number"),
    (lambda d: d.update(start="Z9"), "outside the 1 × 2 grid"),
    (lambda d: d.update(reward_noise=-1), "reward_noise must be at least 0"),
    (lambda d: d["cells"].pop("B0"), "lists 1 cells"),
])
def test_lenient_json_is_refused(tmp_path, edit, message):
    path = tmp_path / "w.json"
    path.write_text(json.dumps(json_world(tmp_path, edit)))
    refused("json", path, message)


def test_duplicated_json_keys_are_refused(tmp_path):
    text = open_json(cl.GridWorld(1, 2), tmp_path / "ok.json")
    path = tmp_path / "w.json"
    path.write_text(text.replace('"slip": 0.0,', '"slip": 0.0, "slip": 0.9,'))
    refused("json", path, "the key 'slip' appears twice")
    path.write_text(text.replace('"up": 0.0,', '"up": 0.0, "up": 5.0,', 1))
    refused("json", path, "the key 'up' appears twice")
    path.write_text(text.replace('"slip": 0.0,', '"slip": NaN,'))
    refused("json", path, "NaN is not a number JSON allows")


@pytest.mark.parametrize("values, message", [
    (np.full((12, 4), "0.5"), "values array holds text"),
    (np.zeros((12, 4), complex), "values array holds complex numbers"),
    (np.zeros((12, 4), "datetime64[s]"), "values array holds dates"),
    (np.zeros((12, 4), [("a", float), ("b", float)]), "structured dtype"),
    (np.zeros((12, 4), bool), "values array holds true/false values"),
    (np.zeros((12, 4), np.float128) if hasattr(np, "float128") else np.zeros((12, 4), "V16"),
     "items of 16 bytes|raw records"),
])
def test_q_table_values_of_another_type_are_refused(tmp_path, values, message):
    refused("q-table", write_zip(tmp_path / "q.npz", table_members(values=npy(values))), message)


@pytest.mark.parametrize("valid, message", [(np.ones((12, 4), np.int8), "valid array holds whole numbers"),
                                            (np.full((12, 4), "1"), "valid array holds text")])
def test_q_table_masks_of_another_type_are_refused(tmp_path, valid, message):
    refused("q-table", write_zip(tmp_path / "q.npz", table_members(valid=npy(valid))), message)


def test_q_table_headers_with_unknown_or_duplicated_keys(tmp_path):
    text = '{"format": "crawlerlib.qtable", "version": 1, "rows": 3, "cols": 4, "inital": 0.0}'
    path = write_zip(tmp_path / "q.npz", table_members(header=header_member(text)))
    refused("q-table", path, r"unknown key 'inital' \(did you mean 'initial'\?\)")
    text = '{"format": "crawlerlib.qtable", "version": 1, "rows": 3, "rows": 5, "cols": 4, "initial": 0}'
    refused("q-table", write_zip(tmp_path / "q.npz", table_members(header=header_member(text))),
            "the key 'rows' appears twice")


def test_an_npz_with_an_extra_or_a_missing_member(tmp_path):
    path = write_zip(tmp_path / "q.npz", table_members(valuez=npy(np.zeros((12, 4)))))
    refused("q-table", path, r"array 'valuez' that ours never hold \(did you mean 'values'\?\)")
    members = table_members()
    del members["valid"]
    refused("q-table", write_zip(tmp_path / "q.npz", members), "no valid array")


def test_model_terminal_flags_must_be_booleans(tmp_path):
    path = write_zip(tmp_path / "m.npz", model_members(terminal=npy(np.full(12, 7.0))))
    refused("model", path, "terminal array holds real numbers")


# --- what held in the review, kept in CI so it goes on holding --------------------------------


def test_xml_entity_expansion_and_external_entities_are_refused(tmp_path):
    laughs = "".join(f'<!ENTITY {chr(98 + i)} "' + f"&{chr(97 + i)};" * 10 + '">' for i in range(9))
    path = tmp_path / "w.gridworld"
    path.write_text(f'<?xml version="1.0"?>\n<!DOCTYPE GridWorld [<!ENTITY a "aaaaaaaaaa">{laughs}]>\n'
                    '<GridWorld cols="2" rows="1">&j;</GridWorld>')
    # expat stops the expansion at its amplification limit, after some megabytes
    assert peak_megabytes(lambda: refused("xml", path, "not valid XML")) < 100
    path.write_text('<?xml version="1.0"?>\n<!DOCTYPE GridWorld [<!ENTITY x SYSTEM "file:///etc/passwd">]>\n'
                    '<GridWorld cols="2" rows="1">&x;</GridWorld>')
    assert "root:" not in refused("xml", path, "undefined entity")


def test_an_object_array_s_reduce_payload_never_runs(tmp_path):
    class Boom:
        def __reduce__(self):
            return (os.system, ("touch " + str(tmp_path / "pwned"),))

    buffer = io.BytesIO()
    np.save(buffer, np.array([Boom()], dtype=object), allow_pickle=True)
    path = write_zip(tmp_path / "q.npz", table_members(values=buffer.getvalue()))
    refused("q-table", path)
    refused("model", write_zip(tmp_path / "m.npz", model_members(counts=buffer.getvalue())))
    assert not (tmp_path / "pwned").exists()
