"""grasp_node: where the right hand will grasp next, around every object."""

from __future__ import annotations

import sys

from geometry_msgs.msg import PointStamped
from sensor_msgs.msg import PointCloud2
from std_msgs.msg import Header

from ..online.estimators import GraspEstimator, carried_object, warm_up_window
from .common import RELIABLE_QOS, WORLD_FRAME, MocapNode, s_to_stamp
from .messages import point_cloud, point_stamped
from .run import run_node


class GraspNode(MocapNode):
    PARAMETERS = {
        "grasp_head": ("gaussian", "graspability density: 'gaussian' or 'vmf'"),
    }

    def __init__(self, **kwargs):
        super().__init__("grasp_node", **kwargs)
        head = self.param("grasp_head")          # checked with the other parameters at start-up
        self.estimator = GraspEstimator(self.scene, self.models_dir, head)
        self.density_pub = self.create_publisher(PointCloud2, "/affordance/grasp/density", RELIABLE_QOS)
        self.goal_pub = self.create_publisher(PointStamped, "/affordance/grasp/goal", RELIABLE_QOS)
        self.estimator.warm_up(*warm_up_window(self.scene, self.body))
        self.timer = self.create_timer(self.period, lambda: self.guarded(self._on_tick),
                                       callback_group=self.cycle_group)
        self.names = [o.body_name for o in self.scene.objects]
        self.get_logger().info(f"grasp_node: {len(self.scene.objects)} objects, {head} head")

    def _on_tick(self) -> None:
        win = self.start_cycle()
        if win is None:
            return
        q, links, newest, poses, _ = win
        if not poses:
            self.publish_diagnostics(1, "no object poses yet", {})
            return
        if carried_object(self.scene, poses, links[-1, 9]) is not None:
            self.publish_diagnostics(0, "hand busy: no grasp to predict", {})
            return
        est = self.estimator.estimate(links, poses)
        header = Header(frame_id=WORLD_FRAME)
        s_to_stamp(newest, header.stamp)
        cols = {"x": est.points[:, 0], "y": est.points[:, 1], "z": est.points[:, 2]}
        if est.params.shape[1] == 5:
            cols.update({"dir_x": est.params[:, 0], "dir_y": est.params[:, 1], "dir_z": est.params[:, 2],
                         "kappa": est.params[:, 3], "distance": est.params[:, 4]})
        else:
            cols["sigma"] = est.params[:, 0]
        cols["weight"] = est.weights
        cols["object"] = [self.names.index(n) for n in est.objects]
        self.density_pub.publish(point_cloud(header, cols))
        self.goal_pub.publish(point_stamped(header, est.goal))
        self.end_cycle()
        best = int(est.weights.argmax())
        self.publish_diagnostics(0, f"next grasp most likely {est.objects[best]} (p={est.weights[best]:.2f})",
                                 {"input age s": round(self.input_age_s(newest), 3)})


def main(args=None) -> int:
    return run_node(GraspNode, args)


if __name__ == "__main__":
    sys.exit(main())
