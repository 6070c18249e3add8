"""SVG and text pictures of the continuous problems and of tile coding."""

import math
from xml.etree import ElementTree

import pytest

from crawlerlib.continuous.features import TileCoder
from crawlerlib.continuous.render import (
    mountain_car_svg,
    mountain_car_text,
    pole_svg,
    pole_text,
    tile_coding_svg,
)

SVG = "{http://www.w3.org/2000/svg}"


def parse(svg):
    root = ElementTree.fromstring(svg)
    assert root.tag == SVG + "svg" and root.find(SVG + "title") is not None
    return root


def test_the_mountain_car_moves_in_the_picture():
    left, right = parse(mountain_car_svg(-1.0)), parse(mountain_car_svg(0.3, 0.02, 2))
    car = [g.get("transform") for g in (left.find(SVG + "g"), right.find(SVG + "g"))]
    assert car[0] != car[1]
    assert len(right.findall(SVG + "polygon")) == len(left.findall(SVG + "polygon")) + 1  # arrow


def test_the_pole_turns_red_when_it_has_fallen():
    def pole_colour(theta):
        lines = parse(pole_svg(0.0, theta)).findall(SVG + "line")
        return [ln.get("stroke") for ln in lines if ln.get("stroke-width") == "6"][0]

    assert pole_colour(0.05) != pole_colour(math.radians(20))
    assert pole_colour(math.radians(20)) == pole_colour(math.pi)


def test_tile_coding_draws_every_tiling_and_the_tiles_of_a_point():
    coder = TileCoder([-1.2, -0.07], [0.5, 0.07], tilings=4, tiles=5)
    root = parse(tile_coding_svg(coder, point=[-0.5, 0.01], names=("position", "velocity")))
    paths = root.findall(SVG + "path")
    assert [p.get("class") for p in paths] == [f"tiling-{t}" for t in range(4)]
    # Each tiling: the inner borders of its tiles, across and up.
    assert all(p.get("d").count("M") == len(coder.edges(t, 0)) - 2 + len(coder.edges(t, 1)) - 2
               for t, p in enumerate(paths))
    filled = [r for r in root.findall(SVG + "rect") if r.get("fill-opacity")]
    assert len(filled) == 4 and len(root.findall(SVG + "circle")) == 1
    assert "position" in "".join(root.itertext())
    only_two = parse(tile_coding_svg(coder, tilings=[0, 2]))
    assert len(only_two.findall(SVG + "path")) == 2
    with pytest.raises(ValueError, match="dims must be two different state variables"):
        tile_coding_svg(coder, dims=(0, 2))


def test_text_pictures():
    assert mountain_car_text(-1.2, 0.0).startswith("|o") and mountain_car_text(0.5, 0.0).count("o") == 1
    lines = pole_text(0.0, 0.0).splitlines()
    assert lines[0].strip() == "|" and lines[0].index("|") == lines[1].index("#")
    assert pole_text(0.0, math.pi).splitlines()[0].strip() == "v"
