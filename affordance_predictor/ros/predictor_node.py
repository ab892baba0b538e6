"""predictor_node: the goal-conditioned full-body prediction, 1.5 s ahead, at 20 Hz."""

from __future__ import annotations

import math
import sys
import time

import numpy as np
from geometry_msgs.msg import PointStamped
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import PointCloud2
from std_msgs.msg import Header, String
from trajectory_msgs.msg import JointTrajectory
from visualization_msgs.msg import MarkerArray

from ..body.description import DEFAULT_PREFIX, description_urdf
from ..motion.goal import GoalConfig
from ..online.cycle import GRASP, PLACE, Goal, GoalBoard, PredictorCycle
from ..online.estimators import warm_up_window
from ..online.window import Window
from .common import RELIABLE_QOS, MocapNode, s_to_stamp, stamp_to_s
from .messages import delete_all, joint_trajectory
from .views import PredictionViews
from .run import run_node

#: How long (wall time) a cycle on simulated time waits for the suite's affordance cycles of
#: the previous sample; on wall time it never waits.
SIM_GOAL_WAIT_S = 10.0
#: Alone, a predictor that has received no goal on either topic for this long (wall time) says
#: so: a killed place_node or grasp_node stays in the ROS graph for a while, so no publisher is
#: not the only sign.
GOALS_SILENT_S = 2.0
#: /human_description: latched (transient local), as robot_state_publisher offers its
#: robot_description, so that a viewer started later still gets it.
DESCRIPTION_QOS = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                             durability=DurabilityPolicy.TRANSIENT_LOCAL)


class PredictorNode(MocapNode):
    USES_OBJECTS = False
    OWN_BODY = True
    #: The solver settings, one parameter each (``motion.goal.GoalConfig``), all live.
    PARAMETERS = {**GoalConfig.parameters(),
                  "link_prefix": (DEFAULT_PREFIX, "prefix of the link names in /human_description")}
    LIVE_PARAMETERS = frozenset(GoalConfig.parameters())

    def __init__(self, **kwargs):
        super().__init__("predictor_node", **kwargs)
        self.config = GoalConfig().replace(**{name: self.param(name) for name in GoalConfig.parameters()})
        self.predictor = PredictorCycle(self.body, self.models_dir, self.config, self.scene)
        # Before the output exists: whoever waits for /predicted_motion (the lock-step player)
        # then finds a node that is ready.
        self.predictor.warm_up(*warm_up_window(self.scene, self.body))
        self._set_budget()
        self.traj_pub = self.create_publisher(JointTrajectory, "predicted_motion", RELIABLE_QOS)
        self.marker_pub = self.create_publisher(MarkerArray, "predicted_motion/markers", RELIABLE_QOS)
        self.links_pub = self.create_publisher(PointCloud2, "predicted_motion/links", RELIABLE_QOS)
        self.description_pub = self.create_publisher(String, "human_description", DESCRIPTION_QOS)
        self.views = PredictionViews(self.body)
        self._described: tuple | None = None
        self._markers_shown = False
        self._describe()
        # In the suite the affordance cycles post their goals on the shared board; alone, the
        # goals come over their topics.
        self.in_process = self.board is not None
        if self.in_process:
            self.board.register_predictor()
        else:
            self.board = GoalBoard()
            for kind in (PLACE, GRASP):
                self.create_subscription(PointStamped, f"affordance/{kind}/goal",
                                         lambda msg, k=kind: self._on_goal(msg, k), RELIABLE_QOS)
        self._previous: float | None = None
        # Relative names (a namespace applies); resolved for what the diagnostics say.
        self._goal_topics = [self.resolve_topic_name(f"affordance/{kind}/goal") for kind in (PLACE, GRASP)]
        self._silent_sources: list[str] = []
        self._sources_checked = -1.0
        self._goal_arrived = {t: time.monotonic() for t in self._goal_topics}
        self._solves, self._cuts_reported = 0, 0
        self.start_cycles()
        self.get_logger().info(f"predictor_node: {self.predictor.vred.config.horizon} steps, "
                               f"alpha1={self.config.alpha1}, alpha2={self.config.alpha2}, "
                               f"alpha3={self.config.alpha3}, controls={self.config.controls}")

    def _apply_parameters(self, params) -> None:
        values = {p.name: p.value for p in params if p.name in GoalConfig.parameters()}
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
        self._goal_arrived[self._goal_topics[(PLACE, GRASP).index(kind)]] = time.monotonic()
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
        try:
            out = self.predictor.run(window, goal)
            header = Header(frame_id=self.frame_id)
            s_to_stamp(window.stamp, header.stamp)
            self.traj_pub.publish(joint_trajectory(header, self.body.joint_names, out.prediction.future))
        finally:
            if self.in_process:
                self.board.predicted(window.stamp)      # the affordance cycles of this sample may go
        self.publish_views(header, window, out)
        self._describe()
        self.end_cycle()
        self._solves += out.used
        self.report_cycle(0, out.message, {**out.values, "goal sources": self._goal_sources_value()}, window.stamp,
                          {"objective of conditioned solves": out.prediction.objective} if out.used else None)

    def publish_views(self, header, window: Window, out) -> None:
        """What viewers and planners take (each built only when someone listens): every link's
        predicted position (``/predicted_motion/links``) and the markers (key joints, the
        skeleton now and predicted)."""
        want_markers = self.marker_pub.get_subscription_count() > 0
        want_links = self.links_pub.get_subscription_count() > 0
        if not (want_markers or want_links):
            return
        links = self.views.links(out.prediction.future)
        if want_links:
            self.links_pub.publish(self.views.cloud(header, links))
        if want_markers:
            self.marker_pub.publish(self.views.markers(header, links, window.q[-1], out.prediction.conditioned))
            self._markers_shown = True

    def _describe(self) -> None:
        """Publish /human_description when the segment lengths differ from the last one sent."""
        scale = tuple(sorted((k, round(v, 6)) for k, v in self.body.scale.items()))
        if scale != self._described:
            self._described = scale
            self.description_pub.publish(String(data=description_urdf(self.body, str(self.param("link_prefix")))))

    def after_health(self, values: dict) -> None:
        """No prediction in the last period: take the markers down (they expire anyway)."""
        if self._markers_shown and values.get("cycles in the last period", 0) == 0:
            header = Header(frame_id=self.frame_id)
            header.stamp = self.get_clock().now().to_msg()
            arr = MarkerArray()
            arr.markers.append(delete_all(header))
            self.marker_pub.publish(arr)
            self._markers_shown = False

    def _goal_sources_value(self) -> str:
        if self.in_process:
            return "in process"
        return f"{len(self._goal_topics) - len(self._missing_goal_sources())} of {len(self._goal_topics)}"

    def health_problems(self) -> list[tuple[int, str]]:
        """No goal source (alone: the goals come from place_node and grasp_node; the predictions
        go on, unconditioned while there is no goal, and resume when it is back), and solves
        cut by the time budget in the last period."""
        problems = []
        silent = self._missing_goal_sources()
        if silent:
            problems.append((1, f"no goal source: nothing publishes {', '.join(silent)}"))
        elif not self.in_process:
            now = time.monotonic()
            ages = {t: now - a for t, a in self._goal_arrived.items()}
            if min(ages.values()) > GOALS_SILENT_S:
                problems.append((1, f"no goal received for {min(ages.values()):.1f} s (last "
                                 + ", ".join(f"{t} {a:.1f} s ago" for t, a in sorted(ages.items(), key=lambda x: -x[1]))
                                 + "): is place_node or grasp_node running?"))
        cuts = self.predictor.budget_cuts - self._cuts_reported
        solves, self._solves = self._solves, 0
        self._cuts_reported = self.predictor.budget_cuts
        if cuts > 0:
            problems.append((1, f"{cuts} of {solves} goal solves in the last period cut by the time budget "
                                f"(solve_budget_ms = {self.config.solve_budget_ms:g}): those predictions are not "
                                "the optimum"))
        return problems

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
