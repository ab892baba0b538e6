"""The person's own timing (``online.timing``): contacts found in the object tracks, the misses
of the time-to-contact models learnt from them, and the predictor's use of the correction."""

from __future__ import annotations

import numpy as np
import pytest

from affordance_predictor.data.history import STEP_S, WRIST, window_times
from affordance_predictor.online.timing import GRASP, MODEL_AFTER_S, PLACE, ContactTiming
from affordance_predictor.online.window import Window

START = np.array([1.0, 2.0, 0.76])       # where the cup stands first
END = np.array([2.0, 1.0, 0.90])         # where it is put down
LEAVE_S, REST_S = 3.0, 4.5               # it leaves START then, and comes to rest at END then


def cup_at(t: np.ndarray) -> np.ndarray:
    """(N, 7) poses of a cup picked up at LEAVE_S and put down at REST_S (straight, steady)."""
    share = np.clip((np.asarray(t) - LEAVE_S) / (REST_S - LEAVE_S), 0.0, 1.0)[:, None]
    pos = (1 - share) * START + share * END
    return np.concatenate([pos, np.tile([0.0, 0.0, 0.0, 1.0], (len(pos), 1))], 1)


def window(stamp: float, track=cup_at) -> Window:
    times = window_times(stamp)
    now = track(np.array([stamp]))[0]
    return Window(stamp, int(round(stamp / STEP_S)), np.zeros((len(times), 66)), np.zeros((len(times), 6, 3)),
                  times, {"cup_1": now}, {}, lambda name, t: track(t))


def run(timing: ContactTiming, until: float, late_s: float = 0.0, goal_at=END, hold_s: float = 0.25,
        start: float = 1.0) -> list:
    """Every 50 ms tick from ``start`` to ``until``: observe, and record a model time ``late_s``
    later than the models' own target (``MODEL_AFTER_S`` after the contact) for the coming
    contact (a grasp before LEAVE_S, a placement after)."""
    found = []
    for stamp in np.arange(start, until, STEP_S):
        found += timing.observe(window(stamp))
        if stamp < LEAVE_S:
            timing.record(stamp, GRASP, LEAVE_S - hold_s - stamp + MODEL_AFTER_S[GRASP] + late_s, START)
        elif stamp < REST_S:
            timing.record(stamp, PLACE, REST_S - stamp + MODEL_AFTER_S[PLACE] + late_s, goal_at)
    return found


def test_the_contacts_of_a_carry_are_found_once_each_at_their_times():
    timing = ContactTiming()
    found = run(timing, 7.0)
    assert [(k, o) for _, k, o in found] == [(GRASP, "cup_1"), (PLACE, "cup_1")]
    # Where the track crosses 5 mm from the rest, between two of the window's 50 ms samples.
    assert found[0][0] == pytest.approx(LEAVE_S, abs=0.01) and found[1][0] == pytest.approx(REST_S, abs=0.01)
    # A model that was right learns (almost) nothing.
    assert abs(timing.correction(GRASP)) <= 0.01 and abs(timing.correction(PLACE)) <= 0.01


def test_a_late_model_is_corrected_by_the_mean_miss_shrunk_towards_none():
    timing = ContactTiming(prior=2.0, max_s=0.5)
    run(timing, 7.0, late_s=0.3)
    miss = timing.misses[PLACE]
    assert len(miss) == 1 and miss[0] == pytest.approx(0.3, abs=0.01)
    assert timing.correction(PLACE) == pytest.approx(miss[0] / 3)
    assert timing.misses[GRASP][0] == pytest.approx(0.3, abs=0.01)
    # The largest correction holds, and 0 switches it off.
    timing.max_s = 0.05
    assert timing.correction(PLACE) == pytest.approx(0.05)
    timing.max_s = 0.0
    assert timing.correction(PLACE) == 0.0


def test_a_goal_elsewhere_teaches_nothing_and_time_going_back_forgets():
    timing = ContactTiming()
    run(timing, 7.0, late_s=0.3, goal_at=END + np.array([1.0, 0.0, 0.0]))     # the wrong surface's time
    assert list(timing.misses[PLACE]) == [] and len(timing.misses[GRASP]) == 1
    timing.observe(window(2.0))                          # a looped bag
    assert not timing.misses[PLACE] and not timing.misses[GRASP] and timing.correction(GRASP) == 0.0


def test_a_still_object_and_one_carried_through_the_window_are_no_contacts():
    still = ContactTiming()
    assert all(still.observe(window(t, lambda ts: cup_at(np.zeros_like(ts)))) == [] for t in np.arange(1, 6, STEP_S))
    moving = ContactTiming()               # carried all along: never at rest for 0.5 s
    assert all(moving.observe(window(t)) == [] for t in np.arange(LEAVE_S + 0.05, REST_S, STEP_S))


def test_the_predictor_takes_the_persons_correction_off_both_models(monkeypatch):
    """A model 0.3 s late on every placement: once a placement is seen, the next placement
    goal's time (and step) is the model's less the learnt correction; diagnostics say so; with
    timing_max_s = 0 the model's time is used as it is."""
    from affordance_predictor.body import HumanBody
    from affordance_predictor.motion.goal import GoalConfig
    from affordance_predictor.online import cycle as cycle_mod
    from affordance_predictor.online.cycle import Goal, Prediction, PredictorCycle
    from affordance_predictor.online.estimators import warm_up_window
    from affordance_predictor.resources import weights_dir
    from affordance_predictor.scene import load_scene

    q, links, _ = warm_up_window(load_scene(), HumanBody.from_urdf())
    late = lambda stamp: (REST_S if stamp < REST_S else REST_S + 6.0) - stamp + MODEL_AFTER_S[PLACE] + 0.3

    def outputs(config, late=late):
        predictor = PredictorCycle(HumanBody.from_urdf(), weights_dir(), config, load_scene())
        model_time = {}
        monkeypatch.setattr(predictor, "time_to_contact", lambda *a, **k: model_time["s"])
        monkeypatch.setattr(cycle_mod, "gated_time_to_contact", lambda *a, **k: (model_time["s"], 0.9))
        monkeypatch.setattr(predictor, "step", lambda *a, **k: Prediction(np.zeros((30, 66)), True, 1, 0.0, 0, 0.0))
        outs = []
        for stamp in np.arange(LEAVE_S + 0.2, REST_S + 5.0, STEP_S):
            w = window(stamp)
            w.q, w.links = q, links
            model_time["s"] = late(stamp)
            outs.append((stamp, model_time["s"], predictor.run(w, Goal(PLACE, END, stamp))))
        return predictor, outs

    predictor, outs = outputs(GoalConfig())
    assert len(predictor.timing.misses[PLACE]) == 1
    before = [o for s, _, o in outs if s < REST_S]
    after = [(m, o) for s, m, o in outs if s > REST_S + 4.0]
    assert all(o.values["timing correction s"] == 0.0 for o in before)
    c = predictor.timing.correction(PLACE)
    assert 0.08 <= c <= 0.12                          # 0.3 s over 1 + 2 contacts
    for m, o in after:
        assert o.time_to_contact_s == pytest.approx(m - c) and o.values["timing correction s"] == round(c, 3)
        assert o.values["contacts learnt from"] == 1 and o.step == predictor.goal_step(m - c, PLACE)
    _, off = outputs(GoalConfig(timing_max_s=0.0))
    assert all(o.time_to_contact_s == pytest.approx(m) for _, m, o in off)
    # Near the contact the shift tapers off: in proportion to the model's time below timing_taper_s.
    assert predictor.timing.correction(PLACE, 0.5) == pytest.approx(c / 2)
    assert predictor.timing.correction(PLACE, 2.0) == pytest.approx(c) and predictor.timing.correction(PLACE, -0.1) == 0
    near = lambda stamp: late(stamp) if stamp < REST_S + 4.0 else 0.4
    predictor, outs = outputs(GoalConfig(), near)
    for s, m, o in outs:
        if s > REST_S + 4.0:
            assert m == 0.4 and o.time_to_contact_s == pytest.approx(0.4 - 0.4 * c)
            assert o.values["timing correction s"] == round(0.4 * c, 3)
    predictor, outs = outputs(GoalConfig(timing_taper_s=0.0), near)
    assert all(o.time_to_contact_s == pytest.approx(0.4 - c) for s, _, o in outs if s > REST_S + 4.0)


def test_a_live_change_of_the_timing_settings_reaches_the_learnt_correction():
    from affordance_predictor.body import HumanBody
    from affordance_predictor.motion.goal import GoalConfig
    from affordance_predictor.online.cycle import PredictorCycle
    from affordance_predictor.resources import weights_dir

    predictor = PredictorCycle(HumanBody.from_urdf(), weights_dir(), GoalConfig())
    run(predictor.timing, 7.0, late_s=0.3)
    assert predictor.timing.correction(PLACE) == pytest.approx(0.1, abs=0.01)
    predictor.configure(GoalConfig(timing_prior=0.0))
    assert predictor.timing.correction(PLACE) == pytest.approx(0.3, abs=0.01)     # one contact, trusted
    predictor.configure(GoalConfig(timing_max_s=0.0))
    assert predictor.timing.correction(PLACE) == 0.0 and len(predictor.timing.misses[PLACE]) == 1
    predictor.reset()                                                               # a new timeline
    assert not predictor.timing.misses[PLACE]


def test_the_correction_follows_the_newest_contacts():
    from affordance_predictor.online import timing as timing_mod

    timing = ContactTiming(prior=0.0, max_s=1.0)
    timing.misses[PLACE].extend([0.4] * timing_mod.KEEP_CONTACTS)
    assert timing.correction(PLACE) == pytest.approx(0.4)
    timing.misses[PLACE].extend([0.0] * timing_mod.KEEP_CONTACTS)      # the person changed pace
    assert timing.correction(PLACE) == pytest.approx(0.0)


def test_place_turn_turns_the_wrist_offset_by_the_expected_heading_change():
    """``place_turn``: a placement's wrist goal keeps the place point (goal less the wrist's
    offset from the carried object) and turns the offset about the vertical by the share of the
    heading change that the previous cycle's prediction has at the expected arrival; with no
    object at the hand, no recent prediction or the setting at 0 the goal is left alone."""
    from affordance_predictor.body import HumanBody
    from affordance_predictor.motion.goal import GoalConfig
    from affordance_predictor.online.cycle import PredictorCycle
    from affordance_predictor.online.estimators import warm_up_window
    from affordance_predictor.resources import weights_dir
    from affordance_predictor.scene import load_scene

    q, links, _ = warm_up_window(load_scene(), HumanBody.from_urdf())
    wrist = links[-1, WRIST]
    offset = np.array([0.1, 0.0, -0.05])                       # the wrist 10 cm along x from the object
    poses = {"cup": np.r_[wrist - offset, 0.0, 0.0, 0.0, 1.0], "far": np.r_[wrist + 2.0, 0.0, 0.0, 0.0, 1.0]}
    w = Window(10.0, 200, q, links, window_times(10.0), poses)
    goal = np.array([2.0, 1.0, 0.9])
    place = goal - offset
    future = np.repeat(q[-1:], 30, 0).astype(float)
    future[:, 5] = q[-1, 5] + np.linspace(0.0, np.pi, 30)      # turning by pi over the horizon
    predictor = PredictorCycle(HumanBody.from_urdf(), weights_dir(), GoalConfig(place_turn=1.0), load_scene())
    predictor._previous = (10.0 - STEP_S, future)
    tau = 0.5                                                  # arrival 0.55 s after the previous stamp: its step 11
    turn = future[10, 5] - q[-1, 5]
    c, s = np.cos(turn), np.sin(turn)
    expected = place + np.array([c * offset[0] - s * offset[1], s * offset[0] + c * offset[1], offset[2]])
    np.testing.assert_allclose(predictor.turned_place_goal(goal, w, tau), expected, atol=1e-9)
    predictor.configure(GoalConfig(place_turn=0.5))
    c, s = np.cos(turn / 2), np.sin(turn / 2)
    half = place + np.array([c * offset[0] - s * offset[1], s * offset[0] + c * offset[1], offset[2]])
    np.testing.assert_allclose(predictor.turned_place_goal(goal, w, tau), half, atol=1e-9)
    predictor.configure(GoalConfig(place_turn=0.0))
    np.testing.assert_array_equal(predictor.turned_place_goal(goal, w, tau), goal)
    predictor.configure(GoalConfig())                          # the default turns it all the way
    np.testing.assert_allclose(predictor.turned_place_goal(goal, w, tau), expected, atol=1e-9)
    away = Window(10.0, 200, q, links, window_times(10.0), {"far": poses["far"]})
    np.testing.assert_array_equal(predictor.turned_place_goal(goal, away, tau), goal)
    predictor._previous = (10.0 - 0.5, future)                 # too old
    np.testing.assert_array_equal(predictor.turned_place_goal(goal, w, tau), goal)
    predictor.reset()
    assert predictor._previous is None
    np.testing.assert_array_equal(predictor.turned_place_goal(goal, w, tau), goal)


def test_place_heading_stance_turns_the_wrist_offset_to_face_the_place_point():
    """``place_heading`` stance: the heading at a placement faces the place point from the
    stance with the point ``place_lateral_m`` to the right of the heading line, the offset of
    the wrist from the object turns by the share of that heading change which the time to the
    contact leaves (none from ``place_face_after_s`` on, all from ``place_face_ramp_s`` before
    it), and the place point itself stays; no object at the hand leaves the goal alone."""
    from affordance_predictor.body import HumanBody
    from affordance_predictor.motion.goal import GoalConfig
    from affordance_predictor.motion.stance_model import facing_offset
    from affordance_predictor.online.cycle import PredictorCycle
    from affordance_predictor.online.estimators import warm_up_window
    from affordance_predictor.resources import weights_dir
    from affordance_predictor.scene import load_scene

    def turned(v, a):
        c, s = np.cos(a), np.sin(a)
        return np.array([c * v[0] - s * v[1], s * v[0] + c * v[1], v[2]])

    stance, point, offset = np.array([1.0, 2.0]), np.array([1.6, 2.3, 0.8]), np.array([0.1, 0.04, 0.06])
    heading = np.arctan2(0.3, 0.6) + np.arcsin(0.12 / np.hypot(0.6, 0.3))
    local = turned(np.r_[point[:2] - stance, 0.0], -heading)
    assert local[1] == pytest.approx(-0.12) and local[0] > 0      # ahead, 12 cm to the right
    yaw = heading - 0.8
    np.testing.assert_allclose(facing_offset(offset, yaw, point, stance, 0.12), turned(offset, 0.8), atol=1e-12)
    np.testing.assert_allclose(facing_offset(offset, yaw, point, stance, 0.12, 0.5), turned(offset, 0.4), atol=1e-12)
    np.testing.assert_array_equal(facing_offset(offset, yaw, point, stance, 0.12, 0.0), offset)
    np.testing.assert_array_equal(facing_offset(offset, yaw, point, point[:2], 0.12), offset)
    # The turn goes the short way round.
    np.testing.assert_allclose(facing_offset(offset, heading + 2 * np.pi - 0.3, point, stance, 0.12),
                               turned(offset, 0.3), atol=1e-12)

    config = GoalConfig(place_face_after_s=0.5, place_face_ramp_s=0.75)
    assert [config.place_face_share(t) for t in (0.2, 0.5, 0.875, 1.25, 3.0)] == pytest.approx([0, 0, 0.5, 1, 1])
    assert GoalConfig(place_face_ramp_s=0.0).place_face_share(0.51) == 1.0

    q, links, _ = warm_up_window(load_scene(), HumanBody.from_urdf())
    wrist = links[-1, WRIST]
    poses = {"cup": np.r_[wrist - offset, 0.0, 0.0, 0.0, 1.0], "far": np.r_[wrist + 2.0, 0.0, 0.0, 0.0, 1.0]}
    w = Window(10.0, 200, q, links, window_times(10.0), poses)
    goal = point + offset
    predictor = PredictorCycle(HumanBody.from_urdf(), weights_dir(), GoalConfig(place_heading="stance"), load_scene())
    cfg = predictor.config
    full = point + facing_offset(offset, q[-1, 5], point, stance, cfg.place_lateral_m)
    np.testing.assert_allclose(predictor.turned_place_goal(goal, w, 2.0, stance), full, atol=1e-9)
    assert np.linalg.norm(full - goal) > 0.01                  # the warm-up body does not face the point
    tau = cfg.place_face_after_s + cfg.place_face_ramp_s / 2
    half = point + facing_offset(offset, q[-1, 5], point, stance, cfg.place_lateral_m, 0.5)
    np.testing.assert_allclose(predictor.turned_place_goal(goal, w, tau, stance), half, atol=1e-9)
    np.testing.assert_array_equal(predictor.turned_place_goal(goal, w, cfg.place_face_after_s, stance), goal)
    np.testing.assert_array_equal(predictor.turned_place_goal(goal, w, 2.0), goal)         # no stance
    away = Window(10.0, 200, q, links, window_times(10.0), {"far": poses["far"]})
    np.testing.assert_array_equal(predictor.turned_place_goal(goal, away, 2.0, stance), goal)

    # both (the default): the stance's turn alone without a previous prediction, the mean of the
    # two turns with one; prediction: the stance is not read.
    predictor.configure(GoalConfig())
    assert predictor.config.place_heading == "both"
    np.testing.assert_allclose(predictor.turned_place_goal(goal, w, 2.0, stance), full, atol=1e-9)
    future = np.repeat(q[-1:], 30, 0).astype(float)
    future[:, 5] = q[-1, 5] + 0.6
    predictor._previous = (10.0 - STEP_S, future)
    face = float(np.angle(np.exp(1j * (np.arctan2(*(point[:2] - stance)[::-1]) + np.arcsin(0.12 / np.hypot(0.6, 0.3))
                                       - q[-1, 5]))))
    np.testing.assert_allclose(predictor.turned_place_goal(goal, w, 2.0, stance),
                               point + turned(offset, (face + 0.6) / 2), atol=1e-9)
    np.testing.assert_allclose(predictor.turned_place_goal(goal, w, 2.0), point + turned(offset, 0.6), atol=1e-9)
    predictor.configure(GoalConfig(place_heading="prediction"))
    np.testing.assert_allclose(predictor.turned_place_goal(goal, w, 2.0, stance), point + turned(offset, 0.6),
                               atol=1e-9)
