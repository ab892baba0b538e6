"""Suite benchmark: the three nodes in one process under a 120 Hz mocap stream.

    python benchmarks/bench_suite.py [--seconds 300] [--objects-hz 120]

A publisher process replays a generated session in real time (skeleton at 120 Hz, every object
pose at --objects-hz, stamped with the wall clock); the suite runs as its own process; this
process subscribes to /predicted_motion and /diagnostics. Prints the achieved prediction rate,
p50/p99 latency from the newest skeleton stamp used to reception here, skipped cycles, and the
suite's resident memory when the nodes are ready, after the first 10 s of data and at the end.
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

#: The mocap source of the benchmarks, run as its own process:
#:   python -c PUBLISHER SECONDS OBJECTS_EVERY SEED SESSION_S
#: a generated person (seed SEED) played in real time, stamped with the wall clock, skeleton at
#: 120 Hz and objects every OBJECTS_EVERY frames; a session of SESSION_S seconds (0: as long as
#: the run) is looped for the SECONDS of the run.
PUBLISHER = r'''
import sys
sys.setswitchinterval(0.0002)
import rclpy
from affordance_predictor.ros.stream import SessionPublisher
from affordance_predictor.scene import load_scene
from affordance_predictor.sim.person import sample_people
from affordance_predictor.sim.session import simulate_session
seconds, every, seed, session_s = float(sys.argv[1]), int(sys.argv[2]), int(sys.argv[3]), float(sys.argv[4])
session_s = session_s or seconds
scene = load_scene()
session = simulate_session(scene, sample_people(5, 0)[4], session_s / 60 + 0.2, seed=seed)
rclpy.init()
node = rclpy.create_node("bench_mocap")
publisher = SessionPublisher(node, scene)
print("ready", flush=True)
left = seconds
while left > 0:                       # the stamps are wall time, so a looped session goes on
    publisher.stream(session, 0, min(left, session_s), objects_every=every)
    left -= session_s
node.destroy_node()
rclpy.shutdown()
'''


def publisher_command(seconds: float, objects_every: int = 1, seed: int = 1, session_s: float = 0.0) -> list[str]:
    """The command line of the mocap source (``PUBLISHER``)."""
    return [sys.executable, "-c", PUBLISHER, str(seconds), str(objects_every), str(seed), str(session_s)]


def local_env(domain_base: int, domains: int) -> dict:
    """The environment with a DDS domain of this run's own (``domain_base`` + pid % ``domains``),
    kept on this host; set for this process too, before it first uses DDS."""
    env = dict(os.environ, ROS_DOMAIN_ID=str(domain_base + os.getpid() % domains),
               ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST")
    os.environ.update(env)
    return env


def start_node(exe: str, env: dict, log: str, ros_args=(), mode: str = "w") -> subprocess.Popen:
    """One installed node executable (``place_node``, ``affordance_suite``, ...), its stderr to ``log``."""
    return subprocess.Popen([os.path.join(os.path.dirname(sys.executable), exe), *ros_args], env=env,
                            stdout=subprocess.DEVNULL, stderr=open(log, mode))


def rss_mb(pid: int) -> float:
    """Resident memory of a process and of its child processes, if it has any."""
    total = 0.0
    with open(f"/proc/{pid}/status") as f:
        for line in f:
            if line.startswith("VmRSS:"):
                total += int(line.split()[1]) / 1024
    try:
        children = open(f"/proc/{pid}/task/{pid}/children").read().split()
    except OSError:
        children = []
    return total + sum(rss_mb(int(c)) for c in children)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=300.0)
    parser.add_argument("--objects-hz", type=float, default=120.0)
    parser.add_argument("--separate", action="store_true",
                        help="run place_node, grasp_node and predictor_node as three processes instead")
    parser.add_argument("--param", action="append", default=[], metavar="NAME:=VALUE",
                        help="a node parameter for the suite (repeatable), e.g. solve_budget_ms:=0.0")
    args = parser.parse_args()
    sys.setswitchinterval(0.0002)
    env = local_env(150, 50)
    import rclpy
    from diagnostic_msgs.msg import DiagnosticArray
    from trajectory_msgs.msg import JointTrajectory

    from affordance_predictor.online.health import parse_series
    from affordance_predictor.ros.common import RELIABLE_QOS

    exes = ["place_node", "grasp_node", "predictor_node"] if args.separate else ["affordance_suite"]
    ros_args = ["--ros-args"] + [a for p in args.param for a in ("-p", p)] if args.param else []
    procs = [start_node(e, env, f"/tmp/bench_suite_{e}.log", ros_args) for e in exes]
    rclpy.init()
    node = rclpy.create_node("bench_listener")
    received, diags = [], {}

    def on_traj(msg):
        received.append((time.time(), msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9))

    reasons, cycle_ms, node_ms, input_age_ms, cuts, costs = {}, [], {}, [], [0], []

    def on_diag(msg):
        # Each node reports once a second, with the per-cycle series of that second.
        for st in msg.status:
            values = diags[st.name] = {kv.key: kv.value for kv in st.values}
            if st.name == "predictor_node":
                cycle_ms.extend(parse_series(values.get("cycle latencies ms (last period)", "")))
                if "solves cut by the time budget" in values:
                    cuts[0] = max(cuts[0], int(values["solves cut by the time budget"]))
                costs.extend(parse_series(values.get("objective of conditioned solves (last period)", "")))
                input_age_ms.extend(1e3 * v for v in parse_series(values.get("input ages s (last period)", "")))
                outcomes = values.get("outcomes in the last period", "none")
                for item in outcomes.split("; ") if outcomes != "none" else ():
                    key, _, count = item.rpartition(": ")
                    reasons[key] = reasons.get(key, 0) + int(count)
            else:
                # The affordance nodes' cycles that computed an estimate.
                node_ms.setdefault(st.name, []).extend(
                    parse_series(values.get("latency of cycles with an estimate ms (last period)", "")))

    node.create_subscription(JointTrajectory, "/predicted_motion", on_traj, RELIABLE_QOS)
    node.create_subscription(DiagnosticArray, "/diagnostics", on_diag, RELIABLE_QOS)
    spin = threading.Thread(target=rclpy.spin, args=(node,), daemon=True)
    spin.start()
    while len(diags) < 3:
        time.sleep(0.2)
    rss_start = sum(rss_mb(p.pid) for p in procs)
    every = max(1, int(round(120 / args.objects_hz)))
    pub = subprocess.Popen(publisher_command(args.seconds, every), env=env,
                           stdout=subprocess.PIPE, text=True)
    pub.stdout.readline()
    t_start = time.time()
    rss_track = []          # (seconds since the stream began, MB), once a second

    def sample_rss():
        while pub.poll() is None:
            rss_track.append((time.time() - t_start, sum(rss_mb(p.pid) for p in procs)))
            time.sleep(1.0)

    threading.Thread(target=sample_rss, daemon=True).start()
    pub.wait()
    t_end = time.time()
    time.sleep(0.5)
    rss_end = sum(rss_mb(p.pid) for p in procs)
    for p, e in zip(procs, exes):
        if p.poll() is not None:
            print(f"{e} exited with code {p.returncode} during the run (see /tmp/bench_suite_{e}.log)")
    skipped = diags.get("predictor_node", {}).get("skipped cycles", "?")
    for p in procs:
        p.send_signal(signal.SIGINT)
    for p in procs:
        p.wait(timeout=20)
    # The rate counts from the first prediction after the stream began (before it: DDS discovery
    # and the first 1 s of history), or from 1.5 s in, whichever is later.
    first = next((r for r, _ in received if r >= t_start), t_end)
    w_start = max(t_start + 1.5, first)
    window = [(r, s) for r, s in received if w_start <= r <= t_end]
    lat = np.array([(r - s) * 1e3 for r, s in window])
    rate = len(window) / max(t_end - w_start, 1e-9)
    print(f"{os.cpu_count()} CPU cores; {args.seconds:.0f} s of 120 Hz skeleton, objects at "
          f"{120 / every:.0f} Hz ({len(received)} predictions received)")
    print(f"/predicted_motion rate: {rate:.2f} Hz (target 20 Hz +- 2 %), counted over {t_end - w_start:.1f} s; "
          f"first prediction {first - t_start:.1f} s after the stream began")
    print(f"latency newest skeleton stamp -> received: p50 {np.percentile(lat, 50):.1f} ms, "
          f"p99 {np.percentile(lat, 99):.1f} ms")
    print(f"skipped cycles (predictor_node): {skipped}")
    if cycle_ms:
        c = np.array(cycle_ms)
        print(f"predictor cycle compute time: p50 {np.percentile(c, 50):.1f} ms, p99 {np.percentile(c, 99):.1f} ms, "
              f"max {c.max():.1f} ms")
    if input_age_ms:
        print(f"predictor input age (newest skeleton stamp to its diagnostics, after the trajectory and markers): p50 "
              f"{np.percentile(input_age_ms, 50):.1f} ms, p99 {np.percentile(input_age_ms, 99):.1f} ms")
    for name, values in sorted((k, v) for k, v in node_ms.items() if v):
        print(f"{name} cycle compute time (cycles with an estimate): p50 {np.percentile(values, 50):.1f} ms, "
              f"p99 {np.percentile(values, 99):.1f} ms")
    print(f"goal solves cut by the predictor's time budget (solve_budget_ms): {cuts[0]} of {len(costs)} conditioned")
    if costs:
        print(f"optimiser objective of the conditioned cycles: median {np.median(costs):.6f}, mean {np.mean(costs):.5f}")
    print("predictor cycles by outcome: " + ", ".join(f"{k}: {v}" for k, v in sorted(reasons.items())))
    after10 = next((mb for t, mb in rss_track if t >= 10.0), rss_end)
    print(f"{'three node processes' if args.separate else 'suite'} resident memory: ready {rss_start:.0f} MB, "
          f"after 10 s of data {after10:.0f} MB, end {rss_end:.0f} MB; growth from 10 s to the end "
          f"{rss_end - after10:+.0f} MB, over the whole run {rss_end - rss_start:+.0f} MB")
    node.destroy_node()
    rclpy.shutdown()


if __name__ == "__main__":
    main()
