"""The scene: file loading and validation, surface frames, plane features, placement checks."""

from __future__ import annotations

import math

import numpy as np
import pytest
import yaml

from affordance_predictor.scene import (
    GRID, SceneError, cell_centres, fits, free_space_sdf, load_scene, objects_on, plane_features,
    scene_from_dict, shipped_scene_path, valid_mask,
)
from affordance_predictor.scene.layout import pose_at, seats, set_table
from conftest import assert_close


def test_shipped_rooms_load():
    default = load_scene()
    second = load_scene(shipped_scene_path("second_room"))
    assert default.room_size == (4.0, 4.0)
    for scene in (default, second):
        kinds = {s.kind for s in scene.surfaces}
        assert kinds == {"table", "shelf"}
        assert len(scene.surface("table").seats) == 4
        assert {"cup", "plate", "jug", "bowl"} == set(scene.object_types)
        assert sum(s.name.startswith("big_shelf") for s in scene.surfaces) >= 3
    # The second layout really differs: other furniture placement and sizes.
    assert default.surface("table").center != second.surface("table").center
    assert default.surface("table").size != second.surface("table").size


def test_real_object_sizes(scene):
    by_type = {o.type: o for o in scene.objects}
    assert 0.125 <= by_type["plate"].footprint.radius <= 0.14
    assert 0.035 <= by_type["cup"].footprint.radius <= 0.045
    assert 0.06 <= by_type["jug"].footprint.radius <= 0.075 and 0.2 <= by_type["jug"].height <= 0.25
    assert 0.075 <= by_type["bowl"].footprint.radius <= 0.1
    table = scene.surface("table")
    assert 0.72 <= table.height <= 0.76 and 1.2 <= table.size[0] <= 1.6


@pytest.mark.parametrize("yaw_deg", [0.0, 90.0, -37.0])
def test_surface_frame_round_trip(scene, yaw_deg, rng):
    base = scene.surface("table")
    surface = type(base)(base.name, base.kind, base.center, math.radians(yaw_deg), base.height, base.size)
    uv = rng.uniform(-0.5, 0.5, size=(20, 2))
    xyz = surface.to_world(uv)
    assert_close(xyz[:, 2], np.full(20, surface.height), 1e-12, "height")
    assert_close(surface.to_surface(xyz[:, :2]), uv, 1e-12, "round trip")
    assert_close(surface.world_T_surface[:3, :3] @ np.array([1.0, 0, 0]),
                 [math.cos(surface.yaw), math.sin(surface.yaw), 0.0], 1e-12, "u axis")


def _one_cup_scene():
    return scene_from_dict({
        "name": "handmade", "room": {"size_x": 3, "size_y": 3},
        "surfaces": [{"name": "board", "kind": "table", "center": [1.0, 1.0], "yaw_deg": 0.0,
                      "height": 0.7, "size": [1.2, 0.6]}],
        "objects": [{"name": "cup", "id": 1, "type": "cup", "height": 0.1,
                     "footprint": {"shape": "circle", "radius": 0.05}},
                    {"name": "box", "id": 1, "type": "box", "height": 0.1,
                     "footprint": {"shape": "box", "size": [0.2, 0.1]}}],
    })


def test_sdf_sign_and_magnitude_on_a_handmade_layout():
    scene = _one_cup_scene()
    board = scene.surface("board")
    # A cup at u = -0.3 and a 0.2 x 0.1 box at u = +0.3 (both at v = 0); the box off the board's z
    # would not count, so both stand on it.
    poses = {"cup 1": pose_at(board, np.array([-0.3, 0.0])), "box 1": pose_at(board, np.array([0.3, 0.0]))}
    placed = objects_on(scene, board, poses)
    assert len(placed) == 2
    points = np.array([
        [-0.3, 0.0],     # cup centre: -radius
        [-0.3, 0.12],    # 0.07 outside the cup rim; edge at 0.18 -> +0.07
        [0.0, 0.0],      # 0.25 from the cup, 0.2 from the box's side, 0.3 from the long edges -> +0.2
        [0.3, 0.0],      # box centre: -(half of its short side) = -0.05
        [0.55, 0.0],     # 0.15 from the box, 0.05 from the short edge -> +0.05
        [0.0, 0.29],     # 0.01 from the long edge -> +0.01
        [0.0, 0.35],     # off the board: -0.05
    ])
    expected = [-0.05, 0.07, 0.2, -0.05, 0.05, 0.01, -0.05]
    assert_close(free_space_sdf(board, placed, points), expected, 1e-12, "SDF values")
    features = plane_features(scene, board, poses)
    assert features.shape == (4, GRID, GRID) and features.dtype == np.float32
    centres = cell_centres(board)
    assert_close(features[1], centres[..., 0], 1e-6, "u map")
    assert_close(features[2], centres[..., 1], 1e-6, "v map")
    # Occupancy agrees with the SDF sign, and both objects show up with their areas.
    assert np.array_equal(features[0] > 0.5, features[3] < 0.0)
    cell_area = (1.2 / GRID) * (0.6 / GRID)
    occupied_area = features[0].sum() * cell_area
    assert abs(occupied_area - (math.pi * 0.05 ** 2 + 0.2 * 0.1)) < 0.4 * (math.pi * 0.05 ** 2 + 0.02)


def test_object_off_the_surface_height_is_ignored():
    scene = _one_cup_scene()
    board = scene.surface("board")
    lifted = pose_at(board, np.array([0.0, 0.0]))
    lifted[2] += 0.2   # carried above the board
    features = plane_features(scene, board, {"cup 1": lifted})
    assert features[0].sum() == 0.0
    assert features[3].min() > 0.0


def test_fits(scene):
    table = scene.surface("table")
    poses = set_table(scene)
    cup = scene.object("cup 1")
    plate2 = scene.object("plate 2")
    # The cup's own spot stays valid (it excludes itself); on plate 2 it is not.
    assert fits(scene, table, cup, table.to_surface(poses["cup 1"][:2]), poses)
    assert not fits(scene, table, cup, table.to_surface(poses["plate 2"][:2]), poses)
    # Hanging over the edge is not valid; the middle gap between seats is.
    assert not fits(scene, table, cup, np.array([table.size[0] / 2 - 0.01, 0.0]), poses)
    assert not fits(scene, table, plate2, np.array([0.0, 0.0]), poses), "jug and bowl are in the middle"
    empty: dict = {}
    assert fits(scene, table, plate2, np.array([0.0, 0.0]), empty)
    uv = cell_centres(table)
    mask = valid_mask(scene, table, cup, poses, uv)
    assert mask.shape == (GRID, GRID) and 0 < mask.sum() < GRID * GRID


def test_set_table_layout_is_valid_and_conventional(scene):
    poses = set_table(scene)
    assert set(poses) == {o.body_name for o in scene.objects}
    table = scene.surface("table")
    for spec in scene.objects:
        surface = scene.surface_of(poses[spec.body_name])
        assert surface is not None, spec.body_name
        assert fits(scene, surface, spec, surface.to_surface(poses[spec.body_name][:2]), poses), spec.body_name
    for seat in seats(table):
        # Forward points into the table from the seat.
        seat_uv = table.to_surface(np.asarray(table.seats[seat.index]))
        assert np.dot(seat.forward_uv, -seat_uv) > 0


BASE = {
    "room": {"size_x": 4, "size_y": 4},
    "surfaces": [{"name": "t", "center": [1, 1], "height": 0.7, "size": [1, 1]}],
    "objects": [{"name": "cup", "id": 1, "type": "cup", "height": 0.1, "footprint": {"shape": "circle", "radius": 0.04}}],
}


@pytest.mark.parametrize("mutate, field", [
    (lambda d: d.pop("room"), "'room'"),
    (lambda d: d["surfaces"][0].pop("height"), r"surfaces\[0\]\.height"),
    (lambda d: d["surfaces"][0].update(size=[1]), r"surfaces\[0\]\.size"),
    (lambda d: d["surfaces"][0].update(size=[1, -2]), r"surfaces\[0\]\.size"),
    (lambda d: d["surfaces"][0].update(center="here"), r"surfaces\[0\]\.center"),
    (lambda d: d["objects"][0]["footprint"].update(shape="star"), r"objects\[0\]\.footprint\.shape"),
    (lambda d: d["objects"][0].update(id="one"), r"objects\[0\]\.id"),
    (lambda d: d["objects"][0].update(height=float("nan")), r"objects\[0\]\.height"),
    (lambda d: d.update(surfaces=[]), "'surfaces'"),
    (lambda d: d["surfaces"].append(dict(d["surfaces"][0])), "unique"),
])
def test_bad_scene_files_name_the_field(tmp_path, mutate, field):
    import copy

    raw = copy.deepcopy(BASE)
    mutate(raw)
    path = tmp_path / "bad.yaml"
    path.write_text(yaml.safe_dump(raw))
    with pytest.raises(SceneError, match=field) as info:
        load_scene(path)
    assert str(path) in str(info.value)


def test_unreadable_scene_files(tmp_path):
    with pytest.raises(SceneError, match="not found"):
        load_scene(tmp_path / "nope.yaml")
    bad = tmp_path / "bad.yaml"
    bad.write_text("surfaces: [unclosed")
    with pytest.raises(SceneError, match="cannot parse"):
        load_scene(bad)


def test_scene_save_round_trip(scene, tmp_path):
    for suffix in (".yaml", ".json"):
        path = tmp_path / f"room{suffix}"
        scene.save(path)
        again = load_scene(path)
        assert again.to_dict() == scene.to_dict()
