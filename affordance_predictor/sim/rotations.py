"""Vectorised rotation helpers for the body's X-Y-Z ball joints (R = Rx(a) Ry(b) Rz(c))."""

from __future__ import annotations

import numpy as np


def rx(a: np.ndarray) -> np.ndarray:
    a = np.asarray(a, dtype=float)
    c, s, o, z = np.cos(a), np.sin(a), np.ones_like(a), np.zeros_like(a)
    return np.stack([np.stack([o, z, z], -1), np.stack([z, c, -s], -1), np.stack([z, s, c], -1)], -2)


def ry(b: np.ndarray) -> np.ndarray:
    b = np.asarray(b, dtype=float)
    c, s, o, z = np.cos(b), np.sin(b), np.ones_like(b), np.zeros_like(b)
    return np.stack([np.stack([c, z, s], -1), np.stack([z, o, z], -1), np.stack([-s, z, c], -1)], -2)


def rz(c_: np.ndarray) -> np.ndarray:
    c_ = np.asarray(c_, dtype=float)
    c, s, o, z = np.cos(c_), np.sin(c_), np.ones_like(c_), np.zeros_like(c_)
    return np.stack([np.stack([c, -s, z], -1), np.stack([s, c, z], -1), np.stack([z, z, o], -1)], -2)


def xyz_to_matrix(angles: np.ndarray) -> np.ndarray:
    """(..., 3) X, Y, Z angles -> (..., 3, 3) rotation Rx @ Ry @ Rz."""
    angles = np.asarray(angles, dtype=float)
    return rx(angles[..., 0]) @ ry(angles[..., 1]) @ rz(angles[..., 2])


def matrix_to_xyz(r: np.ndarray) -> np.ndarray:
    """(..., 3, 3) -> (..., 3) X, Y, Z angles with R = Rx @ Ry @ Rz (Y in [-pi/2, pi/2])."""
    b = np.arcsin(np.clip(r[..., 0, 2], -1.0, 1.0))
    a = np.arctan2(-r[..., 1, 2], r[..., 2, 2])
    c = np.arctan2(-r[..., 0, 1], r[..., 0, 0])
    return np.stack([a, b, c], -1)


def yaw_quaternion(yaw: np.ndarray) -> np.ndarray:
    """(...,) yaw -> (..., 4) quaternion x, y, z, w about +z."""
    yaw = np.asarray(yaw, dtype=float)
    z = np.zeros_like(yaw)
    return np.stack([z, z, np.sin(yaw / 2), np.cos(yaw / 2)], -1)
