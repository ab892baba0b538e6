"""The nodes on real DDS topics: outputs of the documented types and shapes, robustness to
malformed input (property-based), and start/stop as separate processes."""

from __future__ import annotations

import os
import subprocess
import sys
import threading
import time

import numpy as np
import pytest

os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
os.environ["ROS_DOMAIN_ID"] = str(20 + os.getpid() % 80)

import rclpy  # noqa: E402
from diagnostic_msgs.msg import DiagnosticArray  # noqa: E402
from geometry_msgs.msg import PointStamped, PoseStamped  # noqa: E402
from hypothesis import HealthCheck, given, settings  # noqa: E402
from hypothesis import strategies as st  # noqa: E402
from nav_msgs.msg import OccupancyGrid  # noqa: E402
from rclpy.executors import MultiThreadedExecutor  # noqa: E402
from rclpy.node import Node  # noqa: E402
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy  # noqa: E402
from sensor_msgs.msg import JointState, PointCloud2  # noqa: E402
from std_msgs.msg import String  # noqa: E402
from trajectory_msgs.msg import JointTrajectory  # noqa: E402
from visualization_msgs.msg import MarkerArray  # noqa: E402

from affordance_predictor.ros.common import RELIABLE_QOS, SENSOR_QOS, s_to_stamp  # noqa: E402
from conftest import ros_domain, spinning, stop  # noqa: E402
from affordance_predictor.ros.messages import cloud_to_arrays  # noqa: E402
from affordance_predictor.scene import load_scene  # noqa: E402
from affordance_predictor.sim.person import sample_people  # noqa: E402
from affordance_predictor.sim.session import simulate_session  # noqa: E402

T0 = 1000.0
VIEW_TOPICS = ("/predicted_motion/markers", "/predicted_motion/links", "/affordance/place/markers",
               "/affordance/place/heatmap")
sys.setswitchinterval(0.0002)   # the probe's publisher and its executor thread share the lock


class Probe(Node):
    """Publishes mocap like a driver and records everything the suite publishes."""

    def __init__(self, scene, context, views: bool = True):
        """``views``: also take the viewer topics (markers, links), which cost the predictor and
        this process a few ms a cycle; off where only the predictions are counted."""
        super().__init__("probe", context=context)
        self.skel = self.create_publisher(JointState, "/mocap/skeleton", SENSOR_QOS)
        self.poses = {o.body_name: self.create_publisher(PoseStamped, f"/mocap/objects/{o.topic_name}/pose",
                                                         SENSOR_QOS) for o in scene.objects}
        self.got: dict[str, list] = {}
        self.lock = threading.Lock()
        for topic, typ in (("/predicted_motion", JointTrajectory), ("/predicted_motion/markers", MarkerArray),
                           ("/affordance/place/density", PointCloud2), ("/affordance/place/goal", PointStamped),
                           ("/affordance/place/heatmap", OccupancyGrid), ("/affordance/grasp/density", PointCloud2),
                           ("/affordance/grasp/goal", PointStamped), ("/diagnostics", DiagnosticArray),
                           ("/predicted_motion/links", PointCloud2), ("/affordance/place/markers", MarkerArray)):
            if views or topic not in VIEW_TOPICS:
                self.create_subscription(typ, topic, lambda m, t=topic: self._store(t, m), RELIABLE_QOS)
        # Latched, as a viewer subscribes to a robot description.
        latched = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                             durability=DurabilityPolicy.TRANSIENT_LOCAL)
        self.create_subscription(String, "/human_description", lambda m: self._store("/human_description", m), latched)

    def _store(self, topic, msg):
        with self.lock:
            self.got.setdefault(topic, []).append(msg)

    def count(self, topic) -> int:
        with self.lock:
            return len(self.got.get(topic, []))

    def publish_frame(self, t, names, q, scale_names, scale_values, objects, with_objects=True):
        js = JointState()
        s_to_stamp(t, js.header.stamp)
        js.name = list(names) + list(scale_names)
        js.position = [float(v) for v in q] + [float(v) for v in scale_values]
        self.skel.publish(js)
        for name, pose in objects.items() if with_objects else ():
            ps = PoseStamped()
            ps.header.frame_id = "world"
            s_to_stamp(t, ps.header.stamp)
            (ps.pose.position.x, ps.pose.position.y, ps.pose.position.z) = map(float, pose[:3])
            (ps.pose.orientation.x, ps.pose.orientation.y, ps.pose.orientation.z,
             ps.pose.orientation.w) = map(float, pose[3:])
            self.poses[name].publish(ps)


@pytest.fixture(scope="module")
def graph():
    """The whole suite as a separate process (as a user runs it); a probe node in this process."""
    scene = load_scene()
    session = simulate_session(scene, sample_people(1, 11)[0], 0.6, seed=11)
    exe = os.path.join(os.path.dirname(sys.executable), "affordance_suite")
    suite = subprocess.Popen([exe], env=dict(os.environ), stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    context = rclpy.Context()
    rclpy.init(context=context)
    probe = Probe(scene, context)
    executor = MultiThreadedExecutor(num_threads=2, context=context)
    executor.add_node(probe)
    with spinning(executor):
        deadline = time.time() + 60
        while probe.count("/diagnostics") < 3 and time.time() < deadline:   # the suite is up
            time.sleep(0.2)
        yield {"scene": scene, "session": session, "suite": suite, "probe": probe}
        stop(suite)
    probe.destroy_node()
    rclpy.try_shutdown(context=context)


def diagnostics_value(probe, node: str, key: str) -> float:
    with probe.lock:
        msgs = list(probe.got.get("/diagnostics", []))
    for d in reversed(msgs):
        for st_ in d.status:
            if st_.name == node:
                for kv in st_.values:
                    if kv.key == key:
                        return float(kv.value)
    return float("nan")


def stream(g, start_frame: int, seconds: float, t_offset: float = 0.0):
    """Publish a stretch of the session in real time: the skeleton at 120 Hz, the objects at
    30 Hz (every 4th frame; the probe is Python too, and shares the two cores with the suite)."""
    session, probe = g["session"], g["probe"]
    names = session.joint_names
    scale_names = sorted(session.scale)
    scale_values = [session.scale[k] for k in scale_names]
    t_wall = time.perf_counter()
    for k in range(int(seconds * 120)):
        f = start_frame + k
        t = T0 + t_offset + f / 120.0
        probe.publish_frame(t, names, session.q[f], scale_names, scale_values,
                            {n: tr[f] for n, tr in session.objects.items()}, with_objects=k % 4 == 0)
        time.sleep(max(0.0, t_wall + (k + 1) / 120.0 - time.perf_counter()))


def _first_grasp(session):
    return next(a for a in session.actions if a["type"] == "grasp")


def test_outputs_have_the_documented_types_and_shapes(graph):
    session, probe = graph["session"], graph["probe"]
    grasp = _first_grasp(session)
    start = max(0, grasp["contact"] - 3 * 120)
    stream(graph, start, 5.5)
    time.sleep(0.5)
    got = probe.got
    # Predictions kept coming while the stream ran (it needs 1 s of history first); the rate
    # itself is measured by benchmarks/bench_suite.py, not here.
    assert probe.count("/predicted_motion") >= 20, probe.count("/predicted_motion")
    traj = got["/predicted_motion"][-1]
    assert len(traj.joint_names) == 66 and len(traj.points) == 30
    assert all(len(p.positions) == 66 for p in traj.points)
    assert traj.points[-1].time_from_start.sec == 1 and traj.points[-1].time_from_start.nanosec == 500_000_000
    stamps = {T0 + f / 120.0 for f in range(start, start + int(5.5 * 120))}
    s = traj.header.stamp.sec + traj.header.stamp.nanosec * 1e-9
    assert min(abs(s - x) for x in stamps) < 1e-6, "header stamp = the newest skeleton sample used"
    markers = got["/predicted_motion/markers"][-1].markers       # a DELETEALL, 30 steps, 2 skeletons
    assert len(markers) == 33 and markers[0].action == markers[0].DELETEALL
    assert {m.ns for m in markers[1:]} == {"predicted_key_joints", "skeleton_now", "skeleton_predicted"}
    # Grasp density before the grasp: one point per object, weights summing to 1.
    g = cloud_to_arrays(got["/affordance/grasp/density"][0])
    assert set(g) >= {"x", "y", "z", "sigma", "weight", "object"}
    assert len(g["x"]) == len(graph["scene"].objects) and abs(g["weight"].sum() - 1) < 1e-4
    # Place density while carrying: 7 kernels on each surface, weights summing to 1.
    assert probe.count("/affordance/place/density") > 0, "no placeability output while carrying"
    p = cloud_to_arrays(got["/affordance/place/density"][-1])
    assert set(p) == {"x", "y", "z", "weight", "sigma_u", "sigma_v", "surface"}
    assert len(p["x"]) == 7 * len(graph["scene"].surfaces) and abs(p["weight"].sum() - 1) < 1e-4
    heat = got["/affordance/place/heatmap"][-1]
    assert heat.info.width == 24 and heat.info.height == 24 and len(heat.data) == 576
    assert got["/affordance/place/goal"][-1].header.frame_id == "world"
    names = {st.name for d in got["/diagnostics"] for st in d.status}
    assert names == {"place_node", "grasp_node", "predictor_node"}
    keys = {kv.key for d in got["/diagnostics"] for st in d.status for kv in st.values}
    assert {"cycle latency ms", "rejected messages", "skipped cycles", "input age s", "cycle rate Hz"} <= keys
    # When the predictor conditions on a goal it says so, and where it expects the person to stand.
    pred = [{kv.key: kv.value for kv in st.values} for d in got["/diagnostics"] for st in d.status
            if st.name == "predictor_node"]
    assert any("conditioned on the" in v["outcomes in the last period"] for v in pred), pred[-3:]
    conditioned = [v for v in pred if v.get("goal", "none") != "none"]
    # A stance on every conditioned cycle but a grasp happening now, whose goal is the wrist
    # itself (arrival share above 0.9: less than 0.025 s to the contact) and the base stays.
    # (A placement's goal moves to the wrist over ``place_arrival_s``, its stance kept.)
    at_object = [float(v["goal moved to the arriving wrist"]) > 0.9 and v["goal"] == "grasp" for v in conditioned]
    moving = [v for v, now in zip(conditioned, at_object) if not now]
    assert all(len(v["stance"].split(",")) == 2 for v in moving), pred[-3:]
    assert all(v["stance"] == "none" for v, now in zip(conditioned, at_object) if now)
    # The stream's stamps (T0 = 1000 s) are far from this wall clock: the input is stale, and says so.
    levels = [st.level for d in got["/diagnostics"] for st in d.status if st.name == "predictor_node"]
    assert bytes([1]) in levels or bytes([2]) in levels


def test_an_outside_subscriber_sees_the_human_the_swept_volume_and_health_at_1_hz(graph):
    """What a viewer or planner gets, read with the message definitions alone (no code of ours):
    the latched URDF with visuals, every link over the 1.5 s horizon, markers that expire, and
    one status a second per node."""
    import xml.etree.ElementTree as ET

    probe = graph["probe"]
    with probe.lock:
        got = {k: list(v) for k, v in probe.got.items()}
    urdf = ET.fromstring(got["/human_description"][-1].data)
    links = {link.get("name"): link for link in urdf.iter("link")}
    assert all(n.startswith("human_") for n in links) and len([ln for ln in links.values() if ln.find("visual")
                                                                is not None]) >= 20
    joint_names = {j.get("name") for j in urdf.iter("joint")}
    assert set(got["/predicted_motion"][-1].joint_names) <= joint_names
    # Sent again once the person's segment lengths arrived: the elbow sits at the measured offset.
    elbow = next(j for j in urdf.iter("joint") if j.get("name") == "rElbowRotX")
    offset = [float(v) for v in elbow.find("origin").get("xyz").split()]
    scale = graph["session"].scale
    assert np.allclose(offset, [scale[f"rElbowTrans{a}"] for a in "XYZ"], atol=1e-6), offset
    assert len(got["/human_description"]) >= 2, "the default body first, then the measured one"
    cloud = got["/predicted_motion/links"][-1]
    fields = {f.name: f.offset for f in cloud.fields}
    assert set(fields) == {"x", "y", "z", "t", "link", "radius"} and all(f.datatype == 7 for f in cloud.fields)
    rows = np.frombuffer(bytes(cloud.data), dtype=np.float32).reshape(cloud.width, cloud.point_step // 4)
    t = rows[:, fields["t"] // 4]
    assert abs(t.max() - 1.5) < 1e-6 and abs(t.min() - 0.05) < 1e-6 and len(np.unique(t)) == 30
    n_links = len(np.unique(rows[:, fields["link"] // 4]))
    assert n_links >= 20 and cloud.width == 30 * n_links and rows[:, fields["radius"] // 4].min() > 0
    traj_stamps = {(m.header.stamp.sec, m.header.stamp.nanosec) for m in got["/predicted_motion"]}
    assert (cloud.header.stamp.sec, cloud.header.stamp.nanosec) in traj_stamps, "the links of a published prediction"
    for arr in got["/predicted_motion/markers"][-3:] + got.get("/affordance/place/markers", [])[-3:]:
        adds = [m for m in arr.markers if m.action == m.ADD]
        assert adds and all(0 < m.lifetime.sec + m.lifetime.nanosec * 1e-9 <= 1.0 for m in adds)
    assert got.get("/affordance/place/markers"), "no place density markers while carrying"
    # Diagnostics: about once a second per node (the stream ran 5.5 s), each with a hardware id.
    stamps = {}
    for d in got["/diagnostics"]:
        for st_ in d.status:
            stamps.setdefault(st_.name, []).append(d.header.stamp.sec + d.header.stamp.nanosec * 1e-9)
            assert st_.hardware_id
    for name, ts in stamps.items():
        ts = np.array(ts)
        span = ts.max() - ts.min()
        assert span > 3.0 and (len(ts) - 1) / span <= 2.0, (name, len(ts), span)


joint_states = st.builds(
    lambda drop, extra, nan_at, short, back: (drop, extra, nan_at, short, back),
    drop=st.lists(st.integers(0, 65), max_size=3), extra=st.sampled_from([[], ["tailRotX"], ["pelvisRotX"]]),
    nan_at=st.one_of(st.none(), st.integers(0, 65)), short=st.booleans(), back=st.booleans())


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(case=joint_states)
def test_malformed_skeletons_are_rejected_and_nodes_keep_running(graph, case):
    drop, extra, nan_at, short, back = case
    session, probe = graph["session"], graph["probe"]
    names = [n for i, n in enumerate(session.joint_names) if i not in drop] + extra
    values = [float(v) for i, v in enumerate(session.q[0]) if i not in drop] + [0.0] * len(extra)
    if nan_at is not None and nan_at < len(values):
        values[nan_at] = float("nan")
    if short:
        values = values[:-1]
    js = JointState(name=names, position=values)
    s_to_stamp(T0 - 500.0 if back else T0 + 900.0 + probe.count("/diagnostics") * 1e-3, js.header.stamp)
    probe.skel.publish(js)
    time.sleep(0.002)
    assert graph["suite"].poll() is None


def test_nodes_alive_and_publishing_after_the_fuzz(graph):
    probe = graph["probe"]
    before = probe.count("/predicted_motion")
    stream(graph, 200, 2.0, t_offset=1000.0)                  # good data again, later stamps
    time.sleep(0.3)
    assert graph["suite"].poll() is None
    assert probe.count("/predicted_motion") > before + 5
    assert diagnostics_value(probe, "predictor_node", "rejected messages") > 0


def test_input_in_another_frame_is_rejected_and_counted(graph):
    """frame_id is world: a skeleton or pose stamped in another frame is refused and counted."""
    session, probe = graph["session"], graph["probe"]
    before = diagnostics_value(probe, "place_node", "rejected /mocap/skeleton")
    before = 0.0 if np.isnan(before) else before
    for k in range(5):
        js = JointState(name=list(session.joint_names), position=[float(v) for v in session.q[100 + k]])
        js.header.frame_id = "camera_link"
        s_to_stamp(T0 + 2500.0 + k / 120.0, js.header.stamp)
        probe.skel.publish(js)
        time.sleep(0.01)
    deadline = time.time() + 5.0
    while diagnostics_value(probe, "place_node", "rejected /mocap/skeleton") < before + 5 and time.time() < deadline:
        time.sleep(0.2)
    assert diagnostics_value(probe, "place_node", "rejected /mocap/skeleton") >= before + 5
    assert graph["suite"].poll() is None


def test_burst_of_ten_times_the_rate(graph):
    session, probe = graph["session"], graph["probe"]
    names = session.joint_names
    t_wall = time.perf_counter()
    for k in range(2400):                                      # 2 s at 1200 Hz
        js = JointState(name=names, position=[float(v) for v in session.q[400 + k // 10]])
        s_to_stamp(T0 + 3000.0 + k / 1200.0, js.header.stamp)
        probe.skel.publish(js)
        time.sleep(max(0.0, t_wall + (k + 1) / 1200.0 - time.perf_counter()))
    time.sleep(0.5)
    assert graph["suite"].poll() is None
    before = probe.count("/predicted_motion")
    stream(graph, 600, 3.0, t_offset=3100.0)
    assert probe.count("/predicted_motion") > before + 5, "predictions resume after the burst"


def _env():
    return dict(os.environ, ROS_DOMAIN_ID=str(100 + os.getpid() % 100), ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST")


@pytest.mark.parametrize("name", ["predictor_node", "affordance_suite"])
def test_node_process_starts_and_stops_on_sigint(name):
    """The suite's C++ input executor must be stopped before its nodes are destroyed, or the
    process hangs on SIGINT."""
    exe = os.path.join(os.path.dirname(sys.executable), name)
    proc = subprocess.Popen([exe], env=_env(), stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    lines, started = [], threading.Event()

    def read():
        for line in proc.stdout:
            lines.append(line)
            if "predictor_node:" in line:       # its nodes are being made: past the imports
                started.set()
    threading.Thread(target=read, daemon=True).start()
    try:
        # On a loaded machine the imports alone can take longer than a fixed wait, and a SIGINT
        # then ends the interpreter before the node code runs: wait for the node's first line.
        assert started.wait(60.0), "".join(lines)
        time.sleep(3.0)                         # the warm-up, then spinning
        assert proc.poll() is None, "".join(lines)
        assert stop(proc, timeout=15) == 0, "".join(lines)
    finally:
        if proc.poll() is None:
            proc.kill()


def test_missing_weights_give_a_clear_error_and_non_zero_exit(tmp_path):
    exe = os.path.join(os.path.dirname(sys.executable), "place_node")
    proc = subprocess.run([exe, "--ros-args", "-p", f"models_dir:={tmp_path}"], env=_env(), capture_output=True,
                          text=True, timeout=60)
    assert proc.returncode == 1
    assert "not found" in proc.stderr and str(tmp_path) in proc.stderr


def test_shipped_bag_replayed_through_the_live_suite(graph):
    """replay publishes a shipped bag on the mocap topics; the running suite predicts from it."""
    bag = os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))), "bags", "p4_table_and_shelves")
    probe = graph["probe"]
    before = probe.count("/predicted_motion")
    exe = os.path.join(os.path.dirname(sys.executable), "replay")
    t0 = time.time()
    proc = subprocess.run([exe, bag, "--rate", "4"], env=dict(os.environ), capture_output=True, text=True, timeout=120)
    elapsed = time.time() - t0
    assert proc.returncode == 0, proc.stderr
    time.sleep(0.5)
    with probe.lock:
        new = probe.got["/predicted_motion"][before:]
    assert len(new) >= 0.3 * 20 * elapsed / 2, (len(new), elapsed)      # predictions kept coming
    stamps = [m.header.stamp.sec + m.header.stamp.nanosec * 1e-9 for m in new]
    assert all(b >= a for a, b in zip(stamps, stamps[1:])), "stamps follow the bag's time"
    assert min(stamps) > 1_600_000_000, "stamps come from the bag, not the test stream"
    assert all(len(m.points) == 30 and len(m.joint_names) == 66 for m in new)


def test_predictor_parameters_are_checked_over_the_parameter_service(graph):
    """What ``ros2 param set /predictor_node ...`` does: a bad value is refused with a reason, a
    good one is taken (and the node goes on predicting)."""
    from rcl_interfaces.msg import Parameter, ParameterType, ParameterValue
    from rcl_interfaces.srv import SetParameters

    probe = graph["probe"]
    client = probe.create_client(SetParameters, "/predictor_node/set_parameters")
    try:
        assert client.wait_for_service(timeout_sec=20.0)

        def set_param(name, string=None, double=None, integer=None):
            value = (ParameterValue(type=ParameterType.PARAMETER_STRING, string_value=string) if string is not None
                     else ParameterValue(type=ParameterType.PARAMETER_INTEGER, integer_value=integer)
                     if integer is not None
                     else ParameterValue(type=ParameterType.PARAMETER_DOUBLE, double_value=double))
            future = client.call_async(SetParameters.Request(parameters=[Parameter(name=name, value=value)]))
            deadline = time.time() + 20
            while not future.done() and time.time() < deadline:
                time.sleep(0.05)
            assert future.done(), f"no answer to setting {name}"
            return future.result().results[0]

        bad = set_param("controls", string="late")
        assert not bad.successful and "ramp" in bad.reason and "uniform" in bad.reason
        assert not set_param("solve_budget_ms", double=-1.0).successful
        assert not set_param("alpha3", double=-1.0).successful
        zero_goal_weight = set_param("alpha2", double=0.0)
        assert not zero_goal_weight.successful and "alpha2" in zero_goal_weight.reason
        assert set_param("alpha3", double=0.0).successful           # the wrist goal alone
        assert set_param("alpha3", double=30.0).successful
        assert set_param("controls", string="uniform").successful
        assert not set_param("controls", double=1.0).successful            # wrong type
        assert set_param("goal_timeout_s", integer=1).successful           # an integer for a float
        assert set_param("goal_timeout_s", double=0.5).successful
        # Start-up parameters are read-only while the node runs: refused, with that reason.
        fixed = set_param("rate_hz", double=10.0)
        assert not fixed.successful and "read-only" in fixed.reason, fixed.reason
        assert set_param("controls", string="ramp").successful
        before = probe.count("/predicted_motion")
        stream(graph, 2400, 3.0, t_offset=2.0e9)           # later stamps than every test before (and the bag)
        assert probe.count("/predicted_motion") > before
    finally:
        probe.destroy_client(client)


def test_a_looped_bag_keeps_producing_predictions_on_every_pass(graph, tmp_path):
    """replay --loop starts the bag again: its stamps jump back, and the suite takes the new
    timeline (after a few samples) instead of refusing every later message."""
    from affordance_predictor.bags import record_bag

    record_bag(graph["session"], graph["scene"], tmp_path / "loop", start_s=20.0, duration_s=3.0, progress=False)
    probe = graph["probe"]
    before = probe.count("/predicted_motion")
    exe = os.path.join(os.path.dirname(sys.executable), "replay")
    # (stderr to a file: a pipe nobody reads blocks the process once it is full)
    proc = subprocess.Popen([exe, str(tmp_path / "loop"), "--loop"], env=dict(os.environ),
                            stdout=subprocess.DEVNULL, stderr=open(tmp_path / "replay.log", "w"), text=True)
    def passes():
        with probe.lock:
            new = list(probe.got.get("/predicted_motion", []))[before:]
        stamps = np.array([m.header.stamp.sec + m.header.stamp.nanosec * 1e-9 for m in new])
        return np.split(stamps, np.nonzero(np.diff(stamps) < 0)[0] + 1)

    try:
        # Passes of 3 s: wait until the fourth has begun (the player's start-up takes seconds on
        # a loaded machine), at most 50 s.
        deadline = time.monotonic() + 50.0
        while len(passes()) < 4 and time.monotonic() < deadline:
            time.sleep(0.25)
    finally:
        stop(proc)
    time.sleep(0.5)
    assert graph["suite"].poll() is None
    got = passes()
    assert len(got) >= 3, [len(p) for p in got]
    # Every later pass starts a new timeline (its stamps jump back; the first one too where a test
    # before streamed later stamps than the bag's), so each whole pass must keep getting
    # predictions. The first pass may be cut short at its start (the suite's first window needs
    # 1 s of history, and the player's and the suite's start-up eat into the 3 s: one prediction
    # on a loaded CI machine) and the last at its end (the stop), so the passes between them are
    # compared. Their count is the machine's: about 40 from 1 s of history on an idle one, 18 on a
    # loaded CI machine, and passes of one run differed by up to 26 against 15 there, so the test
    # compares the passes, not a rate. A suite that refused the stamps of a pass after the jump
    # would publish none for it, or only a few.
    whole = got[1:-1]
    assert max(len(p) for p in whole) >= 5, [len(p) for p in got]
    for p in whole:
        assert len(p) >= 0.3 * max(len(q) for q in whole), [len(p) for p in got]
    assert diagnostics_value(probe, "predictor_node", "time jumps back (new timelines)") >= 1


def test_a_predictor_without_goal_sources_goes_on_and_says_so(tmp_path):
    """predictor_node alone (no place_node, no grasp_node): it keeps publishing the network's
    prediction, and its diagnostics warn that nothing publishes the goals."""
    # A domain of its own, away from the suite this module runs (whose goals it must not hear).
    env = dict(os.environ, ROS_DOMAIN_ID=str(int(os.environ["ROS_DOMAIN_ID"]) + 100),
               ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST")
    exe = os.path.join(os.path.dirname(sys.executable), "predictor_node")
    # (stderr to a file: a pipe nobody reads blocks the node once it is full, and then SIGINT
    # cannot stop it)
    node_proc = subprocess.Popen([exe], env=env, stdout=subprocess.DEVNULL, stderr=open(tmp_path / "node.log", "w"),
                                 text=True)
    scene = load_scene()
    session = simulate_session(scene, sample_people(1, 12)[0], 0.1, seed=12)
    try:
        with ros_domain(env["ROS_DOMAIN_ID"]) as context:
            probe = Probe(scene, context, views=False)
            executor = MultiThreadedExecutor(num_threads=2, context=context)
            executor.add_node(probe)
            with spinning(executor):
                deadline = time.time() + 60
                while probe.count("/diagnostics") < 1 and time.time() < deadline:     # the node is up
                    time.sleep(0.2)
                stream({"session": session, "probe": probe}, 0, 3.0)
                time.sleep(0.5)
                # It kept publishing: about 40 from 1 s of history on an idle machine, half that or
                # less on a loaded one (the rate is bench_suite.py's to measure).
                assert probe.count("/predicted_motion") > 5
                with probe.lock:
                    last = [st_ for d in probe.got["/diagnostics"] for st_ in d.status
                            if st_.name == "predictor_node"][-1]
                assert last.level == bytes([1]) and "no goal source" in last.message, last
                assert "/affordance/place/goal" in last.message and "/affordance/grasp/goal" in last.message
            probe.destroy_node()
    finally:
        assert stop(node_proc) == 0


def test_a_namespace_applies_to_every_topic_but_diagnostics(tmp_path):
    """`ros2 launch ... namespace:=person1` (or -r __ns:=/person1): the suite's topics move under
    the namespace, its inputs included; /diagnostics stays where aggregators look for it."""
    env = dict(os.environ, ROS_DOMAIN_ID=str(int(os.environ["ROS_DOMAIN_ID"]) + 60),
               ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST")
    exe = os.path.join(os.path.dirname(sys.executable), "affordance_suite")
    proc = subprocess.Popen([exe, "--ros-args", "-r", "__ns:=/person1"], env=env, stdout=subprocess.DEVNULL,
                            stderr=open(tmp_path / "suite.log", "w"), text=True)
    try:
        with ros_domain(env["ROS_DOMAIN_ID"]) as context:
            node = rclpy.create_node("graph_reader", context=context)
            names: set[str] = set()
            deadline = time.time() + 60
            while "/person1/predicted_motion/links" not in names and time.time() < deadline:
                time.sleep(0.5)
                names = {n for n, _ in node.get_topic_names_and_types()}
            node.destroy_node()
    finally:
        stop(proc)
    assert {"/person1/predicted_motion", "/person1/predicted_motion/links", "/person1/human_description",
            "/person1/affordance/place/goal", "/person1/affordance/grasp/density", "/person1/mocap/skeleton",
            "/diagnostics"} <= names, sorted(names)
    assert "/predicted_motion" not in names and "/mocap/skeleton" not in names
