"""Soak benchmark: a long run of 120 Hz mocap through the suite, reported every minute.

    python benchmarks/bench_soak.py [--minutes 30] [--separate]

A publisher process plays a generated session in real time (skeleton and objects at 120 Hz,
stamped with the wall clock; the session loops if the run is longer). Every minute this prints
the minute's /predicted_motion rate and latency p99, the nodes' resident memory, and the
predictor's cycles and skipped cycles so far; at the end the memory growth after the first
minute and the share of skipped cycles.
"""

from __future__ import annotations

import argparse
import os
import signal
import subprocess
import sys
import threading
import time

import numpy as np

from bench_suite import local_env, publisher_command, rss_mb, start_node


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--minutes", type=float, default=30.0)
    parser.add_argument("--separate", action="store_true", help="the three nodes as three processes")
    args = parser.parse_args()
    sys.setswitchinterval(0.0002)
    env = local_env(160, 40)
    import rclpy
    from diagnostic_msgs.msg import DiagnosticArray
    from trajectory_msgs.msg import JointTrajectory

    from affordance_predictor.ros.common import RELIABLE_QOS

    exes = ["place_node", "grasp_node", "predictor_node"] if args.separate else ["affordance_suite"]
    procs = [start_node(e, env, f"/tmp/bench_soak_{e}.log") for e in exes]
    rclpy.init()
    node = rclpy.create_node("soak_listener")
    received, diags = [], {}
    lock = threading.Lock()

    def on_traj(msg):
        with lock:
            received.append((time.time(), msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9))

    def on_diag(msg):
        for st in msg.status:
            diags[st.name] = {kv.key: kv.value for kv in st.values}

    node.create_subscription(JointTrajectory, "/predicted_motion", on_traj, RELIABLE_QOS)
    node.create_subscription(DiagnosticArray, "/diagnostics", on_diag, RELIABLE_QOS)
    threading.Thread(target=rclpy.spin, args=(node,), daemon=True).start()
    while len(diags) < 3:
        time.sleep(0.2)
    seconds = args.minutes * 60.0
    pub = subprocess.Popen(publisher_command(seconds, 1, seed=3, session_s=min(seconds, 600.0)), env=env,
                           stdout=subprocess.PIPE, text=True)
    pub.stdout.readline()
    t_start = time.time()
    print(f"{os.cpu_count()} CPU cores; {'three node processes' if args.separate else 'suite'}; {args.minutes:g} min "
          f"of 120 Hz mocap")
    print(f"{'minute':>6s} {'Hz':>7s} {'p99 ms':>7s} {'RSS MB':>7s} {'cycles':>8s} {'skipped':>8s}")
    rss, minute = [], 0
    while pub.poll() is None:
        time.sleep(min(1.0, max(0.0, t_start + 60.0 * (minute + 1) - time.time())))
        if time.time() < t_start + 60.0 * (minute + 1):
            continue
        a, b = t_start + 60.0 * minute, t_start + 60.0 * (minute + 1)
        with lock:
            window = [(r, s) for r, s in received if a <= r < b]
        lat = np.array([(r - s) * 1e3 for r, s in window]) if window else np.zeros(1)
        mb = sum(rss_mb(p.pid) for p in procs)
        rss.append(mb)
        pred = diags.get("predictor_node", {})
        print(f"{minute + 1:6d} {len(window) / 60.0:7.2f} {np.percentile(lat, 99):7.1f} {mb:7.0f} "
              f"{pred.get('cycles', '?'):>8s} {pred.get('skipped cycles', '?'):>8s}", flush=True)
        minute += 1
    time.sleep(0.5)
    for p, e in zip(procs, exes):
        if p.poll() is not None:
            print(f"{e} exited with code {p.returncode} during the run (see /tmp/bench_soak_{e}.log)")
        p.send_signal(signal.SIGINT)
    codes = [p.wait(timeout=30) for p in procs]
    pred = diags.get("predictor_node", {})
    cycles, skipped = int(pred.get("cycles", 0)), int(pred.get("skipped cycles", 0))
    if rss:
        print(f"memory growth after the first minute: {rss[-1] - rss[0]:+.1f} MB ({rss[0]:.0f} -> {rss[-1]:.0f} MB); "
              f"skipped cycles {skipped} of {cycles} ({100.0 * skipped / max(cycles, 1):.3f} %); exit codes {codes}")
    node.destroy_node()
    rclpy.shutdown()


if __name__ == "__main__":
    main()
