"""Object files, the library, rounding and convex decomposition."""

from __future__ import annotations

import numpy as np
import pytest

from pioneer_push_predictor.sim import ObjectFileError, convex_pieces, library, load_object
from pioneer_push_predictor.sim.objects import ObjectType, rounded_polygon, signed_area

PAPER_OBJECTS = (
    "training_cube",
    "test_cube",
    "cuboid",
    "triangular_prism",
    "rounded_triangular_prism",
    "cylinder",
    "large_box",
    "small_box",
)


@pytest.mark.parametrize("name", PAPER_OBJECTS)
def test_library_holds_the_papers_objects(name):
    spec = load_object(name)
    assert spec.name == name and spec.mass == 0.5
    assert name in library()


def test_l_shape_is_split_into_convex_pieces_of_the_same_area():
    spec = load_object("l_prism")
    outline = spec.outline()
    pieces = convex_pieces(outline)
    assert len(pieces) == 2
    assert sum(signed_area(p) for p in pieces) == pytest.approx(signed_area(outline))
    for p in pieces:  # every piece convex and counter-clockwise
        edges = np.roll(p, -1, axis=0) - p
        cross = edges[:, 0] * np.roll(edges[:, 1], -1) - edges[:, 1] * np.roll(edges[:, 0], -1)
        assert np.all(cross >= -1e-12)


def test_rounding_one_vertex_keeps_the_others_and_shrinks_the_area():
    tri = np.array([[0.11547005, 0.0], [-0.05773503, 0.1], [-0.05773503, -0.1]])
    rounded = rounded_polygon(tri, 0.03, (0,))
    assert len(rounded) == 2 + 9
    assert np.allclose(rounded[-2:], tri[1:])
    assert 0 < signed_area(tri) - signed_area(rounded) < 0.002


@pytest.mark.parametrize(
    ("text", "match"),
    [
        ("type: sphere\nmass: 1\n", "'type' must be one of"),
        ("type: box\nsize: [0.1, 0.1]\nmass: 1\n", "'size' must be a list"),
        ("type: box\nsize: [0.1, 0.1, 0.1]\n", "missing key 'mass'"),
        ("type: cylinder\nradius: -1\nheight: 0.2\nmass: 1\n", "'radius' must be a positive"),
        (
            "type: prism\npolygon: [[0, 0], [0, 1], [1, 0]]\nheight: 0.1\nmass: 1\n",
            "counter-clockwise",
        ),
        (
            "type: prism\npolygon: [[0, 0], [1, 1], [1, 0], [0, 1]]\nheight: 0.1\nmass: 1\n",
            "not simple|counter-clockwise|degenerate",
        ),
        (
            "type: prism\npolygon: [[0, 0], [1, 0], [0, 1]]\nheight: 0.1\nmass: 1\n"
            "round_radius: 2\n",
            "too large",
        ),
        ("type: box\nsize: [1, 1, 1]\nmass: 1\ncolour: red\n", "unknown keys"),
        ("[unclosed", "not valid YAML"),
    ],
)
def test_malformed_files_name_the_file_and_the_problem(tmp_path, text, match):
    path = tmp_path / "bad.yaml"
    path.write_text(text)
    with pytest.raises(ObjectFileError, match=match) as info:
        load_object(path)
    assert "bad.yaml" in str(info.value)


def test_unknown_name_and_missing_file():
    with pytest.raises(ObjectFileError, match="unknown object 'teapot'"):
        load_object("teapot")
    with pytest.raises(ObjectFileError, match="cannot read"):
        load_object("/nonexistent/thing.yaml")


def test_a_user_file_loads(tmp_path):
    path = tmp_path / "wedge.yaml"
    path.write_text(
        "type: prism\npolygon: [[0, 0], [0.2, 0], [0, 0.2]]\nheight: 0.1\n"
        "mass: 0.3\nfriction: 0.2\n"
    )
    spec = load_object(path)
    assert spec.type is ObjectType.PRISM and spec.friction == 0.2 and spec.rest_height == 0.05
