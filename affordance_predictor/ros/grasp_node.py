"""grasp_node: where the right hand will grasp next, around every object."""

from __future__ import annotations

import sys

from geometry_msgs.msg import PointStamped
from sensor_msgs.msg import PointCloud2

from ..online.cycle import GraspCycle
from ..online.estimators import GraspEstimate, warm_up_window
from .common import RELIABLE_QOS, AffordanceNode
from .messages import point_cloud, point_stamped
from .run import run_node


class GraspNode(AffordanceNode):
    PARAMETERS = {
        "grasp_head": ("gaussian", "graspability density: 'gaussian' or 'vmf'"),
    }

    def __init__(self, **kwargs):
        super().__init__("grasp_node", **kwargs)
        head = self.param("grasp_head")          # checked with the other parameters at start-up
        grasp = GraspCycle(self.scene, self.models_dir, head)
        self.density_pub = self.create_publisher(PointCloud2, "affordance/grasp/density", RELIABLE_QOS)
        self.goal_pub = self.create_publisher(PointStamped, "affordance/grasp/goal", RELIABLE_QOS)
        grasp.estimator.warm_up(*warm_up_window(self.scene, self.body))
        self.names = [o.body_name for o in self.scene.objects]
        self.start_affordance(grasp)
        self.get_logger().info(f"grasp_node: {len(self.scene.objects)} objects, {head} head")

    def publish_estimate(self, est: GraspEstimate, header) -> None:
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


def main(args=None) -> int:
    return run_node(GraspNode, args)


if __name__ == "__main__":
    sys.exit(main())
