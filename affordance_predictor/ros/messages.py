"""Building the output messages from arrays (no node needed; tests call these directly)."""

from __future__ import annotations

import numpy as np
from builtin_interfaces.msg import Duration
from geometry_msgs.msg import Point, PointStamped
from nav_msgs.msg import OccupancyGrid
from sensor_msgs.msg import PointCloud2, PointField
from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint
from visualization_msgs.msg import Marker, MarkerArray


def point_cloud(header, columns: dict[str, np.ndarray]) -> PointCloud2:
    """A PointCloud2 with one FLOAT32 field per column (all columns the same length)."""
    names = list(columns)
    n = len(next(iter(columns.values()))) if columns else 0
    data = np.zeros(n, dtype=[(k, np.float32) for k in names])
    for k in names:
        data[k] = np.asarray(columns[k], dtype=np.float32)
    msg = PointCloud2()
    msg.header = header
    msg.height, msg.width = 1, n
    msg.fields = [PointField(name=k, offset=4 * i, datatype=PointField.FLOAT32, count=1) for i, k in enumerate(names)]
    msg.is_bigendian = False
    msg.point_step = 4 * len(names)
    msg.row_step = msg.point_step * n
    msg.is_dense = True
    msg.data = data.tobytes()
    return msg


def cloud_to_arrays(msg: PointCloud2) -> dict[str, np.ndarray]:
    dtype = np.dtype({"names": [f.name for f in msg.fields], "formats": [np.float32] * len(msg.fields),
                      "offsets": [f.offset for f in msg.fields], "itemsize": msg.point_step})
    data = np.frombuffer(bytes(msg.data), dtype=dtype, count=msg.width * msg.height)
    return {f.name: data[f.name].copy() for f in msg.fields}


def point_stamped(header, xyz) -> PointStamped:
    msg = PointStamped()
    msg.header = header
    msg.point = Point(x=float(xyz[0]), y=float(xyz[1]), z=float(xyz[2]))
    return msg


def occupancy_grid(header, density: np.ndarray, resolution: float, world_T_surface: np.ndarray,
                   size_uv) -> OccupancyGrid:
    """The density on a surface as an OccupancyGrid (0-100, scaled to the maximum)."""
    msg = OccupancyGrid()
    msg.header = header
    h, w = density.shape
    msg.info.resolution = float(resolution)
    msg.info.width, msg.info.height = w, h
    # Origin: the surface's (-u/2, -v/2) corner, axes along the surface frame.
    corner = world_T_surface @ np.array([-size_uv[0] / 2, -size_uv[1] / 2, 0.0, 1.0])
    yaw = float(np.arctan2(world_T_surface[1, 0], world_T_surface[0, 0]))
    msg.info.origin.position.x, msg.info.origin.position.y, msg.info.origin.position.z = map(float, corner[:3])
    msg.info.origin.orientation.z, msg.info.origin.orientation.w = float(np.sin(yaw / 2)), float(np.cos(yaw / 2))
    peak = float(density.max()) or 1.0
    msg.data = [int(v) for v in np.clip(np.round(100 * density / peak), 0, 100).astype(np.int8).ravel()]
    return msg


def joint_trajectory(header, joint_names: list[str], future: np.ndarray, dt: float = 0.05) -> JointTrajectory:
    msg = JointTrajectory()
    msg.header = header
    msg.joint_names = list(joint_names)
    for k, q in enumerate(future, start=1):
        t = k * dt
        msg.points.append(JointTrajectoryPoint(positions=[float(v) for v in q],
                                               time_from_start=Duration(sec=int(t), nanosec=int(round((t % 1) * 1e9)))))
    return msg


#: How long a viewer shows a predicted-joints marker without a newer one (s): a stopped
#: predictor's last prediction disappears instead of staying forever.
MARKER_LIFETIME_S = 0.5


def key_joint_markers(header, positions: np.ndarray, conditioned: bool) -> MarkerArray:
    """Predicted key joints as one sphere list per horizon step (fading with time), after a
    DELETEALL of the namespace (a shorter prediction leaves no stale steps behind); each
    expires after ``MARKER_LIFETIME_S``."""
    out = MarkerArray()
    clear = Marker()
    clear.header = header
    clear.ns = "predicted_key_joints"
    clear.action = Marker.DELETEALL
    out.markers.append(clear)
    steps = len(positions)
    for k, pts in enumerate(positions):
        m = Marker()
        m.header = header
        m.ns = "predicted_key_joints"
        m.id = k
        m.lifetime.sec, m.lifetime.nanosec = int(MARKER_LIFETIME_S), int(round(MARKER_LIFETIME_S % 1 * 1e9))
        m.type = Marker.SPHERE_LIST
        m.action = Marker.ADD
        m.scale.x = m.scale.y = m.scale.z = 0.04
        m.pose.orientation.w = 1.0
        m.color.r, m.color.g, m.color.b = (0.1, 0.8, 0.2) if conditioned else (0.8, 0.6, 0.1)
        m.color.a = float(1.0 - 0.8 * k / max(steps - 1, 1))
        m.points = [Point(x=float(p[0]), y=float(p[1]), z=float(p[2])) for p in pts]
        out.markers.append(m)
    return out


def get_message(msgtype: str):
    """'sensor_msgs/msg/JointState' -> the rclpy message class."""
    import importlib

    package, kind, name = msgtype.split("/")
    return getattr(importlib.import_module(f"{package}.{kind}"), name)


def copy_bag_message(src, dst) -> None:
    """Copy a rosbags message (dataclass) into the rclpy message of the same type."""
    for name in dst.get_fields_and_field_types():
        value = getattr(src, name)
        current = getattr(dst, name)
        if hasattr(current, "get_fields_and_field_types"):
            copy_bag_message(value, current)
        elif hasattr(value, "tolist"):
            setattr(dst, name, value.tolist())
        else:
            setattr(dst, name, value)
