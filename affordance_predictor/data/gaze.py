"""Eye gaze in MoGaze's layout: the tracker pose, the calibration, and the world direction."""

from __future__ import annotations

import numpy as np

#: Rigid-body name of the eye tracker in the object file (humoro reads ``int(name.split()[1])``).
GOGGLES = "goggles 900"


def is_goggles(body_name: str) -> bool:
    """Whether a rigid body of the object file is the eye tracker (``goggles <id>``)."""
    return body_name.split()[0] == "goggles"


def rotation_to_quaternion(r: np.ndarray) -> np.ndarray:
    """(…, 3, 3) -> (…, 4) x y z w."""
    import pinocchio as pin

    flat = r.reshape(-1, 3, 3)
    out = np.empty((len(flat), 4))
    for i, m in enumerate(flat):
        q = pin.Quaternion(m)
        out[i] = (q.x, q.y, q.z, q.w)
    return out.reshape(r.shape[:-2] + (4,))


def quaternion_to_rotation(q: np.ndarray) -> np.ndarray:
    """(…, 4) x y z w -> (…, 3, 3)."""
    q = np.asarray(q, dtype=float)
    q = q / np.linalg.norm(q, axis=-1, keepdims=True)
    x, y, z, w = np.moveaxis(q, -1, 0)
    return np.stack([np.stack([1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)], -1),
                     np.stack([2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)], -1),
                     np.stack([2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)], -1)], -2)


def world_direction(goggles: np.ndarray, vector: np.ndarray, calibration: np.ndarray) -> np.ndarray:
    """The world gaze direction from the tracker pose (T, 7), the gaze vector in its frame
    (T, 3) and the calibration quaternion (4,) — R(goggles) R(calibration) v, normalised, with a
    vector pointing backwards mirrored as humoro's player does."""
    v = np.asarray(vector, dtype=float).copy()
    v[v[:, 2] < 0] *= -1.0
    rot = quaternion_to_rotation(goggles[:, 3:7]) @ quaternion_to_rotation(calibration)
    d = np.einsum("tij,tj->ti", rot, v)
    return d / np.clip(np.linalg.norm(d, axis=-1, keepdims=True), 1e-9, None)


def first_fixation(origin: np.ndarray, direction: np.ndarray, point: np.ndarray, start: int, stop: int,
                   tolerance_deg: float, valid: np.ndarray | None = None) -> int | None:
    """The first frame in ``[start, stop]`` at which the gaze (``origin``, unit ``direction``,
    both (T, 3)) points within ``tolerance_deg`` of ``point``, counting only ``valid`` frames
    when given; None if it never does."""
    to = point - origin[start:stop + 1]
    to = to / np.clip(np.linalg.norm(to, axis=-1, keepdims=True), 1e-9, None)
    on = (to * direction[start:stop + 1]).sum(-1) > np.cos(np.radians(tolerance_deg))
    if valid is not None:
        on &= valid[start:stop + 1]
    hits = np.flatnonzero(on)
    return start + int(hits[0]) if len(hits) else None
