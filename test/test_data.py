"""MoGaze-format IO, events, the person split and the training windows."""

from __future__ import annotations

import h5py
import numpy as np
import pytest

from affordance_predictor.body import HumanBody
from affordance_predictor.data import DatasetError, find_sessions, load_session, write_session
from affordance_predictor.data.events import events_from_segments, split_people
from affordance_predictor.data.history import MOCAP_HZ
from affordance_predictor.data.windows import (
    HISTORY, HISTORY_LINKS, PLACE_TIMES_S, PLACE_TRAIN_TIMES_S, SessionView, grasp_samples, motion_sequence,
    place_samples,
)
from affordance_predictor.scene import load_scene
from affordance_predictor.sim.person import sample_people
from affordance_predictor.sim.session import simulate_session


@pytest.fixture(scope="module")
def written(tmp_path_factory):
    scene = load_scene()
    session = simulate_session(scene, sample_people(1, 5)[0], 1.5, seed=5)
    out = tmp_path_factory.mktemp("mogaze")
    write_session(out, session)
    return out, scene, session


def test_round_trip(written):
    out, _, session = written
    assert find_sessions(out) == [(1, 1)]
    back = load_session(out, 1)
    assert np.array_equal(back.q, session.q)
    assert back.joint_names == session.joint_names
    assert back.scale == pytest.approx(session.scale)
    assert back.segments == session.segments
    for name, track in session.objects.items():
        assert np.array_equal(back.objects[name], track)
    assert back.ground_truth["actions"][0]["type"] == "grasp"
    with h5py.File(out / "p1_1_human_data.hdf5") as f:
        assert f["data"].shape == (session.frames, 66)
        assert f["data"].attrs["description"][0] == b"baseTransX"


def test_load_reorders_to_the_body(written, tmp_path):
    out, _, session = written
    body = HumanBody.from_urdf()
    # A file with the columns in another order loads in the body's order.
    perm = np.random.default_rng(0).permutation(66)
    with h5py.File(out / "p1_1_human_data.hdf5") as f:
        attrs = dict(f["data"].attrs)
    with h5py.File(tmp_path / "p1_1_human_data.hdf5", "w") as f:
        data = f.create_dataset("data", data=session.q[:, perm])
        for k, v in attrs.items():
            data.attrs[k] = v
        data.attrs["description"] = np.array([session.joint_names[i].encode() for i in perm])
    for suffix in ("object_data.hdf5", "segmentations.hdf5"):
        (tmp_path / f"p1_1_{suffix}").write_bytes((out / f"p1_1_{suffix}").read_bytes())
    back = load_session(tmp_path, 1, joint_names=body.joint_names)
    assert np.array_equal(back.q, session.q)


def _copy(out, tmp_path):
    for p in out.iterdir():
        (tmp_path / p.name).write_bytes(p.read_bytes())


def test_clear_errors(written, tmp_path):
    out, _, _ = written
    with pytest.raises(DatasetError, match="dataset folder not found"):
        find_sessions(tmp_path / "nothing")
    with pytest.raises(DatasetError, match="missing p3_1_human_data.hdf5"):
        load_session(out, 3)
    _copy(out, tmp_path)

    def replace_data(f, values, attrs):
        del f["data"]
        new = f.create_dataset("data", data=values)
        for k, v in attrs.items():
            new.attrs[k] = v

    with h5py.File(tmp_path / "p1_1_human_data.hdf5", "r+") as f:
        data, attrs = f["data"][()], dict(f["data"].attrs)
        replace_data(f, data[:, :60], attrs)
    with pytest.raises(DatasetError, match=r"shape \(\d+, 60\) but 'description' names 66"):
        load_session(tmp_path, 1)
    with h5py.File(tmp_path / "p1_1_human_data.hdf5", "r+") as f:
        bad = data.copy()
        bad[10, 3] = np.nan
        replace_data(f, bad, attrs)
    with pytest.raises(DatasetError, match="NaN or inf"):
        load_session(tmp_path, 1)
    with h5py.File(tmp_path / "p1_1_human_data.hdf5", "r+") as f:
        names = [n.decode() for n in attrs["description"]]
        names[7] = "tailRotX"
        replace_data(f, data, {**attrs, "description": np.array([n.encode() for n in names])})
    with pytest.raises(DatasetError, match="unknown: \\['tailRotX'\\]"):
        load_session(tmp_path, 1, joint_names=HumanBody.from_urdf().joint_names)
    (tmp_path / "p1_1_human_data.hdf5").write_bytes(b"not hdf5")
    with pytest.raises(DatasetError, match="not a readable HDF5"):
        load_session(tmp_path, 1)


def test_our_files_read_the_way_the_mogaze_tools_read_them(written):
    """humoro's readers, done with plain h5py: Trajectory.loadTrajHDF5 (attributes of 'data'),
    objectParser.parseHDF5 (body names '<name> <int id>'), SegmentManager (fields start, end,
    label)."""
    out, _, session = written
    with h5py.File(out / "p1_1_human_data.hdf5", "r") as f:
        dset = f["data"]
        description = [x.decode("utf-8") for x in dset.attrs["description"]]
        startframe = dset.attrs["startframe"]
        keys = [x.decode("utf-8") for x in dset.attrs["keys_fixed"]]
        fixed = dict(zip(keys, dset.attrs["values_fixed"]))
        assert description == session.joint_names and startframe == 0 and dset[:].shape == (session.frames, 66)
        assert fixed == pytest.approx(session.scale)
    with h5py.File(out / "p1_1_object_data.hdf5", "r") as f:
        ids = [int(name.split()[1]) for name in f["bodies"].keys()]
        # The scene's objects and the eye tracker (goggles), every one with an integer id.
        assert len(ids) == len(session.objects) + 1 and all(f["bodies"][n][0:-1].shape[1] == 7 for n in f["bodies"])
    with h5py.File(out / "p1_1_segmentations.hdf5", "r") as f:
        ds = f["segments"]
        rows = [(ds[i, "start"], ds[i, "end"], ds[i, "label"].decode("utf-8")) for i in range(len(ds))]
    assert rows == session.segments


def test_a_session_written_as_the_mogaze_tools_write_it_loads(written, tmp_path):
    """Trajectory.storeTrajHDF5 (str lists as attributes of 'data'), rigid bodies under
    'bodies', a resizable SegmentManager table: our reader takes it, in the body's column order."""
    out, _, session = written
    perm = np.random.default_rng(1).permutation(66)
    with h5py.File(tmp_path / "p2_1_human_data.hdf5", "w") as f:
        dset = f.create_dataset("data", data=session.q[:, perm])
        dset.attrs["description"] = [session.joint_names[i] for i in perm]
        dset.attrs["startframe"] = 0
        dset.attrs["keys_fixed"] = list(session.scale)
        dset.attrs["values_fixed"] = list(session.scale.values())
    with h5py.File(tmp_path / "p2_1_object_data.hdf5", "w") as f:
        for name, track in session.objects.items():
            f.create_dataset(f"bodies/{name}", data=track)
    dt = np.dtype([("start", np.int64), ("end", np.int64), ("label", "S32")])
    with h5py.File(tmp_path / "p2_1_segmentations.hdf5", "w") as f:
        ds = f.create_dataset("segments", (0,), maxshape=(None,), dtype=dt, chunks=True)
        ds.resize((len(session.segments),))
        for i, (a, b, label) in enumerate(session.segments):
            ds[i, "start"], ds[i, "end"], ds[i, "label"] = a, b, label
    back = load_session(tmp_path, 2, joint_names=HumanBody.from_urdf().joint_names)
    assert np.array_equal(back.q, session.q) and back.scale == pytest.approx(session.scale)
    assert back.segments == session.segments and set(back.objects) == set(session.objects)


def test_the_older_layout_still_loads_with_a_warning(written, tmp_path):
    out, _, session = written
    _copy(out, tmp_path)
    with h5py.File(tmp_path / "p1_1_human_data.hdf5", "r+") as f:
        for k, v in dict(f["data"].attrs).items():
            f.attrs[k] = v
            del f["data"].attrs[k]
    with pytest.warns(UserWarning, match="attributes of the file"):
        back = load_session(tmp_path, 1)
    assert back.joint_names == session.joint_names and back.scale == pytest.approx(session.scale)


def test_events_and_split():
    segments = [(0, 99, "null"), (100, 250, "cup 1"), (251, 400, "null"), (401, 520, "plate 2"), (521, 600, "null")]
    events = events_from_segments(segments)
    assert [(e.kind, e.frame, e.obj) for e in events] == [
        ("grasp", 100, "cup 1"), ("place", 250, "cup 1"), ("grasp", 401, "plate 2"), ("place", 520, "plate 2")]
    assert split_people([5, 1, 2, 4, 3]) == ([1, 2, 3], [4, 5])
    with pytest.raises(ValueError):
        split_people([1])


def test_windows(written):
    out, scene, session = written
    view = SessionView.build(load_session(out, 1), scene)
    places = place_samples(view)
    grasps = grasp_samples(view)
    n_moves = sum(1 for s in session.segments if s[2] != "null")
    assert len(grasps) >= 0.7 * n_moves
    assert len(places) >= n_moves          # several times before each placement
    s = places[0]
    assert s["skeleton"].shape == (HISTORY, len(HISTORY_LINKS), 3) and s["carried"].shape == (HISTORY, 3)
    assert all(p["tte_s"] in PLACE_TRAIN_TIMES_S for p in places)
    assert set(PLACE_TIMES_S) <= set(PLACE_TRAIN_TIMES_S)
    # A carry is sampled back to its grasp (up to 9 s before the placement): the longest
    # training time that fits in the carry is among its samples.
    for event in (e for e in view.events() if e.kind == "place"):
        times = [p["tte_s"] for p in places if p["event_frame"] == event.frame]
        carry_s = (event.frame - event.segment[0]) / MOCAP_HZ
        if times:
            assert max(times) <= carry_s + 1e-6
            assert max(times) == max(t for t in PLACE_TRAIN_TIMES_S if t <= carry_s + 1e-6)
    for s in places:
        # The window ends while the object is carried, and the target lies on the surface.
        surface = scene.surfaces[s["surface"]]
        assert surface.contains(s["target_uv"])
        assert np.linalg.norm(s["carried"][-1, :2] - s["skeleton"][-1, HISTORY_LINKS.index("rWrist"), :2]) < 0.4
    for g in grasps:
        assert g["tte_s"] == 1.0
        assert 0.05 < np.linalg.norm(g["wrist_at_grasp"] - g["object_pos"]) < 0.3
    seq = motion_sequence(view.session)
    assert seq.shape == (len(range(0, session.frames, 6)), 66)


def test_gaze_is_written_as_mogaze_writes_it_and_read_both_ways(written):
    """pN_K_gaze_data.hdf5 with 'gaze' (vector in columns 2-4) and its 'calibration', the tracker
    as 'goggles <id>': read as humoro's load_gaze and player do (R(goggles) R(calibration) v), it
    gives the generated world direction; our loader gives the same and keeps goggles out of the
    objects."""
    from affordance_predictor.data.gaze import quaternion_to_rotation

    out, _, session = written
    with h5py.File(out / "p1_1_gaze_data.hdf5", "r") as f:
        data = f["gaze"][:]
        calibration = f["gaze"].attrs["calibration"]
    vector = data[:, 2:5]
    assert vector.shape == (session.frames, 3) and calibration.shape == (4,)
    with h5py.File(out / "p1_1_object_data.hdf5", "r") as f:
        goggles_name = next(n for n in f["bodies"] if n.startswith("goggles "))
        int(goggles_name.split()[1])
        goggles = f["bodies"][goggles_name][:]
    rot = quaternion_to_rotation(goggles[:, 3:7]) @ quaternion_to_rotation(calibration)
    world = np.einsum("tij,tj->ti", rot, vector)
    world /= np.linalg.norm(world, axis=1, keepdims=True)
    assert np.abs(world - session.gaze.direction).max() < 1e-9
    assert np.abs(goggles[:, :3] - session.gaze.origin).max() < 1e-12
    back = load_session(out, 1)
    assert not any(n.startswith("goggles") for n in back.objects)
    assert np.abs(back.gaze["direction"] - session.gaze.direction).max() < 1e-9 and back.gaze["valid"].all()


def test_a_gaze_file_without_goggles_is_a_clear_error(written, tmp_path):
    out, _, session = written
    _copy(out, tmp_path)
    with h5py.File(tmp_path / "p1_1_object_data.hdf5", "r+") as f:
        del f["bodies"][next(n for n in f["bodies"] if n.startswith("goggles "))]
    with pytest.raises(DatasetError, match="no 'goggles <id>' body"):
        load_session(tmp_path, 1)


def test_place_samples_carry_the_task_context_the_online_cycle_tracks(written):
    """Each placement window says where its object came from and where the placement before
    went; ``TaskContext`` fed the session's object poses tick by tick, as the place cycle is,
    tells the same at every window of a carry (what the surface head trains on is what it
    reads online)."""
    from affordance_predictor.online.cycle import TaskContext

    out, scene, session = written
    view = SessionView.build(load_session(out, 1), scene)
    places = place_samples(view)
    events = [e for e in view.events() if e.kind == "place"]
    dest = {e.frame: scene.surface_of(session.objects[e.obj][min(e.frame + 1, session.frames - 1)], z_tol=0.05)
            for e in events}
    for s in places:
        event = next(e for e in events if e.frame == s["event_frame"])
        source = scene.surface_of(session.objects[s["object"]][event.segment[0] - 1], z_tol=0.05)
        assert s["came_from"] == source.index
        before = [e for e in events if e.frame < event.frame]
        assert s["last_placed"] == (dest[before[-1].frame].index if before else -1)
    assert any(s["last_placed"] >= 0 for s in places) and any(s["last_placed"] == -1 for s in places)
    # Online, at 20 Hz, with the place cycle's carried object: the context of every window that
    # starts after the carry's grasp (-1 where the session had not shown it yet).
    from affordance_predictor.data.history import STEP, WRIST
    from affordance_predictor.online.estimators import carried_object

    context, checked = TaskContext(scene), 0
    for frame in range(0, session.frames, STEP):
        poses = view.poses_at(frame)
        track = lambda name: session.objects[name][max(frame - 19 * STEP, 0):frame + 1:STEP]
        context.update(frame / MOCAP_HZ, poses, carried_object(scene, poses, view.links[frame, WRIST], track))
        for s in (p for p in places if frame <= p["frame"] < frame + STEP):
            assert context.of(s["object"]) == (s["came_from"], s["last_placed"]), (frame, s["object"])
            checked += 1
    assert checked == len(places)


def test_dataset_stats_counts_carries_taken_through_a_shelf_board():
    """An object lifted inside the shelf past the level above its own goes through that board; one
    drawn out of the shelf first and lifted outside it does not; the carry's own levels never count."""
    from affordance_predictor.cli.stats_cmd import through_boards

    scene = load_scene(None)
    low, mid = scene.surface("big_shelf_1"), scene.surface("big_shelf_2")
    start = np.array([*low.to_world(np.array([0.1, 0.0]))[:2], low.height])
    out = np.array([*low.to_world(np.array([0.1, -0.5]))[:2], low.height])     # in front of the shelf
    z = np.linspace(low.height, mid.height + 0.15, 20)
    inside = np.column_stack([np.repeat(start[None, :2], 20, 0), z])
    outside = np.vstack([np.linspace(start, out, 10), np.column_stack([np.repeat(out[None, :2], 20, 0), z])])
    assert through_boards(scene, inside, [low]) == ["big_shelf_2"]
    assert through_boards(scene, outside, [low]) == []
    assert through_boards(scene, inside, [low, mid]) == []          # lifted onto its target level
    assert through_boards(scene, inside[:12], [low]) == []          # stays below the next board
