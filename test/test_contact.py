"""The time-to-contact model: its samples, the shipped model on an unseen person, training,
and how the predictor turns a contact time into a goal step."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from affordance_predictor.body import HumanBody
from affordance_predictor.data import load_session, write_session
from affordance_predictor.data.windows import SessionView
from affordance_predictor.motion.contact import (ContactConfig, ContactTimeNet, contact_errors, contact_loss,
                                                 contact_samples, load_contact)
from affordance_predictor.motion.goal import GoalConfig
from affordance_predictor.online.cycle import Goal, PredictorCycle
from affordance_predictor.resources import weights_dir
from affordance_predictor.scene import load_scene
from affordance_predictor.sim.person import sample_people
from affordance_predictor.sim.session import simulate_session
from affordance_predictor.training import TrainConfig, fit


def _person_samples(seed: int, folder) -> dict:
    """The time-to-contact samples of 2 min of one generated person of ``seed``."""
    scene = load_scene()
    write_session(folder, simulate_session(scene, sample_people(1, seed)[0], 2.0, seed=seed))
    body = HumanBody.from_urdf()
    return contact_samples(SessionView.build(load_session(folder, 1, joint_names=body.joint_names), scene, body))


@pytest.fixture(scope="module")
def samples(tmp_path_factory):
    # A person and a seed that no shipped model has seen.
    return _person_samples(11, tmp_path_factory.mktemp("contact"))


def test_samples_count_down_to_each_contact(samples):
    tau, event = samples["tau"], samples["event"]
    real = np.isfinite(tau)
    assert real.sum() > 300 and (~real).sum() >= real.sum()          # at least one decoy per sample
    assert (tau[real] >= 0).all()
    for e in np.unique(event):
        t = tau[real & (event == e)]
        assert (np.diff(t) <= 0).all(), "time to contact must fall within one phase"
    assert samples["hist"].shape[1:] == (10, 5, 3)
    assert set(np.unique(samples["carrying"])) == {0.0, 1.0}


def test_no_decoy_is_the_coming_contact(samples):
    # A decoy labelled "no contact" at the true goal would teach the model that the coming
    # contact is far: the object just put down is no decoy when it is the one grasped next.
    tau, event, goal = samples["tau"], samples["event"], samples["goal"]
    real = np.isfinite(tau)
    for e in np.unique(event):
        true_goal = goal[real & (event == e)][0]
        decoys = goal[~real & (event == e)]
        assert np.linalg.norm(decoys - true_goal, axis=1).min() > 0.01, f"event {e} has a decoy at its true goal"


@pytest.fixture(scope="module")
def unseen_people(samples, tmp_path_factory):
    """The samples of three people that no shipped model has seen: the fixture's and two more.
    A model is judged across people: on one person alone the error swings with how that person
    moves (over five such people the shipped model's MAE within the horizon ranged 0.06-0.22 s,
    the model before it 0.08-0.24 s)."""
    parts = [samples] + [_person_samples(seed, tmp_path_factory.mktemp(f"contact{seed}")) for seed in (12, 13)]
    return {k: np.concatenate([p[k] for p in parts]) for k in samples}


def test_shipped_model_on_unseen_people(unseen_people):
    samples = unseen_people
    model = load_contact(weights_dir() / "motion_contact.pt")
    rows = {r["time to contact (s)"]: r for r in contact_errors(model, samples)}
    tau = samples["tau"]
    near = np.isfinite(tau) & (tau < 1.5)
    # A constant guess (the mean of the true times within the horizon) as the bar to beat.
    constant = np.abs(tau[near] - tau[near].mean()).mean()
    mae_near = np.average([rows[k]["MAE (s)"] for k in ("0-0.5", "0.5-1", "1-1.5")],
                          weights=[rows[k]["samples"] for k in ("0-0.5", "0.5-1", "1-1.5")])
    assert mae_near < 0.5 * constant, (mae_near, constant)
    assert rows["0-0.5"]["within horizon right"] > 0.9
    # Goals at other objects read as "not within the horizon" most of the time.
    assert rows["decoy goal"]["within horizon right"] > 0.8, rows["decoy goal"]


def test_training_lowers_the_loss(samples):
    torch.manual_seed(0)
    model = ContactTimeNet(ContactConfig(hidden=32))
    data = {k: torch.from_numpy(v) for k, v in samples.items() if k != "event"}
    result = fit(model, contact_loss, data, None, TrainConfig(epochs=8, batch_size=128, lr=3e-3), progress=False)
    losses = [h["train_loss"] for h in result["history"]]
    assert losses[-1] < 0.6 * losses[0], losses
    pred = model(data["hist"][:5], data["goal"][:5], data["yaw"][:5], data["carrying"][:5])
    assert ((pred >= 0) & (pred <= model.config.cap_s)).all()


def test_goal_step_from_the_contact_time():
    predictor = PredictorCycle(HumanBody.from_urdf(), weights_dir(), GoalConfig(contact_slack_s=0.5))
    assert predictor.goal_step(0.01) is None               # happening now: nothing to anticipate
    assert predictor.goal_step(0.05) == 1
    assert predictor.goal_step(0.72) == 14
    assert predictor.goal_step(1.5) == 30
    assert predictor.goal_step(1.9) == 30                  # within the slack: the last step
    assert predictor.goal_step(2.2) is None                # after the horizon and the slack
    predictor.configure(GoalConfig(contact_slack_s=0.0))
    assert predictor.goal_step(1.6) is None
    # A grasp goal goes grasp_hold_s later (the hand holds the object before it moves it), never
    # past the horizon; whether there is a goal at all stays with the contact time.
    predictor.configure(GoalConfig(grasp_hold_s=0.25))
    assert predictor.goal_step(0.72, "grasp") == 19 and predictor.goal_step(0.72, "place") == 14
    assert predictor.goal_step(1.4, "grasp") == 30
    # A grasp happening now still has its hold ahead: the wrist stays at the object until then.
    assert predictor.goal_step(0.01, "grasp") == 5 and predictor.goal_step(0.01, "place") is None
    assert predictor.goal_step(-0.1, "grasp") == 3 and predictor.goal_step(-0.3, "grasp") is None
    assert predictor.goal_step(2.2, "grasp") is None
    predictor.configure(GoalConfig(grasp_hold_s=0.0))
    assert predictor.goal_step(0.72, "grasp") == 14
    assert predictor.goal_step(0.01, "grasp") is None      # no hold: the hand is there now


def test_a_grasp_goal_moves_to_the_arriving_wrist():
    predictor = PredictorCycle(HumanBody.from_urdf(), weights_dir(), GoalConfig(arrival_blend_s=0.25))
    model, wrist = np.array([1.0, 0.0, 0.9]), np.array([0.96, 0.04, 0.9])
    grasp, place = Goal("grasp", model, 0.0), Goal("place", model, 0.0)
    assert np.allclose(predictor.arrival_point(grasp, wrist, 0.5)[0], model)       # still on its way
    point, share = predictor.arrival_point(grasp, wrist, 0.125)
    assert share == pytest.approx(0.5) and np.allclose(point, [0.98, 0.02, 0.9])
    assert np.allclose(predictor.arrival_point(grasp, wrist, 0.0)[0], wrist)       # at the object now
    assert np.allclose(predictor.arrival_point(grasp, wrist, -0.1)[0], wrist)
    assert np.allclose(predictor.arrival_point(place, wrist, 0.0)[0], model)       # a placement: not moved
    assert np.allclose(predictor.arrival_point(grasp, wrist, 0.0, exact_goal=True)[0], model)
    predictor.configure(GoalConfig(arrival_blend_s=0.0))
    assert np.allclose(predictor.arrival_point(grasp, wrist, 0.0)[0], model)


def test_a_placement_goal_moves_to_the_wrist_slowing_into_its_place():
    predictor = PredictorCycle(HumanBody.from_urdf(), weights_dir(), GoalConfig(place_arrival_s=0.2))
    model, wrist = np.array([1.0, 0.0, 0.8]), np.array([0.96, 0.04, 0.84])
    assert np.allclose(predictor.place_arrival_point(model, wrist, 0.3)[0], model)     # still carrying it there
    point, share = predictor.place_arrival_point(model, wrist, 0.1)
    assert share == pytest.approx(0.5) and np.allclose(point, [0.98, 0.02, 0.82])
    assert np.allclose(predictor.place_arrival_point(model, wrist, 0.0)[0], wrist)
    assert np.allclose(predictor.place_arrival_point(model, wrist, -0.05)[0], wrist)
    predictor.configure(GoalConfig(place_arrival_s=0.0))
    point, share = predictor.place_arrival_point(model, wrist, 0.0)
    assert share == 0.0 and np.allclose(point, model)


def test_a_gated_model_tells_true_goals_from_decoys_and_times_only_true_ones(samples):
    torch.manual_seed(0)
    model = ContactTimeNet(ContactConfig(hidden=32, gate=True))
    data = {k: torch.from_numpy(v) for k, v in samples.items() if k != "event"}
    fit(model, contact_loss, data, None, TrainConfig(epochs=8, batch_size=128, lr=3e-3), progress=False)
    model.eval()
    with torch.no_grad():
        tau, logit = model.outputs(data["hist"], data["goal"], data["yaw"], data["carrying"])
    real = torch.isfinite(data["tau"])
    # The gate ranks a true goal above a decoy more often than chance (0.5, which an untrained
    # gate or one trained on shuffled labels gives): the share of (true, decoy) pairs in that
    # order (the ROC area), whatever the threshold. Seconds before a contact nothing in the
    # history tells the goals apart yet, so a small model on 2 min of one person stays far from 1.
    order = torch.argsort(logit)
    ranks = torch.empty_like(order)
    ranks[order] = torch.arange(len(order))
    n_true, n_decoy = int(real.sum()), int((~real).sum())
    auc = (float(ranks[real].sum()) - n_true * (n_true - 1) / 2) / (n_true * n_decoy)
    assert auc > 0.6, auc
    # The time is learnt from the true goals alone: a decoy's label (no contact) is not pulled in.
    near = real & (data["tau"] < 1.5)
    assert float((tau[near] - data["tau"][near]).abs().mean()) < 0.5
    # The rows of the validation table say how the gate did.
    rows = {r["time to contact (s)"]: r for r in contact_errors(model, samples)}
    judged = (rows["gate: true goals judged the coming contact"]["share"]
              + rows["gate: decoys judged not the coming contact"]["share"]) / 2
    assert judged > 0.6, rows                 # balanced accuracy at p = 0.5


def test_the_gated_model_sets_the_step_and_the_plain_one_decides(tmp_path, monkeypatch):
    """With a gated model in the models folder, the plain model still decides whether a goal
    conditions the prediction; the gated one's time gives the step where it trusts the goal."""
    import shutil
    from dataclasses import asdict

    from affordance_predictor.training import save_checkpoint

    from affordance_predictor.online import cycle as cycle_mod
    from affordance_predictor.online.cycle import Goal

    models = tmp_path / "models"
    shutil.copytree(weights_dir(), models)
    torch.manual_seed(0)
    gate = ContactTimeNet(ContactConfig(hidden=16, gate=True))
    save_checkpoint(models / "motion_contact_gate.pt", "motion_contact", asdict(gate.config), gate.state_dict())
    predictor = PredictorCycle(HumanBody.from_urdf(), models, GoalConfig(), scene=load_scene())
    assert predictor.contact_gate is not None and predictor.contact_gate.config.gate
    from affordance_predictor.data.history import WRIST, window_times
    from affordance_predictor.online.estimators import warm_up_window
    from affordance_predictor.online.window import Window

    q, links, poses = warm_up_window(load_scene(), HumanBody.from_urdf())
    window = Window(10.0, 200, q, links, window_times(10.0), poses)
    goal = Goal("grasp", links[-1, WRIST] + np.array([0.3, 0.0, 0.0]), window.stamp)

    def run(plain_tau, gated_tau, p):
        monkeypatch.setattr(predictor, "time_to_contact", lambda *a, **k: plain_tau)
        monkeypatch.setattr(cycle_mod, "gated_time_to_contact", lambda *a, **k: (gated_tau, p))
        predictor.reset()
        return predictor.run(window, goal)

    out = run(0.5, 1.0, 0.9)                 # trusted: the gated time sets the step
    assert out.used and out.step == predictor.goal_step(1.0, "grasp") and out.time_to_contact_s == 1.0
    out = run(0.5, 1.0, 0.2)                 # not trusted: the plain time's step
    assert out.used and out.step == predictor.goal_step(0.5, "grasp") and out.time_to_contact_s == 0.5
    out = run(2.5, 1.0, 0.9)                 # the plain model says beyond the horizon: no goal
    assert not out.used and out.step is None
    assert out.values["goal is the coming contact p"] == "none"
    # The hand at the object now: still conditioned for the hold, on the wrist where it is, with no
    # stance target (the person stands where they grasp).
    out = run(0.0, 0.0, 0.9)
    assert out.used and out.step == 5 and out.stance is None
    assert out.values["goal moved to the arriving wrist"] == 1.0
    out = run(0.5, 0.5, 0.9)
    assert out.used and out.stance is not None and out.values["goal moved to the arriving wrist"] == 0.0
    # A placement 0.2 s ahead: its goal part of the way to the wrist (half with the shipped
    # place_arrival_s, 0.4 s), with a stance; 0.5 s ahead not moved.
    goal = Goal("place", links[-1, WRIST] + np.array([0.3, 0.0, -0.1]), window.stamp)
    out = run(0.2, 0.2, 0.9)
    assert out.used and out.step == 4 and out.stance is not None
    assert out.values["goal moved to the arriving wrist"] == pytest.approx(1 - 0.2 / predictor.config.place_arrival_s)
    out = run(0.5, 0.5, 0.9)
    assert out.used and out.values["goal moved to the arriving wrist"] == 0.0


def test_the_shipped_gated_model_times_true_goals_better_on_unseen_people(unseen_people):
    """The gated model learnt the time from true goals only: within the horizon it must time
    them better than the plain model, which also learnt to read decoys as far away, and its
    gate must take most true goals near their contact for the coming contact."""
    from affordance_predictor.motion.contact import GATE_FILE

    samples = unseen_people
    plain = load_contact(weights_dir() / "motion_contact.pt")
    gated = load_contact(weights_dir() / GATE_FILE)
    assert gated.config.gate and not plain.config.gate
    t = {k: torch.from_numpy(v) for k, v in samples.items() if k != "event"}
    near = torch.isfinite(t["tau"]) & (t["tau"] < 1.5)
    with torch.no_grad():
        tau_p = plain(t["hist"], t["goal"], t["yaw"], t["carrying"])
        tau_g, logit = gated.outputs(t["hist"], t["goal"], t["yaw"], t["carrying"])
    mae_plain = float((tau_p[near] - t["tau"][near]).abs().mean())
    mae_gated = float((tau_g[near] - t["tau"][near]).abs().mean())
    assert mae_gated < mae_plain, (mae_gated, mae_plain)
    assert float((torch.sigmoid(logit[near]) >= 0.5).float().mean()) > 0.8


def test_the_gaze_model_reads_where_the_eyes_look_relative_to_the_goal(tmp_path):
    """The gaze variant's samples carry each sample's gaze window, the one the online cycle
    builds; its input is the gaze's angle to the goal, so a gaze on the goal and one away from
    it give different times, and a window without gaze (gaze_on 0) reads as no gaze at all."""
    from affordance_predictor.data.history import gaze_inputs
    from affordance_predictor.motion.contact import SAMPLE_EVERY
    from affordance_predictor.motion.contact_model import GAZE_STEPS, gaze_to_goal

    scene = load_scene()
    write_session(tmp_path, simulate_session(scene, sample_people(1, 21)[0], 1.0, seed=21))
    body = HumanBody.from_urdf()
    view = SessionView.build(load_session(tmp_path, 1, joint_names=body.joint_names), scene, body)
    plain, with_gaze = contact_samples(view), contact_samples(view, gaze=True)
    for k in plain:
        assert np.array_equal(plain[k], with_gaze[k]), k           # the same samples, gaze added
    assert with_gaze["gaze"].shape == (len(plain["tau"]), GAZE_STEPS, 3)
    # The first sample is the first frame with a full window; its gaze is that frame's window.
    f = next(f for f in range(0, view.events()[0].frame, SAMPLE_EVERY) if view.window_frames(f) is not None)
    g = gaze_inputs(*(a[None] for a in view.gaze_window(f)[:2]), None, 1)
    assert np.allclose(with_gaze["gaze"][0], g["gaze"][0]) and np.allclose(with_gaze["gaze_eyes"][0], g["gaze_eyes"][0])
    assert with_gaze["gaze_on"].mean() > 0.9                       # a generated session has gaze throughout

    eyes = torch.zeros(1, GAZE_STEPS, 3)
    goal = torch.tensor([[1.0, 0.0, 0.0]])
    at = torch.tensor([[1.0, 0.0, 0.0]]).expand(1, GAZE_STEPS, 3)
    away = torch.tensor([[-1.0, 0.0, 0.0]]).expand(1, GAZE_STEPS, 3)
    aside = torch.tensor([[0.0, 1.0, 0.0]]).expand(1, GAZE_STEPS, 3)
    assert torch.allclose(gaze_to_goal(at, eyes, goal), torch.zeros(1, GAZE_STEPS), atol=1e-3)
    assert torch.allclose(gaze_to_goal(away, eyes, goal), torch.ones(1, GAZE_STEPS))
    assert torch.allclose(gaze_to_goal(aside, eyes, goal), torch.full((1, GAZE_STEPS), 0.5))

    torch.manual_seed(0)
    model = ContactTimeNet(ContactConfig(hidden=16, gate=True, gaze=True)).eval()
    t = {k: torch.from_numpy(v[:1]) for k, v in with_gaze.items() if k != "event"}
    args = (t["hist"], t["goal"], t["yaw"], t["carrying"])
    eyes = t["gaze_eyes"]
    towards = t["goal"][:, None, :] - eyes
    towards = towards / towards.norm(dim=-1, keepdim=True)
    with torch.no_grad():
        on_goal = model.outputs(*args, towards, eyes, torch.ones(1))
        off_goal = model.outputs(*args, -towards, eyes, torch.ones(1))
        none = model.outputs(*args)
        masked = model.outputs(*args, towards, eyes, torch.zeros(1))
    assert not torch.allclose(on_goal[0], off_goal[0]) and not torch.allclose(on_goal[1], off_goal[1])
    assert torch.equal(none[0], masked[0]) and torch.equal(none[1], masked[1])
    # Training on the gaze samples runs through the same loss (goals jittered, gaze from the batch).
    data = {k: torch.from_numpy(v) for k, v in with_gaze.items() if k != "event"}
    result = fit(model, contact_loss, data, None, TrainConfig(epochs=2, batch_size=128, lr=3e-3), progress=False)
    assert np.isfinite(result["history"][-1]["train_loss"])


def _windows_and_goal():
    """A synthetic window without eye gaze, the same window with gaze, and a grasp goal 0.3 m
    ahead of its wrist (for the tests of which time-to-contact model a cycle picks)."""
    from dataclasses import replace

    from affordance_predictor.data.history import GAZE_HISTORY, WRIST, window_times
    from affordance_predictor.online.cycle import Goal
    from affordance_predictor.online.estimators import warm_up_window
    from affordance_predictor.online.window import Window

    q, links, poses = warm_up_window(load_scene(), HumanBody.from_urdf())
    plain = Window(10.0, 200, q, links, window_times(10.0), poses)
    gazing = replace(plain, gaze=np.tile([1.0, 0.0, 0.0], (GAZE_HISTORY, 1)),
                     gaze_eyes=np.zeros((GAZE_HISTORY, 3)))
    return plain, gazing, Goal("grasp", links[-1, WRIST] + np.array([0.3, 0.0, 0.0]), plain.stamp)


def test_a_window_with_gaze_is_timed_by_the_gaze_model(tmp_path, monkeypatch):
    """With both gated models in the folder, a window with eye gaze gets its step from the one
    that reads the gaze, and the gaze it is given is the window's; a window without gaze from
    the other. Diagnostics say which."""
    import shutil
    from dataclasses import asdict

    from affordance_predictor.motion.contact import GATE_FILE, GATE_GAZE_FILE
    from affordance_predictor.online import cycle as cycle_mod
    from affordance_predictor.training import save_checkpoint

    models = tmp_path / "models"
    shutil.copytree(weights_dir(), models)
    torch.manual_seed(0)
    for name, gaze in ((GATE_FILE, False), (GATE_GAZE_FILE, True)):
        m = ContactTimeNet(ContactConfig(hidden=16, gate=True, gaze=gaze))
        save_checkpoint(models / name, "motion_contact", asdict(m.config), m.state_dict())
    predictor = PredictorCycle(HumanBody.from_urdf(), models, GoalConfig())
    assert predictor.contact_gate_gaze.config.gaze and not predictor.contact_gate.config.gaze
    plain, gazing, goal = _windows_and_goal()
    seen = []

    def gated(model, *args):
        seen.append((model, args[4:]))
        return 0.8, 0.9
    monkeypatch.setattr(predictor, "time_to_contact", lambda *a, **k: 0.5)
    monkeypatch.setattr(cycle_mod, "gated_time_to_contact", gated)
    out = predictor.run(gazing, goal)
    assert seen[-1][0] is predictor.contact_gate_gaze and seen[-1][1][0] is gazing.gaze
    assert out.values["gated time to contact model"] == "with gaze" and out.step == predictor.goal_step(0.8, "grasp")
    predictor.reset()
    out = predictor.run(plain, goal)
    assert seen[-1][0] is predictor.contact_gate and seen[-1][1] == (None, None)
    assert out.values["gated time to contact model"] == "without gaze"


def test_a_window_with_gaze_is_decided_by_the_plain_gaze_model(tmp_path, monkeypatch):
    """With the plain model that reads the gaze in the folder, a window with eye gaze gets its
    decision (the plain time) from it, with the window's gaze; a window without gaze from the
    plain model. Diagnostics say which; without the file the plain model decides both."""
    import shutil
    from dataclasses import asdict

    from affordance_predictor.motion.contact_model import PLAIN_GAZE_FILE
    from affordance_predictor.online import cycle as cycle_mod
    from affordance_predictor.training import save_checkpoint

    models = tmp_path / "models"
    shutil.copytree(weights_dir(), models)
    (models / PLAIN_GAZE_FILE).unlink(missing_ok=True)
    without = PredictorCycle(HumanBody.from_urdf(), models, GoalConfig())
    torch.manual_seed(0)
    m = ContactTimeNet(ContactConfig(hidden=16, gaze=True))
    save_checkpoint(models / PLAIN_GAZE_FILE, "motion_contact", asdict(m.config), m.state_dict())
    predictor = PredictorCycle(HumanBody.from_urdf(), models, GoalConfig())
    assert without.contact_gaze is None and predictor.contact_gaze.config.gaze
    assert not predictor.contact_gaze.config.gate
    plain, gazing, goal = _windows_and_goal()
    seen = []

    def timed(model, links_, goal_, yaw, carrying, gaze=None, gaze_eyes=None):
        seen.append((model, gaze))
        return 0.6
    monkeypatch.setattr(cycle_mod, "time_to_contact", timed)
    out = predictor.run(gazing, goal)
    assert seen[-1][0] is predictor.contact_gaze and seen[-1][1] is gazing.gaze
    assert out.values["time to contact model"] == "with gaze" and out.values["time to contact s"] == 0.6
    predictor.reset()
    out = predictor.run(plain, goal)
    assert seen[-1] == (predictor.contact, None) and out.values["time to contact model"] == "without gaze"
    out = without.run(gazing, goal)
    assert seen[-1][0] is without.contact and out.values["time to contact model"] == "without gaze"
