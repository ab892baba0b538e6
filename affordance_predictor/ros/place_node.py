"""place_node: where a carried object will be put down, over every support surface."""

from __future__ import annotations

import sys

from geometry_msgs.msg import PointStamped
from nav_msgs.msg import OccupancyGrid
from sensor_msgs.msg import PointCloud2
from std_msgs.msg import Header

from ..affordance.place import DEFAULT_MODEL_FILE
from ..online.estimators import PlaceEstimator, carried_object, warm_up_window
from .common import RELIABLE_QOS, WORLD_FRAME, MocapNode, s_to_stamp
from .messages import occupancy_grid, point_cloud, point_stamped
from .run import run_node


class PlaceNode(MocapNode):
    PARAMETERS = {
        "place_model": (DEFAULT_MODEL_FILE, "placeability checkpoint in models_dir"),
        "point_estimate": ("expected", "goal point: 'expected' (mixture mean) or 'mode' (most likely kernel)"),
    }

    def __init__(self, **kwargs):
        super().__init__("place_node", **kwargs)
        self.estimator = PlaceEstimator(self.scene, self.models_dir, self.param("place_model"),
                                        self.param("point_estimate"))
        self.density_pub = self.create_publisher(PointCloud2, "/affordance/place/density", RELIABLE_QOS)
        self.goal_pub = self.create_publisher(PointStamped, "/affordance/place/goal", RELIABLE_QOS)
        self.heat_pub = self.create_publisher(OccupancyGrid, "/affordance/place/heatmap", RELIABLE_QOS)
        self.estimator.warm_up(*warm_up_window(self.scene, self.body))
        self.timer = self.create_timer(self.period, lambda: self.guarded(self._on_tick),
                                       callback_group=self.cycle_group)
        self.get_logger().info(f"place_node: {len(self.scene.surfaces)} surfaces, models from {self.models_dir}")

    def _on_tick(self) -> None:
        win = self.start_cycle()
        if win is None:
            return
        q, links, newest, poses, times = win
        obj = carried_object(self.scene, poses, links[-1, 9])
        if obj is None:
            self.publish_diagnostics(0, "hand empty: no placement to predict", {"input age s": round(self.input_age_s(newest), 3)})
            return
        track = self.objects[obj].at(times)
        if track is None:
            self.publish_diagnostics(1, f"no pose history for {obj}", {})
            return
        est = self.estimator.estimate(links, track, poses, obj)
        header = Header(frame_id=WORLD_FRAME)
        s_to_stamp(newest, header.stamp)
        c = est.components
        self.density_pub.publish(point_cloud(header, {"x": c[:, 0], "y": c[:, 1], "z": c[:, 2], "weight": c[:, 3],
                                                      "sigma_u": c[:, 4], "sigma_v": c[:, 5], "surface": c[:, 6]}))
        self.goal_pub.publish(point_stamped(header, est.goal))
        surface = self.scene.surfaces[est.surface]
        if self.heat_pub.get_subscription_count() > 0:      # visualisation only
            self.heat_pub.publish(occupancy_grid(header, est.heatmap, est.heatmap_resolution,
                                                 surface.world_T_surface, surface.size))
        self.end_cycle()
        self.publish_diagnostics(0, f"carrying {obj}: most likely {surface.name} "
                                    f"(p={est.surface_probs[est.surface]:.2f})",
                                 {"input age s": round(self.input_age_s(newest), 3)})


def main(args=None) -> int:
    return run_node(PlaceNode, args)


if __name__ == "__main__":
    sys.exit(main())
