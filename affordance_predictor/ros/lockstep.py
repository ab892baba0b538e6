"""Lock-step replay of a bag through running nodes.

The nodes start a cycle on the first skeleton sample of each 50 ms period of the sample
clock (``online.window.TickRule``). The player sends the bag in order (reliably), and before
each sample that starts a cycle it publishes /clock at that sample's stamp, waits until the
nodes acknowledged every message sent before it, sends it, and waits for the predictor's
answer stamped with it before going on. So the nodes see exactly the samples the offline
evaluation sees, whatever the machine's speed. Nodes run with ``use_sim_time:=true`` and
``mocap_reliable:=true`` (no solve budget; the suite's predictor waits for the affordance
cycles of the previous sample).
"""

from __future__ import annotations

import threading
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..data.history import STEP_S, window_times
from ..online.inputs import TimedBuffer
from ..bags.io import SKELETON_TOPIC as SKELETON
from ..online.window import TickRule, lockstep_order, stamp_ns, stamp_seconds


@dataclass
class LockstepResult:
    predictions: list[tuple[float, np.ndarray]] = field(default_factory=list)  # (stamp, (30, J))
    joint_names: list[str] = field(default_factory=list)
    ticks: int = 0
    unanswered: int = 0
    stale: int = 0              # answers on another sample than the one waited for
    seconds: float = 0.0


class LockstepPlayer:
    """Publishes a bag cycle by cycle on ``node`` and collects /predicted_motion.

    ``answer_timeout_s`` only guards against nodes that died: a busy machine makes the wait
    longer, never a tick unanswered."""

    def __init__(self, node, bag: Path, topics: list[str] | None = None, answer_timeout_s: float = 120.0,
                 pace_s: float = 0.0005, settle_s: float = 0.002, rate_hz: float = 1.0 / STEP_S):
        from rclpy.qos import QoSProfile
        from rosgraph_msgs.msg import Clock
        from trajectory_msgs.msg import JointTrajectory

        from ..bags.io import BagError, bag_topics
        from .common import LOCKSTEP_QOS, RELIABLE_QOS
        from .messages import get_message

        self.node, self.bag = node, Path(bag)
        found = bag_topics(self.bag)
        self.topics = topics or list(found)
        missing = [t for t in self.topics if t not in found]
        if missing:
            raise BagError(f"{bag}: topics {missing} are not in the bag; it holds {sorted(found)}")
        if SKELETON not in self.topics:
            raise BagError(f"{bag}: lock-step replay needs {SKELETON} (the cycles follow the skeleton stamps)")
        self.types = {t: get_message(found[t]) for t in self.topics}
        # Reliable, so that before each sample that starts a cycle the player can wait until the
        # nodes (run with mocap_reliable:=true) hold everything sent before it.
        self.pubs = {t: node.create_publisher(self.types[t], t, LOCKSTEP_QOS) for t in self.topics}
        self._unacked: set[str] = set()
        self.clock_pub = node.create_publisher(Clock, "/clock", QoSProfile(depth=10))
        self.answer_timeout_s, self.pace_s, self.settle_s = answer_timeout_s, pace_s, settle_s
        self.rate_hz = rate_hz
        self._answers: dict[int, object] = {}
        self._cond = threading.Condition()
        node.create_subscription(JointTrajectory, "/predicted_motion", self._on_prediction, RELIABLE_QOS)

    def _on_prediction(self, msg) -> None:
        with self._cond:
            self._answers[stamp_ns(msg.header.stamp.sec, msg.header.stamp.nanosec)] = msg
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
        from .messages import copy_bag_message

        out = self.types[topic]()
        copy_bag_message(msg, out)
        self.pubs[topic].publish(out)
        self._unacked.add(topic)
        if topic == SKELETON and self.pace_s:
            time.sleep(self.pace_s)

    def run(self, progress: bool = True, alive=lambda: True) -> LockstepResult:
        """Replay the bag; ``alive()`` False (the nodes' process ended) stops the waits."""
        from tqdm import tqdm

        from ..bags.io import read_bag_messages

        result = LockstepResult()
        t_start = time.perf_counter()
        ticks = TickRule(self.rate_hz)
        # The skeleton stamps sent, to tell (as the nodes' buffers do) whether a cycle has its
        # 1 s window and so will answer.
        sent = TimedBuffer(seconds=3.0)
        bar = tqdm(desc=f"lock-step {self.bag.name}", unit="tick", disable=not progress)
        for topic, _, msg in lockstep_order(read_bag_messages(self.bag, self.topics)):
            if topic != SKELETON:
                self._publish(topic, msg)
                continue
            t_ns = stamp_ns(msg.header.stamp.sec, msg.header.stamp.nanosec)
            stamp = stamp_seconds(msg.header.stamp.sec, msg.header.stamp.nanosec)
            sent.add(stamp, None)
            if ticks(t_ns) is None or sent.at(window_times(stamp), until=stamp) is None:
                self._publish(topic, msg)
                continue
            # A sample that starts a cycle: the clock at its stamp, every message before it
            # received, then the sample, then its answer.
            self._clock(t_ns)
            self._settle()
            self._publish(topic, msg)
            self._wait(t_ns, result, alive)
            bar.update(1)
        bar.close()
        result.seconds = time.perf_counter() - t_start
        return result

    def _settle(self) -> None:
        """Until the nodes acknowledged every message sent since the last cycle (reliable
        delivery), then a moment for their input thread to take them."""
        from rclpy.duration import Duration

        for topic in self._unacked:
            self.pubs[topic].wait_for_all_acked(Duration(seconds=self.answer_timeout_s))
        self._unacked.clear()
        time.sleep(self.settle_s)

    def _wait(self, t_ns: int, result: LockstepResult, alive) -> None:
        result.ticks += 1
        deadline = time.monotonic() + self.answer_timeout_s
        with self._cond:
            while t_ns not in self._answers:
                left = deadline - time.monotonic()
                if left <= 0 or not alive():
                    result.unanswered += 1
                    break
                self._cond.wait(min(left, 1.0))
            m = self._answers.pop(t_ns, None)
            result.stale += sum(1 for k in self._answers if k < t_ns)
            self._answers.clear()
        if m is not None:
            result.predictions.append((stamp_seconds(m.header.stamp.sec, m.header.stamp.nanosec),
                                       np.array([p.positions for p in m.points])))
            result.joint_names = list(m.joint_names)


def player_profile() -> str:
    from ..resources import resource_path

    return str(resource_path("fastdds_lockstep.xml"))


def use_player_profile() -> None:
    """The player's reliable writers need a short heartbeat period for wait_for_all_acked. Fast
    DDS reads its profile file once per process, at the first participant: call this before
    rclpy is first initialised in a process that will play in lock-step (a profile of the
    user's wins)."""
    import os

    os.environ.setdefault("FASTRTPS_DEFAULT_PROFILES_FILE", player_profile())


def suite_env() -> dict:
    """The environment for nodes started by the player: without the player's profile."""
    import os

    env = dict(os.environ)
    if env.get("FASTRTPS_DEFAULT_PROFILES_FILE") == player_profile():
        del env["FASTRTPS_DEFAULT_PROFILES_FILE"]
    return env


def run_live(bag: Path, models: Path | None = None, scene: Path | None = None, use_running: bool = False,
             topics: list[str] | None = None, answer_timeout_s: float = 120.0, node_name: str = "evaluate_lockstep",
             progress: bool = True, log=print, settings: list[str] | None = None) -> LockstepResult:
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
        cmd = [str(Path(sys.executable).parent / "affordance_suite"), "--ros-args", "-p", "use_sim_time:=true",
               "-p", "mocap_reliable:=true"]
        if models is not None:
            cmd += ["-p", f"models_dir:={Path(models).resolve()}"]
        if scene is not None:
            cmd += ["-p", f"scene_file:={Path(scene).resolve()}"]
        for item in settings or ():            # NAME=VALUE solver settings, as parameters
            cmd += ["-p", item.replace("=", ":=", 1)]
        # Its log goes to a file: a pipe nobody reads during the replay could fill and block it.
        suite_log = tempfile.TemporaryFile("w+")
        suite = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=suite_log, text=True, env=suite_env())
    import rclpy
    from rclpy.executors import SingleThreadedExecutor

    use_player_profile()
    rclpy.init()
    node = rclpy.create_node(node_name)
    executor = SingleThreadedExecutor()
    executor.add_node(node)
    # Spun until a flag says stop, and joined before the executor is shut down: shutting an
    # executor down while another thread sits in its spin() can leave that thread spinning at
    # full speed (seen once after a replay: 15 min of CPU, the process never ended).
    from .run import spin_until

    stop = threading.Event()
    spinner = threading.Thread(target=spin_until, args=(executor, stop), daemon=True)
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
        result = player.run(progress=progress, alive=lambda: suite is None or suite.poll() is None)
        log(f"lock-step {Path(bag).name}: {result.ticks} ticks, {len(result.predictions)} predictions "
            f"({result.stale} on an older sample), {result.unanswered} unanswered, {result.seconds:.1f} s")
        return result
    finally:
        stop.set()
        spinner.join(timeout=5.0)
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
