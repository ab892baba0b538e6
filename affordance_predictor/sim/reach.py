"""Whole-body reaching IK on Pinocchio: trunk lean, crouch and the right arm.

Damped least squares on a weighted subset of joints, with joint limits, that puts the right
wrist on a target; the person's ``lean_preference`` sets how much the trunk helps the arm.
The head is then turned to look at the target.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

# Joints the reach may use, with their base cost (higher = used less).
ARM_JOINTS = {"rinnerShoulderRotX": 6.0, "rinnerShoulderRotZ": 6.0,
              "rShoulderRotX": 1.0, "rShoulderRotY": 0.7, "rShoulderRotZ": 1.2,
              "rElbowRotY": 0.8, "rElbowRotZ": 2.0}
TRUNK_JOINTS = {"torsoRotX": 5.0, "torsoRotY": 2.0, "torsoRotZ": 3.0,
                "pelvisRotY": 4.0, "pelvisRotZ": 5.0}
CROUCH = "baseTransZ"
CROUCH_COST = 60.0
GAZE_SPLIT = {"neck": 0.45, "head": 0.55}


@dataclass
class ReachResult:
    q: np.ndarray           # (66,) the reaching posture
    wrist: np.ndarray       # (3,) achieved wrist position
    error_m: float
    crouch_m: float         # how far the pelvis went down


class ReachSolver:
    def __init__(self, body, lean_preference: float = 1.0, max_crouch_m: float = 0.32):
        self.body = body
        self.max_crouch = max_crouch_m
        names = body.joint_names
        costs = dict(ARM_JOINTS)
        costs.update({k: v / lean_preference for k, v in TRUNK_JOINTS.items()})
        costs[CROUCH] = CROUCH_COST
        self.idx = np.array([names.index(n) for n in costs])
        self.weights = np.array(list(costs.values()))
        self._crouch_col = list(costs).index(CROUCH)
        self._no_lean_back = [list(costs).index(n) for n in ("torsoRotY", "pelvisRotY")]
        self._twist = list(costs).index("pelvisRotZ")
        self.gaze_idx = {n: (names.index(f"{n}RotY"), names.index(f"{n}RotZ")) for n in GAZE_SPLIT}

    def solve(self, q_start: np.ndarray, target: np.ndarray, iterations: int = 60,
              tol_m: float = 5e-4) -> ReachResult:
        body = self.body
        q = q_start.copy()
        z_stand = q_start[body.joint_names.index(CROUCH)]
        lo, hi = body.lower[self.idx].copy(), body.upper[self.idx].copy()
        lo[self._crouch_col], hi[self._crouch_col] = z_stand - self.max_crouch, z_stand
        lo[self._no_lean_back] = np.maximum(lo[self._no_lean_back], -0.1)   # people do not lean back to reach
        # The planted feet take the pelvis twist through the hips: keep it small.
        lo[self._twist], hi[self._twist] = -0.25, 0.25
        w_inv = 1.0 / self.weights
        err = np.inf
        for _ in range(iterations):
            p = body.positions(q, ["rWrist"])[0, 0]
            e = target - p
            err = float(np.linalg.norm(e))
            if err < tol_m:
                break
            jac = body.jacobians(q, "rWrist")[0][:, self.idx]          # (3, k)
            jw = jac * w_inv
            lam = 0.02 + 0.2 * min(err, 0.3)
            step = w_inv * (jac.T @ np.linalg.solve(jw @ jac.T + lam ** 2 * np.eye(3), e))
            # Limit the step so the linearisation holds.
            scale = min(1.0, 0.25 / max(np.abs(step).max(), 1e-9))
            q[self.idx] = np.clip(q[self.idx] + scale * step, lo, hi)
        p = body.positions(q, ["rWrist"])[0, 0]
        return ReachResult(q, p, float(np.linalg.norm(target - p)), float(z_stand - q[body.joint_names.index(CROUCH)]))

    def look_at(self, q: np.ndarray, target: np.ndarray) -> np.ndarray:
        """Set neck and head yaw/pitch so the eyes point at the target (returns a copy)."""
        q = q.copy()
        for n in GAZE_SPLIT:
            iy, iz = self.gaze_idx[n]
            q[iy] = q[iz] = 0.0
        m = self.body.placements(q, "neck")[0]
        eyes = self.body.positions(q, ["eyes"])[0, 0]
        d = m[:3, :3].T @ (np.asarray(target) - eyes)
        yaw = math.atan2(d[1], d[0])
        pitch = math.atan2(-d[2], math.hypot(d[0], d[1]))
        for n, share in GAZE_SPLIT.items():
            iy, iz = self.gaze_idx[n]
            q[iy] = np.clip(share * pitch, self.body.lower[iy], self.body.upper[iy])
            q[iz] = np.clip(share * yaw, self.body.lower[iz], self.body.upper[iz])
        return q
