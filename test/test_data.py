"""MoGaze-format IO, events, the person split and the training windows."""

from __future__ import annotations

import h5py
import numpy as np
import pytest

from affordance_predictor.body import HumanBody
from affordance_predictor.data import DatasetError, find_sessions, load_session, write_session
from affordance_predictor.data.events import events_from_segments, split_people
from affordance_predictor.data.windows import (
    HISTORY, HISTORY_LINKS, PLACE_TIMES_S, SessionView, grasp_samples, motion_sequence, place_samples,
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
        assert f.attrs["description"][0] == b"baseTransX"


def test_load_reorders_to_the_body(written, tmp_path):
    out, _, session = written
    body = HumanBody.from_urdf()
    # A file with the columns in another order loads in the body's order.
    perm = np.random.default_rng(0).permutation(66)
    with h5py.File(out / "p1_1_human_data.hdf5") as f:
        attrs = dict(f.attrs)
    with h5py.File(tmp_path / "p1_1_human_data.hdf5", "w") as f:
        f.create_dataset("data", data=session.q[:, perm])
        for k, v in attrs.items():
            f.attrs[k] = v
        f.attrs["description"] = np.array([session.joint_names[i].encode() for i in perm])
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
    with h5py.File(tmp_path / "p1_1_human_data.hdf5", "r+") as f:
        data = f["data"][()]
        del f["data"]
        f.create_dataset("data", data=data[:, :60])
    with pytest.raises(DatasetError, match=r"shape \(\d+, 60\) but 'description' names 66"):
        load_session(tmp_path, 1)
    with h5py.File(tmp_path / "p1_1_human_data.hdf5", "r+") as f:
        del f["data"]
        bad = data.copy()
        bad[10, 3] = np.nan
        f.create_dataset("data", data=bad)
    with pytest.raises(DatasetError, match="NaN or inf"):
        load_session(tmp_path, 1)
    with h5py.File(tmp_path / "p1_1_human_data.hdf5", "r+") as f:
        del f["data"]
        f.create_dataset("data", data=data)
        names = [n.decode() for n in f.attrs["description"]]
        names[7] = "tailRotX"
        f.attrs["description"] = np.array([n.encode() for n in names])
    with pytest.raises(DatasetError, match="unknown: \\['tailRotX'\\]"):
        load_session(tmp_path, 1, joint_names=HumanBody.from_urdf().joint_names)
    (tmp_path / "p1_1_human_data.hdf5").write_bytes(b"not hdf5")
    with pytest.raises(DatasetError, match="not a readable HDF5"):
        load_session(tmp_path, 1)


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
    assert 0.5 <= s["tte_s"] <= 4.0 and s["tte_s"] in PLACE_TIMES_S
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
