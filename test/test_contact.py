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
from affordance_predictor.online.cycle import PredictorCycle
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
    assert predictor.goal_step(0.01, "grasp") is None      # the hand is there now
    predictor.configure(GoalConfig(grasp_hold_s=0.0))
    assert predictor.goal_step(0.72, "grasp") == 14
