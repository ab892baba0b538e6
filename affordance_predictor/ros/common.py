"""What every node shares: QoS profiles, parameters, mocap input handling, diagnostics."""

from __future__ import annotations

import time
from collections import deque
from dataclasses import dataclass, field
from pathlib import Path

import torch
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from geometry_msgs.msg import PoseStamped, Vector3Stamped
from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor, SetParametersResult
from rclpy.callback_groups import MutuallyExclusiveCallbackGroup
from rclpy.clock import Clock, ClockType
from rclpy.exceptions import InvalidParameterValueException
from rclpy.node import Node
from rclpy.serialization import deserialize_message
from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy, qos_profile_sensor_data
from sensor_msgs.msg import JointState
from std_msgs.msg import Header

from ..affordance.grasp_model import HEADS as GRASP_HEADS
from ..body import HumanBody
from ..data.history import RATE_HZ
from ..motion.goal import GoalConfig
from ..online.cycle import TORCH_THREADS
from ..online.estimators import POINT_ESTIMATES
from ..online.health import Health, release_free_heap
from ..online.inputs import InputError, TimedBuffer
from ..online.window import MocapBuffers, Window, apply_scale, stamp_seconds
from ..resources import weights_dir
from ..scene import load_scene
from .messages import parse_pose_stamped

#: The longest joint name a skeleton message may carry (bytes), for its size bound.
MAX_JOINT_NAME_BYTES = 64
#: High-rate mocap streams: best effort, keep only the newest few.
SENSOR_QOS = qos_profile_sensor_data
#: The mocap streams of a lock-step replay (``mocap_reliable``): every message arrives, and the
#: player can wait until it has (``Publisher.wait_for_all_acked``) before the sample that starts
#: a cycle.
LOCKSTEP_QOS = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE, history=HistoryPolicy.KEEP_LAST)
#: Goals and predictions: reliable, a small queue.
RELIABLE_QOS = QoSProfile(depth=5, reliability=ReliabilityPolicy.RELIABLE, history=HistoryPolicy.KEEP_LAST)
WORLD_FRAME = "world"


def stamp_to_s(stamp) -> float:
    return stamp_seconds(stamp.sec, stamp.nanosec)


def s_to_stamp(t: float, msg_stamp) -> None:
    msg_stamp.sec = int(t)
    msg_stamp.nanosec = int(round((t - int(t)) * 1e9)) % 1_000_000_000


@dataclass
class Counters:
    rejected: dict[str, int] = field(default_factory=dict)
    cycles: int = 0
    skipped: int = 0
    time_jumps: int = 0
    last_latency_ms: float = 0.0

    def reject(self, topic: str) -> None:
        self.rejected[topic] = self.rejected.get(topic, 0) + 1

    @property
    def rejected_total(self) -> int:
        return sum(self.rejected.values())


COMMON_PARAMETERS = {
    "scene_file": ("", "scene file (YAML/JSON); empty = the shipped default room"),
    "frame_id": (WORLD_FRAME, "frame of every position in and out (z up, REP 103): poses stamped with another "
                              "frame are rejected and counted"),
    "urdf": ("", "MoGaze-style human URDF; empty = the shipped model"),
    "models_dir": ("", "folder with the model weights; empty = the shipped weights"),
    "rate_hz": (RATE_HZ, "cycle rate (Hz): a cycle starts on the first skeleton sample of each 1/rate_hz "
                        "period of the samples' stamps"),
    "threads": (TORCH_THREADS, "torch CPU threads for this node"),
    "mocap_reliable": (False, "subscribe to the mocap topics with reliable delivery (for lock-step replays, which "
                              "publish reliably; mocap drivers publish best effort, which this then cannot hear)"),
}

#: Allowed values of the node parameters that take one of a few words (the predictor's solver
#: settings are checked by ``GoalConfig``).
CHOICES = {"point_estimate": POINT_ESTIMATES, "grasp_head": GRASP_HEADS}
GOAL_SETTINGS = GoalConfig.parameters()
#: Allowed ranges (inclusive) of the numeric parameters, declared in their descriptors (so that
#: ``ros2 param describe`` and rqt show them) and checked on every change.
RANGES = {"rate_hz": (1.0, 120.0), "threads": (1, 64), **GoalConfig.ranges()}
#: How often each node publishes its status on /diagnostics (s, wall time).
DIAGNOSTICS_PERIOD_S = 1.0


def parameter_descriptor(name: str, default, description: str, read_only: bool) -> ParameterDescriptor:
    """The descriptor a node declares ``name`` with: description, read-only flag and range.
    Dynamic typing, so that ``rate_hz:=20`` (an integer) is taken; ``check_parameter`` types."""
    d = ParameterDescriptor(description=description, dynamic_typing=True, read_only=read_only)
    if name in RANGES:
        lo, hi = RANGES[name]
        if isinstance(default, float):
            d.floating_point_range = [FloatingPointRange(from_value=float(lo), to_value=float(hi), step=0.0)]
        else:
            d.integer_range = [IntegerRange(from_value=int(lo), to_value=int(hi), step=1)]
    return d


def check_parameter(name: str, value, default) -> str | None:
    """Why ``value`` is not a valid value of parameter ``name`` (whose default is ``default``), or
    None when it is. An integer is taken where a float is expected (``rate_hz:=20``)."""
    if name in GOAL_SETTINGS:
        return GoalConfig.check(name, value)
    if isinstance(default, bool) or isinstance(value, bool):
        ok_type = isinstance(value, bool) and isinstance(default, bool)
    elif isinstance(default, float):
        ok_type = isinstance(value, (int, float))
    else:
        ok_type = isinstance(value, type(default))
    if not ok_type:
        want = {float: "a number", int: "an integer", str: "a string", bool: "true or false"}[type(default)]
        return f"{name} must be {want}, not {value!r}"
    if name in CHOICES and value not in CHOICES[name]:
        return f"{name} must be one of {CHOICES[name]}, not {value!r}"
    if name in RANGES and not RANGES[name][0] <= value <= RANGES[name][1]:
        return f"{name} must be within [{RANGES[name][0]:g}, {RANGES[name][1]:g}], not {value!r}"
    return None


class MocapNode(Node):
    """Base of the three nodes: parameters, body, scene, validated mocap buffers, diagnostics."""

    PARAMETERS: dict = {}      # the node's own parameters: name -> (default, description)
    #: Parameters that take effect while the node runs; all others are read once at start-up
    #: and are read-only afterwards (a change is refused with that reason).
    LIVE_PARAMETERS: frozenset = frozenset()
    USES_OBJECTS = True        # subscribe to the object pose topics
    OWN_BODY = False           # the cycle runs FK in its own thread: needs a body of its own in the suite

    @classmethod
    def all_parameters(cls) -> dict:
        return {**COMMON_PARAMETERS, **cls.PARAMETERS}

    def __init__(self, name: str, inputs: "MocapInputs | None" = None, input_node: Node | None = None, board=None,
                 **kwargs):
        super().__init__(name, **kwargs)
        params = self.all_parameters()
        for pname, (default, description) in params.items():
            try:
                self.declare_parameter(pname, default, parameter_descriptor(pname, default, description,
                                                                             pname not in self.LIVE_PARAMETERS))
            except InvalidParameterValueException as exc:
                # A start-up value outside the declared range: say why in our words.
                given = getattr(self, "_parameter_overrides", {}).get(pname)
                reason = check_parameter(pname, given.value, default) if given is not None else None
                raise ValueError(f"{name}: bad parameter: {reason or exc}") from None
        # Start-up values (-p NAME:=VALUE, --params-file) get the same checks as later changes.
        startup = self._check_parameters([self.get_parameter(pname) for pname in params])
        if not startup.successful:
            raise ValueError(f"{name}: bad parameter: {startup.reason}")
        self.add_on_set_parameters_callback(self._on_set_parameters)
        torch.set_num_threads(max(1, int(self.param("threads"))))
        scene_file = self.param("scene_file") or None
        self.scene = load_scene(scene_file)
        urdf = self.param("urdf") or None
        if inputs is not None and not self.OWN_BODY:
            # In the suite a node whose cycle needs no FK of its own uses the shared body,
            # which the input node keeps at the person's segment lengths.
            self.body = inputs.kinematics.body
        else:
            self.body = HumanBody.from_urdf(urdf)
        self.models_dir = Path(self.param("models_dir") or weights_dir())
        self.counters = Counters()
        self.period = 1.0 / float(self.param("rate_hz"))
        self.frame_id = str(self.param("frame_id"))
        if inputs is None:
            # The mocap subscriptions live on this node, or on a separate input node that the
            # suite spins on its own lean executor.
            inputs = MocapInputs(input_node or self, self.scene, self.body, self.USES_OBJECTS,
                                 float(self.param("rate_hz")),
                                 LOCKSTEP_QOS if self.param("mocap_reliable") else SENSOR_QOS, self.frame_id)
        self.inputs = inputs
        self.kin = inputs.kinematics
        #: The suite's in-process goal board (``online.cycle.GoalBoard``), shared by its nodes.
        self.board = board
        # Cycles follow the data: the sample that starts one is queued and triggers a guard
        # condition (from the input thread); its callback runs in the cycle group, so a cycle
        # never waits behind input callbacks (``_on_sample`` decides which queued ones run).
        self.cycle_group = MutuallyExclusiveCallbackGroup()
        self.diag_pub = self.create_publisher(DiagnosticArray, "/diagnostics", RELIABLE_QOS)
        #: The cycles of the current reporting period (``online.health``), published at 1 Hz.
        self.health = Health()
        self._last_tick: int | None = None
        self._guard = None
        #: Samples that started a cycle and wait for it: (tick, stamp), filled by the input thread.
        self._pending: deque = deque(maxlen=64)

    def start_cycles(self) -> None:
        """Run ``cycle(window)`` on every sample that starts a cycle (call at the end of
        ``__init__``, once the node is ready), and publish the node's status once a second (on
        the wall clock: a stopped /clock must not silence it)."""
        self._guard = self.create_guard_condition(lambda: self.guarded(self._on_sample), self.cycle_group)
        self.inputs.buffers.listeners.append(self._on_trigger)
        self.inputs.buffers.reset_listeners.append(lambda _jump_s: self.on_new_timeline())
        self.create_timer(DIAGNOSTICS_PERIOD_S, lambda: self.guarded(self.publish_health),
                          callback_group=self.cycle_group, clock=Clock(clock_type=ClockType.STEADY_TIME))

    def cycle(self, window: Window) -> None:
        """One cycle on ``window`` (the nodes override this)."""

    def on_new_timeline(self) -> None:
        """Time jumped back and the buffers were cleared (called from the input thread); nodes
        with state of their own extend this."""
        self._last_tick = None
        self._pending.clear()

    def _on_trigger(self, _tick: int) -> None:
        """Input thread: a sample started a cycle; remember which and wake the cycle thread."""
        self._pending.append(self.inputs.buffers.trigger)
        self._guard.trigger()

    def _on_sample(self) -> None:
        """The cycles due: on wall time the newest sample's alone (a cycle that could not run in
        its period is skipped, never queued); on simulated time (a lock-step replay) every
        sample's, in order, so that no cycle of a replay depends on the machine's speed."""
        due = []
        while self._pending:
            due.append(self._pending.popleft())
        if not due:
            return
        if not self.sim_time():
            due = due[-1:]
        for trigger in due:
            win = self.start_cycle(trigger)
            if win is not None:
                self.cycle(win)

    def sim_time(self) -> bool:
        """Whether the node runs on simulated time (``use_sim_time``: a replay drives /clock)."""
        return bool(self.get_parameter("use_sim_time").value)

    def health_problems(self) -> list[tuple[int, str]]:
        """Problems of this node beyond its inputs and cycles, as (level, text), for the status
        (nodes extend this; called once a period)."""
        return []

    def publish_health(self) -> None:
        """The status of the last period on /diagnostics (``online.health.Health.report``)."""
        rejected = self.inputs.counters
        counters = {"cycles": self.counters.cycles, "skipped cycles": self.counters.skipped,
                    "rejected messages": rejected.rejected_total + self.counters.rejected_total,
                    "time jumps back (new timelines)": rejected.time_jumps}
        counters.update({f"rejected {k}": v for k, v in {**rejected.rejected, **self.counters.rejected}.items()})
        arrival = self.inputs.last_arrival
        level, message, values = self.health.report(
            DIAGNOSTICS_PERIOD_S, newest_input_s=self.skeleton.newest_stamp,
            now_s=self.get_clock().now().nanoseconds * 1e-9,
            since_input_s=None if arrival is None else time.monotonic() - arrival,
            errors_total=self.counters.rejected.get("cycle errors", 0), problems=self.health_problems(),
            counters=counters)
        status = DiagnosticStatus(level=bytes([level]), name=self.get_name(), message=message,
                                  hardware_id=self.hardware_id)
        status.values = [KeyValue(key=str(k), value=str(v)) for k, v in values.items()]
        arr = DiagnosticArray()
        arr.header.stamp = self.get_clock().now().to_msg()
        arr.status = [status]
        self.diag_pub.publish(arr)
        self.after_health(values)
        release_free_heap(time.monotonic())

    def after_health(self, values: dict) -> None:
        """Called after each status (nodes extend this, e.g. to clear stale markers)."""

    @property
    def hardware_id(self) -> str:
        """What the status is about: the tracked person, as seen in ``frame_id``."""
        return f"human tracked on /mocap/skeleton in frame {self.frame_id!r}"

    # ------------------------------------------------------------------ parameters
    def param(self, name: str):
        return self.get_parameter(name).value

    def _on_set_parameters(self, params) -> SetParametersResult:
        """One callback: check every new value first, and apply them only when all are good (rclpy
        calls the most recently added callback first, so a separate apply callback would run
        before the checks)."""
        result = self._check_parameters(params)
        if result.successful:
            try:
                self._apply_parameters(params)
            except Exception as exc:      # an exception here would leave the caller without an answer
                self.get_logger().error(f"could not apply parameters: {exc}")
                return SetParametersResult(successful=False, reason=f"could not apply: {exc}")
        return result

    def _apply_parameters(self, params) -> None:
        """Act on checked new parameter values (nodes with live-tunable parameters override this)."""

    def _check_parameters(self, params) -> SetParametersResult:
        declared = self.all_parameters()
        for p in params:
            if p.name not in declared:
                continue                   # rclpy's own (use_sim_time) and undeclared names
            reason = check_parameter(p.name, p.value, declared[p.name][0])
            if reason is not None:
                return SetParametersResult(successful=False, reason=reason)
        return SetParametersResult(successful=True)

    @property
    def skeleton(self) -> TimedBuffer:
        return self.inputs.skeleton

    @property
    def objects(self) -> dict[str, TimedBuffer]:
        return self.inputs.objects

    def window(self, trigger: tuple[int, float] | None = None) -> Window | None:
        """The window of the last (or the given) sample that started a cycle
        (``MocapBuffers.window``), or None."""
        win = self.inputs.buffers.window(trigger)
        if win is not None and win.scale and self.body is not self.kin.body:
            # In the suite the shared FK belongs to the first node; this node's own body
            # (used by its cycle alone, e.g. the predictor's goal optimiser) follows it.
            apply_scale(self.body, win.scale)
        return win

    def guarded(self, cycle) -> None:
        """Run one cycle; an unexpected error is logged (throttled) and counted, and the node
        keeps running."""
        try:
            cycle()
        except Exception as exc:  # noqa: BLE001 - one bad cycle must not stop the node
            self.counters.reject("cycle errors")
            self.get_logger().error(f"cycle failed: {type(exc).__name__}: {exc}", throttle_duration_sec=2.0)

    def start_cycle(self, trigger: tuple[int, float] | None = None) -> Window | None:
        """Count the cycle, start its clock and return ``window()``; while the history is not yet
        1 s long, say so in diagnostics and return None. Periods whose cycle could not run (the
        previous one was still busy) count as skipped: they are never queued."""
        self._cycle_t0 = time.perf_counter()
        win = self.window(trigger)
        if win is None:
            self.health.note(1, "waiting for 1 s of skeleton data")
            return None
        if self._last_tick is not None and win.tick > self._last_tick + 1 and win.tick - self._last_tick < 20:
            self.counters.skipped += win.tick - self._last_tick - 1       # (a longer gap: no data came)
        if self._last_tick is not None and win.tick == self._last_tick:
            return None                                                  # this sample's cycle ran already
        self._last_tick = win.tick
        self.counters.cycles += 1
        return win

    def end_cycle(self) -> None:
        self.counters.last_latency_ms = (time.perf_counter() - self._cycle_t0) * 1e3

    def report_cycle(self, level: int, message: str, values: dict, stamp: float, series: dict | None = None) -> None:
        """One finished cycle on the window of ``stamp``, for the next status (after
        ``end_cycle``)."""
        self.health.cycle(level, message, values, self.counters.last_latency_ms, self.input_age_s(stamp), series)

    def input_age_s(self, newest: float) -> float:
        return self.get_clock().now().nanoseconds * 1e-9 - newest


class AffordanceNode(MocapNode):
    """place_node and grasp_node: one affordance cycle (``online.cycle.PlaceCycle`` or
    ``GraspCycle``) per window. In the suite every cycle posts on the goal board, with its goal
    or none, even when it fails: the predictor waits for them on simulated time."""

    def start_affordance(self, affordance) -> None:
        """Use ``affordance`` (its ``run`` and ``kind``) from now on and start the cycles."""
        self.affordance = affordance
        if self.board is not None:
            self.board.register(affordance.kind)
        self.start_cycles()

    def publish_estimate(self, estimate, header) -> None:
        """Publish one estimate (the nodes override this)."""

    def cycle(self, window: Window) -> None:
        out = None
        if self.board is not None:
            # The predictor's cycle on this sample first (it reads the goals of older ones).
            self.board.wait_predicted(window.stamp, self.period)
        try:
            out = self.affordance.run(window)
        finally:
            if self.board is not None:
                self.board.post(self.affordance.kind, window.stamp, out.goal if out is not None else None)
        if out.estimate is not None:
            header = Header(frame_id=self.frame_id)
            s_to_stamp(window.stamp, header.stamp)
            self.publish_estimate(out.estimate, header)
        self.end_cycle()
        self.report_cycle(out.level, out.message, {"eye gaze": "in the window" if window.gaze is not None else
                                                   "none (no /mocap/gaze, or it stopped)"}, window.stamp,
                          {"latency of cycles with an estimate ms": self.counters.last_latency_ms}
                          if out.estimate is not None else None)


class MocapInputs:
    """Validated mocap buffers (``online.window.MocapBuffers``) fed by subscriptions on one
    node; the nodes of one process (the suite) share a single instance, so each message is
    received and checked once."""

    def __init__(self, node: Node, scene, body: HumanBody, with_objects: bool = True, rate_hz: float = RATE_HZ,
                 qos: QoSProfile = SENSOR_QOS, frame_id: str = WORLD_FRAME):
        self.node = node
        self.frame_id = frame_id
        names = [spec.body_name for spec in scene.objects] if with_objects else []
        self.buffers = MocapBuffers(body, names, rate_hz)
        self.buffers.reset_listeners.append(self._on_reset)
        self.counters = Counters()
        self.kinematics = self.buffers.kinematics
        #: When (``time.monotonic``) the newest accepted skeleton sample arrived; None before.
        self.last_arrival: float | None = None
        # Raw: a message is measured before it is decoded, so a hostile one far larger than any
        # skeleton (thousands of names) costs nothing but its bytes.
        names = len(body.joint_names) + len(body.scale_joint_names)
        self.max_skeleton_bytes = 256 + names * (8 + 4 + 4 + MAX_JOINT_NAME_BYTES)
        node.create_subscription(JointState, "mocap/skeleton", self._on_raw_skeleton, qos, raw=True)
        # Optional: the eye gaze (unit direction in frame_id, stamped like the skeleton).
        node.create_subscription(Vector3Stamped, "mocap/gaze", self._on_gaze, qos)
        for spec in scene.objects if with_objects else []:
            topic = f"/mocap/objects/{spec.topic_name}/pose"
            node.create_subscription(PoseStamped, topic[1:],
                                     lambda data, name=spec.body_name, t=topic: self._on_raw_pose(data, name, t), qos,
                                     raw=True)

    @property
    def skeleton(self) -> TimedBuffer:
        return self.buffers.skeleton

    @property
    def objects(self) -> dict[str, TimedBuffer]:
        return self.buffers.objects

    @property
    def scale(self) -> dict[str, float]:
        return self.buffers.scale

    def _on_reset(self, jump_s: float) -> None:
        self.counters.time_jumps += 1
        self.node.get_logger().warn(f"time jumped back by {jump_s:.3f} s (a looped bag or a reset clock): buffers "
                                    "cleared, resuming on the new timeline", throttle_duration_sec=2.0)

    def _on_raw_skeleton(self, data: bytes) -> None:
        if len(data) > self.max_skeleton_bytes:
            self.counters.reject("/mocap/skeleton")
            self.node.get_logger().warn(f"rejected /mocap/skeleton message: {len(data)} bytes, more than a skeleton "
                                        f"of this body can take ({self.max_skeleton_bytes})", throttle_duration_sec=2.0)
            return
        self._on_skeleton(deserialize_message(data, JointState))

    def _on_skeleton(self, msg: JointState) -> None:
        frame = msg.header.frame_id
        if frame and frame != self.frame_id:
            self.counters.reject("/mocap/skeleton")
            self.node.get_logger().warn(f"rejected /mocap/skeleton message: frame {frame[:40]!r} is not "
                                        f"{self.frame_id!r} (the frame_id parameter)", throttle_duration_sec=2.0)
            return
        try:
            self.buffers.add_skeleton(msg.name, msg.position, msg.header.stamp.sec, msg.header.stamp.nanosec)
        except InputError as exc:
            self.counters.reject("/mocap/skeleton")
            self.node.get_logger().warn(f"rejected /mocap/skeleton message: {exc}", throttle_duration_sec=2.0)
            return
        self.last_arrival = time.monotonic()

    def _on_gaze(self, msg: Vector3Stamped) -> None:
        frame = msg.header.frame_id
        if frame and frame != self.frame_id:
            self.counters.reject("/mocap/gaze")
            self.node.get_logger().warn(f"rejected /mocap/gaze message: frame {frame[:40]!r} is not {self.frame_id!r} "
                                        "(the frame_id parameter)", throttle_duration_sec=2.0)
            return
        v = msg.vector
        try:
            self.buffers.add_gaze((v.x, v.y, v.z), stamp_to_s(msg.header.stamp))
        except InputError as exc:
            self.counters.reject("/mocap/gaze")
            self.node.get_logger().warn(f"rejected /mocap/gaze message: {exc}", throttle_duration_sec=2.0)

    def _on_raw_pose(self, data: bytes, name: str, topic: str) -> None:
        """An object pose as bytes: read directly (``parse_pose_stamped``), or decoded as a
        message where the bytes are not the plain little-endian layout."""
        parsed = parse_pose_stamped(data)
        if parsed is None:
            try:
                msg = deserialize_message(data, PoseStamped)
            except Exception as exc:      # noqa: BLE001 - bytes that are no PoseStamped at all
                self.counters.reject(topic)
                self.node.get_logger().warn(f"rejected {topic} message: not a PoseStamped ({exc})",
                                            throttle_duration_sec=2.0)
                return
            self._on_pose(msg, name, topic)
            return
        sec, nanosec, frame, v = parsed
        self._add_pose(name, topic, frame, v[:3], v[3:], stamp_seconds(sec, nanosec))

    def _on_pose(self, msg: PoseStamped, name: str, topic: str) -> None:
        p, o = msg.pose.position, msg.pose.orientation
        self._add_pose(name, topic, msg.header.frame_id, (p.x, p.y, p.z), (o.x, o.y, o.z, o.w),
                       stamp_to_s(msg.header.stamp))

    def _add_pose(self, name: str, topic: str, frame: str, position, orientation, stamp: float) -> None:
        if frame and frame != self.frame_id:
            self.counters.reject(topic)
            self.node.get_logger().warn(f"rejected {topic} message: frame {frame[:40]!r} is not {self.frame_id!r} "
                                        "(the frame_id parameter)", throttle_duration_sec=2.0)
            return
        try:
            self.buffers.add_pose(name, tuple(position), tuple(orientation), stamp)
        except InputError as exc:
            self.counters.reject(topic)
            self.node.get_logger().warn(f"rejected {topic} message: {exc}", throttle_duration_sec=2.0)
