"""Moving world-frame histories into surface and object frames (torch, batched)."""

from __future__ import annotations

import torch


def to_surface_frame(points: torch.Tensor, surface: torch.Tensor) -> torch.Tensor:
    """World points (B, ..., 3) -> surface frame, for surfaces (B, 7) = cx, cy, yaw, h, su, sv, is_table."""
    shape = points.shape
    p = points.reshape(shape[0], -1, 3)
    c, s = torch.cos(surface[:, 2])[:, None], torch.sin(surface[:, 2])[:, None]
    dx, dy = p[..., 0] - surface[:, 0:1], p[..., 1] - surface[:, 1:2]
    out = torch.stack([c * dx + s * dy, -s * dx + c * dy, p[..., 2] - surface[:, 3:4]], -1)
    return out.reshape(shape)


def surface_descriptor(surface: torch.Tensor) -> torch.Tensor:
    """(B, 7) -> (B, 4): is_table, height, size u, size v."""
    return torch.stack([surface[:, 6], surface[:, 3], surface[:, 4], surface[:, 5]], -1)


def history_features(hist: torch.Tensor) -> torch.Tensor:
    """(B, T, P, 3) in a local frame -> (B, 2 * T * P * 3 / T ...) flat features:
    the last pose, and the motion relative to it (scaled so 1 s of walking is ~1)."""
    last = hist[:, -1:]                                          # (B, 1, P, 3)
    motion = (hist - last) * 2.0
    return torch.cat([motion.flatten(1), last.flatten(1)], 1)


def history_dim(steps: int, points: int) -> int:
    return steps * points * 3 + points * 3
