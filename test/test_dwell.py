"""The prediction dwells at its goal (``grasp_dwell_s``, ``place_dwell_s``): the hand slows into
a contact and waits there, so the solved path is re-timed to arrive a little before the goal
step and hold it."""

from __future__ import annotations

import numpy as np
import pytest

from affordance_predictor.data.history import STEP_S, WRIST, window_times
from affordance_predictor.online.cycle import DWELL_SPAN, dwell_at_goal, dwell_cut


def ramp_states(steps: int = 30) -> tuple[np.ndarray, np.ndarray]:
    """Future states (steps, 66) whose values are their step numbers, and ``now`` (step 0); the
    heading goes over +pi (wrapped to -pi) between steps 13 and 14."""
    future = np.tile(np.arange(1, steps + 1, dtype=float)[:, None], (1, 66))
    future[:, 5] = np.angle(np.exp(1j * (np.pi + 0.05 * (np.arange(1, steps + 1) - 13.5))))
    now = np.zeros(66)
    now[5] = np.pi - 0.05 * 13.5
    return future, now


def test_the_path_arrives_early_holds_the_goal_state_and_goes_on_delayed():
    future, now = ramp_states()
    out = dwell_at_goal(future, now, step=20, before=2, after=3)
    span = DWELL_SPAN * 2
    # Before the re-timed span nothing changes.
    np.testing.assert_array_equal(out[:20 - span], future[:20 - span])
    # The span's states are run through two steps sooner: the goal step's state at step 18 ...
    assert out[17, 7] == pytest.approx(20.0)
    assert out[20 - span, 7] == pytest.approx(20 - span + 1 + 1 / 3)         # 8 steps in 6
    # ... held to 3 steps after the goal step, then the states after it, 3 steps late.
    np.testing.assert_array_equal(out[17:23], np.repeat(future[19:20], 6, 0))
    np.testing.assert_array_equal(out[23:], future[20:27])
    # The heading is interpolated the short way round (over +-pi), not through zero: step 13
    # takes the state of step 13 1/3.
    assert out[12, 7] == pytest.approx(13 + 1 / 3)
    assert out[12, 5] == pytest.approx(np.pi + 0.05 * (13 + 1 / 3 - 13.5))
    # Steps asked for and steps given.
    assert dwell_cut(20, 7) == 7 and dwell_cut(6, 7) == 3 and dwell_cut(1, 2) == 0


def test_no_dwell_leaves_the_path_alone():
    future, now = ramp_states()
    assert dwell_at_goal(future, now, 12, 0, 0) is future
    # Early in the horizon the early arrival is cut to half the steps to the goal.
    out = dwell_at_goal(future, now, 4, 7, 0)
    assert out[1, 7] == pytest.approx(4.0) and out[3, 7] == pytest.approx(4.0) and out[4, 7] == 5.0


def test_the_predictor_holds_the_wrist_at_a_grasp_goal_through_the_hold():
    """A grasp 0.8 s ahead (its goal step grasp_hold_s later): with the default ``grasp_dwell_s``
    the published wrist is at its goal-step position from the expected contact on, the way
    there re-timed; with grasp_dwell_s = 0 it is still on the way there then; diagnostics say
    how many steps it was held."""
    from affordance_predictor.body import HumanBody
    from affordance_predictor.motion.goal import GoalConfig
    from affordance_predictor.online.cycle import GRASP, PLACE, Goal, PredictorCycle
    from affordance_predictor.online.estimators import warm_up_window
    from affordance_predictor.online.window import Window
    from affordance_predictor.resources import weights_dir
    from affordance_predictor.scene import load_scene

    body = HumanBody.from_urdf()
    q, links, _ = warm_up_window(load_scene(), body)
    w = Window(10.0, 200, q, links, window_times(10.0), {})
    goal = Goal(GRASP, links[-1, WRIST] + np.array([0.35, 0.1, 0.05]), 10.0)
    wrists = {}
    for dwell in (0.25, 0.0):
        predictor = PredictorCycle(HumanBody.from_urdf(), weights_dir(), GoalConfig(grasp_dwell_s=dwell), load_scene())
        out = predictor.run(w, goal, contact_s=0.8)
        assert out.used and out.step == int(round((0.8 + predictor.config.grasp_hold_s) / STEP_S))
        wrists[dwell] = body.positions(out.prediction.future, ["rWrist"])[:, 0]
        held = int(round(dwell / STEP_S))
        assert out.values["wrist held at the goal, steps before and after the goal step"] == f"{held}, 0"
    k = out.step - 1
    np.testing.assert_allclose(wrists[0.25][k - 5:k + 1], np.repeat(wrists[0.25][k:k + 1], 6, 0), atol=1e-6)
    # The same goal-step wrist as without the dwell (the solve is the same), reached sooner.
    np.testing.assert_allclose(wrists[0.25][k], wrists[0.0][k], atol=1e-6)
    assert np.linalg.norm(wrists[0.0][k - 5] - wrists[0.0][k]) > 0.02
    # The defaults: a grasp through its hold, a placement 0.15 s before its goal step only; a
    # grasp never longer than its hold.
    predictor = PredictorCycle(HumanBody.from_urdf(), weights_dir(), GoalConfig(), load_scene())
    assert predictor.dwell_steps(PLACE) == (3, 0) and predictor.dwell_steps(GRASP) == (5, 0)
    # A goal step the horizon cut short (the contact expected after it): the wrist arrives no
    # sooner than before the uncut step. A grasp 1.4 s ahead has its uncut step at 33 of 30: it
    # arrives at step 28; 1.6 s ahead (step 37) it does not wait, and a placement 1.6 s ahead (32)
    # waits one step (it arrives at 29, three before its uncut step).
    assert predictor.dwell_steps(GRASP, 20, 0.75) == (5, 0)
    assert predictor.dwell_steps(GRASP, 30, 1.4) == (2, 0) and predictor.dwell_steps(GRASP, 30, 1.6) == (0, 0)
    assert predictor.dwell_steps(PLACE, 30, 1.6) == (1, 0) and predictor.dwell_steps(PLACE, 30, 1.5) == (3, 0)
    assert predictor.dwell_steps(GRASP, 5, 0.0) == (2, 0)          # a grasp now: cut to half its steps
    predictor.configure(GoalConfig(grasp_dwell_s=0.6))
    assert predictor.dwell_steps(GRASP) == (5, 0)
    predictor.configure(GoalConfig(place_dwell_after_s=0.15, place_dwell_s=0.0, grasp_dwell_s=0.0))
    assert predictor.dwell_steps(PLACE) == (0, 3) and predictor.dwell_steps(GRASP) == (0, 0)
