"""Footsteps, swing-foot trajectories, pelvis bob and sway, and analytic leg IK.

Feet are placed on footsteps along the walk and stay exactly where they landed during
stance (a planted foot does not slide); the legs follow by analytic two-link IK.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from ..motion.frames import lerp_angle, wrap_angle
from .paths import FPS, Walk
from .profiles import minimum_jerk
from .rotations import matrix_to_xyz, ry as _ry, rz, xyz_to_matrix

LEFT, RIGHT = 0, 1
MAX_FEET_SPREAD = math.radians(50)


@dataclass
class FootState:
    xy: np.ndarray       # (2, 2) ground point under each ankle
    yaw: np.ndarray      # (2,)


@dataclass
class GaitTrack:
    """Per-frame outputs of the gait for one walk (possibly longer than the walk)."""

    ankles: np.ndarray      # (T, 2, 3) ankle joint targets in the world
    feet_yaw: np.ndarray    # (T, 2)
    feet_pitch: np.ndarray  # (T, 2) heel-off pitch about the ball of the foot (rad, >= 0)
    on_ground: np.ndarray   # (T, 2) 0 swing, 1 flat, 2 heel off (ball planted)
    pelvis_xy: np.ndarray   # (T, 2) incl. sway
    yaw: np.ndarray         # (T,)
    bob: np.ndarray         # (T,) pelvis height change (m, <= 0)
    clock: np.ndarray       # (T,) steps since start (k at the k-th landing)
    parity: np.ndarray      # (T,) +1 after a left landing, -1 after a right one
    envelope: np.ndarray    # (T,) 0 standing .. 1 walking at speed
    landings: list = field(default_factory=list)  # (frame, foot)


def standing_feet(xy: np.ndarray, yaw: float, stance_width: float) -> FootState:
    lat = np.array([-math.sin(yaw), math.cos(yaw)])
    return FootState(np.stack([xy + lat * stance_width / 2, xy - lat * stance_width / 2]), np.array([yaw, yaw]))


def walk_gait(walk: Walk, feet: FootState, step_time_s: float, stance_width: float,
              nominal_speed: float, legs: "LegGeometry", rng: np.random.Generator
              ) -> tuple[GaitTrack, FootState]:
    """Footsteps for a walk that starts with the feet in ``feet``; returns the track and end feet.

    A foot about to swing first rolls over its ball (heel off), then swings to its next
    footstep and lands flat; planted parts (whole sole, then the ball) never move.
    """
    t_end = (walk.frames - 1) / FPS
    swing = 0.8 * step_time_s
    walk_w = 0.8 * stance_width

    def pelvis_at(t):
        k = int(round(np.clip(t, 0.0, t_end) * FPS))
        return walk.xy[k], walk.yaw[k]

    final_xy, final_yaw = walk.xy[-1], walk.yaw[-1]
    final = standing_feet(final_xy, final_yaw, stance_width)
    steps = []   # (start_s, land_s, foot, from_xy, to_xy, from_yaw, to_yaw)
    cur_xy, cur_yaw = feet.xy.copy(), feet.yaw.copy()
    # Lead with the foot that is further behind the direction of travel.
    travel = walk.xy[min(len(walk.xy) - 1, int(0.5 * FPS))] - walk.xy[0]
    if np.linalg.norm(travel) > 1e-3:
        foot = int(np.argmin(cur_xy @ travel))
    else:
        foot = int(rng.integers(0, 2))
    t = 0.0
    extra = 0
    while True:
        land = t + swing
        done_walking = t >= t_end
        if done_walking:
            target_xy, target_yaw = final.xy[foot], final.yaw[foot]
        else:
            p, y = pelvis_at(land + 0.5 * step_time_s)
            lat = np.array([-math.sin(y), math.cos(y)])
            side = 1.0 if foot == LEFT else -1.0
            target_xy, target_yaw = p + side * lat * walk_w / 2, y
            if land + 0.5 * step_time_s >= t_end:
                target_xy, target_yaw = final.xy[foot], final.yaw[foot]
        # A foot turns at most 50 deg away from the other (it catches up at the next step).
        spread = wrap_angle(target_yaw - cur_yaw[1 - foot])
        if abs(spread) > MAX_FEET_SPREAD:
            target_yaw = cur_yaw[1 - foot] + math.copysign(MAX_FEET_SPREAD, spread)
            if done_walking:
                extra = min(extra, 1)        # more steps are needed to finish the turn
        moved = (np.linalg.norm(target_xy - cur_xy[foot]) > 0.03
                 or abs(wrap_angle(target_yaw - cur_yaw[foot])) > math.radians(6))
        if moved:
            steps.append((t, land, foot, cur_xy[foot].copy(), target_xy, cur_yaw[foot], target_yaw))
            cur_xy[foot], cur_yaw[foot] = target_xy, target_yaw
        if done_walking:
            extra += 1
            other_ok = (np.linalg.norm(cur_xy[1 - foot] - final.xy[1 - foot]) <= 0.03
                        and abs(wrap_angle(cur_yaw[1 - foot] - final.yaw[1 - foot])) <= math.radians(6))
            if (other_ok and not moved) or extra > 8:
                break
            if other_ok:
                break
        foot = 1 - foot
        t += step_time_s

    last_land = max([s[1] for s in steps], default=0.0)
    total = max(t_end, last_land) + 1.0 / FPS
    n = int(round(total * FPS)) + 1
    ti = np.arange(n) / FPS
    feet_xy = np.repeat(feet.xy[None], n, 0).astype(float)
    feet_yaw = np.repeat(feet.yaw[None], n, 0).astype(float)
    pitch = np.zeros((n, 2))
    lift = np.zeros((n, 2))
    on_ground = np.ones((n, 2), dtype=np.int8)
    last_land = {LEFT: -1, RIGHT: -1}
    heel_off = []   # (a, b, foot, pitch_max): heel rises over frames a..b (b = lift-off)
    for start, land, f, p0, p1, y0, y1 in steps:
        a, b = int(round(start * FPS)), int(round(land * FPS))
        dist = float(np.linalg.norm(p1 - p0))
        p_max = math.radians(28.0) * min(1.0, dist / 0.7)
        h0 = max(last_land[f] + 2, a - int(0.45 * step_time_s * FPS))
        if p_max > math.radians(3) and a - h0 >= 3:
            heel_off.append((h0, a, f, p_max))
        else:
            p_max = 0.0
        tau = (ti[a:b + 1] - start) / max(land - start, 1e-6)
        s = minimum_jerk(tau)
        feet_xy[a:b + 1, f] = p0 + (p1 - p0) * s[:, None]
        feet_yaw[a:b + 1, f] = lerp_angle(y0, y1, s)
        feet_xy[b + 1:, f] = p1
        feet_yaw[b + 1:, f] = y1
        pitch[a:b + 1, f] = p_max * (1 - s)
        clearance = 0.03 + 0.05 * min(1.0, dist / 0.6)
        lift[a:b + 1, f] = clearance * np.sin(np.pi * np.clip(tau, 0, 1)) ** 2
        on_ground[a + 1:b, f] = 0
        last_land[f] = b
    ankles = np.concatenate([feet_xy, np.full((n, 2, 1), legs.ankle_height)], -1)
    # Heel off: the ball of the foot stays where it is; the ankle rotates about it.
    ball_in_foot = legs.toe_offset                     # ankle -> ball in the foot frame
    for h0, a, f, p_max in heel_off:
        tau = (ti[h0:a + 1] - ti[h0]) / max(ti[a] - ti[h0], 1e-6)
        pitch[h0:a + 1, f] = p_max * minimum_jerk(tau)
        on_ground[h0 + 1:a + 1, f] = 2
    for f in (LEFT, RIGHT):
        r = rz(feet_yaw[:, f]) @ _ry(pitch[:, f])
        r_flat = rz(feet_yaw[:, f])
        # Ground point under the ankle (flat foot) -> ball position; rotate the foot about the ball.
        ball = ankles[:, f] + r_flat @ ball_in_foot
        pitched = ball - r @ ball_in_foot
        ankles[:, f] = np.where((pitch[:, f] > 0)[:, None], pitched, ankles[:, f])
        ankles[:, f, 2] += lift[:, f]
    idx = np.minimum(np.arange(n), walk.frames - 1)
    pelvis_xy = walk.xy[idx].copy()
    yaw = follow_feet(np.unwrap(walk.yaw[idx]), feet_yaw)
    speed = walk.speed[idx]
    # Gait clock: k at the k-th landing; parity tells which foot landed last.
    landings = [(int(round(s[1] * FPS)), s[2]) for s in steps]
    clock = np.zeros(n)
    parity = np.zeros(n)
    envelope = np.zeros(n)
    if steps:
        land_t = np.array([s[1] for s in steps])
        k = np.arange(len(steps), dtype=float)
        first = steps[0][0]
        clock = np.interp(ti, np.concatenate([[first], land_t]), np.concatenate([[-1.0], k]))
        # The stance foot is the one that landed last (before the first landing, the other one);
        # it changes exactly when the clock crosses an integer, where the sway is zero.
        foot_of_step = np.array([1.0 if st[2] == LEFT else -1.0 for st in steps])
        k_last = np.floor(clock).astype(int)
        parity = np.where(k_last >= 0, foot_of_step[np.clip(k_last, 0, len(steps) - 1)], -foot_of_step[0])
        stepping = (ti >= first) & (ti <= land_t[-1])
        envelope = np.where(stepping, np.clip(0.35 + speed / max(nominal_speed, 1e-3), 0.0, 1.0), 0.0)
        envelope = np.convolve(np.pad(envelope, 12, mode="edge"), np.ones(25) / 25, mode="valid")
        # Start and end at zero so arm swing and bob blend in and out of standing.
        envelope *= minimum_jerk(ti / 0.4) * minimum_jerk((ti[-1] - ti) / 0.4)
    phase = clock - np.floor(clock)
    bob = -0.022 * envelope * (0.5 + 0.5 * np.cos(2 * np.pi * phase))
    # Sway toward the stance foot (the one that landed last), largest at mid-stance.
    lat = np.stack([-np.sin(yaw), np.cos(yaw)], -1)
    sway = 0.02 * envelope * np.sin(np.pi * phase) * parity
    pelvis_xy = pelvis_xy + lat * sway[:, None]
    track = GaitTrack(ankles, feet_yaw, pitch, on_ground, pelvis_xy, yaw, bob, clock, parity, envelope, landings)
    return track, FootState(cur_xy, cur_yaw)


def follow_feet(yaw: np.ndarray, feet_yaw: np.ndarray, max_twist: float = math.radians(35)) -> np.ndarray:
    """Keep the pelvis heading within ``max_twist`` of both feet (the hips cannot twist further):
    in quick turns the body waits for the steps."""
    rel = wrap_angle(feet_yaw - yaw[:, None])                                  # (T, 2)
    lo = rel.max(axis=1) - max_twist
    hi = rel.min(axis=1) + max_twist
    shift = np.where(lo <= hi, np.clip(0.0, lo, hi), 0.5 * (lo + hi))
    # Smooth the correction, then enforce the bound again (a smooth body, legs within range).
    kernel = np.ones(25) / 25
    smooth = np.convolve(np.pad(shift, 12, mode="edge"), kernel, mode="valid")
    shift = np.where(lo <= hi, np.clip(smooth, lo, hi), smooth)
    return yaw + shift


@dataclass(frozen=True)
class LegGeometry:
    hip_offset: np.ndarray   # (2, 3) in the pelvis frame, left/right
    thigh: float
    shank: float
    ankle_height: float      # ankle above the floor with the foot flat
    toe_offset: np.ndarray   # (3,) ankle -> ball of the foot, in the foot frame

    @classmethod
    def from_scale(cls, scale: dict, body) -> "LegGeometry":
        hips = np.array([[scale[f"{s}HipTrans{a}"] for a in "XYZ"] for s in "lr"])
        thigh = abs(scale["lKneeTransZ"])
        shank = abs(scale["lAnkleTransZ"])
        q = np.zeros(body.nq)
        ankle, heel = body.positions(q, ["lAnkle", "lHeel"])[0]
        toe = np.array([scale[f"lToeTrans{a}"] for a in "XYZ"])
        return cls(hips, thigh, shank, float(ankle[2] - heel[2]), toe)


def max_pelvis_height(pelvis_xyz: np.ndarray, pelvis_rot: np.ndarray, ankles: np.ndarray,
                      legs: LegGeometry, reach: float = 0.997) -> np.ndarray:
    """Highest pelvis z (per frame) at which both ankles stay within ``reach`` of full leg length."""
    length = reach * (legs.thigh + legs.shank)
    best = np.full(len(pelvis_xyz), np.inf)
    for f in (LEFT, RIGHT):
        hip_rel = pelvis_rot @ legs.hip_offset[f]                         # (T, 3)
        dxy = pelvis_xyz[:, :2] + hip_rel[:, :2] - ankles[:, f, :2]
        horiz2 = np.minimum((dxy ** 2).sum(-1), length ** 2 - 1e-6)
        # hip_z = pelvis_z + hip_rel_z must be <= ankle_z + sqrt(L^2 - horiz^2)
        best = np.minimum(best, ankles[:, f, 2] + np.sqrt(length ** 2 - horiz2) - hip_rel[:, 2])
    return best


def leg_ik(pelvis_xyz: np.ndarray, pelvis_rot: np.ndarray, ankles: np.ndarray, feet_yaw: np.ndarray,
           feet_pitch: np.ndarray, legs: LegGeometry) -> np.ndarray:
    """Hip, knee, ankle angles (T, 2, 3, 3) = [frame, foot, joint(hip, knee, ankle), xyz]
    that put each ankle at its target with the foot flat and facing its yaw."""
    out = np.zeros((len(pelvis_xyz), 2, 3, 3))
    l1, l2 = legs.thigh, legs.shank
    for f in (LEFT, RIGHT):
        hip = pelvis_xyz + pelvis_rot @ legs.hip_offset[f]
        d = ankles[:, f] - hip
        dist = np.clip(np.linalg.norm(d, axis=-1), 0.3 * (l1 + l2), 0.9999 * (l1 + l2))
        u = d / np.linalg.norm(d, axis=-1, keepdims=True)
        lateral = np.stack([-np.sin(feet_yaw[:, f]), np.cos(feet_yaw[:, f]), np.zeros(len(d))], -1)
        n = lateral - (lateral * u).sum(-1, keepdims=True) * u
        n /= np.linalg.norm(n, axis=-1, keepdims=True)
        fwd = np.cross(u, n)
        cos_a = np.clip((l1 ** 2 + dist ** 2 - l2 ** 2) / (2 * l1 * dist), -1.0, 1.0)
        sin_a = np.sqrt(1.0 - cos_a ** 2)
        thigh_dir = cos_a[:, None] * u + sin_a[:, None] * fwd
        z_th = -thigh_dir
        y_th = n
        x_th = np.cross(y_th, z_th)
        r_thigh = np.stack([x_th, y_th, z_th], -1)                         # columns = axes
        r_hip_local = np.swapaxes(pelvis_rot, -1, -2) @ r_thigh
        out[:, f, 0] = matrix_to_xyz(r_hip_local)
        knee = hip + l1 * thigh_dir
        shank_dir = (hip + dist[:, None] * u - knee) / l2
        s_local = np.einsum("tji,tj->ti", r_thigh, shank_dir)
        k = np.arctan2(-s_local[:, 0], -s_local[:, 2])
        out[:, f, 1, 1] = k
        r_shank = r_thigh @ _ry(k)
        r_foot = rz(feet_yaw[:, f]) @ _ry(feet_pitch[:, f])
        out[:, f, 2] = matrix_to_xyz(np.swapaxes(r_shank, -1, -2) @ r_foot)
    return out


def pelvis_rotation(base_rot_xyz: np.ndarray, pelvis_xyz_angles: np.ndarray) -> np.ndarray:
    """World rotation of the pelvis link: base Rx Ry Rz, then the pelvis ball joint."""
    return xyz_to_matrix(base_rot_xyz) @ xyz_to_matrix(pelvis_xyz_angles)
