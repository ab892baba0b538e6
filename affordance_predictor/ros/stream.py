"""Publishing a recorded session on the mocap topics in real time (demo and tests)."""

from __future__ import annotations

import time

from geometry_msgs.msg import PoseStamped
from sensor_msgs.msg import JointState

from .common import SENSOR_QOS, s_to_stamp


class SessionPublisher:
    def __init__(self, node, scene):
        self.skel = node.create_publisher(JointState, "/mocap/skeleton", SENSOR_QOS)
        self.poses = {o.body_name: node.create_publisher(PoseStamped, f"/mocap/objects/{o.topic_name}/pose",
                                                         SENSOR_QOS) for o in scene.objects}

    def publish(self, stamp: float, names, q, objects: dict | None) -> None:
        js = JointState(name=list(names), position=[float(v) for v in q])
        s_to_stamp(stamp, js.header.stamp)
        self.skel.publish(js)
        for name, pose in (objects or {}).items():
            ps = PoseStamped()
            ps.header.frame_id = "world"
            s_to_stamp(stamp, ps.header.stamp)
            ps.pose.position.x, ps.pose.position.y, ps.pose.position.z = map(float, pose[:3])
            (ps.pose.orientation.x, ps.pose.orientation.y, ps.pose.orientation.z,
             ps.pose.orientation.w) = map(float, pose[3:])
            self.poses[name].publish(ps)

    def stream(self, session, start: int, seconds: float, objects_every: int = 1) -> None:
        """Real-time replay of frames start.. at 120 Hz, stamped with the wall clock."""
        names = list(session.joint_names) + sorted(session.scale)
        scale = [session.scale[k] for k in sorted(session.scale)]
        t0 = time.perf_counter()
        for k in range(int(seconds * 120)):
            f = start + k
            objs = {n: tr[f] for n, tr in session.objects.items()} if k % objects_every == 0 else None
            self.publish(time.time(), names, list(session.q[f]) + scale, objs)
            time.sleep(max(0.0, t0 + (k + 1) / 120 - time.perf_counter()))
