"""Message builders (no ROS graph needed)."""

from __future__ import annotations

import numpy as np
from std_msgs.msg import Header

from affordance_predictor.ros.messages import (
    cloud_to_arrays, joint_trajectory, key_joint_markers, occupancy_grid, point_cloud,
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
    markers = key_joint_markers(Header(), np.zeros((30, 9, 3)), True)
    # A DELETEALL of the namespace first, then one sphere list per step that expires by itself.
    first, steps = markers.markers[0], markers.markers[1:]
    assert first.action == first.DELETEALL and first.ns == steps[0].ns
    assert len(steps) == 30 and len(steps[0].points) == 9 and {m.id for m in steps} == set(range(30))
    assert all(m.action == m.ADD and 0 < m.lifetime.sec + m.lifetime.nanosec * 1e-9 <= 1.0 for m in steps)
