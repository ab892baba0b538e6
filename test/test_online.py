"""The nodes' computations without a ROS graph: validation, buffers, carried object, messages."""

from __future__ import annotations

import math

import numpy as np
import pytest

from affordance_predictor.body import HumanBody
from affordance_predictor.online.estimators import FREE_SPOT_STEP_M, carried_object, nearest_free_spot
from affordance_predictor.scene import valid_mask
from affordance_predictor.online.inputs import InputError, SkeletonValidator, TimedBuffer, validate_pose, window_times
from affordance_predictor.scene.layout import set_table


@pytest.fixture(scope="module")
def validator():
    body = HumanBody.from_urdf()
    return body, SkeletonValidator(body.joint_names, body.scale_joint_names)


def good(body):
    return list(body.joint_names) + ["rWristTransZ"], list(body.neutral()) + [-0.25]


def test_accepts_a_full_sample_with_scale(validator):
    body, v = validator
    v.last_stamp = -math.inf
    names, values = good(body)
    s = v(names[::-1], values[::-1], 10.0)                      # any order
    assert np.allclose(s.q, body.neutral()) and s.scale == {"rWristTransZ": -0.25}


@pytest.mark.parametrize("mutate, message", [
    (lambda n, p: (n, p[:-1]), "joint names but"),
    (lambda n, p: (n + [n[0]], p + [0.0]), "duplicated"),
    (lambda n, p: (n + ["tailRotX"], p + [0.0]), "unknown joints"),
    (lambda n, p: (n[1:], p[1:]), "missing joints"),
    (lambda n, p: (n, [float("nan")] + p[1:]), "non-finite"),
    (lambda n, p: (n, [float("inf")] + p[1:]), "non-finite"),
])
def test_rejects_malformed_samples(validator, mutate, message):
    body, v = validator
    v.last_stamp = -math.inf
    names, values = mutate(*good(body))
    with pytest.raises(InputError, match=message):
        v(names, values, 5.0)


def test_rejects_time_going_backwards(validator):
    body, v = validator
    v.last_stamp = -math.inf
    names, values = good(body)
    v(names, values, 5.0)
    with pytest.raises(InputError, match="not after"):
        v(names, values, 4.9)
    with pytest.raises(InputError, match="not after"):
        v(names, values, 5.0)


def test_pose_validation():
    pose = validate_pose((1, 2, 0.7), (0, 0, 0, 1), 2.0, 1.0)
    assert pose.shape == (7,)
    with pytest.raises(InputError, match="quaternion norm"):
        validate_pose((1, 2, 0.7), (0, 0, 0, 2), 2.0, 1.0)
    with pytest.raises(InputError, match="non-finite"):
        validate_pose((float("nan"), 2, 0.7), (0, 0, 0, 1), 2.0, 1.0)
    with pytest.raises(InputError, match="not after"):
        validate_pose((1, 2, 0.7), (0, 0, 0, 1), 1.0, 1.0)


def test_timed_buffer_windows_and_bounds():
    buf = TimedBuffer(seconds=2.0, max_samples=1000)
    for k in range(600):                                        # 5 s at 120 Hz
        buf.add(k / 120.0, np.array([k]))
    assert len(buf) <= 241 and buf.newest_stamp == pytest.approx(599 / 120)
    times = window_times(buf.newest_stamp)
    vals = buf.at(times)[:, 0]
    assert len(vals) == 20 and np.all(np.diff(vals) == 6)      # every 50 ms = 6 frames
    assert buf.at(window_times(buf.newest_stamp, steps=400)) is None   # older than the buffer
    burst = TimedBuffer(seconds=2.0, max_samples=500)
    for k in range(20000):                                      # 10x rate burst stays bounded
        burst.add(k / 1200.0, k)
    assert len(burst) == 500


def test_carried_object(scene):
    poses = set_table(scene)
    assert carried_object(scene, poses, np.array([2.0, 2.0, 1.0])) is None
    lifted = dict(poses)
    cup = poses["cup 1"].copy()
    cup[2] += 0.25
    lifted["cup 1"] = cup
    assert carried_object(scene, lifted, cup[:3] + np.array([0.08, 0.0, 0.05])) == "cup 1"
    assert carried_object(scene, lifted, cup[:3] + np.array([1.0, 0.0, 0.0])) is None
    # Lifted and slid onto the table at its height (a track of the last second at 20 Hz), the
    # cup is in the hand while it moves; standing still, just put down, or only starting to
    # slide off the table, it is not, whatever the hand does.
    on_table, wrist = poses["cup 1"], poses["cup 1"][:3] + np.array([0.08, 0.0, 0.05])
    slide = np.repeat(on_table[None], 20, 0)
    slide[:, 0] += np.linspace(-0.20, 0.0, 20)
    slide[:8, 2] += 0.1
    stopped, sliding_off = slide.copy(), slide.copy()
    stopped[-2:] = on_table
    sliding_off[:, 2] = on_table[2]
    track = lambda positions: (lambda name: positions if name == "cup 1" else None)
    assert carried_object(scene, poses, wrist, track(slide)) == "cup 1"
    assert carried_object(scene, poses, wrist, track(stopped)) is None
    assert carried_object(scene, poses, wrist, track(sliding_off)) is None
    assert carried_object(scene, poses, wrist) is None
    jitter = np.repeat(on_table[None], 20, 0)
    jitter[:, :3] += np.random.default_rng(0).normal(0.0, 0.0008, (20, 3))
    assert carried_object(scene, poses, wrist, lambda name: jitter) is None


def _free_points(scene, surface, spec, poses, nu: int, nv: int) -> np.ndarray:
    """The points of an nu x nv grid over ``surface`` (corners included) where ``spec`` fits."""
    su, sv = surface.size
    fine = np.stack(np.meshgrid(np.linspace(-su / 2, su / 2, nu), np.linspace(-sv / 2, sv / 2, nv)), -1).reshape(-1, 2)
    return fine[valid_mask(scene, surface, spec, poses, fine)]


def test_a_taken_place_point_moves_to_the_nearest_free_spot(scene):
    """Where the expected point is free it stays; where another object stands there, the point
    moves to the nearest grid point where the carried object fits, and no free grid point is
    nearer."""
    poses = set_table(scene)
    table = scene.surface("table")
    lifted = dict(poses)
    cup = lifted["cup 1"].copy()
    cup[2] += 0.3
    lifted["cup 1"] = cup
    spec = scene.object("cup 1")
    plate = table.to_surface(poses["plate 1"][None, :2])[0]              # a plate stands there
    assert not valid_mask(scene, table, spec, lifted, plate[None])[0]
    moved = nearest_free_spot(scene, table, "cup 1", plate, lifted)
    assert valid_mask(scene, table, spec, lifted, moved[None])[0]
    d = np.linalg.norm(moved - plate)
    assert 0.03 < d < 0.5
    # No free point of a finer grid is nearer by more than the search grid's half diagonal.
    free = _free_points(scene, table, spec, lifted, 200, 150)
    assert np.linalg.norm(free - plate, axis=1).min() > d - FREE_SPOT_STEP_M * 0.75
    # A free point is kept as it is.
    free_uv = free[len(free) // 2]
    assert np.array_equal(nearest_free_spot(scene, table, "cup 1", free_uv, lifted), free_uv)


def test_the_place_point_is_the_valid_spot_nearest_to_the_mean_over_all_surfaces(scene):
    """Unsure between two surfaces, the published point is the point where the object can stand
    nearest to the mixture's mean over both; its expected squared error (x, y) is the least of
    all such points, less than that of the mean on the more likely surface. Sure of one surface,
    it is the mean on that surface."""
    from affordance_predictor.online.estimators import nearest_spot

    poses = set_table(scene)
    lifted = dict(poses)
    cup = lifted["cup 1"].copy()
    cup[2] += 0.3
    lifted["cup 1"] = cup
    spec = scene.object("cup 1")
    rng = np.random.default_rng(3)
    # Two hypotheses far apart: a point on the table and one on another surface.
    table = scene.surface("table")
    other = next(s for s in scene.surfaces if s is not table and s.kind != "table")
    a = table.to_world(np.zeros(2))[:2]
    b = other.to_world(np.zeros(2))[:2]
    probs = np.zeros(len(scene.surfaces))
    probs[table.index], probs[other.index] = 0.6, 0.4
    mean = 0.6 * a + 0.4 * b
    best, uv = nearest_spot(scene, "cup 1", mean, lifted, probs)
    surface = scene.surfaces[best]
    assert valid_mask(scene, surface, spec, lifted, uv[None])[0]
    point = surface.to_world(uv)[:2]
    # The expected squared error over the two hypotheses (each spread by 5 cm).
    ys = np.concatenate([a + rng.normal(0, 0.05, (600, 2)), b + rng.normal(0, 0.05, (400, 2))])
    mse = lambda p: float(((ys - p) ** 2).sum(-1).mean())   # noqa: E731
    assert mse(point) < mse(a) - 0.1
    # No point where the cup can stand, on any surface, is nearer to the mean (a finer grid).
    for s in scene.surfaces:
        free = _free_points(scene, s, spec, lifted, 120, 60)
        if len(free):
            assert np.linalg.norm(s.to_world(free)[:, :2] - mean, axis=1).min() > (
                np.linalg.norm(point - mean) - FREE_SPOT_STEP_M * 0.75)
    # Sure of the table: the mean on it, where the cup can stand there.
    probs[:] = 0.0
    probs[table.index] = 1.0
    free = _free_points(scene, table, spec, lifted, 120, 60)
    free_uv = free[np.argmin(np.linalg.norm(free, axis=1))]
    best, uv = nearest_spot(scene, "cup 1", table.to_world(free_uv)[:2], lifted, probs)
    assert best == table.index and np.allclose(uv, free_uv)


def test_free_share_is_the_room_left_for_the_object(scene):
    """An empty surface offers its whole inner area (less a rim of the object's radius); every
    object put on it takes room; a plate needs more room than a cup."""
    from affordance_predictor.data.history import free_share

    level = scene.surface("big_shelf_3")
    cup, plate = scene.object("cup 1"), scene.object("plate 1")
    empty = {n: np.array([9.0, 9.0, 0.0, 0, 0, 0, 1]) for n in (o.body_name for o in scene.objects)}
    inner = np.prod(np.asarray(level.size) - 2 * cup.footprint.bounding_radius) / np.prod(level.size)
    assert abs(free_share(scene, level, cup, empty) - inner) < 0.1
    poses = dict(empty)
    shares = [free_share(scene, level, cup, poses)]
    for k, u in enumerate((-0.4, 0.0, 0.4)):
        poses[f"plate {k + 2}"] = np.array([*level.to_world(np.array([u, 0.0])), 0, 0, 0, 1])
        shares.append(free_share(scene, level, cup, poses))
    assert all(b < a for a, b in zip(shares, shares[1:])), shares
    assert free_share(scene, level, plate, poses) < shares[-1]
    # The carried object itself takes no room.
    poses["cup 1"] = np.array([*level.to_world(np.array([0.2, 0.0])), 0, 0, 0, 1])
    assert free_share(scene, level, cup, poses) == shares[-1]


def test_a_surface_head_that_reads_the_room_left_needs_it():
    import torch
    from affordance_predictor.affordance.place_model import SurfaceConfig, SurfaceScorer

    torch.manual_seed(0)
    head = SurfaceScorer(SurfaceConfig(free=True)).eval()
    hist, otype = torch.randn(2, 10, 6, 3), torch.eye(4)[:2]
    surfaces = torch.rand(3, 7)
    with pytest.raises(ValueError, match="free"):
        head(hist, otype, surfaces)
    full, empty = head(hist, otype, surfaces, free=torch.zeros(3)), head(hist, otype, surfaces, free=torch.ones(3))
    assert full.shape == (2, 3) and not torch.equal(full, empty)
    assert torch.equal(head(hist, otype, surfaces, free=torch.ones(2, 3)), empty)


def test_warm_up_leaves_no_trace(scene):
    """The start-up cycle on a synthetic window must not change what the first real cycle gives:
    no warm start, no cached plane features carried over."""
    from affordance_predictor.online.cycle import PredictorCycle
    from affordance_predictor.online.estimators import PlaceEstimator, warm_up_window
    from affordance_predictor.resources import weights_dir

    body = HumanBody.from_urdf()
    q, links, poses = warm_up_window(scene, body)
    assert q.shape == (20, 66) and links.shape[:1] == (20,) and set(poses) == {o.body_name for o in scene.objects}
    # A real cycle: someone 0.6 m further along, with a goal 0.4 m ahead of the wrist.
    q_real = q.copy()
    q_real[:, 1] += 0.6
    links_real = body.positions(q_real, ["pelvis"])     # only to move the goal with the body
    goal = links_real[-1, 0] + np.array([0.4, 0.0, 0.2])
    fresh = PredictorCycle(body, weights_dir())
    warmed = PredictorCycle(body, weights_dir())
    warmed.warm_up(q, links, poses)
    a, b = fresh.step(q_real, goal, 20), warmed.step(q_real, goal, 20)
    assert np.array_equal(a.future, b.future) and a.objective == b.objective

    table = set_table(scene)
    obj = scene.objects[0].body_name
    track = np.repeat(table[obj][None], 20, 0)
    p_fresh, p_warm = PlaceEstimator(scene, weights_dir()), PlaceEstimator(scene, weights_dir())
    p_warm.warm_up(q, links, poses)
    e1, e2 = p_fresh.estimate(links, track, table, obj), p_warm.estimate(links, track, table, obj)
    assert np.array_equal(e1.components, e2.components)
    # The warm-up also runs the models that read the gaze, and leaves them as it found them.
    from affordance_predictor.online.estimators import warm_up_gaze

    gaze, eyes = warm_up_gaze(scene, links)
    assert gaze.shape == eyes.shape == (40, 3) and np.allclose(np.linalg.norm(gaze, axis=1), 1.0)
    g1 = PlaceEstimator(scene, weights_dir()).estimate(links, track, table, obj, gaze, eyes)
    assert np.array_equal(g1.components, p_warm.estimate(links, track, table, obj, gaze, eyes).components)


def test_a_window_with_gaze_uses_the_gaze_heads_and_one_without_the_plain_ones():
    """/mocap/gaze is optional: with it the surface and object heads that read the gaze score the
    candidates, without it the shipped heads do, exactly as before."""
    import numpy as np

    from affordance_predictor.online.estimators import GraspEstimator, PlaceEstimator, warm_up_window
    from affordance_predictor.resources import weights_dir
    from affordance_predictor.scene import load_scene
    from affordance_predictor.body import HumanBody

    scene, body = load_scene(), HumanBody.from_urdf()
    q, links, poses = warm_up_window(scene, body)
    place, grasp = PlaceEstimator(scene, weights_dir()), GraspEstimator(scene, weights_dir())
    assert place.gaze_scorer is not None and grasp.gaze_scorer is not None and place.gaze_mdn is not None
    obj = scene.objects[0].body_name
    track = np.repeat(poses[obj][None], len(links), 0)
    plain = place.estimate(links, track, poses, obj)
    # Looking at the first shelf level from the eyes: a steady gaze on it.
    eyes = links[-1, 3]
    level = scene.surfaces[1]
    direction = level.to_world(np.zeros(2)) - eyes
    gaze = np.repeat((direction / np.linalg.norm(direction))[None], 40, 0)     # 2 s of gaze
    eyes_track = np.repeat(eyes[None], 40, 0)
    looked = place.estimate(links, track, poses, obj, gaze, eyes_track)
    assert not np.allclose(plain.surface_probs, looked.surface_probs)
    assert not np.allclose(plain.components[:, :2], looked.components[:, :2])       # the MDN that reads it
    assert np.array_equal(plain.surface_probs, place.estimate(links, track, poses, obj, None).surface_probs)
    assert abs(looked.surface_probs.sum() - 1) < 1e-5
    g_plain, g_looked = grasp.estimate(links, poses), grasp.estimate(links, poses, gaze, eyes_track)
    assert not np.allclose(g_plain.weights, g_looked.weights) and abs(g_looked.weights.sum() - 1) < 1e-5


def test_a_window_with_gaze_uses_the_mdn_that_reads_it_and_one_without_the_plain_mdn(tmp_path):
    """Where the models folder has an MDN that reads the gaze (``PLACE_GAZE_FILE``), a window with
    gaze gets its mixtures; a window without gets those of the plain MDN, exactly as from a folder
    without it."""
    from dataclasses import asdict

    import torch

    from affordance_predictor.affordance.place import build_place_model, variant_config
    from affordance_predictor.affordance.place_model import GAZE_VARIANT, PLACE_GAZE_FILE
    from affordance_predictor.body import HumanBody
    from affordance_predictor.models.checkpoint import save_checkpoint
    from affordance_predictor.online.estimators import PlaceEstimator, warm_up_window
    from affordance_predictor.resources import weights_dir
    from affordance_predictor.scene import load_scene

    scene, body = load_scene(), HumanBody.from_urdf()
    for f in weights_dir().glob("*.pt"):
        if f.name != PLACE_GAZE_FILE:
            (tmp_path / f.name).symlink_to(f)
    plain = PlaceEstimator(scene, tmp_path)
    assert plain.gaze_mdn is None
    torch.manual_seed(0)
    cfg = variant_config(GAZE_VARIANT, len(scene.object_types))
    model = build_place_model("place_mdn", asdict(cfg))
    save_checkpoint(tmp_path / PLACE_GAZE_FILE, "place_mdn", asdict(cfg), model.state_dict())
    both = PlaceEstimator(scene, tmp_path)
    assert both.gaze_mdn is not None and both.gaze_mdn.config.gaze
    q, links, poses = warm_up_window(scene, body)
    obj = scene.objects[0].body_name
    track = np.repeat(poses[obj][None], len(links), 0)
    eyes = links[-1, 3]
    direction = scene.surfaces[0].to_world(np.zeros(2)) - eyes
    gaze = np.repeat((direction / np.linalg.norm(direction))[None], 40, 0)
    eyes_track = np.repeat(eyes[None], 40, 0)
    assert np.array_equal(plain.estimate(links, track, poses, obj).components,
                          both.estimate(links, track, poses, obj).components)
    with_gaze = both.estimate(links, track, poses, obj, gaze, eyes_track)
    plain_gaze = plain.estimate(links, track, poses, obj, gaze, eyes_track)
    assert np.array_equal(with_gaze.surface_probs, plain_gaze.surface_probs)      # the same surface heads
    assert not np.allclose(with_gaze.components[:, :2], plain_gaze.components[:, :2])


def test_the_gaze_stream_is_validated_and_windowed():
    from affordance_predictor.online.window import MocapBuffers

    body = HumanBody.from_urdf()
    buffers = MocapBuffers(body, [])
    q = body.neutral()
    t0 = 100.0
    for k in range(150):                                      # 1.25 s of skeleton at 120 Hz
        t = t0 + k / 120.0
        buffers.add_skeleton(body.joint_names, q, int(t), int(round((t % 1) * 1e9)))
        buffers.add_gaze((0.0, 0.6, -0.8), t)
    # The gaze models read 2 s of gaze: not yet.
    assert buffers.window() is not None and buffers.window().gaze is None
    for k in range(150, 300):                                 # 2.5 s in all
        t = t0 + k / 120.0
        buffers.add_skeleton(body.joint_names, q, int(t), int(round((t % 1) * 1e9)))
        buffers.add_gaze((0.0, 0.6, -0.8), t)
    win = buffers.window()
    assert win.gaze.shape == (40, 3) and np.allclose(win.gaze, [0.0, 0.6, -0.8])
    assert np.allclose(win.gaze_eyes, body.positions(q[None], ["eyes"])[0, 0])
    for bad, match in (((0.0, 0.0, 2.0), "length"), ((float("nan"), 0.0, 1.0), "non-finite")):
        with pytest.raises(InputError, match=match):
            buffers.add_gaze(bad, t0 + 2.0)
    with pytest.raises(InputError, match="not after"):
        buffers.add_gaze((1.0, 0.0, 0.0), t0)
    # Without new gaze the window has none (the stream stopped).
    for k in range(300, 320):
        t = t0 + k / 120.0
        buffers.add_skeleton(body.joint_names, q, int(t), int(round((t % 1) * 1e9)))
    assert buffers.window().gaze is None
    buffers.reset()
    assert len(buffers.gaze.stamps) == 0


def test_the_affordance_cycles_of_a_sample_wait_for_its_prediction():
    """The goal board lets the predictor's cycle on a sample go first: an affordance cycle
    waits until that cycle is done (or a later one), at most its timeout, and not at all where
    no predictor runs in the process."""
    import threading
    import time

    from affordance_predictor.online.cycle import GoalBoard

    board = GoalBoard()
    t0 = time.monotonic()
    assert board.wait_predicted(1.0, 5.0) and time.monotonic() - t0 < 0.5       # no predictor here
    board.register_predictor()
    t0 = time.monotonic()
    assert not board.wait_predicted(1.0, 0.2)
    assert 0.19 < time.monotonic() - t0 < 2.0                                      # waited its timeout
    done = []
    waiter = threading.Thread(target=lambda: done.append(board.wait_predicted(2.0, 10.0)))
    waiter.start()
    time.sleep(0.2)
    assert not done                                                                # still waiting
    board.predicted(2.05)                                                          # a later sample counts
    waiter.join(5.0)
    assert done == [True]
    assert board.wait_predicted(2.0, 0.0)
    board.clear()                                                                  # a new timeline
    assert not board.wait_predicted(2.0, 0.05)


def test_task_context_follows_pick_ups_and_placements():
    from affordance_predictor.online.cycle import TaskContext
    from affordance_predictor.scene import load_scene

    scene = load_scene()
    table = next(s for s in scene.surfaces if s.kind == "table")
    shelf = next(s for s in scene.surfaces if s.kind != "table")
    on = lambda surface, u: np.array([*surface.to_world(np.array([[u, 0.0]]))[0][:2], surface.height, 0, 0, 0, 1])
    up = np.array([0, 0, 0.3, 0, 0, 0, 0])
    context, clock = TaskContext(scene), iter(np.arange(0.0, 100.0, 0.05))

    def ticks(poses, carried=None, n=1):
        for _ in range(n):
            context.update(next(clock), poses, carried)

    assert context.of("cup") == (-1, -1)
    poses = {"cup": on(shelf, 0.0), "plate": on(table, 0.0)}
    ticks(poses, n=10)
    assert context.of("cup") == (-1, -1)                 # standing takes STILL_S = 0.5 s
    ticks(poses)
    assert context.of("cup") == (shelf.index, -1) and context.of("plate") == (table.index, -1)
    # The cup is carried (in the air), held still for 0.3 s where it could stand on the table,
    # and put down.
    ticks({**poses, "cup": poses["cup"] + up}, "cup", 5)
    ticks({**poses, "cup": on(table, -0.2)}, n=6)
    assert context.of("cup") == (shelf.index, -1)
    poses["cup"] = on(table, 0.3)
    ticks(poses, n=11)
    assert context.of("cup") == (table.index, table.index)
    # Tracking noise is no placement; time going back forgets everything.
    ticks({**poses, "plate": poses["plate"] + [0.008, 0, 0, 0, 0, 0, 0]}, n=11)
    assert context.last_placed == table.index and context.of("plate") == (table.index, table.index)
    context.update(0.0, poses, "cup")
    assert context.of("cup") == (-1, -1) and context.of("plate") == (-1, -1)
