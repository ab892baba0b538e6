"""predictor_node: the goal-conditioned full-body prediction, 1.5 s ahead, at 20 Hz."""

from __future__ import annotations

import math
import sys
import time

import numpy as np
from geometry_msgs.msg import PointStamped
from std_msgs.msg import Header
from trajectory_msgs.msg import JointTrajectory
from visualization_msgs.msg import MarkerArray

from ..body import KEY_JOINTS
from ..motion.goal import GoalConfig
from ..online.cycle import GRASP, PLACE, Goal, GoalBoard, PredictorCycle
from ..online.estimators import warm_up_window
from ..online.window import Window
from .common import RELIABLE_QOS, MocapNode, s_to_stamp, stamp_to_s
from .messages import joint_trajectory, key_joint_markers
from .run import run_node

#: How long (wall time) a cycle on simulated time waits for the suite's affordance cycles of
#: the previous sample; on wall time it never waits.
SIM_GOAL_WAIT_S = 10.0
#: Alone, a predictor that has received no goal on either topic for this long (wall time) says
#: so: a killed place_node or grasp_node stays in the ROS graph for a while, so no publisher is
#: not the only sign.
GOALS_SILENT_S = 2.0


class PredictorNode(MocapNode):
    USES_OBJECTS = False
    OWN_BODY = True
    #: The solver settings, one parameter each (``motion.goal.GoalConfig``), all live.
    PARAMETERS = GoalConfig.parameters()
    LIVE_PARAMETERS = frozenset(PARAMETERS)

    def __init__(self, **kwargs):
        super().__init__("predictor_node", **kwargs)
        self.config = GoalConfig().replace(**{name: self.param(name) for name in self.PARAMETERS})
        self.predictor = PredictorCycle(self.body, self.models_dir, self.config, self.scene)
        # Before the output exists: whoever waits for /predicted_motion (the lock-step player)
        # then finds a node that is ready.
        self.predictor.warm_up(*warm_up_window(self.scene, self.body))
        self._set_budget()
        self.traj_pub = self.create_publisher(JointTrajectory, "/predicted_motion", RELIABLE_QOS)
        self.marker_pub = self.create_publisher(MarkerArray, "/predicted_motion/markers", RELIABLE_QOS)
        # In the suite the affordance cycles post their goals on the shared board; alone, the
        # goals come over their topics.
        self.in_process = self.board is not None
        if not self.in_process:
            self.board = GoalBoard()
            for kind in (PLACE, GRASP):
                self.create_subscription(PointStamped, f"/affordance/{kind}/goal",
                                         lambda msg, k=kind: self._on_goal(msg, k), RELIABLE_QOS)
        self._previous: float | None = None
        self._goal_topics = [f"/affordance/{kind}/goal" for kind in (PLACE, GRASP)]
        self._silent_sources: list[str] = []
        self._sources_checked = -1.0
        self._goal_arrived = {t: time.monotonic() for t in self._goal_topics}
        self.start_cycles()
        self.get_logger().info(f"predictor_node: {self.predictor.vred.config.horizon} steps, "
                               f"alpha1={self.config.alpha1}, alpha2={self.config.alpha2}, "
                               f"alpha3={self.config.alpha3}, controls={self.config.controls}")

    def _apply_parameters(self, params) -> None:
        values = {p.name: p.value for p in params if p.name in self.PARAMETERS}
        if values:
            self.config = self.config.replace(**values)
            self.predictor.configure(self.config)
            self._set_budget()

    def _set_budget(self) -> None:
        """A real-time budget; on simulated time (lock-step replays wait for every answer) none."""
        ms = self.config.solve_budget_ms
        self.predictor.budget_s = ms / 1e3 if ms > 0 and not self.sim_time() else None

    def _on_goal(self, msg: PointStamped, kind: str) -> None:
        p = (msg.point.x, msg.point.y, msg.point.z)
        if not all(math.isfinite(v) for v in p):
            self.counters.reject(f"/affordance/{kind}/goal")
            self.get_logger().warn(f"rejected /affordance/{kind}/goal: non-finite point", throttle_duration_sec=2.0)
            return
        self._goal_arrived[f"/affordance/{kind}/goal"] = time.monotonic()
        self.board.offer(Goal(kind, np.array(p), stamp_to_s(msg.header.stamp)))

    def on_new_timeline(self) -> None:
        super().on_new_timeline()
        self._previous = None
        self.predictor.reset()
        if not self.in_process:
            self.board.clear()           # (the suite's board: its sources post a new timeline anyway)

    def cycle(self, window: Window) -> None:
        if self.in_process and self._previous is not None and self.sim_time():
            # Deterministic replays: the goals of the previous sample are made by the other
            # cycles of this process; wait until they are in.
            self.board.wait_for(self._previous, SIM_GOAL_WAIT_S)
        self._previous = window.stamp
        goal = self.board.goal_for(window.stamp, self.config.goal_timeout_s)
        out = self.predictor.run(window, goal)
        level, message = 0, out.message
        silent = self._missing_goal_sources()
        if silent:
            # Alone, the goals come from place_node and grasp_node: say when one is gone (the
            # predictions go on, unconditioned while there is no goal, and resume when it is back).
            level, message = 1, f"{message}; no goal source: nothing publishes {', '.join(silent)}"
        elif not self.in_process:
            now = time.monotonic()
            ages = {t: now - a for t, a in self._goal_arrived.items()}
            if min(ages.values()) > GOALS_SILENT_S:
                level = 1
                message = (f"{message}; no goal received for {min(ages.values()):.1f} s (last "
                           + ", ".join(f"{t} {a:.1f} s ago" for t, a in sorted(ages.items(), key=lambda x: -x[1]))
                           + "): is place_node or grasp_node running?")
        header = Header(frame_id=self.frame_id)
        s_to_stamp(window.stamp, header.stamp)
        self.traj_pub.publish(joint_trajectory(header, self.body.joint_names, out.prediction.future))
        if self.marker_pub.get_subscription_count() > 0:
            # Visualisation only: built (FK of 30 states, 30 sphere lists) only when someone listens.
            keys = self.body.positions(out.prediction.future, KEY_JOINTS)
            self.marker_pub.publish(key_joint_markers(header, keys, out.prediction.conditioned))
        self.end_cycle()
        self.publish_diagnostics(level, message, {**out.values, "goal sources": "in process" if self.in_process else
                                                  f"{len(self._goal_topics) - len(silent)} of {len(self._goal_topics)}",
                                                  "input age s": round(self.input_age_s(window.stamp), 3)})

    def _missing_goal_sources(self) -> list[str]:
        """The goal topics nothing publishes (looked up at most once a second); none in the suite."""
        if self.in_process:
            return []
        now = time.monotonic()
        if now - self._sources_checked >= 1.0:
            self._sources_checked = now
            self._silent_sources = [t for t in self._goal_topics if self.count_publishers(t) == 0]
        return self._silent_sources


def main(args=None) -> int:
    return run_node(PredictorNode, args)


if __name__ == "__main__":
    sys.exit(main())
