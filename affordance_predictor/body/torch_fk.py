"""Differentiable forward kinematics in torch, built from a ``HumanBody``'s Pinocchio model.

The kinematic tree (joint placements, axes, frame placements) is read once from the reduced
Pinocchio model, so this path and Pinocchio's compute the same function; a test proves they
agree to 1e-6 m and that the autograd gradients match finite differences. Only the joints on
the chains to the requested links are evaluated.
"""

from __future__ import annotations

from typing import Sequence

import numpy as np
import torch

_REVOLUTE = {"JointModelRX": 0, "JointModelRY": 1, "JointModelRZ": 2}
_PRISMATIC = {"JointModelPX": 0, "JointModelPY": 1, "JointModelPZ": 2}


def _joint_axis(joint) -> tuple[str, np.ndarray]:
    short = joint.shortname()
    if short in _REVOLUTE:
        return "R", np.eye(3)[_REVOLUTE[short]]
    if short in _PRISMATIC:
        return "P", np.eye(3)[_PRISMATIC[short]]
    if short == "JointModelRevoluteUnaligned":
        return "R", np.asarray(joint.extract().axis, dtype=float)
    if short == "JointModelPrismaticUnaligned":
        return "P", np.asarray(joint.extract().axis, dtype=float)
    raise ValueError(f"torch FK supports 1-DoF revolute/prismatic joints only, not {short}")


def _axis_angle(axis: torch.Tensor, angle: torch.Tensor) -> torch.Tensor:
    """Rodrigues: unit axis (3,), angles (B,) -> rotations (B, 3, 3)."""
    x, y, z = axis
    c, s = torch.cos(angle), torch.sin(angle)
    t = 1.0 - c
    row0 = torch.stack([c + x * x * t, x * y * t - z * s, x * z * t + y * s], -1)
    row1 = torch.stack([y * x * t + z * s, c + y * y * t, y * z * t - x * s], -1)
    row2 = torch.stack([z * x * t - y * s, z * y * t + x * s, c + z * z * t], -1)
    return torch.stack([row0, row1, row2], -2)


class TorchFK(torch.nn.Module):
    """World positions of a fixed set of links as a differentiable function of the state.

    ``forward(q)``: q (B, nq) -> (B, len(links), 3), in the dtype of q.
    """

    def __init__(self, body, links: Sequence[str], dtype: torch.dtype = torch.float64):
        super().__init__()
        model = body.model
        self.links = list(links)
        fids = [body.frame_id(name) for name in self.links]
        # Joints needed: every ancestor of a requested frame's parent joint.
        needed: set[int] = set()
        for fid in fids:
            j = model.frames[fid].parentJoint
            while j > 0:
                needed.add(j)
                j = model.parents[j]
        self._order = sorted(needed)  # Pinocchio numbers joints so a parent precedes its children.
        self._slot = {j: i for i, j in enumerate(self._order)}
        state_of_pin = {int(i): k for k, i in enumerate(body.pin_index)}
        kinds, parents, qidx = [], [], []
        rot, trans, axes = [], [], []
        for j in self._order:
            kind, axis = _joint_axis(model.joints[j])
            kinds.append(kind)
            axes.append(axis)
            parents.append(self._slot.get(model.parents[j], -1))
            qidx.append(state_of_pin[model.joints[j].idx_q])
            placement = model.jointPlacements[j]
            rot.append(placement.rotation)
            trans.append(placement.translation)
        self._kinds = kinds
        self._parents = parents
        self._qidx = qidx
        self.register_buffer("_rot", torch.tensor(np.array(rot), dtype=dtype))      # (J, 3, 3)
        self.register_buffer("_trans", torch.tensor(np.array(trans), dtype=dtype))  # (J, 3)
        self.register_buffer("_axes", torch.tensor(np.array(axes), dtype=dtype))    # (J, 3)
        self._frame_slot = [self._slot.get(model.frames[f].parentJoint, -1) for f in fids]
        self.register_buffer(
            "_frame_trans",
            torch.tensor(np.array([model.frames[f].placement.translation for f in fids]), dtype=dtype))

    def forward(self, q: torch.Tensor) -> torch.Tensor:
        batch = q.shape[0]
        dtype = q.dtype
        rots: list[torch.Tensor] = []
        poss: list[torch.Tensor] = []
        eye = torch.eye(3, dtype=dtype).expand(batch, 3, 3)
        zero = torch.zeros(batch, 3, dtype=dtype)
        for i, kind in enumerate(self._kinds):
            p = self._parents[i]
            r_parent, t_parent = (eye, zero) if p < 0 else (rots[p], poss[p])
            r_place = self._rot[i].to(dtype)
            t_place = self._trans[i].to(dtype)
            value = q[:, self._qidx[i]]
            # world_T_joint = world_T_parent * parent_T_placement * motion(q)
            r_base = r_parent @ r_place                                    # (B, 3, 3)
            t = t_parent + r_parent @ t_place                              # (B, 3)
            axis = self._axes[i].to(dtype)
            if kind == "R":
                r = r_base @ _axis_angle(axis, value)
            else:
                r = r_base
                t = t + (r_base @ axis) * value[:, None]
            rots.append(r)
            poss.append(t)
        out = []
        for k, slot in enumerate(self._frame_slot):
            offset = self._frame_trans[k].to(dtype)
            if slot < 0:
                out.append(offset.expand(batch, 3))
            else:
                out.append(poss[slot] + rots[slot] @ offset)
        return torch.stack(out, 1)
