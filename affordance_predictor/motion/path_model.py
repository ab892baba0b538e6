"""The path model: where the body will be over the horizon, as a correction of the network's
base path (training and the rationale: ``path.py``).

``PathNet`` reads the base history of the window (in the frame of its last pose), the base that
VRED predicts at ``PATH_STEPS`` (10, 20, 30), the eye gaze (when there is a stream) and the furniture of the
room (each surface in the same frame, a set of any size), and returns the correction of VRED's
base x, y and heading at those steps. ``apply_path`` spreads it over the whole horizon: linearly
between those steps, from no correction at the last observed pose.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import torch
from torch import nn

from ..affordance.frames import gaze_gate
from ..data.history import HISTORY, PATH_BASE, PATH_STEPS, path_inputs
from ..ensemble import Ensemble
from ..scene.model import Scene

#: The path model trained without gaze (every gaze window dropped, ``train_path(plain=True)``),
#: for windows without a gaze stream; ``motion_path.pt``, trained with 30 % of the windows' gaze
#: dropped, serves both where a models folder lacks it.
PLAIN_FILE = "motion_path_plain.pt"
SURFACE_FEATURES = 8
MASKED = -1e4


@dataclass
class PathConfig:
    history: int = HISTORY
    gaze_steps: int = 20
    hidden: int = 256
    surface_hidden: int = 64
    gaze_dropout: float = 0.3


class PathNet(nn.Module):
    def __init__(self, config: PathConfig):
        super().__init__()
        self.config = config
        h, e = config.hidden, config.surface_hidden
        steps = len(PATH_STEPS)
        d_in = config.history * 6 + steps * 3 + config.gaze_steps * 6 + 1
        self.person = nn.Sequential(nn.Linear(d_in, h), nn.ReLU(), nn.Linear(h, h), nn.ReLU())
        self.surface = nn.Sequential(nn.Linear(SURFACE_FEATURES, e), nn.ReLU(), nn.Linear(e, e))
        self.query = nn.Linear(h, e)
        self.out = nn.Sequential(nn.Linear(h + e, h), nn.ReLU(), nn.Linear(h, steps * 3))

    def forward(self, hist: torch.Tensor, vred: torch.Tensor, gaze: torch.Tensor, gaze_on: torch.Tensor,
                surfaces: torch.Tensor, mask: torch.Tensor) -> torch.Tensor:
        """hist (B, 20, 6) local base history, vred (B, 3, 3) VRED's base at ``PATH_STEPS``,
        gaze (B, 20, 6) local gaze directions and eyes, gaze_on (B,), surfaces (B, S, 8), mask
        (B, S) -> the correction (B, 3, 3) of x, y, yaw at ``PATH_STEPS``."""
        on = gaze_gate(gaze_on, self.training, self.config.gaze_dropout)
        p = self.person(torch.cat([hist.flatten(1), vred.flatten(1), gaze.flatten(1) * on[:, None], on[:, None]], 1))
        e = self.surface(surfaces)                                              # (B, S, e)
        score = (e * self.query(p)[:, None]).sum(-1) / e.shape[-1] ** 0.5
        attention = torch.softmax(score.masked_fill(~mask, MASKED), -1)
        pooled = (attention[..., None] * e).sum(1)
        return self.out(torch.cat([p, pooled], 1)).view(-1, len(PATH_STEPS), 3)


class PathEnsemble(Ensemble):
    """Path models with their corrections averaged (``average_paths``): trained on other people
    or seeds, their errors differ in part, and the mean of their squared-error answers is nearer
    the expected base than either. Called as a ``PathNet``, on the same tensors of
    ``path_inputs`` for every member; its ``config`` is the first member's."""

    MEMBER = PathNet
    #: What every member must have alike, since they are called on the same tensors.
    SHARED = ("history", "gaze_steps")
    WHAT = "path models"

    def __init__(self, members: list):
        super().__init__(members)
        #: Whether the members are of one size, so that their weights stack (fixed by the configs).
        self._one_size = len({(c.hidden, c.surface_hidden) for c in members}) == 1
        #: The members' weights stacked for one batched pass (``_stacked``), built at the first
        #: call out of training and rebuilt whenever a weight changed.
        self._stack: tuple | None = None

    def forward(self, *inputs: torch.Tensor) -> torch.Tensor:
        if self.training or torch.is_grad_enabled() or not self._one_size:
            return torch.stack([m(*inputs) for m in self.members]).mean(0)
        return self._stacked(*inputs)

    def _weights(self) -> tuple:
        """Per layer of ``PathNet``, the members' (M, in, out) weights and (M, 1, out) biases.
        A weight loaded or changed in place moves its tensor's version counter, so the key
        (storage and version of every parameter) tells when the stacked copy is stale."""
        key = tuple((p.data_ptr(), p._version) for p in self.parameters())
        if self._stack is None or self._stack[0] != key:
            layers = []
            for pick in (lambda m: m.person[0], lambda m: m.person[2], lambda m: m.surface[0],
                         lambda m: m.surface[2], lambda m: m.query, lambda m: m.out[0], lambda m: m.out[2]):
                lin = [pick(m) for m in self.members]
                layers.append((torch.stack([lay.weight.detach().t() for lay in lin]).contiguous(),
                               torch.stack([lay.bias.detach() for lay in lin])[:, None]))
            self._stack = (key, layers)
        return self._stack[1]

    def _stacked(self, hist, vred, gaze, gaze_on, surfaces, mask) -> torch.Tensor:
        """``PathNet.forward`` of every member in one batched pass (out of training, members of
        one size), averaged: the same numbers as calling each member, in about one member's time.
        It repeats ``PathNet.forward``'s algebra layer by layer; a test holds the two equal."""
        (p1, p2, s1, s2, q, o1, o2) = self._weights()
        n = len(self.members)
        b, s = surfaces.shape[:2]
        on = gaze_on[:, None]
        x = torch.cat([hist.flatten(1), vred.flatten(1), gaze.flatten(1) * on, on], 1).expand(n, -1, -1)
        p = torch.relu(torch.baddbmm(p2[1], torch.relu(torch.baddbmm(p1[1], x, p1[0])), p2[0]))   # (M, B, h)
        f = surfaces.reshape(1, b * s, -1).expand(n, -1, -1)
        e = torch.baddbmm(s2[1], torch.relu(torch.baddbmm(s1[1], f, s1[0])), s2[0]).view(n, b, s, -1)
        score = (e * torch.baddbmm(q[1], p, q[0])[:, :, None]).sum(-1) / e.shape[-1] ** 0.5
        attention = torch.softmax(score.masked_fill(~mask, MASKED), -1)
        pooled = (attention[..., None] * e).sum(2)
        out = torch.baddbmm(o2[1], torch.relu(torch.baddbmm(o1[1], torch.cat([p, pooled], 2), o1[0])), o2[0])
        return out.mean(0).view(-1, len(PATH_STEPS), 3)


def build_path_model(config: dict) -> nn.Module:
    """A ``PathNet`` from its config dict, or a ``PathEnsemble`` from ``{"members": [...]}``."""
    if "members" in config:
        return PathEnsemble([PathConfig(**c) for c in config["members"]])
    return PathNet(PathConfig(**config))


#: The tensors of ``path_inputs`` that ``PathNet`` reads, in the order of its arguments.
INPUTS = ("hist", "vred", "gaze", "gaze_on", "surfaces", "mask")


def run_path(model: nn.Module, x: dict[str, torch.Tensor]) -> torch.Tensor:
    """``model`` (a ``PathNet`` or ``PathEnsemble``) on the tensors of ``path_inputs`` (a batch of
    training tensors or one window)."""
    return model(*(x[k] for k in INPUTS))


def path_profile(horizon: int) -> np.ndarray:
    """(horizon, len(PATH_STEPS)) weights that spread corrections at ``PATH_STEPS`` over the
    horizon: linear between them, from zero before the first step."""
    knots = np.array((0,) + PATH_STEPS, dtype=float)
    t = np.arange(1, horizon + 1, dtype=float)
    out = np.zeros((horizon, len(PATH_STEPS)))
    for k in range(len(PATH_STEPS)):
        unit = np.zeros(len(knots))
        unit[k + 1] = 1.0
        out[:, k] = np.interp(t, knots, unit)
    return out


def apply_path(future_local: np.ndarray, correction: np.ndarray, after: int = 0) -> np.ndarray:
    """A local prediction (T, 66) with its base x, y, yaw corrected by ``correction`` (3, 3); with
    ``after`` (a horizon step, 1..T) only from that step on: the base of steps 1..``after``
    stays, and the correction grows from there as the path profile does."""
    out = np.array(future_local, copy=True)
    profile = path_profile(len(out))
    if after:
        profile = profile[after:] - profile[after - 1]
    out[after:, PATH_BASE] += profile @ np.asarray(correction, dtype=out.dtype)
    return out


@torch.no_grad()
def predict_path(model: nn.Module, scene: Scene, hist_local: np.ndarray, vred_local: np.ndarray, ref: np.ndarray,
                 gaze: np.ndarray | None = None, gaze_eyes: np.ndarray | None = None) -> np.ndarray:
    """The correction (3, 3) for one window: local history (20, 66), VRED's local prediction
    (30, 66), the reference x, y, yaw (3,), and the window's eye gaze (40, 3) when there is a
    stream."""
    x = path_inputs(hist_local[None], vred_local[None], np.asarray(ref)[None], scene,
                    None if gaze is None else gaze[None], None if gaze_eyes is None else gaze_eyes[None])
    if model.training:              # eval() walks every submodule: only where needed
        model.eval()
    return run_path(model, x)[0].numpy().astype(float)
