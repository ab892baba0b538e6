"""The stance model (where the person stands at contact) and the stance term of the goal
optimiser: footprint features, the shipped model on an unseen person, training, and the
optimiser moving the base to the stance."""

from __future__ import annotations

import math

import numpy as np
import pytest
import torch

from affordance_predictor.body import HumanBody
from affordance_predictor.data import load_session, write_session
from affordance_predictor.data.windows import SessionView
from affordance_predictor.motion.contact import GOAL_JITTER_M
from affordance_predictor.motion.frames import reference, to_local
from affordance_predictor.motion.goal import GoalOptimizer
from affordance_predictor.motion.pipeline import load_vred
from affordance_predictor.motion.stance import (StanceConfig, StanceNet, footprint_features, load_stance,
                                                stance_errors, stance_loss_for, stance_samples)
from affordance_predictor.resources import weights_dir
from affordance_predictor.scene import load_scene
from affordance_predictor.sim.person import sample_people
from affordance_predictor.sim.session import simulate_session
from affordance_predictor.training import TrainConfig, fit


@pytest.fixture(scope="module")
def scene():
    return load_scene()


@pytest.fixture(scope="module")
def samples(scene, tmp_path_factory):
    # A person and a seed that no shipped model has seen.
    session = simulate_session(scene, sample_people(1, 12)[0], 2.0, seed=12)
    out = tmp_path_factory.mktemp("stance")
    write_session(out, session)
    body = HumanBody.from_urdf()
    view = SessionView.build(load_session(out, 1, joint_names=body.joint_names), scene, body)
    return stance_samples(view, scene)


def test_footprint_features(scene):
    table = scene.surface("table")
    shelf_low, shelf_high = scene.surface("big_shelf_1"), scene.surface("big_shelf_4")
    on_table = np.r_[table.to_world(np.array([0.3, -0.2]))[:2], table.height + 0.15]
    heading = 0.4
    f = footprint_features(scene, on_table[None], np.array([heading]))[0]
    assert f[:2] == pytest.approx([0.3, -0.2], abs=1e-5)
    assert f[2:4] == pytest.approx([table.size[0] / 2, table.size[1] / 2])
    assert f[4:6] == pytest.approx([math.cos(table.yaw - heading), math.sin(table.yaw - heading)], abs=1e-6)
    assert f[6] == 1.0
    # Just off the table's edge (within the margin) it is still the table's footprint.
    off_edge = np.r_[table.to_world(np.array([table.size[0] / 2 + 0.1, 0.0]))[:2], table.height + 0.1]
    assert footprint_features(scene, off_edge[None], np.zeros(1))[0, 6] == 1.0
    # The levels of a shelf share one footprint: a goal at any height over it gets the same features.
    low = np.r_[shelf_low.to_world(np.array([0.1, 0.0]))[:2], shelf_low.height + 0.1]
    high = np.r_[low[:2], shelf_high.height + 0.1]
    fl, fh = footprint_features(scene, np.stack([low, high]), np.zeros(2))
    assert fl == pytest.approx(fh, abs=1e-6) and fl[6] == 1.0
    # Nothing under a goal in the middle of the free floor.
    assert not footprint_features(scene, np.array([[1.0, 0.8, 1.0]]), np.zeros(1)).any()


def test_samples_end_at_each_contact(samples):
    assert len(samples["base"]) > 300
    assert samples["hist"].shape[1:] == (10, 5, 3)
    assert set(np.unique(samples["carrying"])) == {0.0, 1.0}
    # One label (the base at contact) per event, and the goal (wrist at contact) within arm's reach of it.
    for e in np.unique(samples["event"]):
        m = samples["event"] == e
        assert np.ptp(samples["base"][m], axis=0).max() == 0.0
    reach = np.linalg.norm(samples["goal"][:, :2] - samples["base"], axis=1)
    assert reach.max() < 1.0


def test_shipped_model_on_an_unseen_person(scene, samples):
    model = load_stance(weights_dir() / "motion_stance.pt")
    # The bar to beat: the goal's own x, y offset by the mean stance offset of these samples
    # in the heading frame (where the stance is "in front of the goal" on average).
    c, s = np.cos(samples["yaw"]), np.sin(samples["yaw"])
    d = samples["base"] - samples["goal"][:, :2]
    rel = np.stack([c * d[:, 0] + s * d[:, 1], -s * d[:, 0] + c * d[:, 1]], 1)
    mean = rel.mean(0)
    guess = samples["goal"][:, :2] + np.stack([c * mean[0] - s * mean[1], s * mean[0] + c * mean[1]], 1)
    bar = np.linalg.norm(guess - samples["base"], axis=1).mean()
    exact = stance_errors(model, scene, samples)
    jittered = stance_errors(model, scene, samples, GOAL_JITTER_M)
    assert exact["mean"] < 0.3 * bar, (exact, bar)
    assert jittered["mean"] < 0.5 * bar, (jittered, bar)


def test_training_lowers_the_loss(scene, samples):
    torch.manual_seed(0)
    model = StanceNet(StanceConfig(hidden=32))
    data = {k: torch.from_numpy(v) for k, v in samples.items() if k != "event"}
    data["footprint"] = torch.from_numpy(footprint_features(scene, samples["goal"], samples["yaw"]))
    result = fit(model, stance_loss_for(scene), data, None, TrainConfig(epochs=8, batch_size=128, lr=3e-3),
                 progress=False)
    losses = [h["train_loss"] for h in result["history"]]
    assert losses[-1] < 0.5 * losses[0], losses


def test_prediction_turns_with_the_heading(scene, samples):
    """The stance is learned in the heading frame: the same history, goal and furniture seen
    under another heading give the same offset, turned by the heading difference."""
    torch.manual_seed(0)
    model = StanceNet(StanceConfig(hidden=16)).eval()
    hist = torch.from_numpy(samples["hist"][:1])
    goal = torch.from_numpy(samples["goal"][:1])
    yaw = torch.tensor([0.3])
    foot = torch.from_numpy(footprint_features(scene, samples["goal"][:1], np.array([0.3])))
    a = model(hist, goal, yaw, torch.ones(1), foot)[0] - goal[0, :2]
    # Turn the world by 1 rad about the goal: points, heading and furniture (relative yaw is unchanged).
    turn = 1.0
    c, s = math.cos(turn), math.sin(turn)
    rot = torch.tensor([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
    turned = (hist - goal[:, None, None]) @ rot.T + goal[:, None, None]
    b = model(turned, goal, yaw + turn, torch.ones(1), foot)[0] - goal[0, :2]
    assert torch.allclose(b, rot[:2, :2] @ a, atol=1e-5)


@pytest.fixture(scope="module")
def optimizer():
    body = HumanBody.from_urdf()
    return GoalOptimizer(load_vred(weights_dir() / "motion_vred.pt"), body)


def _history():
    """1 s of walking forward at about 1 m/s (the history of test_motion.py)."""
    body = HumanBody.from_urdf()
    rng = np.random.default_rng(3)
    q = np.repeat(body.neutral()[None], 20, 0)
    q[:, 0] = np.linspace(0.0, 0.95, 20)
    q[:, 6:] += rng.normal(0, 0.01, (20, 60))
    return torch.from_numpy(to_local(q[None], reference(q[-1:]))[0]).float()


def test_stance_term_moves_the_base(optimizer):
    history = _history()
    with torch.no_grad():
        plain = optimizer.predict(history)
        w0 = optimizer.wrist(plain[None])[0]
    goal = w0 + torch.tensor([0.15, 0.1, 0.0])
    stance = plain[-1, :2] + torch.tensor([0.25, -0.2])
    without = optimizer.solve_fast(history, goal)
    fast = optimizer.solve_fast(history, goal, stance=stance)
    ref = optimizer.solve_lbfgs(history, goal, stance=stance)
    for result in (fast, ref):
        before = float(torch.linalg.norm(plain[-1, :2] - stance))
        after = float(torch.linalg.norm(result.future[-1, :2] - stance))
        assert after < 0.5 * before, (before, after)
        # The reported objective is the one with the stance term, recomputed here.
        with torch.no_grad():
            w = optimizer.wrist(result.future[None])[0]
        j = float(optimizer.alpha1 * (result.delta.square().sum(-1) * optimizer.weights).sum()
                  + optimizer.alpha2 * (w - goal).square().sum()
                  + optimizer.alpha3 * (result.future[-1, :2] - stance).square().sum())
        assert result.objective == pytest.approx(j, rel=1e-3)
        assert torch.allclose(result.wrist, w, atol=1e-4)
    assert fast.objective <= 1.01 * ref.objective
    # Without the stance the base stays nearer the network's own prediction.
    assert float(torch.linalg.norm(without.future[-1, :2] - plain[-1, :2])) < \
        float(torch.linalg.norm(fast.future[-1, :2] - plain[-1, :2]))


def test_zero_stance_weight_is_the_wrist_goal_alone(optimizer):
    history = _history()
    with torch.no_grad():
        goal = optimizer.wrist(optimizer.predict(history)[None])[0] + torch.tensor([0.1, 0.0, 0.05])
    off = GoalOptimizer(optimizer.model, optimizer.body, alpha3=0.0)
    a = off.solve_fast(history, goal, stance=torch.tensor([5.0, 5.0]))
    b = off.solve_fast(history, goal)
    assert a.objective == pytest.approx(b.objective, rel=1e-5)
    assert torch.allclose(a.future, b.future, atol=1e-4)
    with pytest.raises(ValueError, match="alpha2 must be > 0"):
        GoalOptimizer(optimizer.model, optimizer.body, alpha2=0.0)


def test_no_regulariser_still_terminates_and_reaches_the_goal(optimizer):
    """alpha1 = 0 (allowed: only the goal counts) leaves the damping its own scale."""
    history = _history()
    with torch.no_grad():
        w0 = optimizer.wrist(optimizer.predict(history)[None])[0]
    goal = w0 + torch.tensor([0.1, -0.1, 0.05])
    free = GoalOptimizer(optimizer.model, optimizer.body, alpha1=0.0)
    result = free.solve_fast(history, goal)
    assert torch.isfinite(result.delta).all()
    assert float(torch.linalg.norm(result.wrist - goal)) < 0.1 * float(torch.linalg.norm(w0 - goal))
