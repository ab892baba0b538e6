"""Input parity: a recorded window gives the model the same tensors through the training path
(dataset arrays -> training tensors) and through the online path (the estimators the cycles
run), and the window the nodes' buffers build from a bag is the recorded one."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
import torch

from affordance_predictor.affordance.dataset import Arrays, _grasp_arrays, _place_arrays
from affordance_predictor.affordance.grasp import grasp_tensors
from affordance_predictor.affordance.place import place_tensors
from affordance_predictor.bags import read_bag_messages, record_bag
from affordance_predictor.body import HumanBody
from affordance_predictor.data.history import WRIST, cue_inputs, gaze_inputs
from affordance_predictor.data.windows import SessionView, place_samples
from affordance_predictor.evaluation.bag_eval import OnlineSuite
from affordance_predictor.motion.contact import SAMPLE_EVERY, contact_samples
from affordance_predictor.motion.stance import _tensors as stance_tensors
from affordance_predictor.motion.stance import stance_samples
from affordance_predictor.online.estimators import GraspEstimator, PlaceEstimator
from affordance_predictor.online.window import lockstep_order
from affordance_predictor.resources import weights_dir
from affordance_predictor.scene import load_scene
from affordance_predictor.sim.person import sample_people
from affordance_predictor.sim.session import simulate_session


def _arrays(part: dict) -> Arrays:
    return Arrays({k: np.asarray(v) for k, v in part.items()})


@pytest.fixture(scope="module")
def recorded():
    scene = load_scene()
    session = simulate_session(scene, sample_people(2, 31)[1], 0.4, seed=31)
    session.person = 4
    return scene, session, SessionView.build(session, scene, HumanBody.from_urdf())


def _assert_same(training: dict, online: dict, keys) -> None:
    for k in keys:
        a, b = training[k], online[k]
        assert a.dtype == b.dtype and a.shape == b.shape, (k, a.dtype, b.dtype, a.shape, b.shape)
        assert torch.equal(a, b), k


def test_place_inputs_are_the_training_tensors(recorded):
    scene, session, view = recorded
    samples = place_samples(view)
    train = place_tensors(_arrays(_place_arrays(view)), scene)
    estimator = PlaceEstimator(scene, weights_dir())
    # The shipped model reads no plane maps, so the cycle does not make them (zeros); a model
    # that reads them gets the training maps.
    with_maps = PlaceEstimator(scene, weights_dir(), "place_mlp_penalty_free.pt")
    with_maps.mdn.config = dataclasses.replace(with_maps.mdn.config, plane="conv")
    assert estimator.mdn.config.plane == "none"
    assert len(samples) >= 10
    for i in range(0, len(samples), max(1, len(samples) // 6)):
        s = samples[i]
        frames = view.window_frames(s["frame"])
        estimator._rows_cache = with_maps._rows_cache = None      # fresh rows: exactly the training ones
        online = estimator.inputs(view.links[frames], session.objects[s["object"]][frames],
                                  view.poses_at(s["frame"]), s["object"])
        row = {k: v[s["surface"]:s["surface"] + 1] for k, v in online.items()}     # the true surface's row
        keys = ("hist", "otype", "surface", "surface_idx", "radius", "others", "free")
        expected = {k: v[i:i + 1] for k, v in train.items()}
        _assert_same(expected, row, keys)
        # The room left on every candidate, as the surface head reads it in training and online.
        _assert_same({"free": train["free_all"][i]}, online, ("free",))
        assert not online["plane"].any()
        maps = with_maps.inputs(view.links[frames], session.objects[s["object"]][frames],
                                view.poses_at(s["frame"]), s["object"])
        _assert_same(expected, {k: v[s["surface"]:s["surface"] + 1] for k, v in maps.items()}, ("plane",))
        # The gaze the training tensors hold is the window's, as the estimator is handed it.
        gaze, eyes, _ = view.gaze_window(s["frame"])
        g = gaze_inputs(gaze[None], eyes[None], None, 1)
        _assert_same({k: v[i:i + 1] for k, v in train.items()}, g, ("gaze", "gaze_eyes", "gaze_on"))
        # The next tick with the other objects where they were: the kept surface tensors.
        again = estimator.inputs(view.links[frames], session.objects[s["object"]][frames],
                                 view.poses_at(s["frame"]), s["object"])
        _assert_same(online, again, keys)


def test_place_rows_are_remade_when_an_object_moves_not_when_it_jitters(recorded):
    scene, session, view = recorded
    s = place_samples(view)[0]
    frames = view.window_frames(s["frame"])
    estimator = PlaceEstimator(scene, weights_dir())
    poses = view.poses_at(s["frame"])
    args = (view.links[frames], session.objects[s["object"]][frames])
    first = estimator.inputs(*args, poses, s["object"])
    on_surface = [n for n in poses if n != s["object"] and scene.surface_of(poses[n], z_tol=0.03) is not None]
    assert on_surface
    name = on_surface[0]
    # Tracking noise (2 mm, 0.5 degrees about z): the rows stay, the history is new.
    jitter = dict(poses)
    turn = np.array([0.0, 0.0, np.sin(np.deg2rad(0.25)), np.cos(np.deg2rad(0.25))])
    jitter[name] = np.concatenate([poses[name][:3] + [0.002, 0.0, 0.0], _quat_mul(turn, poses[name][3:])])
    kept = estimator.inputs(*args, jitter, s["object"])
    assert kept["others"] is first["others"]
    # A real move (3 cm): made again, and the other object is where it is now.
    moved = dict(poses)
    moved[name] = poses[name].copy()
    moved[name][0] += 0.03
    remade = estimator.inputs(*args, moved, s["object"])
    assert remade["others"] is not first["others"]
    assert not torch.equal(remade["others"], first["others"])
    fresh = PlaceEstimator(scene, weights_dir()).inputs(*args, moved, s["object"])
    _assert_same(fresh, remade, ("others", "plane", "radius", "surface"))
    # A turn of 5 degrees makes them again too.
    turned = dict(poses)
    five = np.array([0.0, 0.0, np.sin(np.deg2rad(2.5)), np.cos(np.deg2rad(2.5))])
    turned[name] = np.concatenate([poses[name][:3], _quat_mul(five, poses[name][3:])])
    assert estimator.inputs(*args, turned, s["object"])["others"] is not remade["others"]


def _quat_mul(a, b):
    """Hamilton product of quaternions (x, y, z, w)."""
    ax, ay, az, aw = a
    bx, by, bz, bw = b
    return np.array([aw * bx + ax * bw + ay * bz - az * by, aw * by - ax * bz + ay * bw + az * bx,
                     aw * bz + ax * by - ay * bx + az * bw, aw * bw - ax * bx - ay * by - az * bz])


def test_grasp_inputs_are_the_training_tensors(recorded):
    scene, session, view = recorded
    part = _grasp_arrays(view)
    train = grasp_tensors(_arrays(part), scene)
    estimator = GraspEstimator(scene, weights_dir())
    from affordance_predictor.data.windows import grasp_samples
    from affordance_predictor.affordance.dataset import GRASP_TIMES_S

    samples = grasp_samples(view, GRASP_TIMES_S)
    assert len(samples) == len(part["hist"]) >= 5
    for i, s in enumerate(samples):
        frames = view.window_frames(s["frame"])
        names, online = estimator.inputs(view.links[frames], view.poses_at(s["frame"]))
        assert names == [o.body_name for o in scene.objects]
        _assert_same({"hist": train["hist"][i:i + 1], "objects": train["objects"][i:i + 1],
                      "otypes": train["otypes"][i:i + 1]}, online, ("hist", "objects", "otypes"))
        gaze, eyes, _ = view.gaze_window(s["frame"])
        g = gaze_inputs(gaze[None], eyes[None], None, 1)
        _assert_same({k: train[k][i:i + 1] for k in ("gaze", "gaze_eyes", "gaze_on")}, g,
                     ("gaze", "gaze_eyes", "gaze_on"))


def test_contact_and_stance_inputs_are_the_training_tensors(recorded):
    scene, session, view = recorded
    contact = contact_samples(view)
    event = view.events()[0]
    # The first contact sample: the first frame with a full window, every SAMPLE_EVERY frames
    # from the session start, aimed at the wrist at the first contact.
    f = next(f for f in range(0, event.frame, SAMPLE_EVERY) if view.window_frames(f) is not None)
    goal = view.links[event.frame, WRIST]
    online = cue_inputs(view.links[view.window_frames(f)][None], goal[None], session.q[f:f + 1, 5],
                        np.array([float(event.kind == "place")]))
    _assert_same({k: torch.from_numpy(v[:1]) for k, v in contact.items() if k in online}, online,
                 ("hist", "goal", "yaw", "carrying"))
    stance = stance_samples(view, scene)
    train = stance_tensors(stance, scene)
    f = next(f for f in range(max(0, event.frame - 240), event.frame + 1, SAMPLE_EVERY)
             if view.window_frames(f) is not None)
    online = cue_inputs(view.links[view.window_frames(f)][None], goal[None], session.q[f:f + 1, 5],
                        np.array([float(event.kind == "place")]), scene)
    _assert_same({k: v[:1] for k, v in train.items() if k in online}, online,
                 ("hist", "goal", "yaw", "carrying", "footprint"))


def test_the_nodes_window_from_a_bag_is_the_recorded_window(recorded, tmp_path):
    """What the buffers build from the bag's messages (as the nodes receive them) against the
    session's own 120 Hz frames: joints exact, object tracks exact, FK within 1e-6 m."""
    scene, session, view = recorded
    record_bag(session, scene, tmp_path / "bag", start_s=0.0, duration_s=6.0, progress=False)
    suite = OnlineSuite(scene, weights_dir())
    t0 = None
    checked = gazed = 0
    for topic, _, msg in lockstep_order(read_bag_messages(tmp_path / "bag")):
        if t0 is None:
            t0 = msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9
        if not suite.feed(topic, msg):
            continue
        window = suite.buffers.window()
        if window is None:
            continue
        frame = int(round((window.stamp - t0) * 120))
        frames = view.window_frames(frame)
        if frames is None:
            continue                   # (the nodes start 0.05 s earlier, the tolerance of their lookup)
        np.testing.assert_array_equal(window.q, session.q[frames])
        np.testing.assert_allclose(window.links, view.links[frames], atol=1e-6, rtol=0)
        # /mocap/gaze comes with every skeleton sample: the window's gaze (2 s) is the recorded
        # one, from its eyes (as far as the bag goes back).
        gaze, eyes, on = view.gaze_window(frame)
        if on:
            np.testing.assert_allclose(window.gaze, gaze, atol=1e-6, rtol=0)
            np.testing.assert_allclose(window.gaze_eyes, eyes, atol=1e-6, rtol=0)
            gazed += 1
        # The bag holds the objects at 30 Hz (every 4th frame): the newest pose is that of the
        # last such frame, a track's samples the nearest ones that had arrived.
        for name, pose in window.poses.items():
            np.testing.assert_array_equal(pose[:3], session.objects[name][frame - frame % 4, :3])
        name = scene.objects[checked % len(scene.objects)].body_name
        track = window.track(name)
        for j, fr in enumerate(frames):
            assert any(np.array_equal(track[j, :3], session.objects[name][g, :3])
                       for g in range(max(fr - 3, 0), fr + 3) if g % 4 == 0), (name, fr)
        checked += 1
    assert checked >= 80 and gazed >= 40
