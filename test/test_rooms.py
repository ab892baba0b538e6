"""Procedural rooms: every drawn room is a sound table-setting room that the generator and the
models can use, and ``simulate --rooms`` writes one dataset folder per room."""

from __future__ import annotations

import importlib.util
import math
import re
from pathlib import Path

import numpy as np
import pytest

from affordance_predictor.cli.main import main
from affordance_predictor.data import load_session
from affordance_predictor.scene import load_scene
from affordance_predictor.scene.layout import set_table
from affordance_predictor.scene.model import scene_from_dict
from affordance_predictor.scene.procedural import (SHELF_TOP_MAX_M, TABLE_HEIGHT_M, random_room, room_problems,
                                                   scene_mapping)
from affordance_predictor.sim.tasks import initial_layout

ROOT = Path(__file__).resolve().parents[1]


@pytest.mark.parametrize("seed", range(25))
def test_drawn_rooms_are_sound(seed):
    raw = random_room(np.random.default_rng(seed), f"room{seed}")
    assert room_problems(raw) == []
    scene = scene_from_dict(scene_mapping(raw), f"room{seed}")
    tables = [s for s in scene.surfaces if s.kind == "table"]
    assert len(tables) == 1 and len(tables[0].seats) == 4
    assert TABLE_HEIGHT_M[0] <= tables[0].height <= TABLE_HEIGHT_M[1]
    storage = [s for s in scene.surfaces if s.kind != "table"]
    assert len(storage) >= 3 and all(0.3 <= s.height <= SHELF_TOP_MAX_M for s in storage)
    # The same object types as the training room, so the models' type inputs mean the same.
    assert scene.object_types == load_scene().object_types
    # The table can be set, and the storage holds every object when it is cleared.
    poses = set_table(scene)
    assert all(scene.surface_of(poses[o.body_name]) is tables[0] for o in scene.objects)
    held = initial_layout(scene, np.random.default_rng(seed))
    assert all(scene.surface_of(p) is not None and scene.surface_of(p).kind != "table" for p in held.values())


def test_room_problems_name_what_is_wrong():
    raw = random_room(np.random.default_rng(0))
    table, shelf = raw["_pieces"][0], raw["_pieces"][1]
    assert room_problems(raw) == []
    shelf["center"] = list(table["center"])                     # a shelf in the middle of the table
    problems = room_problems(raw)
    assert any(shelf["name"] in p and "clearance" in p for p in problems), problems
    table["center"] = [-1.0, -1.0]
    assert any("table is not inside the room" in p for p in room_problems(raw))


def test_rooms_spread():
    """The drawn rooms vary in what the issue asks: sizes, the table's angle, level heights."""
    raws = [random_room(np.random.default_rng(s)) for s in range(40)]
    sizes = np.array([[r["room"]["size_x"], r["room"]["size_y"]] for r in raws])
    yaws = np.array([r["surfaces"][0]["yaw_deg"] for r in raws])
    levels = np.array([s["height"] for r in raws for s in r["surfaces"][1:]])
    assert np.ptp(sizes[:, 0]) > 1.0 and np.ptp(sizes[:, 1]) > 0.8
    assert np.ptp(yaws) > 120.0 and len({round(y) for y in yaws}) > 30
    assert levels.min() < 0.45 and levels.max() > 1.2
    kinds = {s["kind"] for r in raws for s in r["surfaces"]}
    assert kinds == {"table", "shelf", "sideboard"}
    assert not math.isclose(np.std([r["objects"][0]["footprint"]["radius"] for r in raws]), 0.0)


def test_simulate_rooms_writes_a_dataset_per_room(tmp_path, capsys):
    out = tmp_path / "rooms"
    assert main(["simulate", "--out", str(out), "--rooms", "2", "--room-seed", "5", "--participants", "1",
                 "--minutes", "0.3", "--jobs", "1"]) == 0
    text = capsys.readouterr().out
    assert "2 rooms:" in text and "table yaw" in text
    assert (out / "rooms.png").stat().st_size > 10_000
    scenes = []
    for r in range(2):
        folder = out / f"room_{r:02d}"
        scene = load_scene(folder / "scene.yaml")
        scenes.append(scene)
        session = load_session(folder, 1)
        assert len(session.q) > 0 and session.segments
        # The objects start on the room's own storage.
        first = {name: track[0] for name, track in session.objects.items() if name in {o.body_name for o in scene.objects}}
        assert first and all(scene.surface_of(p) is not None for p in first.values())
    assert scenes[0].room_size != scenes[1].room_size
    capsys.readouterr()
    assert main(["simulate", "--out", str(out), "--rooms", "1", "--scene", str(out / "room_00" / "scene.yaml")]) == 2
    assert "leave --scene out" in "".join(capsys.readouterr())


def test_training_across_rooms_of_other_layouts(tmp_path):
    """``train place|grasp|contact|stance|path --extra-data`` and ``train heads --rooms`` take rooms
    whose number of surfaces differs from the training room's; the surface head then scores any
    room's candidates, and the stance model reads each room's own furniture."""
    import torch

    from affordance_predictor.data.history import surface_table
    from affordance_predictor.models import load_model

    rooms, default = tmp_path / "rooms", tmp_path / "default"
    assert main(["simulate", "--out", str(rooms), "--rooms", "2", "--room-seed", "3", "--participants", "1",
                 "--minutes", "0.5", "--jobs", "1"]) == 0
    assert main(["simulate", "--out", str(default), "--participants", "4", "--minutes", "0.5", "--seed", "2"]) == 0
    counts = {len(load_scene(rooms / f"room_{r:02d}" / "scene.yaml").surfaces) for r in range(2)} | {7}
    assert len(counts) > 1, "the rooms should differ in their number of surfaces"
    extra = [str(rooms / "room_00"), str(rooms / "room_01")]
    models = tmp_path / "models"
    for what in ("place", "grasp"):
        assert main(["train", what, "--data", str(default), "--out", str(models), "--epochs", "1", "--threads", "1",
                     "--variants", *(["mlp_penalty_free"] if what == "place" else ["gaussian"]),
                     "--extra-data", *extra]) == 0
    assert main(["train", "heads", "--data", str(default), "--out", str(models), "--epochs", "1", "--threads", "1",
                 "--rooms", *extra]) == 0
    # The surface head without gaze can train on the gaze heads' samples too, alone.
    from affordance_predictor.affordance.pipeline import train_heads

    plain = tmp_path / "plain"
    assert main(["train", "heads", "--data", str(default), "--out", str(plain), "--epochs", "1", "--threads", "1",
                 "--variants", "surface_plain", "--rooms", *extra]) == 0
    head = load_model(plain / "place_surface.pt")
    assert not head.config.gaze and head.config.free and head.config.context
    assert not (plain / "place_surface_gaze.pt").exists() and not (plain / "grasp_object_gaze.pt").exists()
    with pytest.raises(ValueError, match="surface_plain"):
        train_heads(default, plain, ("surfaces",))
    # The head with gaze that also reads which candidate the gaze meets best, in its place.
    ranked = tmp_path / "ranked"
    assert main(["train", "heads", "--data", str(default), "--out", str(ranked), "--epochs", "1", "--threads", "1",
                 "--variants", "surface_rank", "--rooms", *extra]) == 0
    head = load_model(ranked / "place_surface_gaze.pt")
    assert head.config.gaze and head.config.gaze_rank and head.config.gaze_in_head
    # And the one that reads how near to each candidate the gaze comes down.
    reached = tmp_path / "reached"
    assert main(["train", "heads", "--data", str(default), "--out", str(reached), "--epochs", "1", "--threads", "1",
                 "--variants", "surface_reach", "--rooms", *extra]) == 0
    head = load_model(reached / "place_surface_gaze.pt")
    assert head.config.gaze and head.config.gaze_reach and not head.config.gaze_rank
    shipped = load_model(models / "place_surface_gaze.pt").config
    assert not shipped.gaze_rank and not shipped.gaze_reach
    for what in ("contact", "stance", "path"):
        assert main(["train", what, "--data", str(default), "--out", str(models), "--epochs", "1", "--threads", "1",
                     "--extra-data", *extra]) == 0
    for name in ("place_surface", "place_surface_gaze", "grasp_object", "grasp_object_gaze", "motion_contact",
                 "motion_stance", "motion_path"):
        assert (models / f"{name}.pt").is_file(), name
    scorer = load_model(models / "place_surface.pt").eval()
    for r in range(2):
        table = torch.from_numpy(surface_table(load_scene(rooms / f"room_{r:02d}" / "scene.yaml")))
        logits = scorer(torch.randn(2, 10, 6, 3), torch.eye(4)[:2], table, free=torch.rand(2, len(table)))
        assert logits.shape == (2, len(table)) and torch.isfinite(logits).all()
    # The path model reads any room's surfaces, as a set.
    from affordance_predictor.motion.path_model import predict_path

    path = load_model(models / "motion_path.pt").eval()
    for r in range(2):
        room = load_scene(rooms / f"room_{r:02d}" / "scene.yaml")
        out = predict_path(path, room, np.zeros((20, 66)), np.zeros((30, 66)), np.zeros(3))
        assert out.shape == (3, 3) and np.isfinite(out).all()
    # The stance samples of each room were paired with that room's footprints.
    from affordance_predictor.data.history import footprint_features
    from affordance_predictor.motion.stance import _footprints

    scenes = [load_scene(rooms / f"room_{r:02d}" / "scene.yaml") for r in range(2)]
    goals = np.array([[*s.center, s.height + 0.05] for s in scenes[1].surfaces[:3]])
    both = _footprints(scenes, np.array([0, 1, 1]), goals, np.zeros(3))
    assert np.allclose(both[1:], footprint_features(scenes[1], goals[1:], np.zeros(2))) and (both[1:, -1] == 1).all()
    assert np.allclose(both[:1], footprint_features(scenes[0], goals[:1], np.zeros(1)))


def _bench_rooms():
    """benchmarks/bench_rooms.py as a module (the benchmarks are scripts, not a package)."""
    spec = importlib.util.spec_from_file_location("bench_rooms", ROOT / "benchmarks" / "bench_rooms.py")
    bench = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(bench)
    return bench


def test_the_new_room_benchmark_refuses_every_training_room_seed():
    # bench_rooms.py scores rooms no model trained on: every room seed that a Makefile target
    # generates training rooms from must be one it refuses, with that target's folder.
    bench = _bench_rooms()
    generated = dict((int(seed), out) for out, seed in
                     re.findall(r"simulate --out (\S+) --rooms \d+ --room-seed (\d+)", (ROOT / "Makefile").read_text()))
    assert len(generated) >= 9
    assert generated == bench.TRAINING_ROOM_SEEDS


def test_the_new_room_benchmark_reads_ours_over_vred_from_the_evaluate_tables(tmp_path):
    # bench_rooms.py --motion prints ours / VRED per room from each room's evaluate tables: the
    # 1.5 s column of the 9 key joints and of the right wrist, and the wrist at the next contact.
    bench = _bench_rooms()
    head = "prediction,joints,250 ms,500 ms,750 ms,1000 ms,1250 ms,1500 ms\n"
    rows = [("VRED", "9 key joints (sum)", 2.5), ("VRED", "right wrist", 0.4), ("ours", "9 key joints (sum)", 1.25),
            ("ours", "right wrist", 0.3), ("oracle goal", "right wrist", 0.01)]
    (tmp_path / "room_07_motion.csv").write_text(head + "".join(f"{p},{j},9,9,9,9,9,{v}\n" for p, j, v in rows))
    (tmp_path / "room_07_at_contact.csv").write_text(
        "prediction,right wrist at contact (m),predictions\nVRED,0.2,40\nours,0.05,40\noracle goal,0.1,40\n")
    assert bench.motion_ratios(tmp_path, "room_07") == pytest.approx((0.5, 0.75, 0.25))
