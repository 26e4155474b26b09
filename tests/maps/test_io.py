"""Loading, validating and writing world files."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from quadlab.maps import MapError, World, bundled_names, load_world, map_problems
from quadlab.maps.io import world_from_dict, world_from_json

GOOD = {"bounds": {"extents": [0, 4, 0, 3, 0, 2]}, "blocks": [{"extents": [1, 2, 1, 2, 0, 2]}]}


def test_shared_folder_has_all_52_maps(shared_dir):
    assert len(list(shared_dir.rglob("*.json"))) == 52


def test_every_shared_map_loads_and_round_trips(shared_map_path):
    path = shared_map_path
    w = load_world(path)
    raw = json.loads(path.read_text())
    assert len(w.blocks) == len(raw.get("blocks", []))
    assert np.all(w.blocks[:, 1::2] >= w.blocks[:, 0::2])
    assert map_problems(w) == []  # SOURCES.md: no start or goal lies inside a block
    back = world_from_json(w.to_json())
    np.testing.assert_array_equal(back.bounds, w.bounds)
    np.testing.assert_array_equal(back.blocks, w.blocks)
    assert back.extras.keys() == w.extras.keys()


@pytest.mark.parametrize("name", bundled_names())
def test_bundled_maps_round_trip(name):
    w = load_world(name)
    back = world_from_json(w.to_json(), source="roundtrip")
    for attr in ("bounds", "blocks", "start", "goal"):
        np.testing.assert_array_equal(getattr(back, attr), getattr(w, attr))
    assert back.colors == w.colors and back.extras == w.extras
    assert w.start is not None and w.goal is not None
    assert map_problems(w, margin=0.25) == []


def test_at_least_nine_bundled_maps():
    names = set(bundled_names())
    assert {"lab_maze_1", "lab_maze_2", "lab_maze_3", "empty_room"} <= names
    assert len(names) >= 9


def test_lab_maze_legs_make_a_loop():
    legs = [load_world(f"lab_maze_{i}") for i in (1, 2, 3)]
    for a, b in zip(legs, legs[1:] + legs[:1], strict=True):
        np.testing.assert_array_equal(a.goal, b.start)
        np.testing.assert_array_equal(a.blocks, b.blocks)


def test_inverted_extents_are_sorted(shared_map):
    p = shared_map("maze_2022_1.json")
    w = load_world(p)
    np.testing.assert_allclose(w.blocks[1, :2], [-1.06, -1.04])
    # The sorted wall is solid: a point in it has negative clearance.
    assert w.clearance(np.array([-1.05, -1.5, 1.0])) == pytest.approx(-0.01)


def test_infinity_token_is_kept_in_extras(shared_map):
    w = load_world(shared_map("test_impossible.json"))
    assert math.isinf(w.extras["expected_path_length"])
    assert "Infinity" in w.to_json()
    np.testing.assert_allclose(w.resolution, [0.5, 0.5, 0.5])
    assert w.margin == pytest.approx(0.1)


def test_colour_forms_load():
    doc = {
        "bounds": {"extents": [0, 5, 0, 5, 0, 5]},
        "blocks": [
            {"extents": [0, 1, 0, 1, 0, 1]},
            {"extents": [1, 2, 0, 1, 0, 1], "color": [0.1, 0.2, 0.3]},
            {"extents": [2, 3, 0, 1, 0, 1], "color": [255, 0, 128]},
            {"extents": [3, 4, 0, 1, 0, 1], "color": "blue", "mass": 3},
        ],
    }
    w = world_from_dict(doc)
    assert w.colors == (None, [0.1, 0.2, 0.3], [255, 0, 128], "blue")
    assert w.block_extras[3] == {"mass": 3}
    assert w.to_dict()["blocks"][3] == {"extents": [3, 4, 0, 1, 0, 1], "color": "blue", "mass": 3}
    from quadlab.maps.plotting import block_rgb

    assert block_rgb([255, 0, 0]) == pytest.approx((1.0, 0.0, 0.0))
    assert block_rgb("blue") == pytest.approx((0.0, 0.0, 1.0))
    assert block_rgb(None) == pytest.approx((0.55, 0.55, 0.6))


def test_missing_blocks_zero_size_duplicates_and_outside_blocks():
    doc = {
        "bounds": {"extents": [0, 5, 0, 5, 0, 5]},
        "blocks": [
            {"extents": [0, 0, 0, 0, 0, 0]},
            {"extents": [1, 2, 1, 2, 0, 9]},
            {"extents": [1, 2, 1, 2, 0, 9]},
        ],
    }
    w = world_from_dict(doc)
    assert len(w.blocks) == 3 and len(w.obstacles) == 2
    assert world_from_dict({"bounds": {"extents": [0, 1, 0, 1, 0, 1]}}).blocks.shape == (0, 6)


def test_scalar_resolution_is_broadcast():
    w = world_from_dict({**GOOD, "resolution": 0.25})
    np.testing.assert_allclose(w.resolution, [0.25] * 3)


BAD = [
    ("not json", "{bounds", "", "not valid JSON"),
    ("not an object", "[1, 2, 3]", "", "expected a JSON object"),
    ("no bounds", '{"blocks": []}', "bounds", "missing"),
    ("bounds not object", '{"bounds": [0,1,0,1,0,1]}', "bounds", "'extents'"),
    ("five extents", '{"bounds": {"extents": [0,1,0,1,0]}}', "bounds.extents", "expected 6"),
    ("string extent", '{"bounds": {"extents": [0,1,0,"a",0,1]}}', "bounds.extents[3]", "number"),
    ("NaN extent", '{"bounds": {"extents": [0,1,0,NaN,0,1]}}', "bounds.extents[3]", "finite"),
    ("bool extent", '{"bounds": {"extents": [0,1,0,true,0,1]}}', "bounds.extents[3]", "number"),
    ("zero volume", '{"bounds": {"extents": [0,1,0,1,2,2]}}', "bounds.extents", "zero-volume"),
    (
        "block extents",
        '{"bounds": {"extents": [0,1,0,1,0,1]}, "blocks": [{"extents": [0,1]}]}',
        "blocks[0].extents",
        "expected 6",
    ),
    (
        "block not object",
        '{"bounds": {"extents": [0,1,0,1,0,1]}, "blocks": [3]}',
        "blocks[0]",
        "extents",
    ),
    (
        "start outside",
        '{"bounds": {"extents": [0,1,0,1,0,1]}, "start": [2,0,0]}',
        "start",
        "outside the bounds",
    ),
    ("goal length", '{"bounds": {"extents": [0,1,0,1,0,1]}, "goal": [0,0]}', "goal", "expected 3"),
    (
        "negative margin",
        '{"bounds": {"extents": [0,1,0,1,0,1]}, "margin": -1}',
        "margin",
        ">= 0",
    ),
    (
        "zero resolution",
        '{"bounds": {"extents": [0,1,0,1,0,1]}, "resolution": [0,1,1]}',
        "resolution",
        "positive",
    ),
]


@pytest.mark.parametrize(("text", "field", "words"), [b[1:] for b in BAD], ids=[b[0] for b in BAD])
def test_bad_input_names_file_and_field(tmp_path, text, field, words):
    f = tmp_path / "bad_map.json"
    f.write_text(text)
    with pytest.raises(MapError) as info:
        load_world(f)
    err = info.value
    assert err.source == str(f) and err.field == field
    assert words in str(err) and str(f) in str(err)
    assert "\n" not in str(err)


def test_hostile_nesting_and_size(tmp_path, monkeypatch):
    f = tmp_path / "deep.json"
    f.write_text("[" * 100_000)
    with pytest.raises(MapError, match=r"deep\.json"):
        load_world(f)
    g = tmp_path / "deep2.json"
    g.write_text('{"a":' * 100_000)
    with pytest.raises(MapError, match="nested too deeply"):
        load_world(g)
    import quadlab.maps.io as mio

    monkeypatch.setattr(mio, "MAX_FILE_BYTES", 100)
    h = tmp_path / "huge.json"
    h.write_text(json.dumps(GOOD) + " " * 200)
    with pytest.raises(MapError, match="more than the 100 accepted"):
        load_world(h)


def test_unknown_name_and_missing_file(tmp_path):
    with pytest.raises(MapError, match="no such bundled map"):
        load_world("no_such_map")
    with pytest.raises(MapError, match="no such file"):
        load_world(tmp_path / "missing.json")


def test_start_inside_obstacle_is_a_map_problem():
    w = world_from_dict({**GOOD, "start": [1.5, 1.5, 1.0], "goal": [3.5, 2.5, 1.0]})
    problems = map_problems(w)
    assert len(problems) == 1 and "start" in problems[0] and "inside an obstacle" in problems[0]
    assert "within the margin" in map_problems(w.with_endpoints([2.1, 1.5, 1.0], None), 0.25)[0]


def test_world_arrays_are_checked_and_read_only():
    with pytest.raises(MapError, match=r"bounds\.extents"):
        World(bounds=np.zeros(5), blocks=np.zeros((0, 6)))
    w = world_from_dict(GOOD)
    with pytest.raises(ValueError):
        w.blocks[0, 0] = 7.0


def test_margin_never_applies_to_bounds(shared_map):
    # maze_2022_2 starts 0.056 m below its ceiling: that is no problem for any margin.
    w = load_world(shared_map("maze_2022_2.json"))
    assert w.upper[2] - w.start[2] == pytest.approx(0.056)
    assert map_problems(w, margin=0.25) == []


def test_save_and_load(tmp_path):
    w = load_world("lab_maze_1")
    w.save(tmp_path / "copy.json")
    back = load_world(tmp_path / "copy.json")
    np.testing.assert_array_equal(back.blocks, w.blocks)
    assert back.name == "copy"
