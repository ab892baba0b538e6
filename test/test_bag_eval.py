"""Bag evaluation in lock-step: deterministic, complete tables and an output bag."""

from __future__ import annotations

import numpy as np
import pytest

from affordance_predictor.bags import BagError, read_bag_messages, record_bag
from affordance_predictor.body import HumanBody
from affordance_predictor.evaluation.bag_eval import bag_contacts, carry_end, evaluate_bag, load_bag
from affordance_predictor.resources import weights_dir
from affordance_predictor.scene import load_scene
from affordance_predictor.sim.person import sample_people
from affordance_predictor.sim.session import simulate_session


@pytest.fixture(scope="module")
def bag(tmp_path_factory):
    scene = load_scene()
    session = simulate_session(scene, sample_people(2, 4)[1], 0.3, seed=4)
    out = tmp_path_factory.mktemp("eval") / "bag"
    record_bag(session, scene, out, start_s=0.0, duration_s=8.0, progress=False)
    return scene, out, session


def test_two_runs_give_identical_numbers(bag, tmp_path):
    scene, path, _ = bag
    a = evaluate_bag(path, scene, weights_dir(), tmp_path / "a", stride=4, log=lambda *_: None)
    b = evaluate_bag(path, scene, weights_dir(), tmp_path / "b", stride=4, log=lambda *_: None)
    assert a["rows"] == b["rows"]
    rows = {(r["prediction"], r["joints"]): r for r in a["rows"]}
    assert len(rows) == 8 and all(np.isfinite(r["1500 ms"]) for r in rows.values())
    # The oracle goal puts the wrist where it really is at 1.5 s.
    assert rows[("oracle goal", "right wrist")]["1500 ms"] < rows[("VRED", "right wrist")]["1500 ms"]
    assert a["before_contact"] == b["before_contact"] and a["at_contact"] == b["at_contact"]
    assert a["at_contact_by_time"] == b["at_contact_by_time"]
    # The breakdown by kind and time covers every cycle of the at-contact table.
    assert sum(r["cycles"] for r in a["at_contact_by_time"]) == a["at_contact"][0]["predictions"]
    # ... and its rows average to the at-contact table, row by row.
    n = a["at_contact"][0]["predictions"]
    for row in a["at_contact"]:
        mean = sum(r[f"{row['prediction']} (m)"] * r["cycles"] for r in a["at_contact_by_time"]) / n
        assert np.isclose(mean, row["right wrist at contact (m)"]), (row, mean)
    assert all(0.0 <= r["goal of its kind"] <= 1.0 for r in a["at_contact_by_time"])
    # The rows by time to the next contact cover the scored cycles and average to the table
    # above, for the 9 key joints and for the right wrist.
    by_time = a["by_time_to_contact"]
    scored = sum(r["cycles"] for r in by_time)
    for row, joints, column in (("ours", "9 key joints (sum)", "ours (m)"), ("VRED", "right wrist", "VRED right wrist (m)"),
                                ("ours", "right wrist", "ours right wrist (m)")):
        mean = sum(r[column] * r["cycles"] for r in by_time) / scored
        assert np.isclose(mean, rows[(row, joints)]["1500 ms"]), (row, joints, mean)
    for name in ("bag_motion.md", "bag_motion.png", "bag_before_contact.csv", "bag_at_contact.md",
                 "bag_at_contact_by_time.csv",
                 "bag_by_time_to_contact.csv", "bag_by_time_to_contact.png"):
        assert (tmp_path / "a" / name).is_file(), name
    preds = [m for _, _, m in read_bag_messages(tmp_path / "a" / "bag_predictions")]
    assert preds and len(preds[0].points) == 30 and len(preds[0].joint_names) == 66


def test_attribution_rows_replace_one_estimate_and_leave_the_suite_alone(bag, tmp_path):
    """--attribution adds two rows to the wrist-at-contact tables and to the every-tick table,
    from two more predictor cycles (one given the true time to the next contact, one the true
    wrist there as its goal); the suite's own rows are the same as without them, and the rows
    by kind and time average to the table's, row by row."""
    from affordance_predictor.evaluation.bag_eval import ATTRIBUTION_ROWS

    scene, path, _ = bag
    a = evaluate_bag(path, scene, weights_dir(), tmp_path / "a", stride=4, log=lambda *_: None)
    b = evaluate_bag(path, scene, weights_dir(), tmp_path / "b", stride=4, log=lambda *_: None, attribution=True)
    assert b["rows"][:len(a["rows"])] == a["rows"] and b["at_contact"][:len(a["at_contact"])] == a["at_contact"]
    # Every tick: each attribution row's body and wrist, scored on the same ticks as the others.
    every = b["rows"][len(a["rows"]):]
    assert [(r["prediction"], r["joints"]) for r in every] == [
        (name, part) for name in ATTRIBUTION_ROWS for part in ("9 key joints (sum)", "right wrist")]
    assert all(np.isfinite(r["1500 ms"]) and r["1500 ms"] > 0 for r in every)
    assert b["before_contact"] == a["before_contact"] and b["at_contact_by_time"][0]["ours (m)"] == (
        a["at_contact_by_time"][0]["ours (m)"])
    extra = {r["prediction"]: r for r in b["at_contact"][len(a["at_contact"]):]}
    assert list(extra) == list(ATTRIBUTION_ROWS)
    n = a["at_contact"][0]["predictions"]
    assert n > 0
    for name, row in extra.items():
        assert np.isfinite(row["right wrist at contact (m)"]) and row["predictions"] == n
        mean = sum(r[f"{name} (m)"] * r["cycles"] for r in b["at_contact_by_time"]) / n
        assert np.isclose(mean, row["right wrist at contact (m)"]), (name, mean)


def test_a_given_time_to_contact_sets_the_goal_step():
    """``PredictorCycle.run(contact_s=...)``: the step comes from the given time, not the models."""
    from affordance_predictor.data.history import WRIST, window_times
    from affordance_predictor.motion.goal import GoalConfig
    from affordance_predictor.online.cycle import Goal, PredictorCycle
    from affordance_predictor.online.estimators import warm_up_window
    from affordance_predictor.online.window import Window

    scene, body = load_scene(), HumanBody.from_urdf()
    predictor = PredictorCycle(body, weights_dir(), GoalConfig(), scene)
    q, links, poses = warm_up_window(scene, body)
    window = Window(10.0, 200, q, links, window_times(10.0), poses)
    goal = Goal("place", links[-1, WRIST] + np.array([0.3, 0.0, 0.0]), window.stamp)
    for given in (0.4, 1.2):
        predictor.reset()
        out = predictor.run(window, goal, contact_s=given)
        assert out.used and out.step == predictor.goal_step(given, "place") and out.time_to_contact_s == given
        assert out.values["gated time to contact model"] == "given"
    predictor.reset()
    out = predictor.run(window, goal, contact_s=2.5)          # beyond the horizon and its slack
    assert not out.used


def test_a_contact_after_the_horizon_moves_the_base_target_on_the_way():
    """``slack_path_base``: a contact expected after the horizon (within the slack) puts the goal
    on the last step with the base's target moved from the stance at the contact towards the
    unconditioned prediction's base there (the person is still walking), linearly over the slack:
    all of the way (times the setting) at its end, half at its middle; the stance model's stance at
    0; a contact within the horizon keeps the stance at the contact."""
    from affordance_predictor.data.history import WRIST, window_times
    from affordance_predictor.motion.goal import GoalConfig
    from affordance_predictor.online.cycle import Goal, PredictorCycle
    from affordance_predictor.online.estimators import warm_up_window
    from affordance_predictor.online.window import Window

    scene, body = load_scene(), HumanBody.from_urdf()
    predictor = PredictorCycle(body, weights_dir(), GoalConfig(slack_path_base=1.0, contact_slack_s=0.5), scene)
    q, links, poses = warm_up_window(scene, body)
    window = Window(10.0, 200, q, links, window_times(10.0), poses)
    goal = Goal("place", links[-1, WRIST] + np.array([0.9, 0.4, 0.0]), window.stamp)
    free = predictor.step(q, None).future[-1, :2]                  # the unconditioned base, 1.5 s ahead
    at_contact = predictor.stance(links, q, goal.point, carrying=True)
    assert np.linalg.norm(at_contact - free) > 0.05                # the two targets differ here
    predictor.reset()
    out = predictor.run(window, goal, contact_s=2.0)               # at the end of the slack
    assert out.used and out.step == 30
    np.testing.assert_allclose(out.stance, free, atol=1e-5)
    assert out.values["stance is"].startswith("on the way")
    predictor.reset()
    out = predictor.run(window, goal, contact_s=1.75)              # half way through it
    np.testing.assert_allclose(out.stance, 0.5 * at_contact + 0.5 * free, atol=1e-5)
    predictor.configure(GoalConfig(slack_path_base=0.5, contact_slack_s=0.5))
    predictor.reset()
    out = predictor.run(window, goal, contact_s=2.0)
    np.testing.assert_allclose(out.stance, 0.5 * at_contact + 0.5 * free, atol=1e-5)
    predictor.configure(GoalConfig(slack_path_base=0.0, contact_slack_s=0.5))
    predictor.reset()
    np.testing.assert_allclose(predictor.run(window, goal, contact_s=2.0).stance, at_contact, atol=1e-6)
    predictor.configure(GoalConfig(slack_path_base=1.0, contact_slack_s=0.5))
    predictor.reset()
    out = predictor.run(window, goal, contact_s=1.2)               # within the horizon
    assert out.step == 24 and out.values["stance is"] == "the stance at the contact"
    np.testing.assert_allclose(out.stance, at_contact, atol=1e-6)


def test_a_contact_late_in_the_slack_goes_over_to_the_unconditioned_prediction():
    """``slack_release``: a contact expected after the horizon keeps the solved prediction up to
    ``slack_release_after_s`` past it, then goes over to the unconditioned one linearly, all the
    way (times the setting) at the end of the slack; 0 keeps the solved prediction."""
    from affordance_predictor.data.history import WRIST, window_times
    from affordance_predictor.motion.goal import GoalConfig
    from affordance_predictor.online.cycle import Goal, PredictorCycle, blend_states
    from affordance_predictor.online.estimators import warm_up_window
    from affordance_predictor.online.window import Window

    scene, body = load_scene(), HumanBody.from_urdf()
    config = GoalConfig(slack_release=1.0, slack_release_after_s=0.3, contact_slack_s=0.5)
    predictor = PredictorCycle(body, weights_dir(), config, scene)
    q, links, poses = warm_up_window(scene, body)
    window = Window(10.0, 200, q, links, window_times(10.0), poses)
    goal = Goal("place", links[-1, WRIST] + np.array([0.9, 0.4, 0.0]), window.stamp)
    free = predictor.free_world(window)
    np.testing.assert_allclose(free, predictor.step(q, None).future, atol=1e-6)

    def run(contact_s, **changes):
        predictor.configure(config.replace(**changes))
        predictor.reset()
        return predictor.run(window, goal, contact_s=contact_s)

    solved = run(2.0, slack_release=0.0)
    assert solved.used and solved.step == 30
    assert np.abs(solved.prediction.future[-1, :3] - free[-1, :3]).max() > 0.02     # the goal bends it
    key = "gone over to the unconditioned (contact after the horizon)"
    assert solved.values[key] == 0.0
    out = run(2.0)                                                # the end of the slack
    assert out.used and out.step == 30 and out.values[key] == 1.0
    assert "100 % gone over to the unconditioned prediction (contact expected 2.00 s ahead" in out.message
    np.testing.assert_allclose(out.prediction.future, free, atol=1e-5)
    out = run(1.9)                                                # (0.4 - 0.3) / (0.5 - 0.3) of the way
    np.testing.assert_allclose(out.prediction.future,
                               blend_states(run(1.9, slack_release=0.0).prediction.future, free, 0.5), atol=1e-5)
    assert run(1.9).values[key] == 0.5
    out, kept = run(1.75), run(1.75, slack_release=0.0)           # 0.25 s late: within slack_release_after_s
    np.testing.assert_allclose(out.prediction.future, kept.prediction.future, atol=1e-6)
    assert out.values[key] == 0.0 and out.message == "conditioned on the place goal at step 30"
    out = run(2.0, slack_release=0.5)
    np.testing.assert_allclose(out.prediction.future, blend_states(solved.prediction.future, free, 0.5), atol=1e-5)


def test_too_short_bag(tmp_path):
    scene = load_scene()
    session = simulate_session(scene, sample_people(1, 5)[0], 0.1, seed=5)
    record_bag(session, scene, tmp_path / "short", duration_s=1.0, progress=False)
    with pytest.raises(BagError, match="at least 3 s"):
        evaluate_bag(tmp_path / "short", scene, weights_dir(), tmp_path / "out", log=lambda *_: None)


def test_contacts_from_the_object_tracks_match_the_ground_truth(bag):
    scene, path, session = bag
    data = load_bag(path, HumanBody.from_urdf(), scene)
    found = bag_contacts(data, scene)
    t0 = data["t"][0]
    truth = []
    for start, end, label in session.segments:
        if label != "null":
            truth += [(start / 120.0, "grasp", label), (end / 120.0, "place", label)]
    truth = [c for c in truth if 0.2 < c[0] < 7.8]         # inside the 8 s bag
    assert truth, "the fixture session should grasp or place something in 8 s"
    assert len(found) == len(truth), (found, truth)
    for (t, kind, obj), (t_true, kind_true, obj_true) in zip(found, truth):
        assert (kind, obj) == (kind_true, obj_true)
        # The object starts to move once the hand has closed on it, and stops as it is set down.
        assert -0.15 <= (t - t0) - t_true <= 0.45, (t - t0, t_true, kind, obj)


@pytest.mark.parametrize("name", ["p4_table_and_shelves", "p5_table_and_shelves"])
def test_ours_beats_vred_on_the_shipped_bags(name, tmp_path):
    """The Table III protocol on the shipped bags: predictions starting 1.5 s before each contact."""
    from pathlib import Path

    path = Path(__file__).resolve().parents[1] / "bags" / name
    r = evaluate_bag(path, load_scene(), weights_dir(), tmp_path, stride=2, log=lambda *_: None)
    assert len(r["contacts"]) >= 10
    rows = {(x["prediction"], x["joints"]): x["1500 ms"] for x in r["before_contact"]}
    for part in ("9 key joints (sum)", "right wrist"):
        assert rows[("ours", part)] < rows[("VRED", part)], (part, rows)
    # The oracle knows the true wrist, so its wrist is better; it knows nothing of the stance,
    # which "ours" also predicts, so its body need not be.
    assert rows[("oracle goal", "right wrist")] < rows[("ours", "right wrist")]
    # The place estimate by the time left to the placement: every scored carrying tick lands in
    # one bin, and in the last half second before the placement it beats the mean over all ticks
    # (scored on every second tick, as `evaluate` does: with every eighth, that bin holds about
    # nine ticks of p5, and one tick on the wrong shelf level decides it).
    bins = r["place_by_time"]
    samples = next(x["samples"] for x in r["affordances"] if x["metric"].startswith("placeability MSE"))
    assert bins and sum(b["cycles"] for b in bins) == samples
    assert all(0.0 <= b["surface right"] <= 1.0 and 0.0 <= b["valid"] <= 1.0 for b in bins)
    assert bins[0]["time to placement (s)"] == "0-0.5"
    mean = next(x["value"] for x in r["affordances"] if x["metric"].startswith("placeability MSE"))
    assert bins[0]["place MSE (m^2)"] < mean
    assert (tmp_path / f"{name}_place_by_time.csv").is_file()
    # The published grasp: every scored tick with a grasp within 3 s says whether its most
    # likely object is the one grasped next; with gaze it is most of the time.
    aff = {x["metric"]: x for x in r["affordances"]}
    right, mse = aff["next object right (most likely)"], aff["grasp MSE (m^2)"]
    assert right["samples"] == mse["samples"] > 0 and 0.6 < right["value"] <= 1.0


def test_a_place_estimate_is_scored_against_the_carry_it_is_about():
    """The placement that ends the carry nearest in time: inside a carry its own; a tick right
    after a placement (the cycles still take the object for carried) that placement, not the
    next carry's; a tick right before a grasp the coming carry's; a carry the bag ends in none."""
    contacts = [(1.0, "grasp", "cup"), (3.0, "place", "cup"), (2.0, "grasp", "plate"),
                (20.0, "grasp", "cup"), (25.0, "place", "cup"), (30.0, "grasp", "cup")]
    contacts.sort()
    assert carry_end(contacts, "cup", 2.0) == 3.0
    assert carry_end(contacts, "cup", 3.05) == 3.0          # just placed: not the placement at 25 s
    assert carry_end(contacts, "cup", 19.9) == 25.0          # about to be grasped
    assert carry_end(contacts, "cup", 10.0) == 3.0 and carry_end(contacts, "cup", 17.0) == 25.0
    assert carry_end(contacts, "cup", 29.9) is None          # the carry from 30 s is not placed in the bag
    assert carry_end(contacts, "plate", 2.5) is None and carry_end(contacts, "jug", 2.5) is None
    # A bag that starts with the object in the hand: its first placement ends that carry.
    assert carry_end([(4.0, "place", "bowl")], "bowl", 0.0) == 4.0
