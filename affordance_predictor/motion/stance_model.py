"""Stance: the model of where the person stands when the hand reaches the goal, and its
inference (training and the rationale: ``stance.py``)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import torch
from torch import nn

from ..affordance.frames import history_dim, history_features
from ..data.history import FOOTPRINT_DIM, cue_inputs
from ..scene.model import Scene
from .contact_model import goal_frame
from .frames import point_to_world, wrap_angle

@dataclass
class StanceConfig:
    steps: int = 10
    points: int = 5
    hidden: int = 128
    dropout: float = 0.1


class StanceNet(nn.Module):
    def __init__(self, config: StanceConfig):
        super().__init__()
        self.config = config
        h = config.hidden
        self.net = nn.Sequential(
            nn.Linear(history_dim(config.steps, config.points) + 2 + FOOTPRINT_DIM, h), nn.ReLU(),
            nn.Dropout(config.dropout), nn.Linear(h, h), nn.ReLU(), nn.Dropout(config.dropout), nn.Linear(h, 2))

    def forward(self, hist: torch.Tensor, goal: torch.Tensor, yaw: torch.Tensor, carrying: torch.Tensor,
                footprint: torch.Tensor) -> torch.Tensor:
        """hist (B, 10, 5, 3) world positions of the history points, goal (B, 3) world, yaw (B,)
        heading, carrying (B,) 0/1, footprint (B, 7) -> base x, y at contact (B, 2), world."""
        x = torch.cat([history_features(goal_frame(hist, goal, yaw)), carrying[:, None], goal[:, 2:3], footprint], 1)
        rel = self.net(x)                                   # heading frame, relative to the goal
        c, s = torch.cos(yaw), torch.sin(yaw)
        return goal[:, :2] + torch.stack([c * rel[:, 0] - s * rel[:, 1], s * rel[:, 0] + c * rel[:, 1]], 1)


@torch.no_grad()
def predict_stance(model: StanceNet, scene: Scene, links: np.ndarray, goal: np.ndarray, yaw: float,
                   carrying: bool) -> np.ndarray:
    """Base x, y (world) at contact, from a (20, L, 3) window of history links and a world goal."""
    x = cue_inputs(np.asarray(links)[None], np.asarray(goal)[None], np.array([yaw]), np.array([float(carrying)]),
                   scene)
    if model.training:              # eval() walks every submodule: only where needed
        model.eval()
    out = model(x["hist"], x["goal"], x["yaw"], x["carrying"], x["footprint"])
    return out[0].numpy().astype(float)



def placement_heading(point: np.ndarray, stance: np.ndarray, lateral_m: float) -> float | None:
    """The heading (yaw, world) of a person who puts something down at ``point`` with the right
    hand standing at ``stance`` (base x, y): turned so that the point lies ``lateral_m`` to the
    right of the heading line. None for a stance at the point."""
    d = np.asarray(point, dtype=float)[:2] - np.asarray(stance, dtype=float)[:2]
    dist = float(np.hypot(d[0], d[1]))
    if dist < 1e-3:
        return None
    return float(np.arctan2(d[1], d[0]) + np.arcsin(np.clip(lateral_m / dist, -0.9, 0.9)))


def facing_turn(yaw: float, point: np.ndarray, stance: np.ndarray, lateral_m: float,
                share: float = 1.0) -> float | None:
    """``share`` of the heading change (the short way round) from ``yaw`` to the
    ``placement_heading`` at ``stance`` for ``point``; None with no share or a stance at the point."""
    heading = placement_heading(point, stance, lateral_m)
    if heading is None or share <= 0.0:
        return None
    return share * float(wrap_angle(heading - yaw))


def facing_offset(offset: np.ndarray, yaw: float, point: np.ndarray, stance: np.ndarray, lateral_m: float,
                  share: float = 1.0) -> np.ndarray:
    """The wrist's offset from a carried object when it is put down at ``point`` (world), from
    the offset now (``offset``, world) and the heading now (``yaw``): the object is rigid in
    the hand and turns with the body, so the offset turns about the vertical by the
    ``facing_turn``. A stance at the point leaves it as it is."""
    offset = np.asarray(offset, dtype=float)
    turn = facing_turn(yaw, point, stance, lateral_m, share)
    if turn is None:
        return offset
    return point_to_world(offset[None], np.array([[0.0, 0.0, turn]]))[0]
