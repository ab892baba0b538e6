"""place_node: where a carried object will be put down, over every support surface."""

from __future__ import annotations

import sys

from geometry_msgs.msg import PointStamped
import numpy as np
from nav_msgs.msg import OccupancyGrid
from sensor_msgs.msg import PointCloud2
from visualization_msgs.msg import MarkerArray

from ..affordance.place_model import DEFAULT_MODEL_FILE
from ..online.cycle import PlaceCycle
from ..online.estimators import PlaceEstimate, warm_up_window
from .common import RELIABLE_QOS, AffordanceNode
from .messages import occupancy_grid, place_markers, point_cloud, point_stamped
from .run import run_node


class PlaceNode(AffordanceNode):
    PARAMETERS = {
        "place_model": (DEFAULT_MODEL_FILE, "placeability checkpoint in models_dir"),
        "point_estimate": ("expected", "place point: 'expected' (the mixture's mean over all surfaces, at the "
                                       "nearest spot where the object can stand: the least expected squared "
                                       "error), 'surface' (the mean on the most likely surface) or 'mode' (the "
                                       "most likely kernel on it)"),
    }

    def __init__(self, **kwargs):
        super().__init__("place_node", **kwargs)
        place = PlaceCycle(self.scene, self.models_dir, self.param("place_model"), self.param("point_estimate"))
        self.density_pub = self.create_publisher(PointCloud2, "affordance/place/density", RELIABLE_QOS)
        self.goal_pub = self.create_publisher(PointStamped, "affordance/place/goal", RELIABLE_QOS)
        self.heat_pub = self.create_publisher(OccupancyGrid, "affordance/place/heatmap", RELIABLE_QOS)
        self.marker_pub = self.create_publisher(MarkerArray, "affordance/place/markers", RELIABLE_QOS)
        self._yaws = [float(np.arctan2(s.world_T_surface[1, 0], s.world_T_surface[0, 0])) for s in self.scene.surfaces]
        place.estimator.warm_up(*warm_up_window(self.scene, self.body))
        self.start_affordance(place)
        self.get_logger().info(f"place_node: {len(self.scene.surfaces)} surfaces, models from {self.models_dir}")

    def publish_estimate(self, est: PlaceEstimate, header) -> None:
        c = est.components
        self.density_pub.publish(point_cloud(header, {"x": c[:, 0], "y": c[:, 1], "z": c[:, 2], "weight": c[:, 3],
                                                      "sigma_u": c[:, 4], "sigma_v": c[:, 5], "surface": c[:, 6]}))
        self.goal_pub.publish(point_stamped(header, est.goal))
        if self.marker_pub.get_subscription_count() > 0:    # visualisation only
            self.marker_pub.publish(place_markers(header, c, self._yaws, est.goal))
        if self.heat_pub.get_subscription_count() > 0:
            surface = self.scene.surfaces[est.surface]
            self.heat_pub.publish(occupancy_grid(header, est.heatmap, est.heatmap_resolution,
                                                 surface.world_T_surface, surface.size))


def main(args=None) -> int:
    return run_node(PlaceNode, args)


if __name__ == "__main__":
    sys.exit(main())
