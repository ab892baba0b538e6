"""rosbag2 (MCAP) bags: round trips through both readers, the shipped bags, bad bags, replay."""

from __future__ import annotations

import os
import select
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
import yaml

from affordance_predictor.bags import BagError, read_bag_messages, record_bag
from affordance_predictor.scene import load_scene
from affordance_predictor.sim.person import sample_people
from affordance_predictor.sim.session import simulate_session
from conftest import ros_domain, spinning

ROOT = Path(__file__).resolve().parents[1]
SHIPPED = sorted((ROOT / "bags").glob("p*_*"))


@pytest.fixture(scope="module")
def recorded(tmp_path_factory):
    scene = load_scene()
    session = simulate_session(scene, sample_people(1, 2)[0], 0.2, seed=2)
    out = tmp_path_factory.mktemp("bags") / "short"
    record_bag(session, scene, out, start_s=1.0, duration_s=2.0, progress=False)
    return scene, session, out


def test_round_trip_with_rosbags(recorded):
    scene, session, out = recorded
    meta = yaml.safe_load((out / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    assert meta["storage_identifier"] == "mcap" and meta["version"] == 9
    skel = [(t, m) for topic, t, m in read_bag_messages(out, ["/mocap/skeleton"])]
    assert len(skel) == 240
    names = list(skel[0][1].name)
    assert names[:66] == session.joint_names
    q = np.array([m.position[:66] for _, m in skel])
    assert np.array_equal(q, session.q[120:360])
    stamps = np.array([m.header.stamp.sec + m.header.stamp.nanosec * 1e-9 for _, m in skel])
    assert np.allclose(np.diff(stamps), 1 / 120, atol=1e-6)
    poses = [m for topic, _, m in read_bag_messages(out, ["/mocap/objects/cup_1/pose"])]
    assert len(poses) == 60                                 # 30 Hz
    p = poses[0].pose.position
    assert np.allclose([p.x, p.y, p.z], session.objects["cup 1"][120, :3])


def test_round_trip_with_the_official_mcap_reader(recorded):
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory

    _, session, out = recorded
    with open(next(out.glob("*.mcap")), "rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        chunks = {c.compression for c in reader.get_summary().chunk_indexes}
        msgs = [m for _, _, _, m in reader.iter_decoded_messages(topics=["/mocap/skeleton"])]
    assert chunks == {"zstd"}
    assert len(msgs) == 240 and np.allclose(np.array([m.position[:66] for m in msgs]), session.q[120:360])


@pytest.mark.parametrize("bag", SHIPPED, ids=lambda p: p.name)
def test_shipped_bags(bag):
    size = sum(f.stat().st_size for f in bag.iterdir())
    assert size <= 10e6, f"{bag.name} is {size / 1e6:.1f} MB"
    tracks: dict[str, list] = {}
    n_skel, gaze = 0, []
    for topic, _, msg in read_bag_messages(bag):
        if topic == "/mocap/skeleton":
            n_skel += 1
        elif topic == "/mocap/gaze":
            gaze.append((msg.vector.x, msg.vector.y, msg.vector.z))
        else:
            p = msg.pose.position
            tracks.setdefault(topic, []).append((p.x, p.y, p.z))
    assert n_skel >= 50 * 120
    # The eye gaze comes with every skeleton sample, as unit vectors.
    assert len(gaze) == n_skel and np.allclose(np.linalg.norm(np.array(gaze), axis=1), 1.0)
    moved = [t for t, xyz in tracks.items() if np.ptp(np.array(xyz), axis=0).max() > 0.3]
    assert len(moved) >= 3, "the bag should hold several grasps and placements"


def test_bad_bags(recorded, tmp_path):
    scene, session, out = recorded
    with pytest.raises(BagError, match="bag not found"):
        list(read_bag_messages(tmp_path / "nope"))
    empty = tmp_path / "empty"
    empty.mkdir()
    with pytest.raises(BagError, match="no metadata.yaml"):
        list(read_bag_messages(empty))
    mcap = next(out.glob("*.mcap"))
    truncated = tmp_path / "truncated.mcap"
    truncated.write_bytes(mcap.read_bytes()[: mcap.stat().st_size // 2])
    with pytest.raises(BagError):
        list(read_bag_messages(truncated))
    foreign = tmp_path / "foreign.mcap"
    foreign.write_bytes(os.urandom(4096))
    with pytest.raises(BagError, match="cannot open|corrupt"):
        list(read_bag_messages(foreign))
    with pytest.raises(BagError, match="none of the topics"):
        list(read_bag_messages(out, ["/not/there"]))
    with pytest.raises(BagError, match="exists"):
        record_bag(session, scene, out, progress=False)


def test_replay_executable(recorded, tmp_path):
    _, _, out = recorded
    exe = os.path.join(os.path.dirname(sys.executable), "replay")
    env = dict(os.environ, ROS_DOMAIN_ID=str(30 + os.getpid() % 60), ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST")
    ok = subprocess.run([exe, str(out), "--rate", "4", "--clock"], env=env, capture_output=True, text=True, timeout=120)
    assert ok.returncode == 0, ok.stderr
    bad = subprocess.run([exe, str(tmp_path / "missing")], env=env, capture_output=True, text=True, timeout=60)
    assert bad.returncode == 2 and "bag not found" in bad.stderr
    wrong = subprocess.run([exe, str(out), "--topics", "/nope"], env=env, capture_output=True, text=True, timeout=60)
    assert wrong.returncode == 2 and "not in the bag" in wrong.stderr
    # ROS arguments after --ros-args (remapping) are ROS's, not the player's.
    remapped = subprocess.run([exe, str(out), "--rate", "0", "--ros-args", "-r", "/mocap/skeleton:=/other/skeleton",
                               "-r", "__node:=player"], env=env, capture_output=True, text=True, timeout=120)
    assert remapped.returncode == 0, remapped.stderr
    # Ctrl-C ends a looping replay cleanly: exit 0, no traceback.
    looping = subprocess.Popen([exe, str(out), "--loop"], env=env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    # Interrupted once it replays (its progress bar is on stderr), however slow the start.
    seen, deadline = b"", time.monotonic() + 60
    while b"msg" not in seen and time.monotonic() < deadline and looping.poll() is None:
        if select.select([looping.stderr], [], [], 0.5)[0]:
            seen += os.read(looping.stderr.fileno(), 4096)
    assert b"msg" in seen, seen.decode(errors="replace")
    time.sleep(0.5)
    looping.send_signal(signal.SIGINT)
    _, rest = looping.communicate(timeout=30)
    err = (seen + rest).decode(errors="replace")
    assert looping.returncode == 0 and "Traceback" not in err, err


def test_replay_interrupted_while_starting(recorded, monkeypatch):
    """Ctrl-C before the first message (while it opens the bag) ends the player cleanly too."""
    from affordance_predictor.bags import io as bag_io
    from affordance_predictor.ros import replay

    def interrupted(*_):
        raise KeyboardInterrupt

    monkeypatch.setattr(bag_io, "bag_topics", interrupted)
    monkeypatch.setattr(sys, "setswitchinterval", lambda _: None)   # the player's own, not this process's
    assert replay.main([str(recorded[2])]) == 0


def test_replay_publishes_clock_once_per_bag_time_and_honours_remapping(recorded):
    """A listener (plain rclpy) hears /clock once per mocap frame, in order, and the skeleton
    on the topic it was remapped to."""
    import rclpy
    from rclpy.qos import QoSProfile, qos_profile_sensor_data
    from rosgraph_msgs.msg import Clock
    from sensor_msgs.msg import JointState

    _, _, out = recorded
    times = sorted({t for _, t, _ in read_bag_messages(out)})
    env = dict(os.environ, ROS_DOMAIN_ID=str(95 + os.getpid() % 60), ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST")
    with ros_domain(env["ROS_DOMAIN_ID"]) as context:
        node = rclpy.create_node("clock_listener", context=context)
        clocks, skeletons = [], []
        node.create_subscription(Clock, "/clock", lambda m: clocks.append(m.clock.sec * 10**9 + m.clock.nanosec),
                                 QoSProfile(depth=1000))
        node.create_subscription(JointState, "/other/skeleton", lambda m: skeletons.append(m),
                                 qos_profile_sensor_data)
        executor = rclpy.executors.SingleThreadedExecutor(context=context)
        executor.add_node(node)
        with spinning(executor):
            time.sleep(1.0)
            exe = os.path.join(os.path.dirname(sys.executable), "replay")
            # (--delay: the player's publishers are new, and discovering this listener takes a while,
            # over 1 s on a loaded machine)
            proc = subprocess.run([exe, str(out), "--rate", "2", "--clock", "--delay", "3.0", "--ros-args", "-r",
                                   "/mocap/skeleton:=/other/skeleton"], env=env, capture_output=True, text=True,
                                  timeout=120)
            assert proc.returncode == 0, proc.stderr
            time.sleep(0.5)
    assert len(clocks) >= 0.9 * len(times) and len(clocks) <= len(times), (len(clocks), len(times))
    assert all(b > a for a, b in zip(clocks, clocks[1:])), "one /clock per bag time, in order"
    assert set(clocks) <= set(times)
    assert len(skeletons) > 0.5 * 120 * 2, len(skeletons)
