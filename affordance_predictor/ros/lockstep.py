"""Lock-step replay of a bag through running nodes.

The bag is cut into 20 Hz ticks. For each tick the player publishes the tick's mocap
messages (paced, so that the nodes' sensor-data queues never overflow), then /clock at the
tick time, and waits for the predictor's answer to it before going on. Nodes run with
``use_sim_time:=true``, so their 20 Hz timers fire once per tick whatever the machine's
speed: the result does not depend on how fast the computer is.
"""

from __future__ import annotations

import threading
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

TICK_NS = 50_000_000
SKELETON = "/mocap/skeleton"


@dataclass
class LockstepResult:
    predictions: list[tuple[float, np.ndarray]] = field(default_factory=list)  # (stamp, (30, J))
    joint_names: list[str] = field(default_factory=list)
    ticks: int = 0
    unanswered: int = 0
    stale: int = 0
    seconds: float = 0.0


class LockstepPlayer:
    """Publishes a bag tick by tick on ``node`` and collects /predicted_motion."""

    def __init__(self, node, bag: Path, topics: list[str] | None = None, answer_timeout_s: float = 2.0,
                 pace_s: float = 0.0005, settle_s: float = 0.002, first_answer_s: float = 20.0):
        from rclpy.qos import QoSProfile
        from rosgraph_msgs.msg import Clock
        from trajectory_msgs.msg import JointTrajectory

        from ..bags.io import BagError, bag_topics
        from .common import RELIABLE_QOS, SENSOR_QOS
        from .replay import get_message

        self.node, self.bag = node, Path(bag)
        found = bag_topics(self.bag)
        self.topics = topics or list(found)
        missing = [t for t in self.topics if t not in found]
        if missing:
            raise BagError(f"{bag}: topics {missing} are not in the bag; it holds {sorted(found)}")
        if SKELETON not in self.topics:
            raise BagError(f"{bag}: lock-step replay needs {SKELETON} (the ticks follow the skeleton stamps)")
        self.types = {t: get_message(found[t]) for t in self.topics}
        self.pubs = {t: node.create_publisher(self.types[t], t, SENSOR_QOS) for t in self.topics}
        self.clock_pub = node.create_publisher(Clock, "/clock", QoSProfile(depth=10))
        self.answer_timeout_s, self.pace_s, self.settle_s = answer_timeout_s, pace_s, settle_s
        self.first_answer_s = first_answer_s
        self._answers: list = []
        self._cond = threading.Condition()
        node.create_subscription(JointTrajectory, "/predicted_motion", self._on_prediction, RELIABLE_QOS)

    def _on_prediction(self, msg) -> None:
        with self._cond:
            self._answers.append(msg)
            self._cond.notify_all()

    def wait_for_nodes(self, timeout_s: float = 60.0) -> None:
        """Until the suite listens to the skeleton and publishes predictions."""
        t0 = time.monotonic()
        while time.monotonic() - t0 < timeout_s:
            if (self.node.count_subscribers(SKELETON) > 0
                    and self.node.count_publishers("/predicted_motion") > 0):
                return
            time.sleep(0.1)
        raise TimeoutError(f"no node subscribed to {SKELETON} and publishing /predicted_motion within "
                           f"{timeout_s:.0f} s; start the suite with use_sim_time:=true")

    def _clock(self, t_ns: int) -> None:
        from rosgraph_msgs.msg import Clock

        c = Clock()
        c.clock.sec, c.clock.nanosec = int(t_ns // 1_000_000_000), int(t_ns % 1_000_000_000)
        self.clock_pub.publish(c)

    def _publish(self, topic: str, msg) -> None:
        from .replay import _copy

        out = self.types[topic]()
        _copy(msg, out)
        self.pubs[topic].publish(out)
        if topic == SKELETON and self.pace_s:
            time.sleep(self.pace_s)

    def run(self, progress: bool = True) -> LockstepResult:
        from tqdm import tqdm

        from ..bags.io import read_bag_messages
        from .common import stamp_to_s

        result = LockstepResult()
        t_start = time.perf_counter()
        first = next_tick = None
        newest = None
        bar = tqdm(desc=f"lock-step {self.bag.name}", unit="tick", disable=not progress)
        for topic, t_ns, msg in read_bag_messages(self.bag, self.topics):
            if first is None:
                first = t_ns
                next_tick = first + 20 * TICK_NS            # 1 s of history before the first tick
                self._clock(first)
            while t_ns > next_tick + 1000:                  # (1 us: stamps rounded to ns)
                self._tick(next_tick, newest, result)
                bar.update(1)
                next_tick += TICK_NS
            self._publish(topic, msg)
            if topic == SKELETON:
                newest = stamp_to_s(msg.header.stamp)
        bar.close()
        result.seconds = time.perf_counter() - t_start
        return result

    def _tick(self, t_ns: int, newest: float | None, result: LockstepResult) -> None:
        """Publish /clock for the tick and wait for a prediction newer than the last one. It
        should be stamped with the newest skeleton sent; one computed on an older sample (the
        message was still in transit when the timer fired) counts as stale."""
        from .common import stamp_to_s

        result.ticks += 1
        last = result.predictions[-1][0] if result.predictions else -np.inf
        time.sleep(self.settle_s)
        self._clock(t_ns)
        deadline = time.monotonic() + (self.answer_timeout_s if result.predictions else self.first_answer_s)
        with self._cond:
            while True:
                fresh = [m for m in self._answers if stamp_to_s(m.header.stamp) > last + 1e-9]
                if fresh:
                    m = fresh[-1]
                    stamp = stamp_to_s(m.header.stamp)
                    result.predictions.append((stamp, np.array([p.positions for p in m.points])))
                    result.joint_names = list(m.joint_names)
                    if newest is not None and abs(stamp - newest) > 1e-6:
                        result.stale += 1
                    del self._answers[:]
                    return
                left = deadline - time.monotonic()
                if left <= 0:
                    result.unanswered += 1
                    return
                self._cond.wait(left)


def run_live(bag: Path, models: Path | None = None, scene: Path | None = None, use_running: bool = False,
             topics: list[str] | None = None, answer_timeout_s: float = 2.0, node_name: str = "evaluate_lockstep",
             progress: bool = True, log=print) -> LockstepResult:
    """Start ``affordance_suite`` with sim time (unless ``use_running``: nodes already run with
    use_sim_time:=true), replay ``bag`` through it in lock-step, stop it, and return its
    predictions."""
    import os
    import signal
    import subprocess
    import sys
    import tempfile

    suite, suite_log = None, None
    if not use_running:
        # The suite started here and this player must hear each other: keep both on this host.
        os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
        cmd = [str(Path(sys.executable).parent / "affordance_suite"), "--ros-args", "-p", "use_sim_time:=true"]
        if models is not None:
            cmd += ["-p", f"models_dir:={Path(models).resolve()}"]
        if scene is not None:
            cmd += ["-p", f"scene_file:={Path(scene).resolve()}"]
        # Its log goes to a file: a pipe nobody reads during the replay could fill and block it.
        suite_log = tempfile.TemporaryFile("w+")
        suite = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=suite_log, text=True)
    import rclpy
    from rclpy.executors import SingleThreadedExecutor

    rclpy.init()
    node = rclpy.create_node(node_name)
    executor = SingleThreadedExecutor()
    executor.add_node(node)
    spinner = threading.Thread(target=executor.spin, daemon=True)
    spinner.start()
    try:
        player = LockstepPlayer(node, bag, topics, answer_timeout_s=answer_timeout_s)
        try:
            player.wait_for_nodes()
        except TimeoutError:
            if suite is not None and suite.poll() is not None:
                suite_log.seek(0)
                raise RuntimeError(f"affordance_suite exited with {suite.returncode}: {suite_log.read()[-2000:]}")
            raise
        result = player.run(progress=progress)
        log(f"lock-step {Path(bag).name}: {result.ticks} ticks, {len(result.predictions)} predictions "
            f"({result.stale} on an older sample), {result.unanswered} unanswered, {result.seconds:.1f} s")
        return result
    finally:
        executor.shutdown()
        node.destroy_node()
        rclpy.try_shutdown()
        if suite is not None:
            suite.send_signal(signal.SIGINT)
            try:
                suite.wait(timeout=20)
            except subprocess.TimeoutExpired:
                suite.kill()
            suite_log.close()
