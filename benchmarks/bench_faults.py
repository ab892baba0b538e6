"""Fault benchmark: hostile input at volume and a node that dies, while a session plays.

    python benchmarks/bench_faults.py [--seconds 40] [--hostile 10000] [--hostile-s 10] [--suite]

place_node, grasp_node and predictor_node run as three processes (``--suite``: the one-process
suite instead); a publisher process plays a generated session in real time (120 Hz skeleton and
objects). From 5 s on this process sends ``--hostile`` malformed messages over ``--hostile-s``
seconds on the mocap topics: huge and empty arrays, names/values length mismatches, unicode and
long names, NaN/inf, stamps far in the past or future, zero quaternions, poses in another frame.
At 20 s place_node is killed with SIGKILL and restarted 4 s later (three-process layout only).
Prints /predicted_motion's rate over the whole run and its lowest 1 s rate, the latency, what the
predictor's diagnostics said while the place goal was gone, whether every node stayed alive, and
every node's exit code on SIGINT.
"""

from __future__ import annotations

import argparse
import math
import os
import signal
import subprocess
import sys
import threading
import time

import numpy as np

from bench_suite import local_env, publisher_command, start_node


def hostile_messages(rng, joint_names, now: float):
    """One malformed message: (topic kind, builder) -- a JointState or a PoseStamped."""
    from geometry_msgs.msg import PoseStamped
    from sensor_msgs.msg import JointState

    from affordance_predictor.ros.common import s_to_stamp

    kind = int(rng.integers(9))
    if kind < 6:
        js = JointState()
        names = list(joint_names)
        values = [0.0] * len(names)
        stamp = now
        if kind == 0:                                   # huge arrays
            names = [f"joint_{i}" for i in range(5000)]
            values = [0.0] * 5000
        elif kind == 1:                                 # empty
            names, values = [], []
        elif kind == 2:                                 # length mismatch
            values = values[:-7]
        elif kind == 3:                                 # unicode and long names
            names = names[:-1] + ["\u00e9\u4e2d\U0001F600" * 200]
        elif kind == 4:                                 # NaN / inf
            values[int(rng.integers(len(values)))] = float(rng.choice([math.nan, math.inf, -math.inf]))
        else:                                           # stamps far in the past or the future
            stamp = now + float(rng.choice([-1e6, -3600.0, 3600.0, 1e7]))
        js.name, js.position = names, values
        s_to_stamp(max(stamp, 1.0), js.header.stamp)
        return "skeleton", js
    ps = PoseStamped()
    ps.header.frame_id = "world"
    s_to_stamp(now, ps.header.stamp)
    ps.pose.position.x, ps.pose.position.y, ps.pose.position.z = 1.0, 2.0, 0.8
    if kind == 6:                                       # a zero quaternion
        ps.pose.orientation.w = 0.0
    elif kind == 7:                                     # another frame
        ps.pose.orientation.w = 1.0
        ps.header.frame_id = "camera_link"
    else:                                               # NaN position
        ps.pose.orientation.w = 1.0
        ps.pose.position.x = math.nan
    return "pose", ps


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=40.0)
    parser.add_argument("--hostile", type=int, default=10000)
    parser.add_argument("--hostile-s", type=float, default=10.0)
    parser.add_argument("--suite", action="store_true", help="the one-process suite (no node is killed)")
    args = parser.parse_args()
    sys.setswitchinterval(0.0002)
    env = local_env(100, 50)
    import rclpy
    from diagnostic_msgs.msg import DiagnosticArray
    from geometry_msgs.msg import PoseStamped
    from sensor_msgs.msg import JointState
    from trajectory_msgs.msg import JointTrajectory

    from affordance_predictor.body import HumanBody
    from affordance_predictor.ros.common import RELIABLE_QOS, SENSOR_QOS
    from affordance_predictor.scene import load_scene

    exes = ["affordance_suite"] if args.suite else ["place_node", "grasp_node", "predictor_node"]

    def start(e):
        return start_node(e, env, f"/tmp/bench_faults_{e}.log", mode="a")

    procs = {e: start(e) for e in exes}
    rclpy.init()
    node = rclpy.create_node("bench_faults")
    received, diags, outage_messages = [], {}, []
    phase = {"outage": False}

    def on_traj(msg):
        received.append((time.time(), msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9))

    def on_diag(msg):
        for st in msg.status:
            diags[st.name] = st
            if st.name == "predictor_node" and phase["outage"]:
                outage_messages.append((st.level, st.message))

    node.create_subscription(JointTrajectory, "/predicted_motion", on_traj, RELIABLE_QOS)
    node.create_subscription(DiagnosticArray, "/diagnostics", on_diag, RELIABLE_QOS)
    skel = node.create_publisher(JointState, "/mocap/skeleton", SENSOR_QOS)
    scene = load_scene()
    poses = [node.create_publisher(PoseStamped, f"/mocap/objects/{o.topic_name}/pose", SENSOR_QOS)
             for o in scene.objects]
    threading.Thread(target=rclpy.spin, args=(node,), daemon=True).start()
    while len(diags) < 3:
        time.sleep(0.2)
    pub = subprocess.Popen(publisher_command(args.seconds, 1, seed=2), env=env, stdout=subprocess.PIPE,
                           text=True)
    pub.stdout.readline()
    t_start = time.time()
    joint_names = HumanBody.from_urdf().joint_names
    rng = np.random.default_rng(0)
    sent, deaths, killed_at, restarted_at = 0, [], None, None
    while pub.poll() is None:
        now = time.time() - t_start
        if 5.0 <= now < 5.0 + args.hostile_s and sent < args.hostile:
            due = int((now - 5.0) / args.hostile_s * args.hostile) + 1
            while sent < min(due, args.hostile):
                kind, msg = hostile_messages(rng, joint_names, time.time())
                (skel if kind == "skeleton" else poses[sent % len(poses)]).publish(msg)
                sent += 1
        if not args.suite and killed_at is None and now >= 20.0:
            procs["place_node"].send_signal(signal.SIGKILL)
            procs["place_node"].wait()
            killed_at = now
            phase["outage"] = True
        if killed_at is not None and restarted_at is None and now >= killed_at + 4.0:
            procs["place_node"] = start("place_node")
            restarted_at = now
        if restarted_at is not None and now >= restarted_at + 8.0:
            phase["outage"] = False
        for e, p in procs.items():
            if p.poll() is not None and not (e == "place_node" and killed_at is not None and restarted_at is None):
                deaths.append((e, p.returncode, now))
        time.sleep(0.001)
    t_end = time.time()
    time.sleep(0.5)
    alive = {e: p.poll() is None for e, p in procs.items()}
    for p in procs.values():
        p.send_signal(signal.SIGINT)
    codes = {e: p.wait(timeout=30) for e, p in procs.items()}
    first = next((r for r, _ in received if r >= t_start), t_end)
    w0 = max(t_start + 1.5, first)
    times = np.array([r for r, _ in received if w0 <= r <= t_end])
    lat = np.array([(r - s) * 1e3 for r, s in received if w0 <= r <= t_end])
    per_s = np.histogram(times, bins=np.arange(w0, t_end - 1.0 + 1e-9, 1.0))[0] if len(times) else np.zeros(1)
    print(f"{os.cpu_count()} CPU cores; {'suite' if args.suite else 'three node processes'}; {args.seconds:.0f} s of "
          f"a session at 120 Hz; {sent} hostile messages from 5 s to {5 + args.hostile_s:.0f} s"
          + ("" if args.suite else f"; place_node killed (SIGKILL) at {killed_at:.1f} s, restarted at "
             f"{restarted_at:.1f} s"))
    print(f"/predicted_motion: {len(times) / max(t_end - w0, 1e-9):.2f} Hz over {t_end - w0:.1f} s, lowest 1 s "
          f"{per_s.min():d} Hz, highest {per_s.max():d} Hz, 1 s windows under 19.5 Hz: {int((per_s < 19.5).sum())} of "
          f"{len(per_s)}; latency p50 "
          f"{np.percentile(lat, 50):.1f} ms, p99 {np.percentile(lat, 99):.1f} ms")
    print(f"node processes that died unasked: {deaths or 'none'}; alive at the end: {alive}; exit codes on SIGINT: "
          f"{codes}")
    if outage_messages:
        warned = [m for level, m in outage_messages if level == bytes([1])]
        print(f"predictor diagnostics while place_node was gone and 8 s after its restart: {len(outage_messages)} "
              f"messages, {len(warned)} WARN; first WARN: {warned[0] if warned else 'none'}")
    pst = diags.get("predictor_node")
    if pst is not None:
        values = {kv.key: kv.value for kv in pst.values}
        print("predictor rejected messages: " + ", ".join(f"{k}: {v}" for k, v in values.items()
                                                          if k.startswith("rejected")))
    node.destroy_node()
    rclpy.shutdown()


if __name__ == "__main__":
    main()
