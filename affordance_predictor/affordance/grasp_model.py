"""Graspability: where the right wrist will be at the grasp, around each object.

A shared base over the history seen from the object (positions relative to it), with a
``gaussian`` head (3-D mean offset and diagonal log-std) or a ``vmf`` head (unit direction
from the object centre, concentration kappa, and a distance). ``ObjectScorer`` gives the
probability that each object is grasped next.

The history is seen from the object in one of two frames (``GraspConfig.frame``): ``world``,
the world's axes, or ``approach``, the object's vertical axis turned so that x points from
the object to the person's pelvis now. In the approach frame a room turned about the object
looks the same to the model, and its answers turn with it (its offsets and directions are
turned back to world axes; a Gaussian's standard deviations are along the approach, across
it and up). A room a model never saw then differs from its training rooms in layout, not in
which way the person came from. The object heads (``ObjectConfig.frame``) see each candidate's
history the same way, so that a turned room scores its objects the same.
"""

from __future__ import annotations

from dataclasses import dataclass

import torch
import torch.nn.functional as F
from torch import nn

from .frames import (approach_yaw, gaze_dim, gaze_gate, gaze_in_head_dim, gaze_in_head_features, history_dim,
                     history_features, newest_gaze, object_gaze_features, turn_z)

HEADS = ("gaussian", "vmf")
FRAMES = ("world", "approach")
#: The object head that reads the eye gaze (used for windows with gaze; ``grasp_object.pt``
#: serves those without).
OBJECT_GAZE_FILE = "grasp_object_gaze.pt"


@dataclass
class GraspConfig:
    n_types: int = 4
    steps: int = 10
    points: int = 5
    hidden: int = 128
    head: str = "gaussian"
    dropout: float = 0.1
    #: The frame the history is seen in and the answers are given in, about the object (see the
    #: module's docstring). Checkpoints without the key are ``world``.
    frame: str = "world"

    def __post_init__(self):
        if self.head not in HEADS:
            raise ValueError(f"head must be one of {HEADS}, not {self.head!r}")
        if self.frame not in FRAMES:
            raise ValueError(f"frame must be one of {FRAMES}, not {self.frame!r}")


def object_frame(hist_world: torch.Tensor, object_pos: torch.Tensor) -> torch.Tensor:
    """(B, T, P, 3) - (B, 3): the history seen from the object (world-aligned axes)."""
    return hist_world - object_pos[:, None, None, :]


class GraspNet(nn.Module):
    def __init__(self, config: GraspConfig):
        super().__init__()
        self.config = config
        h = config.hidden
        self.base = nn.Sequential(
            nn.Linear(history_dim(config.steps, config.points) + config.n_types + 1, h), nn.ReLU(),
            nn.Dropout(config.dropout), nn.Linear(h, h), nn.ReLU(), nn.Dropout(config.dropout))
        self.out = nn.Linear(h, 6 if config.head == "gaussian" else 5)

    def forward(self, hist_world: torch.Tensor, object_pos: torch.Tensor, otype_onehot: torch.Tensor) -> dict:
        """-> gaussian: mu (B, 3) offset from the object, log_sigma (B, 3);
        vmf: direction (B, 3) unit, kappa (B,), distance (B,)."""
        rel = object_frame(hist_world, object_pos)
        yaw = approach_yaw(rel) if self.config.frame == "approach" else None
        if yaw is not None:
            rel = turn_z(rel, -yaw)
        x = torch.cat([history_features(rel), otype_onehot, object_pos[:, 2:3]], 1)
        y = self.out(self.base(x))
        if self.config.head == "gaussian":
            out = {"mu": y[:, :3] * 0.2, "log_sigma": y[:, 3:6].clamp(-5.0, 1.0) - 2.5}
            key = "mu"
        else:
            out = {"direction": F.normalize(y[:, :3], dim=-1), "kappa": F.softplus(y[:, 3]) + 1e-3,
                   "distance": F.softplus(y[:, 4]) * 0.15}
            key = "direction"
        if yaw is not None:
            out[key] = turn_z(out[key], yaw)
            out["yaw"] = yaw
        return out

    @staticmethod
    def density_frame(offset: torch.Tensor, out: dict) -> torch.Tensor:
        """World offsets (B, 3) in the frame of the Gaussian's standard deviations: the approach
        frame where the model has one (``out["yaw"]``), else unchanged."""
        return turn_z(offset, -out["yaw"]) if "yaw" in out else offset

    @staticmethod
    def point(out: dict) -> torch.Tensor:
        """Predicted wrist offset from the object centre: (B, 3)."""
        if "mu" in out:
            return out["mu"]
        return out["direction"] * out["distance"][:, None]


@dataclass
class ObjectConfig:
    n_types: int = 4
    steps: int = 10
    points: int = 5
    hidden: int = 128
    dropout: float = 0.1
    #: Read the eye gaze (``frames.object_gaze_features``); windows without gaze are served too.
    gaze: bool = False
    #: Share of training windows whose gaze is hidden (so one model serves both cases).
    gaze_dropout: float = 0.2
    #: Steps of gaze history it reads, the newest of the 20 it is given (1 s: the 2 s the
    #: surface head reads gave 90.1 % instead of 92.1 % on the held-out people, 1 s before).
    gaze_steps: int = 10
    #: Also read where the eyes point within the head over the history's steps
    #: (``frames.gaze_in_head_features``), with ``gaze``.
    gaze_in_head: bool = False
    #: The frame each candidate's history is seen in (``GraspConfig.frame``); checkpoints
    #: without the key are ``world``.
    frame: str = "world"

    def __post_init__(self):
        if self.frame not in FRAMES:
            raise ValueError(f"frame must be one of {FRAMES}, not {self.frame!r}")


class ObjectScorer(nn.Module):
    """A logit per candidate object from the history seen from that object."""

    def __init__(self, config: ObjectConfig):
        super().__init__()
        self.config = config
        extra = ((gaze_dim(config.gaze_steps) if config.gaze else 0)
                 + (gaze_in_head_dim(config.steps) if config.gaze and config.gaze_in_head else 0))
        self.net = nn.Sequential(
            nn.Linear(history_dim(config.steps, config.points) + config.n_types + 1 + extra, config.hidden), nn.ReLU(),
            nn.Dropout(config.dropout), nn.Linear(config.hidden, config.hidden), nn.ReLU(),
            nn.Linear(config.hidden, 1))

    def forward(self, hist_world: torch.Tensor, objects: torch.Tensor, otype_onehot: torch.Tensor,
                gaze: torch.Tensor | None = None, gaze_on: torch.Tensor | None = None,
                gaze_eyes: torch.Tensor | None = None) -> torch.Tensor:
        """hist_world (B, T, P, 3), objects (B, O, 3), otype (B, O, n), and with ``config.gaze``
        the gaze (B, G, 3), its presence (B,) and the eyes at the same times (B, G, 3) (None: no
        gaze) -> logits (B, O)."""
        b, o = objects.shape[:2]
        hist = hist_world[:, None].expand(b, o, *hist_world.shape[1:]).reshape(b * o, *hist_world.shape[1:])
        pos = objects.reshape(b * o, 3)
        rel = object_frame(hist, pos)
        if self.config.frame == "approach":
            rel = turn_z(rel, -approach_yaw(rel))
        parts = [history_features(rel), otype_onehot.reshape(b * o, -1), pos[:, 2:3]]
        if self.config.gaze:
            gaze, gaze_eyes, gaze_on = newest_gaze(gaze, gaze_eyes, gaze_on, b, self.config.gaze_steps)
            # One draw of the dropped windows for every gaze cue.
            on = gaze_gate(gaze_on, self.training, self.config.gaze_dropout)
            parts.append(object_gaze_features(gaze_eyes, gaze, on, objects).reshape(b * o, -1))
            if self.config.gaze_in_head:
                parts.append(gaze_in_head_features(hist_world, gaze, on).repeat_interleave(o, 0))
        return self.net(torch.cat(parts, 1)).view(b, o)
