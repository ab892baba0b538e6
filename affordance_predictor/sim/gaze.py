"""Eye gaze of a generated session, from the published eye–hand facts (HUMAN_MOTION_FACTS.md).

* Contact landmarks are the gaze targets: the object at a grasp, the spot on the surface at a
  placement. Gaze leads the hand to each and leaves it at the contact; the hand and the carried
  object are not fixated (Johansson et al. 2001).
* The gaze shifts to the next contact landmark about 0.1 s after the previous contact
  (Bowman, Johansson & Flanagan 2009), so it is on the next target long before the hand moves.
* While walking, fixations alternate between the path about two steps ahead and the goal
  (Patla & Vickers 2003); in the last 0.6–1.0 s before the contact the eyes stay on the target
  (Land, Mennie & Rusted 1999; Land & Hayhoe 2001).
* A landmark hidden behind the board above it (a low shelf level seen from standing height) is
  looked at where it can be seen: the front edge of its level, in front of it.
* Saccades take about 40 ms; fixations jitter by a fraction of a degree, and the tracker adds
  noise of about half a degree.

The eyes move on their own, within about ±30° of the head (Smeets et al. 1996): the head keeps
the posture the session already has (it turns to a reach target 0.5–1.2 s before the contact),
so a target beyond the eyes' range is looked towards at the edge of that range until the head
or the body turns to it. The gaze draws from its own random stream, so the body motion of a
seed is the same with and without it.

The gaze is stored as MoGaze stores it: a ``goggles`` rigid body (the eye tracker on the head:
at the eyes, turning with the head) and, per frame, the gaze vector in the tracker's frame
with a ``calibration`` rotation; the world direction is R(goggles) R(calibration) v.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..body import HumanBody
from ..data.gaze import (GOGGLES, first_fixation, quaternion_to_rotation, rotation_to_quaternion,  # noqa: F401
                         world_direction)
from ..scene import Scene
from .paths import FPS

SHIFT_AFTER_CONTACT_S = 0.1           # Bowman et al. 2009
FINAL_FIXATION_S = (0.6, 1.0)         # Land et al. 1999, Land & Hayhoe 2001
PATH_AHEAD_S = 1.1                    # about two steps ahead at a step time of ~0.55 s
PATH_FIXATION_S = (0.25, 0.45)        # Patla & Vickers 2003: path and goal alternate
GOAL_FIXATION_S = (0.3, 0.6)
SACCADE_S = 0.04
EYE_RANGE_RAD = np.radians(30.0)      # eye-in-head range (Smeets, Hayhoe & Ballard 1996)
WALKING_MPS = 0.25                    # pelvis speed above which the person walks
JITTER_RAD = np.radians(0.4)          # fixational drift
TRACKER_NOISE_RAD = np.radians(0.5)
#: The eye tracker's axes in the head frame: its z looks forward (head x), its x points right
#: (head -y), its y down (head -z). MoGaze stores such a rotation as ``calibration``.
CALIBRATION = np.array([[0.0, 0.0, 1.0], [-1.0, 0.0, 0.0], [0.0, -1.0, 0.0]])


@dataclass
class Gaze:
    """Per 120 Hz frame: where the eyes are and look (world), and what they fixate."""

    origin: np.ndarray          # (T, 3) eyes
    direction: np.ndarray       # (T, 3) unit gaze direction, world
    goggles: np.ndarray         # (T, 7) tracker pose: eyes position, head orientation (x y z qx qy qz qw)
    vector: np.ndarray          # (T, 3) gaze in the tracker's frame (what the gaze file holds)
    calibration: np.ndarray     # (4,) qx qy qz qw of CALIBRATION
    target: np.ndarray          # (T, 3) fixated point
    landmark: np.ndarray        # (T,) index of the action whose contact landmark is fixated, -1 for the path


def landmark_point(scene: Scene, action: dict) -> np.ndarray:
    """The contact landmark of an action: the middle of the object at a grasp, the spot on the
    surface at a placement."""
    if action["type"] == "grasp":
        pose = np.asarray(action["object_pose"], dtype=float)
        return pose[:3] + np.array([0.0, 0.0, 0.5 * scene.object(action["object"]).height])
    surface = scene.surface(action["surface"])
    uv = np.asarray(action["target_uv"], dtype=float)
    return np.append(surface.to_world(uv)[:2], surface.height)


def _smooth_noise(rng: np.random.Generator, n: int, sigma: float, frames: int) -> np.ndarray:
    raw = rng.normal(0.0, 1.0, (n + 2 * frames, 3))
    kernel = np.exp(-0.5 * (np.arange(-2 * frames, 2 * frames + 1) / frames) ** 2)
    kernel /= np.sqrt((kernel ** 2).sum())
    out = np.stack([np.convolve(raw[:, k], kernel, mode="same") for k in range(3)], -1)[frames:frames + n]
    return sigma * out


def _perturb(d: np.ndarray, noise: np.ndarray) -> np.ndarray:
    """Turn unit directions (T, 3) by small angles (T, 3) (the noise's part across d)."""
    across = noise - (noise * d).sum(-1, keepdims=True) * d
    out = d + across
    return out / np.linalg.norm(out, axis=-1, keepdims=True)


def _visible(scene: Scene, surface, eyes: np.ndarray, points: np.ndarray) -> np.ndarray:
    """Fixation points (N, 3) on ``surface``, moved to the front edge of the surface (in front
    of them, towards the eyes) where a surface above hides them from the eyes (N, 3)."""
    blocked = np.zeros(len(points), bool)
    for other in scene.surfaces:
        if other is surface or other.height <= surface.height:
            continue
        span = points[:, 2] - eyes[:, 2]
        with np.errstate(divide="ignore", invalid="ignore"):
            f = (other.height - eyes[:, 2]) / span
        cross = eyes + np.clip(np.nan_to_num(f), 0, 1)[:, None] * (points - eyes)
        uv = other.to_surface(cross[:, :2])
        half = np.asarray(other.size) / 2
        blocked |= (f > 0) & (f < 1) & (np.abs(uv) <= half).all(1)
    if not blocked.any():
        return points
    out = points.copy()
    half = np.asarray(surface.size) / 2
    uv_p = surface.to_surface(points[blocked, :2])
    uv_e = surface.to_surface(eyes[blocked, :2])
    outside = np.abs(uv_e) > half
    uv = np.where(outside, np.sign(uv_e) * (half - 0.02), uv_p)
    out[blocked, :2] = surface.to_world(uv)[:, :2]
    out[blocked, 2] = surface.height
    return out


def _within_eye_range(d: np.ndarray, head: np.ndarray, limit: float = EYE_RANGE_RAD) -> np.ndarray:
    """Directions (T, 3) turned back to at most ``limit`` from the head's forward axis, towards
    where they point."""
    forward, left = head[:, :, 0], head[:, :, 1]
    cos = (forward * d).sum(-1)
    out = d.copy()
    far = cos < np.cos(limit)
    if far.any():
        side = d[far] - cos[far, None] * forward[far]
        norm = np.linalg.norm(side, axis=-1, keepdims=True)
        side = np.where(norm > 1e-6, side / np.clip(norm, 1e-9, None), left[far])
        out[far] = np.cos(limit) * forward[far] + np.sin(limit) * side
    return out


def simulate_gaze(scene: Scene, body: HumanBody, q: np.ndarray, actions: list[dict],
                  rng: np.random.Generator) -> Gaze:
    """The gaze of a session with joint values ``q`` (T, 66) and its ``actions``."""
    n = len(q)
    eyes = np.empty((n, 3))
    head = np.empty((n, 3, 3))
    for a in range(0, n, 4000):
        chunk = q[a:a + 4000]
        eyes[a:a + len(chunk)] = body.positions(chunk, ["eyes"])[:, 0]
        head[a:a + len(chunk)] = body.placements(chunk, "head")[:, :3, :3]
    pelvis_xy = q[:, :2]
    speed = np.zeros(n)
    speed[1:] = np.linalg.norm(np.diff(pelvis_xy, axis=0), axis=1) * FPS
    speed = np.convolve(speed, np.ones(12) / 12, mode="same")
    walking = speed > WALKING_MPS

    acts = sorted(actions, key=lambda a: a["contact"])
    target = np.repeat(eyes[:1] + head[0][:, 0] * 2.0, n, 0)      # before anything: straight ahead
    landmark = np.full(n, -1)
    start = 0
    for i, action in enumerate(acts):
        point = landmark_point(scene, action)
        contact = int(action["contact"])
        stop = min(n, contact + int(SHIFT_AFTER_CONTACT_S * FPS) + 1)
        if i + 1 < len(acts):
            stop = min(stop, int(acts[i + 1]["contact"]))
        final = contact - int(rng.uniform(*FINAL_FIXATION_S) * FPS)
        f = start
        on_goal = True                          # a shift goes to the new target first
        while f < stop:
            if f >= final or not walking[f]:
                length = stop - f if f >= final else max(1, int(0.1 * FPS))
                target[f:f + length] = point
                landmark[f:f + length] = i
            else:
                span = GOAL_FIXATION_S if on_goal else PATH_FIXATION_S
                length = max(1, min(int(rng.uniform(*span) * FPS), final - f))
                if on_goal:
                    target[f:f + length] = point
                    landmark[f:f + length] = i
                else:
                    ahead = min(n - 1, f + int(PATH_AHEAD_S * FPS))
                    target[f:f + length] = np.append(pelvis_xy[ahead], 0.0)
                    landmark[f:f + length] = -1
                on_goal = not on_goal
            f += length
        start = stop
    if start < n:
        target[start:] = target[start - 1] if start > 0 else target[start:]
    for i, action in enumerate(acts):
        frames = np.nonzero(landmark == i)[0]
        if len(frames):
            target[frames] = _visible(scene, scene.surface(action["surface"]), eyes[frames], target[frames])
    direction = target - eyes
    direction /= np.clip(np.linalg.norm(direction, axis=-1, keepdims=True), 1e-6, None)
    direction = _within_eye_range(direction, head)
    # Saccades: a quick blend at each change of target.
    frames = max(1, int(round(SACCADE_S * FPS)))
    changes = np.nonzero(np.any(np.abs(np.diff(target, axis=0)) > 1e-9, axis=1))[0] + 1
    for c in changes:
        a, b = max(0, c - 1), min(n, c + frames)
        w = np.linspace(0.0, 1.0, b - a + 1)[1:, None]
        blend = (1 - w) * direction[a] + w * direction[a + 1:b + 1] if b < n else None
        if blend is not None:
            direction[a + 1:b + 1] = blend / np.linalg.norm(blend, axis=-1, keepdims=True)
    direction = _perturb(direction, _smooth_noise(rng, n, JITTER_RAD, 12) + rng.normal(0, TRACKER_NOISE_RAD, (n, 3)))
    goggles = np.concatenate([eyes, rotation_to_quaternion(head)], -1)
    calibration = rotation_to_quaternion(CALIBRATION[None])[0]
    vector = np.einsum("ji,tkj,tk->ti", CALIBRATION, head, direction)
    return Gaze(eyes, direction, goggles, vector, calibration, target, landmark)


def eye_in_head_deg(gaze: Gaze) -> np.ndarray:
    """Angle (degrees) between the gaze and the head's forward axis, per frame."""
    forward = quaternion_to_rotation(gaze.goggles[:, 3:7])[:, :, 0]
    cos = np.clip((forward * gaze.direction).sum(-1), -1.0, 1.0)
    return np.degrees(np.arccos(cos))


def gaze_lead_s(gaze: Gaze, actions: list[dict], origin_of_landmark, tolerance_deg: float = 10.0) -> list[dict]:
    """For each contact: how long before it the gaze first landed on its landmark (within
    ``tolerance_deg``, after the previous contact), and how long after the previous contact
    the gaze left for it. ``origin_of_landmark(action)`` gives the landmark point."""
    acts = sorted(actions, key=lambda a: a["contact"])
    out = []
    for i, action in enumerate(acts):
        contact = int(action["contact"])
        prev = int(acts[i - 1]["contact"]) if i else 0
        if contact <= prev or contact >= len(gaze.direction):
            continue
        first = first_fixation(gaze.origin, gaze.direction, origin_of_landmark(action), prev, contact, tolerance_deg)
        if first is None:
            out.append({"type": action["type"], "lead_s": None, "shift_after_previous_s": None})
            continue
        out.append({"type": action["type"], "lead_s": (contact - first) / FPS,
                    "shift_after_previous_s": (first - prev) / FPS if i else None})
    return out
