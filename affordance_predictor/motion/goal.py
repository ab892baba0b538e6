"""Goal-conditioned prediction: controls delta bend the VRED rollout so the right wrist
reaches a goal p* at step k of the horizon (by default its end, k = T):

    J(delta) = alpha1 * sum_t w_t ||delta_t||^2 + alpha2 * ||FK_rWrist(x_k(delta)) - p*||^2

with per-step weights w_t (``controls``): "uniform" (w_t = 1, the paper's loss) or "ramp"
(w_t = (T + 1) / 2t, the default). Both have mean(1/w_t) = 1, the same total room to bend, but
the ramp makes late controls cheap: the bend grows over the horizon, and the first steps,
where the network alone is most accurate, stay close to it. On the training people (Table III
protocol, 810 events) the ramp lowered the body error at every horizon from 750 ms on (1500
ms: 0.950 -> 0.940 m; placements 1.161 -> 1.129 m), the wrist error staying level.

Online, k is the expected contact step from the time-to-contact model (``contact.py``).

Two solvers on the same objective:

* ``solve_lbfgs``: the straightforward reference, ``torch.optim.LBFGS`` with strong-Wolfe line
  search over all of delta (T x 66), cold start.
* ``solve_fast``: Levenberg-Marquardt with the Gauss-Newton model of the wrist. The goal term
  depends on delta only through the 3-D wrist position, so w(delta) ~ w_k + G (delta - delta_k)
  with G = dw/d delta (3 x T*66: Pinocchio's wrist Jacobian at x_k seeds the decoder's
  hand-written adjoint pass, ``VRED.adjoint``), and the damped least squares (damping
  mu ||delta - delta_k||_W^2) has a closed form through a 3 x 3 system. G is reused for a few
  updates (Newton-chord, one forward pass each), corrected after each by a Broyden rank-one
  update from the wrist motion it produced. Each update tries two dampings in one batched
  forward pass (a batch of two costs about 1.1 of one); an update is kept only when it lowers
  the true objective, and the damping follows the ratio of actual to predicted decrease
  (Nielsen's rule). The solve stops when a fresh linearisation predicts little left to gain,
  or when the chord model does and its last update gained what it predicted (within
  ``RHO_TRUST``): most solves then end without the adjoint pass that only confirmed it (on
  ``bench_goal``'s 200 cycles, 1.6 adjoint passes per solve instead of 2.6, median objective
  2.0e-5 for both). Warm-starts from the previous cycle's delta, or from delta = 0 when that
  is better, and from the previous cycle's last G (``jacobian0``): a control's effect on the
  wrist depends mostly on how many steps before the goal it acts, so G is read at equal lags
  (``align_jacobian``), and a fresh adjoint pass follows only when an update from it fails or
  gains clearly other than it predicted (on 400 consecutive cycles of the held-out people, 8 runs
  of 50 with the stance: 0.6 adjoint passes per solve instead of 1.3). The network's passes
  run in C where the extension is built (``kernels.py``).

  The damping matters: the network answers large bends nonlinearly, and the previous cycle's
  controls often fit the next history badly (in the benchmark, their median objective on the
  next history is about 250 x the median a solve ends at). Undamped steps from there overshoot; with only step halving, a fast path
  of one linearisation and five chord updates ended within 1 % of the reference in 86 % of
  the benchmark's cycles, this one in all of them (``benchmarks/bench_goal.py``).
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field, fields, replace

import numpy as np
import torch

from ..body import TorchFK
from .model import VRED

CONTROL_PROFILES = ("uniform", "ramp")
#: Where a placement's heading at the arrival comes from (``place_heading``).
PLACE_HEADINGS = ("stance", "prediction", "both")
CHORD_STEPS = 2              # accepted updates per linearisation
RTOL = 0.5                   # stop when a fresh linearisation predicts < RTOL x objective left
MU_START = 0.1               # the fast path's first Levenberg-Marquardt damping (x alpha1)
MU_MIN = 0.01                # the second damping of an update is at least this
MU_DOWN = 0.7                # the most it shrinks after a good step (Nielsen's rule, floored)
MU_UP = 4.0                  # the second damping of each update is MU_UP^2 x the first; after a
                             # rejected update the first becomes MU_UP x that second one
MU_MAX = 1e8                 # the damping at which it gives up a linearisation
RHO_TRUST = 0.25             # a chord model whose last update gained (1 +- this) x what it predicted
                             # is trusted for the stop test, as a fresh linearisation is


def _setting(default, description: str, *, low: float | None = None, above: float | None = None,
             high: float | None = None, choices=None):
    """A setting: its default, description and allowed values (``low`` <= v, ``above`` < v,
    v <= ``high``, or one of ``choices``)."""
    return field(default=default, metadata={"description": description, "low": low, "above": above,
                                            "high": high, "choices": choices})


@dataclass(frozen=True)
class GoalConfig:
    """Everything that decides the predictor's goal solve, checked on construction. The
    predictor node's parameters (names, defaults, descriptions, checks), the shipped parameter
    file, the bag evaluation, Table III and ``bench_goal`` are all built from it: a new setting
    is one field here."""

    alpha1: float = _setting(1.0, "weight of ||delta||^2 (stay close to the network's prediction)", low=0.0,
                             high=1e4)
    alpha2: float = _setting(30.0, "weight of the squared wrist-to-goal distance at the goal step (> 0)", above=0.0,
                             high=1e4)
    alpha3: float = _setting(30.0, "weight of the squared distance of the base (x, y) from where the stance model "
                                   "expects the person to stand at the goal step (0 = the wrist goal alone, the "
                                   "paper's objective)", low=0.0, high=1e4)
    controls: str = _setting("ramp", "weights of ||delta_t||^2 over the horizon: ramp (late controls cheap, the "
                                     "bend grows towards the goal) or uniform (the paper's ||delta||^2)",
                             choices=CONTROL_PROFILES)
    max_iterations: int = _setting(4, "most Gauss-Newton linearisations (adjoint passes) per cycle "
                                      "(0 = never condition on goals)", low=0, high=100)
    goal_timeout_s: float = _setting(0.5, "a goal older than this (by its stamp) is not used", above=0.0,
                                   high=10.0)
    solve_budget_ms: float = _setting(20.0, "time budget of one goal solve: the optimiser's updates stop after it "
                                            "and the best controls so far are used (0 = no budget; not applied "
                                            "with use_sim_time or offline)", low=0.0, high=1000.0)
    tolerance_m: float = _setting(0.005, "the solve also stops once what is left to gain is below the cost of missing "
                                       "the wrist goal by this much, alpha2 * tolerance_m^2 (the goals themselves are "
                                       "off by centimetres; 0 = the relative test alone)", low=0.0, high=0.1)
    path_weight: float = _setting(1.0, "share of the path model's correction of the base (x, y, heading) applied to "
                                       "a prediction that no goal conditions (0 = the network's own path; needs a "
                                       "motion_path.pt and the scene)", low=0.0, high=1.0)
    path_after_goal: float = _setting(1.0, "share of the path model's correction of the base applied after the "
                                           "goal step of a conditioned prediction, where the goal no longer holds "
                                           "the body (0 = the solved path; needs a motion_path.pt and the scene)",
                                      low=0.0, high=1.0)
    goal_release_s: float = _setting(0.5, "after the goal step of a conditioned prediction it goes over to the "
                                          "unconditioned one (the network's with the path model's base) linearly "
                                          "within this time: the goal says where the hand is at the contact, not "
                                          "where the body goes after it (0 = the solved path to the end)",
                                     low=0.0, high=1.5)
    goal_release_after_s: float = _setting(0.25, "with goal_release_s, the solved path is kept this long after the "
                                                 "goal step before the release begins (the expected contact "
                                                 "may come late)", low=0.0, high=1.5)
    grasp_hold_s: float = _setting(0.25, "a grasp goal goes this much after the expected contact: the hand holds the "
                                         "object before it moves it (0.25 s, the median on the generated training "
                                         "people), so the wrist stays at the object until the object moves",
                                   low=0.0, high=1.0)
    arrival_blend_s: float = _setting(0.25, "within this time of a grasp contact the wrist goal moves from the grasp "
                                            "model's point to where the wrist is now, linearly in the time to "
                                            "contact: the hand arriving at the object says where it grasps better "
                                            "than the model's centimetres (0 = the model's point to the end)",
                                      low=0.0, high=2.0)
    place_arrival_s: float = _setting(0.4, "within this time of a placement the wrist goal (the place point plus the "
                                           "wrist's offset from the carried object, turned) moves to where the wrist "
                                           "is now, linearly in the time to contact: the hand slowing into its place "
                                           "says where it puts the object down better than the place model's "
                                           "centimetres (on the generated training people the wrist is 0.8 cm from "
                                           "its place 0.1 s before the contact and 13 cm 0.3 s before, median; the "
                                           "place point is off by 4-5 cm there; 0 = the model's point to the end)",
                                      low=0.0, high=2.0)
    grasp_dwell_s: float = _setting(0.25, "a grasp's prediction has the wrist arrive at its goal this long before the "
                                          "goal step and wait there, the whole body with it (at most grasp_hold_s: "
                                          "the goal step lies that long after the expected contact, and through the "
                                          "hold the hand is at the object); the last steps of the way there are "
                                          "re-timed to arrive sooner, so a contact that comes sooner than expected "
                                          "finds the wrist there (0 = the solved path as it is, the wrist passing "
                                          "the goal at the goal step)", low=0.0, high=1.0)
    place_dwell_s: float = _setting(0.15, "a placement's prediction has the wrist arrive at its goal this long before "
                                          "the goal step and hold it there, the whole body with it, the last steps of "
                                          "the way re-timed to arrive sooner: the hand slows into the contact (on the "
                                          "generated training people the wrist is within 1 cm of its place at the "
                                          "contact from 0.1 s before it and 2.3 cm 0.15 s before, median), and the "
                                          "expected time runs late before placements, so a contact that comes sooner "
                                          "finds the wrist there (0 = as solved)", low=0.0, high=1.0)
    place_dwell_after_s: float = _setting(0.0, "a placement's prediction also holds the wrist (and the whole body) at the "
                                               "goal this long after the goal step, the path after it delayed by as "
                                               "much: the hand rests while it lets go (0 = no hold after)",
                                          low=0.0, high=1.0)
    place_turn: float = _setting(1.0, "share of the heading change that the previous prediction expects by a "
                                      "placement turning the wrist's offset from the carried object in the "
                                      "placement's wrist goal (the object turns with the body; 0 = the offset as "
                                      "it is now)", low=0.0, high=1.0)
    place_heading: str = _setting("both", "the heading at a placement that turns the wrist's offset from the carried "
                                          "object in its wrist goal: prediction (the previous prediction's, by "
                                          "place_turn), stance (facing the place point from the stance model's "
                                          "stance, the point place_lateral_m to the right of the heading line) or "
                                          "both (the mean of the two turns; the stance's alone without a previous "
                                          "prediction)", choices=PLACE_HEADINGS)
    place_lateral_m: float = _setting(0.12, "with place_heading stance or both, how far to the right of the heading line the "
                                            "place point lies at the placement (0.12 m, the median on the generated "
                                            "training people)", low=-0.5, high=0.5)
    place_face_after_s: float = _setting(0.5, "with place_heading stance or both, a placement expected this soon or sooner "
                                              "keeps the offset as it is now (the turn is over by then); the turn is "
                                              "taken in full from place_face_after_s + place_face_ramp_s, linearly "
                                              "in the time to contact between", low=0.0, high=5.0)
    place_face_ramp_s: float = _setting(0.75, "with place_heading stance or both, the time over which the share of the turn "
                                              "grows from none to all (0 = at once)", low=0.0, high=5.0)
    contact_slack_s: float = _setting(0.5, "a contact expected up to this long after the horizon still puts the "
                                           "goal on the last step; later contacts leave the prediction "
                                           "unconditioned", low=0.0, high=5.0)
    slack_path_base: float = _setting(1.0, "a contact expected after the horizon (within contact_slack_s) puts the "
                                           "goal on the last step, where the person is still on the way: the "
                                           "base's target there moves from the stance model's stance at the contact "
                                           "towards the unconditioned prediction's base on that step (the network's, "
                                           "with the path model's correction), the further the later the contact: "
                                           "none of the way at the horizon, this share of it at the end of the slack "
                                           "(0 = the stance at the contact)", low=0.0, high=1.0)
    slack_release: float = _setting(1.0, "a contact expected after the horizon (within contact_slack_s) puts the goal on "
                                         "the last step, though the later it is expected the likelier it comes after "
                                         "the horizon: the prediction goes over to the unconditioned one (the "
                                         "network's, with the path model's base), none of the way for a contact up to "
                                         "slack_release_after_s after the horizon, this share of it at the end of the "
                                         "slack (0 = the solved prediction)", low=0.0, high=1.0)
    slack_release_after_s: float = _setting(0.3, "with slack_release, a contact expected up to this long after the "
                                                 "horizon keeps the solved prediction whole (the time to contact is "
                                                 "off by a few tenths of a second there)", low=0.0, high=5.0)
    timing_max_s: float = _setting(0.3, "largest correction of the time-to-contact models by the person's own timing, "
                                        "learnt from the contacts the object tracks showed so far (the mean miss "
                                        "per kind of contact against the models' own target, the hand's arrival; "
                                        "0 = off, the models' times as they are)", low=0.0, high=2.0)
    timing_taper_s: float = _setting(1.0, "the person's timing correction is taken in full off a model time of at least "
                                          "this long and in proportion to the time below it, none at the contact: "
                                          "there the models see the hand at the object, and the whole shift would put "
                                          "the goal step where the hand cannot be yet (0 = in full at every time)",
                                     low=0.0, high=5.0)
    timing_prior: float = _setting(2.0, "the person's timing correction is shrunk towards none as if this many "
                                        "more contacts had shown no miss (how little one contact is trusted)",
                                   low=0.0, high=100.0)

    def place_face_share(self, tau_s: float) -> float:
        """The share of the turn to the placement's heading taken ``tau_s`` before it
        (``place_face_after_s``, ``place_face_ramp_s``)."""
        late = tau_s - self.place_face_after_s
        if late <= 0.0:
            return 0.0
        return 1.0 if self.place_face_ramp_s <= 0.0 else min(1.0, late / self.place_face_ramp_s)

    def __post_init__(self):
        for f in fields(self):
            reason = self.check(f.name, getattr(self, f.name))
            if reason is not None:
                raise ValueError(reason)

    @classmethod
    def parameters(cls) -> dict[str, tuple]:
        """name -> (default, description) of every setting, as the node declares them."""
        return {f.name: (f.default, f.metadata["description"]) for f in fields(cls)}

    @classmethod
    def check(cls, name: str, value) -> str | None:
        """Why ``value`` is not a valid ``name`` setting, or None. An integer is taken for a float."""
        f = {f.name: f for f in fields(cls)}[name]
        kind = type(f.default)
        if isinstance(value, bool) or not (isinstance(value, kind) or (kind is float and isinstance(value, int))):
            want = {float: "a number", int: "an integer", str: "a string"}[kind]
            return f"{name} must be {want}, not {value!r}"
        m = f.metadata
        if m["choices"] is not None and value not in m["choices"]:
            return f"{name} must be one of {m['choices']}, not {value!r}"
        if m["above"] is not None and not value > m["above"]:
            return f"{name} must be > {m['above']:g}" + (" (the goal's weight)" if name == "alpha2" else "")
        if m["low"] is not None and not value >= m["low"]:
            return f"{name} must be >= {m['low']:g}" + (" (0 = no budget)" if name == "solve_budget_ms" else "")
        if m["high"] is not None and not value <= m["high"]:
            return f"{name} must be <= {m['high']:g}"
        return None

    @classmethod
    def ranges(cls) -> dict[str, tuple[float, float]]:
        """name -> (lowest, highest) allowed value of every numeric setting (a strict lower
        bound, ``above``, is given as its value: the node's parameter descriptors hold inclusive
        ranges, and ``check`` refuses the bound itself)."""
        out = {}
        for f in fields(cls):
            m = f.metadata
            if m["choices"] is None and m["high"] is not None:
                out[f.name] = (m["low"] if m["low"] is not None else m["above"], m["high"])
        return out

    def assign(self, assignments) -> "GoalConfig":
        """A copy with ``NAME=VALUE`` strings applied (command lines: ``--set alpha3=0``)."""
        kinds = {f.name: type(f.default) for f in fields(self)}
        changes = {}
        for item in assignments or ():
            name, sep, text = item.partition("=")
            if not sep or name not in kinds:
                raise ValueError(f"{item!r}: expected NAME=VALUE with NAME one of {sorted(kinds)}")
            try:
                changes[name] = kinds[name](text)
            except ValueError as exc:
                raise ValueError(f"{item!r}: {name} takes {kinds[name].__name__} values") from exc
        return self.replace(**changes)

    def replace(self, **changes) -> "GoalConfig":
        """A copy with ``changes`` (checked); integers given for floats become floats."""
        kinds = {f.name: type(f.default) for f in fields(self)}
        unknown = set(changes) - set(kinds)
        if unknown:
            raise ValueError(f"unknown goal settings {sorted(unknown)}; known: {sorted(kinds)}")
        return replace(self, **{k: (float(v) if kinds[k] is float and isinstance(v, int) and not isinstance(v, bool)
                                    else v) for k, v in changes.items()})


#: The defaults, for code that reads one value.
DEFAULTS = GoalConfig()
ALPHA1, ALPHA2, ALPHA3 = DEFAULTS.alpha1, DEFAULTS.alpha2, DEFAULTS.alpha3
CONTROLS, ITERATIONS = DEFAULTS.controls, DEFAULTS.max_iterations


@dataclass
class GoalResult:
    delta: torch.Tensor        # (T, 66)
    future: torch.Tensor       # (T, 66) local states
    objective: float
    wrist: torch.Tensor        # (3,) final wrist (local frame)
    iterations: int
    evaluations: int
    seconds: float
    cut: bool = False          # the time budget ended the updates early
    #: The last linearisation of the wrist (and stance) residual at the goal step, G (m, T*66),
    #: Broyden-corrected by the updates after it, and that goal step's index: the next cycle's
    #: ``solve_fast`` starts from it (``jacobian0``) instead of a fresh adjoint pass.
    jacobian: torch.Tensor | None = None
    index: int | None = None


class GoalOptimizer:
    """The objective and its two solvers for one VRED and body; ``config`` (a ``GoalConfig``,
    default the defaults) gives the weights and the control profile, and keyword overrides
    (``alpha1=0.0``) change single settings."""

    def __init__(self, model: VRED, body, config: GoalConfig | None = None, **overrides):
        config = (config or DEFAULTS).replace(**overrides) if overrides else (config or DEFAULTS)
        self.config = config
        alpha1, alpha2, alpha3, controls = config.alpha1, config.alpha2, config.alpha3, config.controls
        self.model = model.eval()
        for p in self.model.parameters():
            p.requires_grad_(False)
        self.body = body
        self.fk = TorchFK(body, ["rWrist"], dtype=torch.float32)
        self.alpha1, self.alpha2, self.alpha3 = alpha1, alpha2, alpha3
        # The stance term rides on the wrist term's weight: alpha2 ||s (b_k - b*)||^2.
        self._stance_scale = (alpha3 / alpha2) ** 0.5
        self.horizon = model.config.horizon
        self.controls = controls
        t = torch.arange(1, self.horizon + 1, dtype=torch.float32)
        # Per-step weight of ||delta_t||^2; "ramp" makes late controls cheap (the mean of 1/w is 1 in both).
        self.weights = torch.ones(self.horizon) if controls == "uniform" else (self.horizon + 1) / (2.0 * t)
        # The fast path's per-control weights and their inverses, flattened (T*66,), float64.
        d = model.config.state
        self._w_full = np.repeat(self.weights.double().numpy(), d)
        self._w_inv = 1.0 / self._w_full

    def _start(self, history: torch.Tensor):
        """Encoder state and last position/velocity of a (H, 66) local history (no grad)."""
        with torch.no_grad():
            h = self.model.encode(history[None])
        return h, history[-1][None], (history[-1] - history[-2])[None]

    def rollout(self, start, delta: torch.Tensor, steps: int | None = None) -> torch.Tensor:
        """The decoder unrolled with controls ``delta`` (B, T, 66), for ``steps`` steps (default T)."""
        h, last, vel = start
        b = delta.shape[0]
        return self.model.decode(h.expand(b, -1), last.expand(b, -1), vel.expand(b, -1), delta, steps)

    def _index(self, step: int | None) -> int:
        if step is None:
            return self.horizon - 1
        if not 1 <= step <= self.horizon:
            raise ValueError(f"goal step must be in 1..{self.horizon}, got {step}")
        return step - 1

    def wrist(self, future: torch.Tensor, step: int | None = None) -> torch.Tensor:
        return self.fk(future[:, self._index(step)])[:, 0]     # (B, 3)

    def objective(self, delta: torch.Tensor, wrist: torch.Tensor, goal: torch.Tensor) -> torch.Tensor:
        """J for controls (..., T, 66) and the residual vector (..., m) against its target: the
        wrist (m = 3), or the wrist and the scaled stance (m = 5, see ``_target``)."""
        return (self.alpha1 * ((delta ** 2).sum(-1) * self.weights).sum(-1)
                + self.alpha2 * ((wrist - goal) ** 2).sum(-1))

    def _stance_or_none(self, stance: torch.Tensor | None) -> torch.Tensor | None:
        """The stance, or None where its weight alpha3 is 0: the solve is then the wrist goal's
        alone, on the same path (a zero-weighted stance row would change only the rounding)."""
        return None if self.alpha3 == 0 else stance

    def _target(self, goal: torch.Tensor, stance: torch.Tensor | None) -> torch.Tensor:
        """The residual target: the wrist goal (3,), and with a stance b* (2,) also s b*, so that
        alpha2 ||s (b_k - b*)||^2 = alpha3 ||b_k - b*||^2."""
        if stance is None:
            return goal
        return torch.cat([goal, self._stance_scale * stance.to(goal.dtype)])

    def _residual(self, future: torch.Tensor, step: int | None, stance: bool) -> torch.Tensor:
        """(B, T, 66) -> the wrist at the goal step (B, 3), and with ``stance`` the scaled base x, y (B, 5)."""
        w = self.wrist(future, step)
        if not stance:
            return w
        return torch.cat([w, self._stance_scale * future[:, self._index(step), :2]], -1)

    @torch.no_grad()
    def predict(self, history: torch.Tensor) -> torch.Tensor:
        """The unconditioned network prediction (delta = 0): (T, 66)."""
        return self.model(history[None])[0]

    # ------------------------------------------------------------------ reference
    def solve_lbfgs(self, history: torch.Tensor, goal: torch.Tensor, iterations: int = 10,
                    step: int | None = None, stance: torch.Tensor | None = None) -> GoalResult:
        t0 = time.perf_counter()
        stance = self._stance_or_none(stance)
        target = self._target(goal, stance)
        start = self._start(history)
        delta = torch.zeros(1, self.horizon, history.shape[-1], requires_grad=True)
        opt = torch.optim.LBFGS([delta], lr=1.0, max_iter=iterations, line_search_fn="strong_wolfe")
        evals = 0

        def closure():
            nonlocal evals
            evals += 1
            opt.zero_grad()
            loss = self.objective(delta, self._residual(self.rollout(start, delta), step, stance is not None),
                                  target[None])[0]
            loss.backward()
            return loss

        opt.step(closure)
        with torch.no_grad():
            future = self.rollout(start, delta)
            res = self._residual(future, step, stance is not None)
            obj = float(self.objective(delta, res, target[None])[0])
            wrist = res[:, :3]
        state = opt.state[opt._params[0]]
        return GoalResult(delta.detach()[0], future[0], obj, wrist[0], int(state.get("n_iter", 0)), evals,
                          time.perf_counter() - t0)

    # ------------------------------------------------------------------ fast path
    # The fast path keeps its small linear algebra (controls, G, residuals: a few thousand
    # numbers) in float64 numpy arrays: at this size a numpy call costs a third of a torch one,
    # and the solve makes a few hundred of them. Only the network's passes take torch tensors.
    def _residuals(self, states: np.ndarray, stance: bool) -> np.ndarray:
        """Pinocchio FK of the right wrist at B states (B, 66) -> (B, 3), with ``stance`` also the
        scaled base x, y: (B, 5)."""
        w = self.body.positions(states, "rWrist")[:, 0]
        return np.concatenate([w, self._stance_scale * states[:, :2]], -1) if stance else w

    def _residual_jacobian(self, state: np.ndarray, stance: bool) -> np.ndarray:
        """d residual / d state at one state (66,): (3, 66), with ``stance`` (5, 66)."""
        jac = self.body.jacobians(state[None], "rWrist")[0]
        if not stance:
            return jac
        rows = np.zeros((2, jac.shape[1]))
        rows[0, 0] = rows[1, 1] = self._stance_scale           # baseTransX, baseTransY
        return np.concatenate([jac, rows])

    def _evaluate(self, start, deltas: np.ndarray, target: np.ndarray, index: int) -> list[tuple]:
        """Objectives of B candidate controls (B, T, 66), from one batched taped unroll of k
        steps (a batch of two costs little more than one): per candidate (objective, states
        (k, 66) (torch), residual (wrist, and stance), tape). The wrist Jacobian is taken only
        where a linearisation needs it (``_residual_jacobian``)."""
        h, last, vel = start
        future, tapes = self.model.decode_taped(h, last, vel, torch.from_numpy(deltas.astype(np.float32)), index + 1)
        res = self._residuals(future[:, index].numpy().astype(np.float64), target.shape[0] > 3)
        flat = deltas.reshape(deltas.shape[0], -1)
        objs = self.alpha1 * ((flat * flat) @ self._w_full) + self.alpha2 * ((res - target) ** 2).sum(-1)
        return [(float(objs[i]), future[i], res[i], tapes[i]) for i in range(deltas.shape[0])]

    def solve_fast(self, history: torch.Tensor, goal: torch.Tensor, delta0: torch.Tensor | None = None,
                   iterations: int | None = None, chord_steps: int = CHORD_STEPS, step: int | None = None,
                   rtol: float = RTOL, broyden: bool = True, budget_s: float | None = None,
                   stance: torch.Tensor | None = None,
                   jacobian0: tuple[int, torch.Tensor] | None = None) -> GoalResult:
        """Levenberg-Marquardt on the exact objective, with the Gauss-Newton model of the
        wrist: up to ``iterations`` linearisations (an adjoint pass each, at the best controls
        so far), each used for ``chord_steps`` accepted updates (Newton-chord, Broyden-
        corrected). Each update tries two dampings in one batched forward pass and keeps the
        better if it lowers the objective. The solve stops when a fresh linearisation predicts
        less than ``rtol`` of the objective left to gain. Returns the best controls seen.

        The goal depends only on the first k steps, so the passes unroll k steps; the full
        horizon is unrolled once at the end.

        ``budget_s`` (the node's real-time budget; None offline) stops the updates once that
        much time has passed since the call; the best controls so far are returned.

        ``stance`` (base x, y in the local frame, from ``stance.py``) adds alpha3 ||b_k - b*||^2:
        where the body stands at the goal step, besides where the wrist is.

        ``jacobian0`` (the previous cycle's ``(result.index, result.jacobian)``) is the first
        linearisation when the warm start ``delta0`` is the better start: a control's effect on
        the wrist depends mostly on how many steps before the goal step it acts, so G is read
        at equal lags (``align_jacobian``). An update from it that fails, or that gains
        clearly less or more than it predicted, is followed by a fresh linearisation."""
        t0 = time.perf_counter()
        iterations = self.config.max_iterations if iterations is None else iterations
        deadline = None if budget_s is None else t0 + budget_s
        cut = False
        stance = self._stance_or_none(stance)
        target = self._target(goal, stance).detach().numpy().astype(np.float64)     # (3,) or, with a stance, (5,)
        m = target.shape[0]
        atol = self.alpha2 * self.config.tolerance_m ** 2
        index = self._index(step)
        start = self._start(history)
        shape = (self.horizon, history.shape[-1])
        eye = np.eye(m)                                 # one row per residual coordinate
        ratio = self.alpha1 / self.alpha2
        w_inv, w_full = self._w_inv, self._w_full       # (T*66,)
        # Start from the warm start or from delta = 0, whichever is better (one batched pass).
        zero = np.zeros((1, *shape))
        starts = zero if delta0 is None else np.stack([delta0.detach().numpy().astype(np.float64), zero[0]])
        firsts = self._evaluate(start, starts, target, index)
        pick = min(range(len(firsts)), key=lambda i: firsts[i][0])
        flat = starts[pick].reshape(-1).copy()
        best_obj, best_future, best_w, best_tape = firsts[pick]
        # The damping's scale: alpha1, the weight it adds to (1 when alpha1 = 0, no regulariser).
        scale = self.alpha1 if self.alpha1 > 0 else 1.0
        evals, done, accepted, mu = 1, 0, False, MU_START * scale
        g, chords, fresh, trusted, stale = None, 0, False, False, False
        reused = False
        if jacobian0 is not None and pick == 0 and delta0 is not None and jacobian0[1].shape[0] == m:
            g = align_jacobian(np.asarray(jacobian0[1].detach().numpy(), dtype=np.float64), jacobian0[0], index,
                                   self.horizon)
            reused = True
        last_g = g
        while True:
            if best_obj <= atol:
                break                   # less than the tolerance is left to gain, whatever the model says
            if deadline is not None and time.perf_counter() > deadline:
                cut = True
                break
            if g is None:
                # G = dw/d delta = J_fk(x_k) dx_k/d delta: the adjoint pass of the taped
                # unroll at the best controls, seeded by the rows of the wrist (and stance) Jacobian.
                jac = self._residual_jacobian(best_future[index].numpy().astype(np.float64), m > 3)
                g = self.model.adjoint(best_tape, torch.from_numpy(jac.astype(np.float32)))
                g = g.numpy().reshape(m, -1).astype(np.float64)                     # (m, T*66)
                evals += 1
                done += 1
                chords, fresh, reused, last_g = 0, True, False, g
            # Levenberg-Marquardt step on the linearised objective plus mu ||delta - delta_k||_W^2.
            # With c = alpha1 + mu it is delta = (1 - alpha1/c) delta_k + (alpha2/c) W^-1 G^T lam,
            # lam = (c/alpha2 I + G W^-1 G^T)^-1 (c/alpha2 (p* - w_k) + (alpha1/alpha2) G delta_k):
            # an m x m system (m = 3, or 5 with a stance). mu = 0 is the Gauss-Newton step. Two dampings, mu and a larger one.
            gw = g * w_inv
            ggt = gw @ g.T
            gd = g @ flat
            left = target - best_w
            mus = (mu, max(mu * MU_UP * MU_UP, MU_MIN * scale))
            trials, predicted = [], []
            for mu_ in mus:
                c = self.alpha1 + mu_
                lam = np.linalg.solve(c / self.alpha2 * eye + ggt, c / self.alpha2 * left + ratio * gd)
                trial = flat * (1.0 - self.alpha1 / c) + (self.alpha2 / c) * (lam @ gw)
                miss = left - g @ (trial - flat)
                predicted.append(best_obj - (self.alpha1 * float((trial * trial) @ w_full)
                                             + self.alpha2 * float(miss @ miss)))
                trials.append(trial)
            if fresh or trusted:
                # The model at an exact linearisation, or a chord model whose last update did what
                # it predicted, says how much is left to gain: stop once that is under ``rtol``
                # of the objective.
                fresh = trusted = False
                if predicted[0] <= max(rtol * best_obj, atol):
                    break
            if stale:
                # The chord steps of this linearisation are used up and there is more to gain:
                # linearise again at the best controls.
                stale, g = False, None
                continue
            results = self._evaluate(start, np.stack(trials).reshape(2, *shape), target, index)
            evals += 1
            pick = min(range(2), key=lambda i: results[i][0])
            obj, fut, w, tape = results[pick]
            if obj >= best_obj:
                if reused:
                    # The previous cycle's G does not fit this one: linearise here.
                    g = None
                    continue
                # The linearisation overshot: more damping, a shorter step with the same G.
                mu = mus[1] * MU_UP
                if mu > MU_MAX * scale:
                    break
                continue
            # Damping from the ratio of the actual to the predicted decrease (Nielsen's rule).
            rho = (best_obj - obj) / predicted[pick] if predicted[pick] > 0 else 1.0
            mu = mus[pick] * max(MU_DOWN, 1.0 - (2.0 * rho - 1.0) ** 3)
            step_ = trials[pick] - flat
            if broyden:
                # Newton-chord: G is reused for the next step, corrected by a Broyden rank-one
                # update so that it agrees with the wrist motion this step produced.
                ss = float(step_ @ step_)
                if ss > 0.0:
                    g = g + np.outer((w - best_w - g @ step_) / ss, step_)
            flat, best_obj, best_future, best_w, best_tape = trials[pick], obj, fut, w, tape
            accepted = True
            chords += 1
            last_g = g
            trusted = abs(rho - 1.0) <= RHO_TRUST
            if reused and not trusted:
                g = None                    # the previous cycle's G was off: linearise here
            elif chords >= chord_steps:
                if done >= iterations:
                    break
                if trusted:
                    stale = True            # ask the chord model first (no adjoint pass)
                else:
                    g = None
        if not accepted and delta0 is not None and not cut:
            # The warm start could not be improved on: its linearisation no longer fits (the
            # goal or the motion changed). Start again from delta = 0 and keep the better.
            left = None if deadline is None else max(0.0, deadline - time.perf_counter())
            cold = self.solve_fast(history, goal, None, iterations, chord_steps, step, rtol, broyden, left, stance)
            if cold.objective < best_obj:
                return GoalResult(cold.delta, cold.future, cold.objective, cold.wrist, done + cold.iterations,
                                  evals + cold.evaluations, time.perf_counter() - t0, cold.cut, cold.jacobian,
                                  cold.index)
        delta = torch.from_numpy(flat.reshape(shape).astype(np.float32))
        if best_future.shape[0] < self.horizon:
            with torch.no_grad():
                best_future = self.rollout(start, delta[None])[0]
        return GoalResult(delta, best_future, best_obj, torch.from_numpy(best_w[:3]).float(), done, evals,
                          time.perf_counter() - t0, cut, None if last_g is None else torch.from_numpy(last_g), index)


def align_jacobian(g: np.ndarray, index_from: int, index_to: int, horizon: int) -> np.ndarray:
    """G (m, T*66) of a goal at step index ``index_from`` read for one at ``index_to``: the
    column of a control ``l`` steps before the goal step is the earlier one's at the same lag
    ``l`` (the earliest control's where the earlier goal had no control that far back), and
    controls after the goal step get zeros."""
    m = g.shape[0]
    g = g.reshape(m, horizon, -1)
    t = np.clip(np.arange(horizon) + (index_from - index_to), 0, horizon - 1)
    out = g[:, t]                                   # a copy (fancy indexing)
    out[:, index_to + 1:] = 0.0
    return out.reshape(m, -1)
