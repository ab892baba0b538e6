"""Publishing a recorded session on the mocap topics in real time (demo and tests)."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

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


def live_suite(data: Path, scene) -> None:
    """The demo's live step: start ``affordance_suite``, feed it 12 s of person 2 of ``data`` in
    real time, and print what came back on /predicted_motion."""
    sys.setswitchinterval(0.0002)
    from .lockstep import suite_env

    env = dict(suite_env(), ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST",
               ROS_DOMAIN_ID=os.environ.get("ROS_DOMAIN_ID", str(60 + os.getpid() % 40)))
    os.environ.update({k: env[k] for k in ("ROS_AUTOMATIC_DISCOVERY_RANGE", "ROS_DOMAIN_ID")})
    import rclpy
    from trajectory_msgs.msg import JointTrajectory

    from ..body import HumanBody
    from ..data import load_session
    from .common import RELIABLE_QOS

    session = load_session(data, 2, joint_names=HumanBody.from_urdf().joint_names)
    exe = Path(sys.executable).parent / "affordance_suite"
    # Its log goes to a file: a pipe read only at the end would block the suite once it is full.
    log = tempfile.TemporaryFile("w+")
    suite = subprocess.Popen([str(exe)], env=env, stdout=subprocess.DEVNULL, stderr=log, text=True)
    rclpy.init()
    node = rclpy.create_node("demo_probe")
    got = []
    node.create_subscription(JointTrajectory, "/predicted_motion", lambda m: got.append((time.time(), m)),
                             RELIABLE_QOS)
    threading.Thread(target=rclpy.spin, args=(node,), daemon=True).start()
    time.sleep(6.0)                         # the suite loads its models
    pub = SessionPublisher(node, scene)
    grasp = next(a for a in session.ground_truth["actions"] if a["type"] == "grasp")
    t0 = time.time()
    pub.stream(session, max(0, grasp["contact"] - 480), 12.0, objects_every=4)
    t1 = time.time()
    suite.send_signal(signal.SIGINT)
    suite.wait(timeout=20)
    node.destroy_node()
    rclpy.try_shutdown()
    if not got:
        log.seek(0)
        print("      no /predicted_motion received:", log.read()[-500:])
        return
    late = [m for r, m in got if r > t0 + 1.5]
    last = got[-1][1]
    print(f"      /predicted_motion: {len(got)} trajectories ({len(late) / max(t1 - t0 - 1.5, 1e-9):.1f} Hz "
          f"after the first second), {len(last.points)} points x {len(last.joint_names)} joints, "
          f"last point at {last.points[-1].time_from_start.sec + last.points[-1].time_from_start.nanosec * 1e-9:.2f} s")
