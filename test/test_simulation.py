"""Plausibility of the generated motion, checked on the data as written to disk."""

from __future__ import annotations

import numpy as np
import pytest

from affordance_predictor.body import HumanBody
from affordance_predictor.data import load_session
from affordance_predictor.data.events import events_from_segments
from affordance_predictor.scene import load_scene
from affordance_predictor.sim.person import sample_people
from affordance_predictor.sim.session import simulate_session

FPS = 120


@pytest.fixture(scope="module")
def generated(tmp_path_factory):
    """Two people, 3 minutes each, written and read back in the MoGaze layout."""
    from affordance_predictor.cli.main import main

    out = tmp_path_factory.mktemp("sim")
    assert main(["simulate", "--out", str(out), "--participants", "2", "--minutes", "3", "--seed", "7"]) == 0
    scene = load_scene(out / "scene.yaml")
    views = []
    for person in (1, 2):
        body = HumanBody.from_urdf()
        session = load_session(out, person, joint_names=body.joint_names)
        body.set_scale(session.scale)
        views.append((session, body))
    return out, scene, views


def test_session_files_and_counts(generated):
    out, scene, views = generated
    for session, _ in views:
        assert session.q.shape[1] == 66 and session.frames >= 3 * 60 * FPS
        assert set(session.objects) == {o.body_name for o in scene.objects}
        n_moves = sum(1 for s in session.segments if s[2] != "null")
        # About 9 actions per minute in MoGaze; demand at least 5 per minute here.
        assert n_moves >= 15, n_moves
        assert len(session.ground_truth["actions"]) == 2 * n_moves


def test_wrist_within_2cm_of_the_grasp_point_at_contact(generated):
    _, _, views = generated
    for session, body in views:
        actions = session.ground_truth["actions"]
        frames = np.array([a["contact"] for a in actions])
        wrist = body.positions(session.q[frames], ["rWrist"])[:, 0]
        target = np.array([a["wrist_target"] for a in actions])
        err = np.linalg.norm(wrist - target, axis=1)
        assert err.max() < 0.02, f"wrist {err.max():.3f} m from the grasp/place point"
        # The grasp point lies at an object-type-specific distance from the object.
        for a, w in zip(actions, wrist):
            if a["type"] == "grasp":
                d = np.linalg.norm(w[:2] - np.array(a["object_pose"][:2]))
                assert 0.07 < d < 0.25, (a["object_type"], d)


def test_objects_rest_on_surfaces_and_never_overlap(generated):
    _, scene, views = generated
    for session, _ in views:
        carried = np.full(session.frames, "", dtype=object)
        for a, b, label in session.segments:
            if label != "null":
                carried[a:b + 1] = label
        for frame in range(0, session.frames, 30):
            resting = [(name, track[frame]) for name, track in session.objects.items() if carried[frame] != name]
            for name, pose in resting:
                assert scene.surface_of(pose, z_tol=0.01) is not None, (frame, name, pose[:3])
            for i, (na, pa) in enumerate(resting):
                for nb, pb in resting[i + 1:]:
                    if abs(pa[2] - pb[2]) > 0.01:
                        continue
                    ra, rb = (scene.object(n).footprint.bounding_radius for n in (na, nb))
                    gap = np.linalg.norm(pa[:2] - pb[:2]) - ra - rb
                    assert gap > -0.002, f"{na} and {nb} overlap by {-gap:.3f} m at frame {frame}"


def test_carried_object_moves_rigidly_with_the_wrist(generated):
    _, _, views = generated
    session, body = views[0]
    for a, b, label in session.segments:
        if label == "null":
            continue
        frames = np.arange(a, b + 1, 6)
        wrist = body.positions(session.q[frames], ["rWrist"])[:, 0]
        dist = np.linalg.norm(session.objects[label][frames, :3] - wrist, axis=1)
        # Constant up to the mocap noise of the skeleton and the object markers.
        assert dist.std() < 0.004, (label, dist.std())


def test_no_joint_beyond_its_limit(generated):
    _, _, views = generated
    for session, body in views:
        assert np.all(session.q >= body.lower - 1e-9) and np.all(session.q <= body.upper + 1e-9)


def test_feet_do_not_slide_while_planted(generated):
    _, _, views = generated
    for session, body in views:
        pos = body.positions(session.q[::2], ["lHeel", "rHeel", "lToe", "rToe"])     # 60 Hz
        rest = pos[:, 2:, 2].min()                      # ball height with the foot flat
        for k in range(4):
            z = pos[:, k, 2]
            on_floor = z < (0.006 if k < 2 else rest + 0.004)
            # Over every quarter second fully on the floor, the contact point stays put: the
            # means of its first and last 5 samples (mocap jitter averages out, sliding does not).
            window = 15
            for start in range(0, len(z) - window, window):
                if on_floor[start:start + window].all():
                    xy = pos[start:start + window, k, :2]
                    drift = np.linalg.norm(xy[-5:].mean(0) - xy[:5].mean(0))
                    assert drift < 0.01, f"foot point {k} slid {drift:.3f} m at frame {2 * start}"


def test_walking_and_reaching_speeds_are_human(generated):
    _, _, views = generated
    walk_peaks, reach_peaks = [], []
    for session, body in views:
        pos = body.positions(session.q, ["pelvis", "rWrist"])
        pelvis_speed = np.linalg.norm(np.gradient(pos[:, 0, :2], axis=0), axis=1) * FPS
        moving = pelvis_speed > 0.3
        edges = np.flatnonzero(np.diff(moving.astype(int)))
        bounds = np.concatenate([[0], edges + 1, [len(moving)]])
        walk_peaks += [pelvis_speed[a:b].max() for a, b in zip(bounds[:-1], bounds[1:])
                       if moving[a] and b - a > FPS]
        rel = np.linalg.norm(np.gradient(pos[:, 1] - pos[:, 0], axis=0), axis=1) * FPS
        for a in session.ground_truth["actions"]:
            reach_peaks.append(rel[a["start"]:a["contact"] + 1].max())
    walk_peaks, reach_peaks = np.array(walk_peaks), np.array(reach_peaks)
    assert 0.9 <= np.median(walk_peaks) <= 1.4, np.median(walk_peaks)
    assert walk_peaks.max() <= 1.6
    assert 0.5 <= np.median(reach_peaks) <= 1.5, np.median(reach_peaks)
    assert np.percentile(reach_peaks, 95) <= 2.2


def test_reach_speed_profile_is_bell_shaped(generated):
    """The wrist (relative to the pelvis) accelerates, peaks once, and slows to the contact."""
    _, _, views = generated
    session, body = views[0]
    pos = body.positions(session.q, ["pelvis", "rWrist"])
    rel = np.linalg.norm(np.gradient(pos[:, 1] - pos[:, 0], axis=0), axis=1) * FPS
    peaks_inside = 0
    actions = session.ground_truth["actions"]
    for a in actions:
        speed = rel[a["start"]:a["contact"] + 1]
        k = int(np.argmax(speed))
        if 0.15 * len(speed) < k < 0.85 * len(speed):
            peaks_inside += 1
        assert speed[-1] < 0.35 * speed.max() + 0.05
    assert peaks_inside >= 0.8 * len(actions)


def test_generation_is_deterministic():
    scene = load_scene()
    person = sample_people(2, 3)[1]
    a = simulate_session(scene, person, 0.4, seed=3)
    b = simulate_session(scene, person, 0.4, seed=3)
    c = simulate_session(scene, person, 0.4, seed=4)
    assert np.array_equal(a.q, b.q) and a.segments == b.segments
    assert not np.array_equal(a.q[: len(c.q)][:1000], c.q[:1000])


def test_people_differ():
    people = sample_people(5, 0)
    heights = [p.height_m for p in people]
    assert min(heights) >= 1.55 and max(heights) <= 1.95 and max(heights) - min(heights) > 0.2
    assert len({round(p.walk_speed_mps, 2) for p in people}) == 5


def test_second_room_generates(tmp_path):
    from affordance_predictor.scene import shipped_scene_path

    scene = load_scene(shipped_scene_path("second_room"))
    session = simulate_session(scene, sample_people(1, 1)[0], 1.0, seed=1)
    assert len(events_from_segments(session.segments)) >= 8


def test_gaze_follows_the_eye_hand_facts_and_leaves_the_body_as_it_was():
    from affordance_predictor.sim.gaze import eye_in_head_deg, gaze_lead_s, landmark_point

    scene = load_scene()
    person = sample_people(1, 21)[0]
    session = simulate_session(scene, person, 2.0, seed=21)
    assert np.array_equal(session.q, simulate_session(scene, person, 2.0, seed=21, gaze=False).q)
    gaze = session.gaze
    assert np.allclose(np.linalg.norm(gaze.direction, axis=1), 1.0)
    # The eyes stay within about 30 degrees of the head (plus tracker noise).
    assert np.percentile(eye_in_head_deg(gaze), 99) < 33.0
    leads = gaze_lead_s(gaze, session.actions, lambda a: landmark_point(scene, a))
    landed = [x for x in leads if x["lead_s"] is not None]
    # Gaze is on (nearly) every contact landmark before the hand gets there ...
    assert len(landed) >= 0.95 * len(leads)
    assert np.median([x["lead_s"] for x in landed]) >= 0.6
    # ... and it is sent there 0.1 s after the previous contact, not before.
    contacts = sorted(a["contact"] for a in session.actions)
    for i in range(1, len(contacts)):
        first = np.nonzero(gaze.landmark == i)[0]
        assert len(first) and first[0] >= contacts[i - 1] + 0.1 * 120 - 1, (i, first[:1], contacts[i - 1])
    # While walking, fixations alternate between the path and the goal.
    assert (gaze.landmark == -1).mean() > 0.05 and (gaze.landmark >= 0).mean() > 0.5


def test_clear_boards_takes_objects_out_of_and_into_shelves_level_with_them():
    """With ``clear_boards`` no carry takes the object through a shelf board on its way (the
    check of ``dataset-stats``), where the same person without it does; grasps and placements
    still land where the actions say, and the object stays rigid in the hand."""
    from affordance_predictor.cli.stats_cmd import through_boards

    scene = load_scene()
    person = sample_people(3, 5150)[0]
    body = HumanBody.for_height(person.height_m)          # the generator's body of that person

    def crossings(session):
        out = []
        for g, p in zip(session.actions[0::2], session.actions[1::2]):
            track = session.objects[g["object"]][g["contact"]:p["contact"] + 1, :3]
            out.append(through_boards(scene, track, [scene.surface(g["surface"]), scene.surface(p["surface"])]))
        return out

    before = simulate_session(scene, person, 3.0, seed=5150, gaze=False)
    after = simulate_session(scene, person, 3.0, seed=5150, gaze=False, clear_boards=True)
    assert sum(bool(c) for c in crossings(before)) >= 3
    carries = crossings(after)
    assert len(carries) >= 15 and not any(carries), carries
    # The hand still reaches each contact, and the object moves with it while carried.
    for a in after.actions:
        assert np.linalg.norm(np.asarray(a["wrist"]) - np.asarray(a["wrist_target"])) < 0.02
    for g, p in zip(after.actions[0::2], after.actions[1::2]):
        frames = np.arange(g["contact"], p["contact"] + 1, 6)
        wrist = body.positions(after.q[frames], ["rWrist"])[:, 0]
        dist = np.linalg.norm(after.objects[g["object"]][frames, :3] - wrist, axis=1)
        assert dist.std() < 0.004, (g["object"], dist.std())


def test_simulate_clear_boards_says_so_in_people_json(tmp_path):
    """``simulate --clear-boards`` writes the option into each person of people.json; without it
    people.json is as it always was."""
    import json

    from affordance_predictor.cli.main import main

    for flag, out in ((["--clear-boards"], tmp_path / "on"), ([], tmp_path / "off")):
        assert main(["simulate", "--out", str(out), "--participants", "1", "--minutes", "0.3", "--seed", "3",
                     "--jobs", "1", *flag]) == 0
    on = json.loads((tmp_path / "on" / "people.json").read_text())
    off = json.loads((tmp_path / "off" / "people.json").read_text())
    assert [p.get("clear_boards") for p in on] == [True] and "clear_boards" not in off[0]
    assert {k: v for k, v in on[0].items() if k != "clear_boards"} == off[0]
