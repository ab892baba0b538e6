"""Building the output messages from arrays (no node needed; tests call these directly)."""

from __future__ import annotations

import struct

import numpy as np
from builtin_interfaces.msg import Duration
from geometry_msgs.msg import Point, PointStamped
from nav_msgs.msg import OccupancyGrid
from sensor_msgs.msg import PointCloud2, PointField
from std_msgs.msg import ColorRGBA
from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint
from visualization_msgs.msg import Marker, MarkerArray


#: A serialized PoseStamped: the 4-byte CDR encapsulation (little endian: 00 01), then stamp
#: (int32 sec, uint32 nanosec) and frame_id (uint32 length with the NUL, the bytes), then 7
#: float64 (position x y z, orientation x y z w) aligned to 8 bytes of the payload.
_STAMP = struct.Struct("<iII")
_POSE = struct.Struct("<7d")


def parse_pose_stamped(data: bytes) -> tuple[int, int, str, tuple[float, ...]] | None:
    """The stamp (sec, nanosec), frame_id and the 7 pose values of a serialized
    ``geometry_msgs/PoseStamped``, read straight from its bytes (a fraction of the cost of
    building the message objects, at 1,200 object poses a second); None where the bytes are
    not a little-endian CDR PoseStamped (the caller then decodes it the usual way)."""
    if len(data) < 4 + 12 + 56 or data[0] != 0 or data[1] != 1:
        return None
    sec, nanosec, n = _STAMP.unpack_from(data, 4)
    if n < 1 or 16 + n > len(data) or data[16 + n - 1] != 0:
        return None
    offset = 4 + ((12 + n + 7) & ~7)
    if offset + 56 != len(data):
        return None
    try:
        frame = bytes(data[16:16 + n - 1]).decode("utf-8")
    except UnicodeDecodeError:
        return None
    return sec, nanosec, frame, _POSE.unpack_from(data, offset)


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


#: How long a viewer shows a marker without a newer one (s): a stopped node's last markers
#: disappear instead of staying forever (and a DELETEALL follows once the node notices).
MARKER_LIFETIME_S = 0.5
#: The predicted skeletons drawn in ``/predicted_motion/markers``: every 5th step (each 250 ms).
SKELETON_EVERY = 5


def _marker(header, ns: str, mid: int, kind: int) -> Marker:
    m = Marker()
    m.header = header
    m.ns = ns
    m.id = mid
    m.type = kind
    m.action = Marker.ADD
    m.lifetime.sec, m.lifetime.nanosec = int(MARKER_LIFETIME_S), int(round(MARKER_LIFETIME_S % 1 * 1e9))
    m.pose.orientation.w = 1.0
    return m


def delete_all(header, ns: str = "") -> Marker:
    """A DELETEALL (of everything shown from this topic; RViz reads an empty namespace as all)."""
    m = Marker()
    m.header = header
    m.ns = ns
    m.action = Marker.DELETEALL
    return m


def _time_colour(frac: float) -> ColorRGBA:
    """Colour by time along the horizon: green now, through yellow, to red at 1.5 s."""
    return ColorRGBA(r=float(min(1.0, 2 * frac)), g=float(min(1.0, 2 * (1 - frac))), b=0.1, a=0.9)


def prediction_markers(header, key_positions: np.ndarray, conditioned: bool, now: np.ndarray | None = None,
                       links: np.ndarray | None = None, bones=()) -> MarkerArray:
    """The prediction for viewers, after a DELETEALL (a shorter prediction leaves no stale
    markers behind), each marker expiring after ``MARKER_LIFETIME_S``:

    * ``predicted_key_joints``: one sphere list per horizon step (green when conditioned on a
      goal, amber when not), fading with time;
    * with ``links`` (T, L, 3), ``now`` (L, 3) and ``bones`` (index pairs): ``skeleton_now``, the
      skeleton of the newest sample as a white line list, and ``skeleton_predicted``, every
      ``SKELETON_EVERY``-th predicted skeleton as one line list coloured by time."""
    out = MarkerArray()
    out.markers.append(delete_all(header))
    steps = len(key_positions)
    for k, pts in enumerate(key_positions):
        m = _marker(header, "predicted_key_joints", k, Marker.SPHERE_LIST)
        m.scale.x = m.scale.y = m.scale.z = 0.04
        m.color.r, m.color.g, m.color.b = (0.1, 0.8, 0.2) if conditioned else (0.8, 0.6, 0.1)
        m.color.a = float(1.0 - 0.8 * k / max(steps - 1, 1))
        m.points = [Point(x=float(p[0]), y=float(p[1]), z=float(p[2])) for p in pts]
        out.markers.append(m)
    if links is not None and now is not None and len(bones):
        a, b = np.array([i for i, _ in bones]), np.array([j for _, j in bones])
        m = _marker(header, "skeleton_now", 0, Marker.LINE_LIST)
        m.scale.x = 0.02
        m.color = ColorRGBA(r=1.0, g=1.0, b=1.0, a=1.0)
        seg = np.stack([now[a], now[b]], axis=1).reshape(-1, 3)
        m.points = [Point(x=float(p[0]), y=float(p[1]), z=float(p[2])) for p in seg]
        out.markers.append(m)
        m = _marker(header, "skeleton_predicted", 0, Marker.LINE_LIST)
        m.scale.x = 0.012
        m.color = ColorRGBA(r=1.0, g=1.0, b=1.0, a=1.0)
        for k in range(SKELETON_EVERY - 1, len(links), SKELETON_EVERY):
            colour = _time_colour((k + 1) / len(links))
            seg = np.stack([links[k][a], links[k][b]], axis=1).reshape(-1, 3)
            m.points += [Point(x=float(p[0]), y=float(p[1]), z=float(p[2])) for p in seg]
            m.colors += [colour] * len(seg)
        out.markers.append(m)
    return out


def links_cloud(header, positions: np.ndarray, radii, dt: float = 0.05) -> PointCloud2:
    """Every link's predicted position at every horizon step: ``positions`` (T, L, 3) ->
    PointCloud2 with fields ``x y z t link radius`` (t: seconds from the header stamp, step k at
    k * dt; link: index into the links list; radius: the segment's capsule radius, m)."""
    steps, n = positions.shape[:2]
    t = np.repeat(np.arange(1, steps + 1) * dt, n)
    link = np.tile(np.arange(n), steps)
    r = np.tile(np.asarray(radii, dtype=float), steps)
    flat = positions.reshape(-1, 3)
    return point_cloud(header, {"x": flat[:, 0], "y": flat[:, 1], "z": flat[:, 2], "t": t, "link": link,
                                "radius": r})


def place_markers(header, components: np.ndarray, yaws, goal) -> MarkerArray:
    """The placeability mixture for viewers: one flat disc per kernel (semi-axes 2 sigma along
    the surface's axes, opacity by weight) and the goal p* as a sphere, after a DELETEALL."""
    out = MarkerArray()
    out.markers.append(delete_all(header))
    peak = float(components[:, 3].max()) if len(components) else 1.0
    for i, (x, y, z, w, su, sv, surface) in enumerate(components):
        m = _marker(header, "place_density", i, Marker.CYLINDER)
        m.pose.position = Point(x=float(x), y=float(y), z=float(z) + 0.002)
        yaw = float(yaws[int(surface)])
        m.pose.orientation.z, m.pose.orientation.w = float(np.sin(yaw / 2)), float(np.cos(yaw / 2))
        m.scale.x, m.scale.y, m.scale.z = float(4 * su), float(4 * sv), 0.004
        m.color = ColorRGBA(r=0.2, g=0.4, b=1.0, a=float(0.1 + 0.8 * w / (peak or 1.0)))
        out.markers.append(m)
    m = _marker(header, "place_goal", 0, Marker.SPHERE)
    m.pose.position = Point(x=float(goal[0]), y=float(goal[1]), z=float(goal[2]))
    m.scale.x = m.scale.y = m.scale.z = 0.05
    m.color = ColorRGBA(r=1.0, g=0.2, b=0.2, a=1.0)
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
