"""predictor_node: the goal-conditioned full-body prediction, 1.5 s ahead, at 20 Hz."""

from __future__ import annotations

import sys

import numpy as np
from geometry_msgs.msg import PointStamped
from std_msgs.msg import Header
from trajectory_msgs.msg import JointTrajectory
from visualization_msgs.msg import MarkerArray

from ..body import KEY_JOINTS
from ..motion.goal import ALPHA1, ALPHA2, ALPHA3, CONTROLS, ITERATIONS
from ..online.estimators import CONTACT_SLACK_S, MotionPredictor, warm_up_window
from .common import RELIABLE_QOS, WORLD_FRAME, MocapNode, s_to_stamp, stamp_to_s
from .messages import joint_trajectory, key_joint_markers
from .run import run_node


class PredictorNode(MocapNode):
    USES_OBJECTS = False
    OWN_BODY = True
    PARAMETERS = {
        "alpha1": (ALPHA1, "weight of ||delta||^2 (stay close to the network's prediction)"),
        "alpha2": (ALPHA2, "weight of the squared wrist-to-goal distance at the goal step (> 0)"),
        "alpha3": (ALPHA3, "weight of the squared distance of the base (x, y) from where the stance model expects "
                           "the person to stand at the goal step (0 = the wrist goal alone, the paper's objective)"),
        "controls": (CONTROLS, "weights of ||delta_t||^2 over the horizon: ramp (late controls cheap, the bend "
                               "grows towards the goal) or uniform (the paper's ||delta||^2)"),
        "max_iterations": (ITERATIONS, "most Gauss-Newton linearisations (adjoint passes) per cycle "
                                       "(0 = never condition on goals)"),
        "goal_timeout_s": (0.5, "a goal older than this (by its stamp) is not used"),
        "solve_budget_ms": (20.0, "time budget of one goal solve: the optimiser's updates stop after it and the "
                                  "best controls so far are used (0 = no budget; not applied with use_sim_time)"),
        "contact_slack_s": (CONTACT_SLACK_S, "a contact expected up to this long after the horizon still puts "
                                             "the goal on the last step; later contacts leave the prediction "
                                             "unconditioned"),
    }

    LIVE_PARAMETERS = frozenset({"alpha1", "alpha2", "alpha3", "controls", "max_iterations", "goal_timeout_s",
                                 "solve_budget_ms", "contact_slack_s"})

    def __init__(self, **kwargs):
        super().__init__("predictor_node", **kwargs)
        self.predictor = MotionPredictor(self.body, self.models_dir, float(self.param("alpha1")),
                                         float(self.param("alpha2")), int(self.param("max_iterations")),
                                         float(self.param("contact_slack_s")), str(self.param("controls")),
                                         float(self.param("alpha3")), self.scene)
        # Before the output exists: whoever waits for /predicted_motion (the lock-step player)
        # then finds a node that is ready.
        self.predictor.warm_up(*warm_up_window(self.scene, self.body))
        self._set_budget(float(self.param("solve_budget_ms")))
        self.budget_cuts = 0
        self.traj_pub = self.create_publisher(JointTrajectory, "/predicted_motion", RELIABLE_QOS)
        self.marker_pub = self.create_publisher(MarkerArray, "/predicted_motion/markers", RELIABLE_QOS)
        self.goals: dict[str, tuple[float, np.ndarray]] = {}
        for kind in ("place", "grasp"):
            self.create_subscription(PointStamped, f"/affordance/{kind}/goal",
                                     lambda msg, k=kind: self._on_goal(msg, k), RELIABLE_QOS)
        self._last_input = None
        self.timer = self.create_timer(self.period, lambda: self.guarded(self._on_tick),
                                       callback_group=self.cycle_group)
        self.get_logger().info(f"predictor_node: {self.predictor.vred.config.horizon} steps, "
                               f"alpha1={self.param('alpha1')}, alpha2={self.param('alpha2')}, "
                               f"alpha3={self.param('alpha3')}, "
                               f"controls={self.param('controls')}")

    def _apply_parameters(self, params) -> None:
        values = {p.name: p.value for p in params}
        if {"alpha1", "alpha2", "alpha3", "controls"} & set(values):
            self.predictor.rebuild(float(values.get("alpha1", self.param("alpha1"))),
                                   float(values.get("alpha2", self.param("alpha2"))),
                                   str(values.get("controls", self.param("controls"))),
                                   float(values.get("alpha3", self.param("alpha3"))))
        if "max_iterations" in values:
            self.predictor.iterations = int(values["max_iterations"])
        if "contact_slack_s" in values:
            self.predictor.contact_slack_s = float(values["contact_slack_s"])
        if "solve_budget_ms" in values:
            self._set_budget(float(values["solve_budget_ms"]))

    def _set_budget(self, ms: float) -> None:
        """A real-time budget; on simulated time (lock-step replays wait for every answer) none."""
        sim = self.get_parameter("use_sim_time").value
        self.predictor.budget_s = ms / 1e3 if ms > 0 and not sim else None

    def _on_goal(self, msg: PointStamped, kind: str) -> None:
        p = np.array([msg.point.x, msg.point.y, msg.point.z])
        if not np.isfinite(p).all():
            self.counters.reject(f"/affordance/{kind}/goal")
            self.get_logger().warn(f"rejected /affordance/{kind}/goal: non-finite point", throttle_duration_sec=2.0)
            return
        self.goals[kind] = (stamp_to_s(msg.header.stamp), p)

    def current_goal(self, newest: float) -> tuple[str, np.ndarray] | None:
        """The freshest goal: the place goal exists only while carrying, the grasp goal only while
        the hand is empty, so the newest one is the right one."""
        fresh = [(stamp, kind, p) for kind, (stamp, p) in self.goals.items()
                 if newest - stamp <= float(self.param("goal_timeout_s"))]
        if not fresh:
            return None
        _, kind, p = max(fresh, key=lambda x: x[0])
        return kind, p

    def _on_tick(self) -> None:
        win = self.start_cycle()
        if win is None:
            return
        q, links, newest, _, _ = win
        if self._last_input == newest:
            self.publish_diagnostics(0, "no new skeleton sample since the last cycle", {})
            return
        self._last_input = newest
        goal = self.current_goal(newest) if self.predictor.iterations > 0 else None
        tau, step, stance = None, None, None
        if goal is not None:
            # When will the hand get there? Beyond the horizon (or right now) the goal is left out.
            tau = self.predictor.time_to_contact(links, q, goal[1], carrying=goal[0] == "place")
            step = self.predictor.goal_step(tau)
            if step is None:
                goal = None
            else:
                # And where will the person stand then?
                stance = self.predictor.stance(links, q, goal[1], carrying=goal[0] == "place")
        pred = self.predictor.step(q, None if goal is None else goal[1], step, stance)
        self.budget_cuts += pred.cut
        header = Header(frame_id=WORLD_FRAME)
        s_to_stamp(newest, header.stamp)
        self.traj_pub.publish(joint_trajectory(header, self.body.joint_names, pred.future))
        if self.marker_pub.get_subscription_count() > 0:
            # Visualisation only: built (FK of 30 states, 30 sphere lists) only when someone listens.
            keys = self.body.positions(pred.future, KEY_JOINTS)
            self.marker_pub.publish(key_joint_markers(header, keys, pred.conditioned))
        self.end_cycle()
        if goal:
            msg = f"conditioned on the {goal[0]} goal at step {step}"
        elif tau is not None and tau < 0.05:
            msg = "the hand is at the goal now: unconditioned network prediction"
        elif tau is not None:
            msg = f"goal contact expected in {tau:.2f} s, outside the horizon: unconditioned network prediction"
        else:
            msg = "no fresh goal: unconditioned network prediction"
        self.publish_diagnostics(0, msg, {"optimiser iterations": pred.iterations,
                                          "optimiser cost": round(pred.objective, 6),
                                          "input age s": round(self.input_age_s(newest), 3),
                                          "goal": goal[0] if goal else "none",
                                          "time to contact s": "none" if tau is None else round(tau, 3),
                                          "goal step": step or 0,
                                          "stance": "none" if stance is None else
                                          f"{stance[0]:.2f}, {stance[1]:.2f}",
                                          "solves cut by the time budget": self.budget_cuts})


def main(args=None) -> int:
    return run_node(PredictorNode, args)


if __name__ == "__main__":
    sys.exit(main())
