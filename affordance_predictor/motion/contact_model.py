"""Time to contact: the model and its inference (training: ``contact.py``).

The affordance models say *where* the wrist will be at the next grasp or placement, not
*when*. ``ContactTimeNet`` regresses the time until the right wrist reaches a goal from the
1 s history seen from the goal in the person's heading frame, plus whether an object is
carried and the goal height; ``goal_step`` turns it into the horizon step the goal goes on.
The gaze variant (``ContactConfig.gaze``) also reads, over the last 2 s, the angle between the
eye gaze and the line from the eyes to the goal: the eyes land on a contact landmark before the
hand sets off and stay on it for the last 0.6-1.0 s before the contact (Land, Mennie & Rusted
1999; Land & Hayhoe 2001), so how long they have been there tells how close the contact is.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import torch
from torch import nn

from ..affordance.frames import history_dim, history_features
from ..data.history import GAZE_HISTORY, HORIZON, STEP_S, STRIDE, cue_inputs, gaze_inputs

#: Checkpoint of the gated time-to-contact model (``ContactConfig.gate``) in a models folder.
GATE_FILE = "motion_contact_gate.pt"
#: The gated model that also reads the eye gaze (``ContactConfig.gaze``), for windows with gaze.
GATE_GAZE_FILE = "motion_contact_gate_gaze.pt"
#: The plain model that also reads the eye gaze, for windows with gaze.
PLAIN_GAZE_FILE = "motion_contact_gaze.pt"
#: Gaze steps the gaze variant reads (every ``STRIDE``-th of the ``GAZE_HISTORY`` window).
GAZE_STEPS = GAZE_HISTORY // STRIDE

@dataclass
class ContactConfig:
    steps: int = 10
    points: int = 5
    hidden: int = 256
    cap_s: float = 3.0
    dropout: float = 0.1
    #: A second output, the probability that the goal is the coming contact at all (trained
    #: against the decoy goals); the time is then learnt from the true goals alone, instead of
    #: reading a wrong goal as far away (``motion_contact_gate.pt``).
    gate: bool = False
    #: Also read the gaze's angle to the goal over the gaze window (``gaze_to_goal``).
    gaze: bool = False


def gaze_to_goal(gaze: torch.Tensor, eyes: torch.Tensor, goal: torch.Tensor) -> torch.Tensor:
    """Gaze directions (B, S, 3, unit, world), the eyes at the same steps (B, S, 3) and goals
    (B, 3) -> the angle between each gaze direction and the line from the eyes to the goal,
    in units of pi (B, S): 0 looking right at it, 1 looking away."""
    to = goal[:, None, :] - eyes
    to = to / to.norm(dim=-1, keepdim=True).clamp_min(1e-6)
    return torch.arccos((to * gaze).sum(-1).clamp(-1.0, 1.0)) / np.pi


def goal_frame(hist: torch.Tensor, goal: torch.Tensor, yaw: torch.Tensor) -> torch.Tensor:
    """(B, T, P, 3) world points -> relative to the goal (B, 3), x/y rotated by -yaw (B,)."""
    rel = hist - goal[:, None, None, :]
    c, s = torch.cos(yaw)[:, None, None], torch.sin(yaw)[:, None, None]
    return torch.stack([c * rel[..., 0] + s * rel[..., 1], -s * rel[..., 0] + c * rel[..., 1], rel[..., 2]], -1)


class ContactTimeNet(nn.Module):
    def __init__(self, config: ContactConfig):
        super().__init__()
        self.config = config
        h = config.hidden
        self.net = nn.Sequential(
            nn.Linear(history_dim(config.steps, config.points) + 2 + (GAZE_STEPS + 1 if config.gaze else 0), h),
            nn.ReLU(), nn.Dropout(config.dropout),
            nn.Linear(h, h), nn.ReLU(), nn.Dropout(config.dropout), nn.Linear(h, 2 if config.gate else 1))

    def outputs(self, hist: torch.Tensor, goal: torch.Tensor, yaw: torch.Tensor, carrying: torch.Tensor,
                gaze: torch.Tensor | None = None, gaze_eyes: torch.Tensor | None = None,
                gaze_on: torch.Tensor | None = None) -> tuple[torch.Tensor, torch.Tensor | None]:
        """Time to contact (B,) in s, in [0, cap_s], and with ``config.gate`` the logit (B,) of
        the goal being the coming contact (None without). A gaze model also takes the gaze
        window (``gaze_inputs``: gaze, gaze_eyes (B, 20, 3), gaze_on (B,)); without one (or
        where gaze_on is 0) it reads as no gaze."""
        parts = [history_features(goal_frame(hist, goal, yaw)), carrying[:, None], goal[:, 2:3]]
        if self.config.gaze:
            b = len(goal)
            if gaze is None:
                angle, on = goal.new_zeros(b, GAZE_STEPS), goal.new_zeros(b)
            else:
                on = torch.ones(b) if gaze_on is None else gaze_on
                angle = gaze_to_goal(gaze, gaze_eyes, goal) * on[:, None]
            parts += [angle, on[:, None]]
        x = torch.cat(parts, 1)
        out = self.net(x)
        tau = torch.sigmoid(out[:, 0]) * self.config.cap_s
        return tau, (out[:, 1] if self.config.gate else None)

    def forward(self, hist: torch.Tensor, goal: torch.Tensor, yaw: torch.Tensor, carrying: torch.Tensor
                ) -> torch.Tensor:
        """hist (B, 10, 5, 3) world positions of the model's history points, goal (B, 3) world,
        yaw (B,) body heading, carrying (B,) 0/1 -> time to contact (B,) in s, in [0, cap_s]."""
        return self.outputs(hist, goal, yaw, carrying)[0]


def _one(model: ContactTimeNet, links: np.ndarray, goal: np.ndarray, yaw: float, carrying: bool,
         gaze: np.ndarray | None = None, gaze_eyes: np.ndarray | None = None):
    """The model's outputs (``ContactTimeNet.outputs``) on one window of history links (20, L, 3)
    and one goal (world), with the window's gaze (40, 3) and eyes (40, 3) where there are."""
    x = cue_inputs(np.asarray(links)[None], np.asarray(goal)[None], np.array([yaw]), np.array([float(carrying)]))
    if model.training:              # eval() walks every submodule: only where needed
        model.eval()
    g = {}
    if model.config.gaze and gaze is not None:
        g = gaze_inputs(np.asarray(gaze)[None], np.asarray(gaze_eyes)[None], None, 1)
    return model.outputs(x["hist"], x["goal"], x["yaw"], x["carrying"], **g)


@torch.no_grad()
def time_to_contact(model: ContactTimeNet, links: np.ndarray, goal: np.ndarray, yaw: float, carrying: bool,
                    gaze: np.ndarray | None = None, gaze_eyes: np.ndarray | None = None) -> float:
    """Seconds until the wrist reaches ``goal`` (world), from a (20, L, 3) window of history links;
    a gaze model reads ``gaze`` and ``gaze_eyes`` (40, 3) too (without them, as no gaze)."""
    return float(_one(model, links, goal, yaw, carrying, gaze, gaze_eyes)[0][0])


@torch.no_grad()
def gated_time_to_contact(model: ContactTimeNet, links: np.ndarray, goal: np.ndarray, yaw: float, carrying: bool,
                          gaze: np.ndarray | None = None, gaze_eyes: np.ndarray | None = None
                          ) -> tuple[float, float]:
    """A gated model's seconds until the wrist reaches ``goal`` (if it is the coming contact) and
    the probability that it is; a gaze model reads ``gaze`` and ``gaze_eyes`` (40, 3) too."""
    if not model.config.gate:
        raise ValueError("gated_time_to_contact needs a model trained with a gate (ContactConfig.gate)")
    tau, logit = _one(model, links, goal, yaw, carrying, gaze, gaze_eyes)
    return float(tau[0]), float(torch.sigmoid(logit[0]))


def goal_step(tau_s: float, horizon: int = HORIZON, slack_s: float = 0.5, step_s: float = STEP_S) -> int | None:
    """The horizon step (1..horizon) for a contact ``tau_s`` ahead; None when the contact is more
    than ``slack_s`` beyond the horizon, or already happening (nothing left to anticipate)."""
    step = int(round(tau_s / step_s))
    if step < 1 or step > horizon + int(round(slack_s / step_s)):
        return None
    return min(step, horizon)

