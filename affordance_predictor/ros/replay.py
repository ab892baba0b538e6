"""replay: publish a rosbag2 (MCAP) bag with its original timing, faster, as fast as possible, or in lock-step.

    replay BAG [--rate 2.0] [--clock] [--topics /mocap/skeleton ...] [--loop]
    replay BAG --lockstep

With --clock it also publishes /clock (rosgraph_msgs/Clock) from the bag's stamps, once per
bag time (before that time's messages), for nodes run with use_sim_time:=true. With --lockstep it waits, after each skeleton sample that starts
a cycle (the first of each 50 ms of sample time), for the predictor's answer to it on
/predicted_motion before going on (run the nodes with use_sim_time:=true and
mocap_reliable:=true: the player publishes reliably and waits until everything sent before
such a sample was received). Truncated, corrupt or foreign bags give a clear error.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="replay", description=__doc__.splitlines()[0])
    p.add_argument("bag", type=Path, help="rosbag2 directory (metadata.yaml + .mcap) or an .mcap file")
    p.add_argument("--rate", type=float, default=1.0, help="speed factor (0 = as fast as possible)")
    p.add_argument("--clock", action="store_true", help="publish /clock from the bag's stamps")
    p.add_argument("--topics", nargs="+", default=None, help="only these topics")
    p.add_argument("--loop", action="store_true", help="start again at the end")
    p.add_argument("--delay", type=float, default=0.0,
                   help="seconds to wait before the first message, so that subscribers started just before "
                        "are discovered and hear the bag from its start (as ros2 bag play --delay)")
    p.add_argument("--lockstep", action="store_true",
                   help="one 20 Hz tick at a time, each waiting for /predicted_motion (implies /clock)")
    p.epilog = "ROS arguments go after --ros-args, e.g. --ros-args -r /mocap/skeleton:=/other/skeleton"
    p.add_argument("--answer-timeout", type=float, default=120.0,
                   help="lock-step: seconds to wait for an answer before counting it unanswered (only "
                        "nodes that died or were never started run into it)")
    return p


def main(argv=None) -> int:
    try:
        return _main(argv)
    except KeyboardInterrupt:
        # Ctrl-C while it was starting (imports, opening the bag): nothing half-done to undo.
        try:
            import rclpy
            rclpy.try_shutdown()
        except Exception:                 # noqa: BLE001 - interrupted before rclpy was usable
            pass
        return 0


def _main(argv=None) -> int:
    argv = sys.argv[1:] if argv is None else list(argv)
    # Everything from --ros-args on is ROS's (remapping, -p use_sim_time:=true, ...).
    cut = argv.index("--ros-args") if "--ros-args" in argv else len(argv)
    args = build_parser().parse_args(argv[:cut])
    ros_args = argv[cut:]
    sys.setswitchinterval(0.0002)
    import rclpy
    from rclpy.executors import ExternalShutdownException
    from rclpy.qos import QoSProfile
    from rosgraph_msgs.msg import Clock
    from tqdm import tqdm

    from ..bags.io import BagError, bag_topics, read_bag_messages
    from .common import SENSOR_QOS
    from .messages import copy_bag_message, get_message

    try:
        topics = bag_topics(args.bag)
        wanted = args.topics or list(topics)
        missing = [t for t in wanted if t not in topics]
        if missing:
            raise BagError(f"{args.bag}: topics {missing} are not in the bag; it holds {sorted(topics)}")
    except BagError as exc:
        print(f"replay: error: {exc}", file=sys.stderr)
        return 2
    if args.lockstep:
        return _lockstep(args)
    rclpy.init(args=["replay"] + ros_args if ros_args else None)
    node = rclpy.create_node("replay")
    pubs = {t: node.create_publisher(get_message(topics[t]), t, SENSOR_QOS) for t in wanted}
    clock_pub = node.create_publisher(Clock, "/clock", QoSProfile(depth=10)) if args.clock else None
    code = 0
    try:
        if args.delay > 0:
            time.sleep(args.delay)
        while True:
            t_wall0 = t_bag0 = last_clock = None
            for topic, t_ns, msg in tqdm(read_bag_messages(args.bag, wanted), desc="replay", unit="msg"):
                if t_bag0 is None:
                    t_wall0, t_bag0 = time.perf_counter(), t_ns
                if args.rate > 0:
                    delay = t_wall0 + (t_ns - t_bag0) * 1e-9 / args.rate - time.perf_counter()
                    if delay > 0:
                        time.sleep(delay)
                if clock_pub is not None and t_ns != last_clock:
                    # Once per bag time (a mocap frame), before that time's messages.
                    c = Clock()
                    c.clock.sec, c.clock.nanosec = int(t_ns // 1_000_000_000), int(t_ns % 1_000_000_000)
                    clock_pub.publish(c)
                    last_clock = t_ns
                ros_msg = get_message(topics[topic])()
                copy_bag_message(msg, ros_msg)
                pubs[topic].publish(ros_msg)
            if not args.loop:
                break
    except BagError as exc:
        print(f"replay: error: {exc}", file=sys.stderr)
        code = 2
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except Exception:                     # noqa: BLE001 - a publish racing Ctrl-C's shutdown
        if rclpy.ok():
            raise
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
    return code


def _lockstep(args) -> int:
    from ..bags.io import BagError
    from .lockstep import run_live

    try:
        run_live(args.bag, use_running=True, topics=args.topics, answer_timeout_s=args.answer_timeout,
                 node_name="replay", log=lambda m: print(f"replay: {m}"))
        return 0
    except BagError as exc:
        print(f"replay: error: {exc}", file=sys.stderr)
        return 2
    except TimeoutError as exc:
        print(f"replay: error: {exc}", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        return 0


if __name__ == "__main__":
    sys.exit(main())
