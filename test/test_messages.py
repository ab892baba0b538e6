"""Message builders (no ROS graph needed)."""

from __future__ import annotations

import numpy as np
from std_msgs.msg import Header

from affordance_predictor.body import HumanBody
from affordance_predictor.body.description import bones, view_links
from affordance_predictor.ros.messages import (
    cloud_to_arrays, joint_trajectory, links_cloud, occupancy_grid, place_markers, point_cloud, prediction_markers,
)


def test_point_cloud_round_trip():
    cols = {"x": np.arange(5.0), "y": np.ones(5), "z": np.zeros(5), "weight": np.full(5, 0.2)}
    msg = point_cloud(Header(frame_id="world"), cols)
    assert msg.width == 5 and [f.name for f in msg.fields] == list(cols)
    back = cloud_to_arrays(msg)
    for k, v in cols.items():
        assert np.allclose(back[k], v)


def test_joint_trajectory_timing():
    names = [f"j{i}" for i in range(66)]
    msg = joint_trajectory(Header(), names, np.zeros((30, 66)))
    assert len(msg.points) == 30 and msg.joint_names == names
    t = [p.time_from_start.sec + p.time_from_start.nanosec * 1e-9 for p in msg.points]
    assert np.allclose(t, 0.05 * np.arange(1, 31))


def test_occupancy_grid_and_markers():
    dens = np.zeros((24, 24))
    dens[3, 4] = 1.0
    grid = occupancy_grid(Header(), dens, 0.05, np.eye(4), (1.2, 1.2))
    assert grid.info.width == 24 and max(grid.data) == 100 and grid.data[3 * 24 + 4] == 100
    markers = prediction_markers(Header(), np.zeros((30, 9, 3)), True)
    # A DELETEALL first, then one sphere list per step that expires by itself.
    first, steps = markers.markers[0], markers.markers[1:]
    assert first.action == first.DELETEALL
    assert len(steps) == 30 and len(steps[0].points) == 9 and {m.id for m in steps} == set(range(30))
    assert all(m.action == m.ADD and 0 < m.lifetime.sec + m.lifetime.nanosec * 1e-9 <= 1.0 for m in steps)


def test_skeleton_markers_draw_every_bone_now_and_every_fifth_step_coloured_by_time():
    body = HumanBody.from_urdf()
    names = [n for n, _ in view_links(body)]
    pairs = bones(body)
    future = np.tile(body.neutral(), (30, 1))
    future[:, 0] = np.linspace(0.05, 1.5, 30)           # walking along x
    links = body.positions(future, names)
    now = body.positions(body.neutral()[None], names)[0]
    arr = prediction_markers(Header(), links[:, :9], False, now, links, pairs)
    by_ns = {m.ns: m for m in arr.markers[1:]}
    skel_now, skel_pred = by_ns["skeleton_now"], by_ns["skeleton_predicted"]
    assert skel_now.type == skel_now.LINE_LIST and len(skel_now.points) == 2 * len(pairs)
    assert len(skel_pred.points) == 2 * len(pairs) * 6 and len(skel_pred.colors) == len(skel_pred.points)
    # The last drawn skeleton is the one 1.5 s ahead (x moved by 1.5 m), and it is the reddest.
    assert abs(skel_pred.points[-1].x - (now[pairs[-1][1], 0] + 1.5)) < 1e-6
    assert skel_pred.colors[-1].r > skel_pred.colors[0].r and skel_pred.colors[-1].g < skel_pred.colors[0].g
    assert all(0 < m.lifetime.nanosec * 1e-9 + m.lifetime.sec <= 1.0 for m in arr.markers[1:])


def test_links_cloud_covers_the_horizon_with_time_link_and_radius():
    positions = np.random.default_rng(0).normal(size=(30, 4, 3))
    cloud = cloud_to_arrays(links_cloud(Header(), positions, [0.1, 0.05, 0.04, 0.03]))
    assert set(cloud) == {"x", "y", "z", "t", "link", "radius"} and len(cloud["x"]) == 120
    assert np.allclose(np.unique(cloud["t"]), 0.05 * np.arange(1, 31))
    k = 7 * 4 + 2                                          # step 8, link 2
    assert cloud["t"][k] == np.float32(0.4) and cloud["link"][k] == 2 and cloud["radius"][k] == np.float32(0.04)
    assert np.allclose([cloud["x"][k], cloud["y"][k], cloud["z"][k]], positions[7, 2], atol=1e-6)


def test_place_markers_one_disc_per_kernel_and_the_goal():
    comps = np.array([[1.0, 2.0, 0.75, 0.7, 0.05, 0.02, 0], [1.2, 2.1, 0.75, 0.3, 0.04, 0.04, 1]])
    arr = place_markers(Header(), comps, [0.0, np.pi / 2], (1.0, 2.0, 0.75))
    assert arr.markers[0].action == arr.markers[0].DELETEALL
    discs = [m for m in arr.markers if m.ns == "place_density"]
    assert len(discs) == 2 and abs(discs[0].scale.x - 0.2) < 1e-9 and discs[0].color.a > discs[1].color.a
    assert abs(discs[1].pose.orientation.z - np.sin(np.pi / 4)) < 1e-9     # along its surface's axes
    assert [m.ns for m in arr.markers].count("place_goal") == 1


def test_a_pose_read_from_its_bytes_equals_the_decoded_message():
    """``parse_pose_stamped`` reads what rclpy's own deserializer reads, for frame ids of every
    length up to the 8-byte alignment and beyond, and declines bytes of another layout."""
    from geometry_msgs.msg import PoseStamped
    from rclpy.serialization import deserialize_message, serialize_message

    from affordance_predictor.ros.messages import parse_pose_stamped

    rng = np.random.default_rng(5)
    for n in range(0, 20):
        msg = PoseStamped()
        msg.header.frame_id = "w" * n
        msg.header.stamp.sec, msg.header.stamp.nanosec = int(rng.integers(0, 2 ** 31)), int(rng.integers(0, 10 ** 9))
        v = rng.normal(size=7)
        (msg.pose.position.x, msg.pose.position.y, msg.pose.position.z, msg.pose.orientation.x,
         msg.pose.orientation.y, msg.pose.orientation.z, msg.pose.orientation.w) = map(float, v)
        data = serialize_message(msg)
        back = deserialize_message(data, PoseStamped)
        sec, nanosec, frame, values = parse_pose_stamped(data)
        assert (sec, nanosec, frame) == (back.header.stamp.sec, back.header.stamp.nanosec, back.header.frame_id)
        p, o = back.pose.position, back.pose.orientation
        assert values == (p.x, p.y, p.z, o.x, o.y, o.z, o.w)
    assert parse_pose_stamped(b"\x00\x00" + data[2:]) is None          # big endian: decoded the usual way
    assert parse_pose_stamped(data[:-8]) is None                         # cut short
    assert parse_pose_stamped(data + b"\x00" * 8) is None                # not this layout
