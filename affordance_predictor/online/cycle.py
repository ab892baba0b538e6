"""The cycles: what each node computes for one window, free of rclpy.

* ``PlaceCycle`` / ``GraspCycle``: the carried object (or none), the affordance estimate and
  the wrist goal p* it gives.
* ``GoalBoard``: the goals the affordance cycles produced, as the predictor may use them.
* ``PredictorCycle``: time to contact -> goal step -> stance -> goal solve -> trajectory.

Each returns everything its node publishes and everything its diagnostics say. The nodes
(``ros/``), the bag evaluation (offline and ``--live``), Table III's online row and the
benchmarks call these and nothing else, so every reported online number is what a node does.

Goals are pipelined: the predictor's cycle on a sample uses the goals the affordance cycles
made on the *previous* ticks (strictly older samples), never one that may or may not have
arrived yet. The three cycles run in parallel in the suite, and the result does not depend
on which thread finishes first.
"""

from __future__ import annotations

import threading
import time
from collections import deque
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import torch

from ..body import HumanBody
from ..data.history import GAZE_HISTORY, HISTORY_LINKS, STEP_S, WRIST
from ..models import load_model, require
from ..motion.contact_model import (GATE_FILE, GATE_GAZE_FILE, PLAIN_GAZE_FILE, gated_time_to_contact, goal_step,
                                    time_to_contact)
from ..motion.frames import point_to_local, point_to_world, reference, to_local, to_world, wrap_angle
from ..motion.goal import DEFAULTS, GoalConfig, GoalOptimizer
from ..motion.path_model import PLAIN_FILE as PATH_PLAIN_FILE, apply_path, predict_path
from ..motion.stance_model import facing_turn, predict_stance
from ..scene import Scene
from .estimators import (GraspEstimate, GraspEstimator, PlaceEstimate, PlaceEstimator, carried_object,
                         optional_model)
from .timing import GRASP, PLACE, ContactTiming
from .window import Window

#: The gated time-to-contact model (``GATE_FILE``) sets the goal step where it
#: gives the goal at least this probability of being the coming contact.
GATE_MIN_P = 0.5
#: torch CPU threads of a node's cycles (its ``threads`` parameter), and of the offline
#: evaluation: another count changes the floating-point sums, and the predictions with them.
TORCH_THREADS = 1


@dataclass(frozen=True)
class Goal:
    kind: str                  # "place" (while carrying) or "grasp" (hand empty)
    point: np.ndarray          # (3,) wrist goal p*, world
    stamp: float               # the sample its cycle read


@dataclass
class AffordanceOutput:
    """One affordance cycle: what its node publishes (``estimate``, ``goal``) and says."""

    level: int                 # diagnostics level: 0 OK, 1 WARN
    message: str
    carried: str | None = None
    estimate: PlaceEstimate | GraspEstimate | None = None
    goal: Goal | None = None


class TaskContext:
    """What the object tracks tell of the task so far: the surface each object last stood on
    and the surface of the last placement (any object). ``update`` reads one tick's poses (the
    carried object left out). An object stands on a surface when it is on it and has stayed
    within ``STILL_M`` of one spot for ``STILL_S`` (one held still at the height of a shelf
    level while the person turns away is not put down there); one found standing more than
    ``MOVED_M`` from where it last stood was put down. Time going back (a looped bag) forgets
    everything."""

    STILL_M = 0.01
    STILL_S = 0.5
    MOVED_M = 0.05
    Z_TOL_M = 0.05

    def __init__(self, scene: Scene):
        self.scene = scene
        self.reset()

    def reset(self) -> None:
        self.rest: dict[str, tuple[np.ndarray, int]] = {}
        #: Per object: where and since when it is still, and whether that spell was looked up.
        self.anchor: dict[str, list] = {}
        self.last_placed = -1
        self.stamp = -np.inf

    def update(self, stamp: float, poses: dict[str, np.ndarray], carried: str | None) -> None:
        if stamp < self.stamp:
            self.reset()
        self.stamp = stamp
        for name, pose in poses.items():
            p = np.array(pose[:3], dtype=np.float64)
            anchor = self.anchor.get(name)
            if name == carried or anchor is None or float(np.sum((p - anchor[0]) ** 2)) >= self.STILL_M ** 2:
                self.anchor[name] = [p, stamp, False]
                continue
            if anchor[2] or stamp - anchor[1] < self.STILL_S - 1e-9:
                continue                      # looked up already in this spell, or not still long enough
            anchor[2] = True
            surface = self.scene.surface_of(p, z_tol=self.Z_TOL_M)
            if surface is None:
                continue
            rest = self.rest.get(name)
            if rest is not None and np.linalg.norm(rest[0] - p) > self.MOVED_M:
                self.last_placed = surface.index
            self.rest[name] = (p, surface.index)

    def of(self, obj: str) -> tuple[int, int]:
        """(surface ``obj`` was picked up from, surface of the last placement); -1: not known."""
        came = self.rest.get(obj)
        return (-1 if came is None else came[1]), self.last_placed


class PlaceCycle:
    """While an object is carried: where it will be put down (``PlaceEstimator``), from the
    window and the task so far (``TaskContext``)."""

    kind = PLACE

    def __init__(self, scene: Scene, models: Path, model_name: str | None = None, point: str = "expected"):
        self.scene = scene
        self.estimator = (PlaceEstimator(scene, models, model_name, point) if model_name
                          else PlaceEstimator(scene, models, point=point))
        self.context = TaskContext(scene)

    def run(self, window: Window) -> AffordanceOutput:
        obj = carried_object(self.scene, window.poses, window.links[-1, WRIST], window.track)
        self.context.update(window.stamp, window.poses, obj)
        if obj is None:
            return AffordanceOutput(0, "hand empty: no placement to predict")
        track = window.track(obj)
        if track is None:
            return AffordanceOutput(1, f"no pose history for {obj}", obj)
        came, last = self.context.of(obj)
        est = self.estimator.estimate(window.links, track, window.poses, obj, window.gaze, window.gaze_eyes,
                                      (came, last))
        surface = self.scene.surfaces[est.surface]
        name = lambda i: "?" if i < 0 else self.scene.surfaces[i].name
        return AffordanceOutput(0, f"carrying {obj} (from {name(came)}, last put down on {name(last)}): most likely "
                                   f"{surface.name} (p={est.surface_probs[est.surface]:.2f})", obj, est,
                                Goal(PLACE, est.goal, window.stamp))


class GraspCycle:
    """While the right hand is empty: where it will grasp next (``GraspEstimator``)."""

    kind = GRASP

    def __init__(self, scene: Scene, models: Path, head: str = "gaussian"):
        self.scene = scene
        self.estimator = GraspEstimator(scene, models, head)

    def run(self, window: Window) -> AffordanceOutput:
        if not window.poses:
            return AffordanceOutput(1, "no object poses yet")
        held = carried_object(self.scene, window.poses, window.links[-1, WRIST], window.track)
        if held is not None:
            return AffordanceOutput(0, "hand busy: no grasp to predict", held)
        est = self.estimator.estimate(window.links, window.poses, window.gaze, window.gaze_eyes)
        best = int(est.weights.argmax())
        return AffordanceOutput(0, f"next grasp most likely {est.objects[best]} (p={est.weights[best]:.2f})", None,
                                est, Goal(GRASP, est.goal, window.stamp))


class GoalBoard:
    """The goals of the affordance cycles, kept per source with the sample they read.

    ``post`` records a finished cycle of an in-process source (with its goal, or None: no goal
    on that sample); ``offer`` a goal that came over a topic. ``goal_for`` answers what the
    predictor may use on a sample: per source the latest entry on an *older* sample, the
    freshest of those goals within the timeout. ``wait_for`` blocks until every in-process
    source finished a given sample (the lock-step replay relies on it).

    The predictor uses the goals of older samples only, so on each sample its cycle goes first:
    it calls ``predicted`` when its trajectory is out, and the in-process affordance cycles
    ``wait_predicted`` for that (at most a period) before they start. Under one interpreter
    lock the cycles of one sample otherwise share the cores, and each takes as long as all
    of them."""

    KEEP = 8                   # entries per source

    def __init__(self):
        self._entries: dict[str, deque] = {}
        self._local: set[str] = set()
        self._cond = threading.Condition()
        self._predictor = False
        self._predicted = -np.inf

    def register(self, source: str) -> None:
        """An in-process source, which posts after every cycle."""
        with self._cond:
            self._local.add(source)
            self._entries.setdefault(source, deque(maxlen=self.KEEP))

    def post(self, source: str, stamp: float, goal: Goal | None) -> None:
        with self._cond:
            entries = self._entries.setdefault(source, deque(maxlen=self.KEEP))
            if entries and stamp < entries[-1][0]:
                entries.clear()               # time jumped back: a new timeline
            entries.append((stamp, goal))
            self._cond.notify_all()

    def clear(self) -> None:
        """Forget every goal (time jumped back: a new timeline)."""
        with self._cond:
            for entries in self._entries.values():
                entries.clear()
            self._predicted = -np.inf
            self._cond.notify_all()

    def register_predictor(self) -> None:
        """An in-process predictor, which calls ``predicted`` after every cycle."""
        with self._cond:
            self._predictor = True

    def predicted(self, stamp: float) -> None:
        """The predictor's cycle on ``stamp`` is done (an earlier stamp: a new timeline)."""
        with self._cond:
            self._predicted = stamp
            self._cond.notify_all()

    def wait_predicted(self, stamp: float, timeout_s: float) -> bool:
        """Until the in-process predictor has done its cycle on ``stamp`` (or a later one), at
        most ``timeout_s``; at once where there is none. Whether it had."""
        deadline = time.monotonic() + timeout_s
        with self._cond:
            while self._predictor and self._predicted < stamp:
                left = deadline - time.monotonic()
                if left <= 0:
                    return False
                self._cond.wait(left)
            return True

    def offer(self, goal: Goal) -> None:
        self.post(goal.kind, goal.stamp, goal)

    def wait_for(self, stamp: float, timeout_s: float) -> bool:
        """Until every in-process source has finished its cycle on ``stamp`` (or a later one)."""
        deadline = time.monotonic() + timeout_s
        with self._cond:
            while True:
                if all(self._entries[s] and self._entries[s][-1][0] >= stamp for s in self._local):
                    return True
                left = deadline - time.monotonic()
                if left <= 0:
                    return False
                self._cond.wait(left)

    def goal_for(self, stamp: float, timeout_s: float) -> Goal | None:
        """The goal the predictor uses on a sample ``stamp``: of the goals held after each
        source's last cycle on an older sample, the freshest no older than ``timeout_s``."""
        best = None
        with self._cond:
            for entries in self._entries.values():
                older = [e for e in entries if e[0] < stamp]
                if not older or older[-1][1] is None:
                    continue
                goal = older[-1][1]
                if stamp - goal.stamp <= timeout_s and (best is None or goal.stamp > best.stamp):
                    best = goal
        return best


#: ``place_turn`` reads the heading change from a prediction at most this old (s).
TURN_PREVIOUS_S = 0.12


def blend_states(solved: np.ndarray, free: np.ndarray, share) -> np.ndarray:
    """``share`` (a number, or one per step (T, 1)) of the way from the states ``solved`` (T, 66)
    to ``free`` (same frame, local or world): the heading (and every angle) by its wrapped
    difference."""
    d = np.asarray(free, dtype=float) - solved
    d[:, 3:6] = wrap_angle(d[:, 3:6])
    return (solved + share * d).astype(solved.dtype)


def release_goal(solved: np.ndarray, free: np.ndarray, step: int, steps: int) -> np.ndarray:
    """A conditioned local prediction (T, 66) that goes over to the unconditioned one ``free``
    linearly over the ``steps`` steps after step ``step`` (1..T; the goal step plus
    ``goal_release_after_s``): the same up to it, ``free`` from ``step + steps`` on."""
    share = np.clip((np.arange(1, len(solved) + 1) - step) / steps, 0.0, 1.0)[:, None]
    return blend_states(solved, free, share)


#: ``dwell_at_goal`` re-times only the last DWELL_SPAN x (steps it arrives early) steps before the
#: goal step: the steps before them stay as solved.
DWELL_SPAN = 4


def dwell_cut(step: int, before: int) -> int:
    """The steps a prediction with its goal on ``step`` arrives early when ``before`` are asked
    for: at most half the ``DWELL_SPAN * before`` steps re-timed, and those within the goal step."""
    before = max(before, 0)
    return min(before, min(step, DWELL_SPAN * before) // 2)


def dwell_at_goal(future: np.ndarray, now: np.ndarray, step: int, before: int, after: int) -> np.ndarray:
    """A conditioned local prediction (T, 66) re-timed to dwell at its goal: the last
    ``DWELL_SPAN * before`` steps up to the goal step ``step`` (1..T) are run through
    ``before`` steps sooner, the goal step's state is held from there to ``after`` steps past
    the goal step, and the states after it follow, delayed by ``after``. ``now`` is the newest
    state (step 0); between steps the states are interpolated (``blend_states``). ``before`` is
    cut so that the re-timed steps keep at least half their length."""
    before, after = dwell_cut(step, before), max(after, 0)
    span = min(step, DWELL_SPAN * before)
    if before == 0 and after == 0:
        return future
    states = np.concatenate([np.asarray(now, dtype=future.dtype)[None], future])   # row i = step i
    last = len(future)
    first, arrive = step - span, step - before
    # Which (fractional) step of the solved path each output step shows: as solved up to the
    # span, run through faster in it, the goal step held, then the rest delayed.
    i = np.arange(1, last + 1, dtype=float)
    s = np.where(i <= first, i,
                 np.where(i <= arrive, first + (i - first) * span / max(span - before, 1),
                          np.where(i <= step + after, float(step), np.minimum(i - after, last))))
    lo = np.minimum(np.floor(s).astype(int), last)
    hi = np.minimum(lo + 1, last)
    return blend_states(states[lo], states[hi], (s - lo)[:, None])


def local_window(q_window: np.ndarray) -> tuple[np.ndarray, np.ndarray, torch.Tensor]:
    """A (20, 66) window of joint values in the frame of its newest sample: the reference
    (x, y, yaw), the local window and the same as the network's float tensor."""
    ref = reference(q_window[-1:])
    local = to_local(q_window[None], ref)[0]
    return ref, local, torch.from_numpy(local).float()


@dataclass
class Prediction:
    future: np.ndarray          # (30, 66) world states
    conditioned: bool
    goal_step: int | None       # horizon step (1..30) the goal was put on, None if unconditioned
    objective: float
    iterations: int
    seconds: float
    cut: bool = False           # the optimiser's time budget ended its updates early
    path: bool = False          # the base path is the path model's (``motion.path``; after the goal step, if conditioned)
    path_plain: bool = False    # ... the one trained without gaze (``PATH_PLAIN_FILE``)


@dataclass
class PredictorOutput:
    """One predictor cycle: the trajectory it publishes and what its diagnostics say."""

    prediction: Prediction
    goal: Goal | None           # the goal offered to the cycle
    used: bool                  # whether the prediction is conditioned on it
    #: The time to contact the goal step came from: the gated model's where it set the step,
    #: else the plain model's (None without a goal).
    time_to_contact_s: float | None
    step: int | None
    stance: np.ndarray | None   # base x, y (world) at the goal step
    message: str
    values: dict = field(default_factory=dict)


class PredictorCycle:
    """History and goal in, the 1.5 s trajectory out; warm-starts from the previous controls.

    The goal goes on the horizon step where the time-to-contact model expects the hand to
    reach it, with the stance model's base position on the same step; a contact later than
    the horizon (plus ``contact_slack_s``), or happening now, leaves the network's prediction
    unconditioned. An unconditioned prediction gets its base path (x, y, heading) from the
    path model (``motion.path``), which sees the room and the gaze, where the models folder has
    one and the cycle has the scene (``path_weight`` says how much of it); a conditioned one gets
    the same correction after its goal step (``path_after_goal``). On a window without gaze the
    path model trained without it (``motion_path_plain.pt``) takes its place where the folder
    has one.

    Where the models folder also has the gated time-to-contact model (``motion_contact_gate.pt``),
    the plain model still decides whether the goal conditions the prediction (a wrong goal reads
    as far away to it, so the prediction is left alone), and the gated one, whose time was learnt
    from true goals only, puts the goal on its step when it judges the goal the coming contact.
    On a window with eye gaze, the models that read the gaze take their places where the folder
    has them: the plain one (``motion_contact_gaze.pt``) decides, the gated one
    (``motion_contact_gate_gaze.pt``) sets the step."""

    def __init__(self, body: HumanBody, models: Path, config: GoalConfig = DEFAULTS, scene: Scene | None = None):
        self.vred = load_model(require(models, "motion_vred.pt"), "motion_vred")
        self.contact = load_model(require(models, "motion_contact.pt"), "motion_contact")
        self.contact_gate = optional_model(models, GATE_FILE, "motion_contact")
        self.contact_gate_gaze = optional_model(models, GATE_GAZE_FILE, "motion_contact")
        #: The plain model that reads the eye gaze, for the decision on windows with gaze.
        self.contact_gaze = optional_model(models, PLAIN_GAZE_FILE, "motion_contact")
        self.body = body
        self.config = config
        self.optimizer = GoalOptimizer(self.vred, body, config)
        #: The stance model needs the furniture: without a scene the goal is the wrist alone.
        self.scene = scene
        self.stance_model = (load_model(require(models, "motion_stance.pt"), "motion_stance")
                             if scene is not None else None)
        #: Where the body goes when no goal conditions the prediction (the scene is its input).
        self.path_model = optional_model(models, "motion_path.pt", "motion_path") if scene is not None else None
        #: ... and the one trained without gaze, for windows without it, where the folder has one.
        self.path_model_plain = optional_model(models, PATH_PLAIN_FILE, "motion_path") if scene is not None else None
        #: Real-time budget of one goal solve (s); None (offline, lock-step) for no limit.
        self.budget_s: float | None = None
        self._delta: torch.Tensor | None = None
        self._jacobian: tuple[int, torch.Tensor] | None = None
        self.budget_cuts = 0
        #: The person's own timing, learnt from the contacts seen (``timing_max_s``, ``timing_prior``).
        self.timing = ContactTiming(config.timing_prior, config.timing_max_s, config.grasp_hold_s,
                                    config.timing_taper_s)
        #: The last cycle's stamp and world prediction (``place_turn`` reads its heading).
        self._previous: tuple[float, np.ndarray] | None = None

    def configure(self, config: GoalConfig) -> None:
        """New settings; the optimiser is rebuilt when the objective changed."""
        objective = ("alpha1", "alpha2", "alpha3", "controls")
        if any(getattr(config, k) != getattr(self.config, k) for k in objective):
            self.optimizer = GoalOptimizer(self.vred, self.body, config)
        self.config = config
        self.timing.prior, self.timing.max_s = config.timing_prior, config.timing_max_s
        self.timing.hold_s, self.timing.taper_s = config.grasp_hold_s, config.timing_taper_s

    def reset(self) -> None:
        """Forget the warm start, the last prediction and the person's timing (a new timeline)."""
        self._delta = self._jacobian = None
        self._previous = None
        self.timing.reset()

    def warm_up(self, q: np.ndarray, links: np.ndarray, poses: dict[str, np.ndarray]) -> None:
        """A conditioned and an unconditioned cycle on a synthetic window (``warm_up_window``);
        the warm start is cleared afterwards."""
        goal = links[-1, WRIST] + np.array([0.3, 0.0, 0.0])
        # A synthetic gaze window: looking along x from the eyes' last position.
        gaze = np.tile([1.0, 0.0, 0.0], (GAZE_HISTORY, 1))
        eyes = np.repeat(links[-1:, HISTORY_LINKS.index("eyes")], GAZE_HISTORY, 0)
        self.time_to_contact(links, q, goal, carrying=False)
        if self.contact_gaze is not None:
            self.time_to_contact(links, q, goal, False, gaze, eyes)
        if self.contact_gate is not None:
            gated_time_to_contact(self.contact_gate, links, goal, q[-1, 5], False)
        if self.contact_gate_gaze is not None:
            gated_time_to_contact(self.contact_gate_gaze, links, goal, q[-1, 5], False, gaze, eyes)
        stance = self.stance(links, q, goal, carrying=False)
        for _ in range(2):      # TorchScript optimises a function on its second call
            self.step(q, goal, self.optimizer.horizon, stance)
            self.step(q, None, gaze=gaze, gaze_eyes=eyes)
            if self.path_model_plain is not None:
                self.step(q, None)                      # the path model for windows without gaze
        self._delta = self._jacobian = None
        self.budget_cuts = 0

    def stance(self, links: np.ndarray, q_window: np.ndarray, goal_world: np.ndarray, carrying: bool
               ) -> np.ndarray | None:
        """Where the base (x, y, world) will be when the hand reaches ``goal_world``; None without
        a scene or with the stance term off (alpha3 = 0)."""
        if self.stance_model is None or self.optimizer.alpha3 == 0:
            return None
        return predict_stance(self.stance_model, self.scene, links, goal_world, q_window[-1, 5], carrying)

    def time_to_contact(self, links: np.ndarray, q_window: np.ndarray, goal_world: np.ndarray,
                        carrying: bool, gaze: np.ndarray | None = None, gaze_eyes: np.ndarray | None = None) -> float:
        """Expected seconds until the right wrist reaches ``goal_world`` (capped at the model's cap);
        with the window's ``gaze`` (and ``gaze_eyes``), the plain model that reads it where the
        models folder has one (``PLAIN_GAZE_FILE``)."""
        if gaze is not None and self.contact_gaze is not None:
            return time_to_contact(self.contact_gaze, links, goal_world, q_window[-1, 5], carrying, gaze, gaze_eyes)
        return time_to_contact(self.contact, links, goal_world, q_window[-1, 5], carrying)

    def dwell_steps(self, kind: str, step: int | None = None, tau_s: float | None = None) -> tuple[int, int]:
        """How many steps the prediction dwells at a goal of ``kind`` before and after its goal
        step (``dwell_at_goal``): a grasp ``grasp_dwell_s`` (at most ``grasp_hold_s``) before,
        a placement ``place_dwell_s`` before and ``place_dwell_after_s`` after. With the goal
        ``step`` and the time to contact ``tau_s`` it set: where the horizon cut that step short
        (the contact expected after it, in the slack), the wrist arrives no sooner than it would
        have before the uncut step, and the re-timing is cut to what fits (``dwell_cut``)."""
        c = self.config
        if kind == GRASP:
            before, after = int(round(min(c.grasp_dwell_s, c.grasp_hold_s) / STEP_S)), 0
        else:
            before, after = int(round(c.place_dwell_s / STEP_S)), int(round(c.place_dwell_after_s / STEP_S))
        if step is not None and tau_s is not None:
            before = dwell_cut(step, min(before, max(0, step - (self.uncut_step(tau_s, kind) - before))))
        return before, after

    def uncut_step(self, tau_s: float, kind: str = PLACE) -> int:
        """The step a contact of ``kind`` ``tau_s`` ahead has its goal on, before the horizon
        cuts it (``goal_step``): a grasp's ``grasp_hold_s`` later."""
        return int(round((tau_s + (self.config.grasp_hold_s if kind == GRASP else 0.0)) / STEP_S))

    def goal_step(self, tau_s: float, kind: str = PLACE) -> int | None:
        """The horizon step (1..T) for a contact ``tau_s`` ahead, or None (see
        ``contact_model.goal_step``). A grasp goal goes ``grasp_hold_s`` later: the hand holds
        the object that long before it moves it, and the goal is where the wrist is until then.
        So a grasp whose contact is happening now still has its hold ahead and conditions the
        prediction (the wrist stays at the object), where a placement happening now does not."""
        if kind != GRASP:
            return goal_step(tau_s, self.optimizer.horizon, self.config.contact_slack_s)
        if goal_step(max(tau_s, STEP_S), self.optimizer.horizon, self.config.contact_slack_s) is None:
            return None                                     # beyond the horizon and its slack
        step = self.uncut_step(tau_s, GRASP)
        return min(self.optimizer.horizon, step) if step >= 1 else None

    def arrival_point(self, goal: Goal, wrist: np.ndarray, tau_s: float, exact_goal: bool = False
                      ) -> tuple[np.ndarray, float]:
        """The wrist goal of a cycle and the share of the wrist's own position in it: a grasp
        goal less than ``arrival_blend_s`` from its contact moves towards the wrist, all the way
        at the contact (the hand is at the object and holds it there). ``exact_goal``: the point
        is the truth (the bag evaluation's attribution), used as it is."""
        if exact_goal or goal.kind != GRASP:
            return goal.point, 0.0
        return self.towards_wrist(goal.point, wrist, tau_s, self.config.arrival_blend_s)

    @staticmethod
    def towards_wrist(point: np.ndarray, wrist: np.ndarray, tau_s: float, blend_s: float) -> tuple[np.ndarray, float]:
        """``point`` moved towards ``wrist`` for a contact ``tau_s`` ahead: none of the way from
        ``blend_s`` on, all of it at the contact (linear in between); and the share moved."""
        if blend_s <= 0 or tau_s >= blend_s:
            return point, 0.0
        share = 1.0 - max(tau_s, 0.0) / blend_s
        return (1.0 - share) * np.asarray(point) + share * np.asarray(wrist), share

    def place_arrival_point(self, point: np.ndarray, wrist: np.ndarray, tau_s: float) -> tuple[np.ndarray, float]:
        """A placement's wrist goal (after its turn) within ``place_arrival_s`` of the contact,
        moved towards where the wrist is now (``towards_wrist``): the hand slows into its place
        (``place_dwell_s``), so that close to the contact the wrist says where the object goes
        down better than the place model's point."""
        return self.towards_wrist(point, wrist, tau_s, self.config.place_arrival_s)

    def _held_offset(self, window: Window) -> np.ndarray | None:
        """The wrist's offset from the carried object now (world), the object found in the window
        as the place cycle finds it (``carried_object``; over topics the goal is a point only);
        None without one or without a scene."""
        if self.scene is None:
            return None
        wrist = np.asarray(window.links[-1, WRIST], dtype=float)
        held = carried_object(self.scene, window.poses, wrist, window.track)
        return None if held is None else wrist - np.asarray(window.poses[held][:3], dtype=float)

    def prediction_turn(self, window: Window, tau_s: float) -> float | None:
        """``place_turn`` of the heading change that the previous cycle's prediction has at the
        expected arrival, ``tau_s`` ahead; None without a prediction of the last
        ``TURN_PREVIOUS_S`` or with ``place_turn`` 0."""
        if (self.config.place_turn <= 0 or self._previous is None
                or not 0.0 < window.stamp - self._previous[0] <= TURN_PREVIOUS_S):
            return None
        stamp, future = self._previous
        k = int(np.clip(round((window.stamp + tau_s - stamp) / STEP_S) - 1, 0, len(future) - 1))
        return self.config.place_turn * float(wrap_angle(future[k, 5] - window.q[-1, 5]))

    def facing_turn(self, window: Window, place: np.ndarray, stance: np.ndarray, tau_s: float) -> float | None:
        """The heading change to facing the place point ``place`` from ``stance`` with the point
        ``place_lateral_m`` to the right (``stance_model.facing_turn``), by the share of it that
        ``tau_s`` before the contact still lies ahead (``GoalConfig.place_face_share``); None
        where that share is none."""
        return facing_turn(float(window.q[-1, 5]), place, stance, self.config.place_lateral_m,
                           self.config.place_face_share(tau_s))

    def turned_place_goal(self, point: np.ndarray, window: Window, tau_s: float,
                          stance: np.ndarray | None = None) -> np.ndarray:
        """A placement's wrist goal (the place point plus the wrist's offset from the carried object
        now) with that offset turned about the vertical to the heading at the arrival, ``tau_s``
        ahead: the object is rigid in the hand and turns with the body, so where the person still
        turns before putting it down the offset at the arrival is not today's. ``place_heading``
        says where that heading comes from: the previous prediction (``prediction_turn``), facing
        the place point from ``stance`` (``facing_turn``), or the mean of the two turns (both; one
        of them where the other has none). Without a carried object, or without either turn, the
        goal stays as it is."""
        offset = self._held_offset(window)
        if offset is None:
            return point
        heading = self.config.place_heading
        place = np.asarray(point, dtype=float) - offset
        turns = []
        if heading in ("prediction", "both"):
            turns.append(self.prediction_turn(window, tau_s))
        if heading in ("stance", "both") and stance is not None:
            turns.append(self.facing_turn(window, place, stance, tau_s))
        turns = [t for t in turns if t is not None]
        if not turns:
            return point
        turn = float(np.mean(turns))
        return place + point_to_world(offset[None], np.array([[0.0, 0.0, turn]]))[0]

    def run(self, window: Window, goal: Goal | None, contact_s: float | None = None,
            exact_goal: bool = False) -> PredictorOutput:
        """The cycle on one window with the goal the board gave (or None). ``contact_s``: a time
        to contact to use instead of the models' (the bag evaluation's attribution rows: what the
        estimated time costs); ``exact_goal``: the goal point is the truth (the attribution's
        other row), not moved towards the arriving wrist (``arrival_point``)."""
        q, links = window.q, window.links
        if contact_s is None:
            self.timing.observe(window)                  # the contacts the object tracks show
        if self.config.max_iterations == 0:
            goal = None
        tau, step_tau, step, stance, gated, gate_name, plain_name = None, None, None, None, None, "none", "none"
        stance_from = "none"
        correction, free, released, turned_m = 0.0, None, 0.0, 0.0
        if goal is not None and contact_s is not None:
            tau = step_tau = float(contact_s)
            step = self.goal_step(tau, goal.kind)
            gate_name = plain_name = "given"
        elif goal is not None:
            # When will the hand get there? Beyond the horizon (or right now) the goal is left out.
            # Both models' times less the person's own timing correction (``ContactTiming``),
            # tapered to none at the contact by the plain model's time (``timing_taper_s``).
            model_tau = self.time_to_contact(links, q, goal.point, goal.kind == PLACE, window.gaze,
                                             window.gaze_eyes)
            correction = self.timing.correction(goal.kind, model_tau)
            tau = step_tau = model_tau - correction
            plain_name = "with gaze" if window.gaze is not None and self.contact_gaze is not None else "without gaze"
            step = self.goal_step(tau, goal.kind)
            use_gaze = window.gaze is not None and self.contact_gate_gaze is not None
            gate = self.contact_gate_gaze if use_gaze else self.contact_gate
            if step is not None and gate is not None:
                # The step from the gated model, where it takes the goal for the coming contact.
                gate_name = "with gaze" if use_gaze else "without gaze"
                gated = gated_time_to_contact(gate, links, goal.point, q[-1, 5], goal.kind == PLACE,
                                              window.gaze, window.gaze_eyes)
                gated_tau = gated[0] - correction
                gated_step = self.goal_step(gated_tau, goal.kind) if gated[1] >= GATE_MIN_P else None
                if gated_step is not None:
                    step, step_tau, model_tau = gated_step, gated_tau, gated[0]
            self.timing.record(window.stamp, goal.kind, model_tau, goal.point)
        point, arrival = (None, 0.0)
        if step is not None:
            point, arrival = self.arrival_point(goal, links[-1, WRIST], step_tau, exact_goal)
            place_goal = goal.kind == PLACE and not exact_goal
            unturned = point
            if place_goal and self.config.place_heading != "stance":
                point = self.turned_place_goal(point, window, step_tau)    # the previous prediction's turn
            # And where will the person stand then? (A grasp happening now, in its hold: where
            # they stand now; the stance model's answer would add only its error.)
            if step_tau >= STEP_S / 2:
                stance = self.stance(links, q, point, carrying=goal.kind == PLACE)
            if place_goal and self.config.place_heading != "prediction" and stance is not None:
                point = self.turned_place_goal(unturned, window, step_tau, stance)
            turned_m = float(np.linalg.norm(np.asarray(point) - np.asarray(unturned)))
            if place_goal:
                point, arrival = self.place_arrival_point(point, links[-1, WRIST], step_tau)
            late = step_tau - self.optimizer.horizon * STEP_S
            released = self.slack_release_share(late)
            on_the_way = stance is not None and late > 0 and self.config.slack_path_base > 0
            if on_the_way or released > 0:
                # A contact after the horizon: the unconditioned prediction says where the person
                # is on the way there when the horizon ends (one pass for both of its uses).
                free = self.free_world(window)
            if stance is not None and late > 0:
                stance, stance_from = self.on_the_way(stance, step_tau, free), "on the way (contact after the horizon)"
            elif stance is not None:
                stance_from = "the stance at the contact"
        used = step is not None
        dwell = self.dwell_steps(goal.kind, step, step_tau) if used else (0, 0)
        pred = self.step(q, point, step, stance, window.gaze, window.gaze_eyes, dwell)
        if released > 0:
            pred.future = blend_states(pred.future, free, released)
        self._previous = (window.stamp, pred.future)
        self.budget_cuts += pred.cut
        plain = "the path model's base path" if pred.path else "unconditioned network prediction"
        if used:
            message = f"conditioned on the {goal.kind} goal at step {step}"
            if released > 0:
                message += (f", {100 * released:.0f} % gone over to the unconditioned prediction "
                            f"(contact expected {step_tau:.2f} s ahead, after the horizon)")
        elif tau is not None and tau < 0.05:
            message = f"the hand is at the goal now: {plain}"
        elif tau is not None:
            message = f"goal contact expected in {tau:.2f} s, outside the horizon: {plain}"
        elif self.config.max_iterations == 0:
            message = f"max_iterations is 0: {plain}"
        else:
            message = f"no fresh goal: {plain}"
        values = {"optimiser iterations": pred.iterations, "optimiser cost": round(pred.objective, 6),
                  "goal": goal.kind if used else "none",
                  "path model": ("on, trained without gaze" if pred.path_plain else "on") if pred.path else "off",
                  "time to contact s": "none" if tau is None else round(tau, 3), "goal step": step or 0,
                  "goal moved to the arriving wrist": round(arrival, 3),
                  "placement heading from": self.config.place_heading,
                  "wrist goal moved by the turn of the offset m": round(turned_m, 3),
                  "wrist held at the goal, steps before and after the goal step": f"{dwell[0]}, {dwell[1]}",
                  "time to contact model": plain_name,
                  "timing correction s": round(correction, 3),
                  "contacts learnt from": sum(len(m) for m in self.timing.misses.values()),
                  "gated time to contact s": "none" if gated is None else round(gated[0], 3),
                  "gated time to contact model": gate_name,
                  "goal is the coming contact p": "none" if gated is None else round(gated[1], 3),
                  "stance": "none" if stance is None else f"{stance[0]:.2f}, {stance[1]:.2f}",
                  "stance is": stance_from,
                  "gone over to the unconditioned (contact after the horizon)": round(released, 3),
                  "solves cut by the time budget": self.budget_cuts}
        return PredictorOutput(pred, goal, used, step_tau, step, stance, message, values)

    def on_the_way(self, stance: np.ndarray, tau_s: float, free: np.ndarray) -> np.ndarray:
        """The base's target (x, y, world) on the horizon's last step for a contact expected
        ``tau_s`` ahead, after the horizon: from ``stance`` (the stance model's, at the contact)
        towards the base of ``free`` (the unconditioned world prediction, ``free_world``) on that
        step, the further the later the contact (none of the way at the horizon,
        ``slack_path_base`` of it from the horizon plus ``contact_slack_s`` on). The person is
        still walking there when the horizon ends; pinning the base to the stance at the contact
        pulls the whole body ahead of time, and the network with the path model says where it is
        by then."""
        late = tau_s - self.optimizer.horizon * STEP_S
        slack = self.config.contact_slack_s
        share = self.config.slack_path_base * (min(1.0, late / slack) if slack > 0 else 1.0)
        if share <= 0:
            return stance
        return (1.0 - share) * np.asarray(stance, dtype=float) + share * free[-1, :2].astype(float)

    def slack_release_share(self, late_s: float) -> float:
        """How far a prediction whose contact is expected ``late_s`` after the horizon goes over
        to the unconditioned one: none up to ``slack_release_after_s``, then linearly to
        ``slack_release`` at the end of the slack (``contact_slack_s``); 0 within the horizon.
        The later the contact is expected, the likelier it comes after the horizon, where a wrist
        held at the goal on the last step pulls the body ahead of where it is then."""
        after, slack = self.config.slack_release_after_s, self.config.contact_slack_s
        if late_s <= after or self.config.slack_release <= 0 or slack <= after:
            return 0.0
        return self.config.slack_release * min(1.0, (late_s - after) / (slack - after))

    def free_world(self, window: Window) -> np.ndarray:
        """The unconditioned world prediction (T, 66) on ``window``: the network's, its base path
        corrected by the path model where there is one (what ``step`` gives without a goal),
        without touching the warm start."""
        ref, local, hist = local_window(window.q)
        path_model, _ = self.path_model_for(window.gaze)
        free = self.unconditioned(hist, local, ref, path_model, window.gaze, window.gaze_eyes)
        return to_world(free[None], ref)[0]

    def path_model_for(self, gaze: np.ndarray | None):
        """(path model, whether it is the one trained without gaze) for a window with or without
        ``gaze``; the model is None where the folder has none (or there is no scene)."""
        plain = gaze is None and self.path_model_plain is not None
        return (self.path_model_plain if plain else self.path_model), plain

    def unconditioned(self, hist: torch.Tensor, local: np.ndarray, ref: np.ndarray, path_model,
                      gaze: np.ndarray | None, gaze_eyes: np.ndarray | None) -> np.ndarray:
        """The local prediction without a goal: the network's, its base path corrected by the
        path model (``path_weight``) where there is one."""
        future = self.optimizer.predict(hist).numpy()
        if path_model is not None and self.config.path_weight > 0:
            correction = predict_path(path_model, self.scene, local, future, ref[0], gaze, gaze_eyes)
            future = apply_path(future, self.config.path_weight * correction)
        return future

    def step(self, q_window: np.ndarray, goal_world: np.ndarray | None, goal_step: int | None = None,
             stance_world: np.ndarray | None = None, gaze: np.ndarray | None = None,
             gaze_eyes: np.ndarray | None = None, dwell: tuple[int, int] = (0, 0)) -> Prediction:
        """One solve; ``goal_step`` (1..T, default T) is the step the goal applies to, and
        ``stance_world`` (base x, y at that step, from ``stance``) the base's target there;
        ``dwell`` (steps before, after the goal step) re-times the solved path to hold the goal
        (``dwell_at_goal``).
        Without a goal: the network's prediction, its base path corrected by the path model
        where there is one (``gaze``, ``gaze_eyes`` (40, 3): the window's eye gaze, when there
        is a stream), and the warm start is cleared."""
        ref, local, hist = local_window(q_window)
        path_model, plain = self.path_model_for(gaze)
        if goal_world is None:
            t0 = time.perf_counter()
            self._delta = self._jacobian = None
            path = path_model is not None and self.config.path_weight > 0
            future = self.unconditioned(hist, local, ref, path_model, gaze, gaze_eyes)
            return Prediction(to_world(future[None], ref)[0], False, None, 0.0, 0, time.perf_counter() - t0,
                              path=path, path_plain=path and plain)
        goal = point_to_local(torch.from_numpy(np.asarray(goal_world, dtype=np.float32)[None]),
                              torch.from_numpy(ref).float())[0]
        warm = None
        if self._delta is not None:
            # The previous controls, one step on (the last step repeated).
            warm = torch.cat([self._delta[1:], self._delta[-1:]])
        step = self.optimizer.horizon if goal_step is None else goal_step
        stance = None
        if stance_world is not None and self.optimizer.alpha3 > 0:
            b = np.array([[stance_world[0], stance_world[1], 0.0]], dtype=np.float32)
            stance = point_to_local(torch.from_numpy(b), torch.from_numpy(ref).float())[0, :2]
        res = self.optimizer.solve_fast(hist, goal, warm, self.config.max_iterations, step=step,
                                        budget_s=self.budget_s, stance=stance, jacobian0=self._jacobian)
        self._delta = res.delta
        # The last linearisation, for the next cycle's first update (no adjoint pass where it fits).
        self._jacobian = None if res.jacobian is None else (res.index, res.jacobian)
        future = dwell_at_goal(res.future.numpy(), local[-1], step, *dwell)
        path = path_model is not None and self.config.path_after_goal > 0 and step < len(future)
        if path:
            # After the goal step nothing holds the body: the path model corrects the base from
            # there on, reading the solved prediction (the warm start keeps the solver's own).
            correction = predict_path(path_model, self.scene, local, future, ref[0], gaze, gaze_eyes)
            future = apply_path(future, self.config.path_after_goal * correction, after=step)
        release = int(round(self.config.goal_release_s / STEP_S))
        start = step + int(round(self.config.goal_release_after_s / STEP_S))
        if release > 0 and start < len(future):
            future = release_goal(future, self.unconditioned(hist, local, ref, path_model, gaze, gaze_eyes),
                                  start, release)
        return Prediction(to_world(future[None], ref)[0], True, step, res.objective, res.iterations,
                          res.seconds, res.cut, path=path, path_plain=path and plain)
