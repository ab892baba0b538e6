"""The body-relative state representation of the motion model.

A 20 Hz window is expressed relative to the base pose of its last observed frame: base x, y
rotated into that heading, base yaw minus that yaw (yaw is continuous, so nothing jumps at
+-pi), everything else unchanged. The model therefore does not depend on where the person
stands or which way they face. (The base roll and pitch of the data are near zero, so the
yaw offset commutes with them to within the mocap noise.)
"""

from __future__ import annotations

import numpy as np
import torch

BASE_X, BASE_Y, BASE_YAW = 0, 1, 5


def wrap_angle(a):
    """Angles (a number or an array, rad) wrapped into [-pi, pi): the short way round."""
    return (np.asarray(a, dtype=float) + np.pi) % (2 * np.pi) - np.pi


def lerp_angle(a, b, t):
    """``t`` (a number or an array) of the way from angle ``a`` to angle ``b``, the short way round."""
    return a + wrap_angle(b - a) * t


def reference(q_last: np.ndarray) -> np.ndarray:
    """(..., 66) -> (..., 3): x, y, yaw of the reference pose."""
    return np.stack([q_last[..., BASE_X], q_last[..., BASE_Y], q_last[..., BASE_YAW]], -1)


def to_local(q: np.ndarray, ref: np.ndarray) -> np.ndarray:
    """World states (B, T, 66) -> local, for references (B, 3)."""
    out = q.copy()
    c, s = np.cos(ref[:, 2])[:, None], np.sin(ref[:, 2])[:, None]
    dx, dy = q[..., BASE_X] - ref[:, 0:1], q[..., BASE_Y] - ref[:, 1:2]
    out[..., BASE_X] = c * dx + s * dy
    out[..., BASE_Y] = -s * dx + c * dy
    out[..., BASE_YAW] = q[..., BASE_YAW] - ref[:, 2:3]
    return out


def to_world(q: np.ndarray, ref: np.ndarray) -> np.ndarray:
    out = q.copy()
    c, s = np.cos(ref[:, 2])[:, None], np.sin(ref[:, 2])[:, None]
    out[..., BASE_X] = ref[:, 0:1] + c * q[..., BASE_X] - s * q[..., BASE_Y]
    out[..., BASE_Y] = ref[:, 1:2] + s * q[..., BASE_X] + c * q[..., BASE_Y]
    out[..., BASE_YAW] = q[..., BASE_YAW] + ref[:, 2:3]
    return out


def point_to_local(p: np.ndarray | torch.Tensor, ref: np.ndarray | torch.Tensor):
    """World points (B, 3) -> the local frame of references (B, 3)."""
    lib = torch if isinstance(p, torch.Tensor) else np
    c, s = lib.cos(ref[:, 2]), lib.sin(ref[:, 2])
    dx, dy = p[:, 0] - ref[:, 0], p[:, 1] - ref[:, 1]
    return lib.stack([c * dx + s * dy, -s * dx + c * dy, p[:, 2]], -1)


def point_to_world(p, ref):
    lib = torch if isinstance(p, torch.Tensor) else np
    c, s = lib.cos(ref[:, 2]), lib.sin(ref[:, 2])
    return lib.stack([ref[:, 0] + c * p[:, 0] - s * p[:, 1], ref[:, 1] + s * p[:, 0] + c * p[:, 1], p[:, 2]], -1)
