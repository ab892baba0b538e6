"""The kinematic tree of the human body model, its proportions and its joint limits.

The tree follows the MoGaze conventions: a floating base of six 1-DoF joints
(``baseTransX/Y/Z``, ``baseRotX/Y/Z``), then 20 ball joints, each written as three
revolute joints ``<segment>RotX/RotY/RotZ`` (applied in that order), and the offset of
every ball joint from its parent written as three prismatic joints
``<segment>TransX/Y/Z`` whose values are fixed per person (the body scale).

Zero pose: standing upright, facing +x, left side towards +y, z up, arms hanging.

Segment proportions are fractions of standing height H from Drillis & Contini (1966),
as tabled in D. A. Winter, *Biomechanics and Motor Control of Human Movement*, 4th ed.,
Fig. 4.1 (eye 0.936 H, shoulder 0.818 H, elbow 0.630 H, wrist 0.485 H, hip 0.530 H,
knee 0.285 H, ankle 0.039 H, upper arm 0.186 H, forearm 0.146 H, hand 0.108 H,
thigh 0.245 H, shank 0.246 H, foot 0.152 H, shoulder width 0.259 H, hip width 0.191 H).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

DEFAULT_HEIGHT_M = 1.75

BASE_JOINTS = ("baseTransX", "baseTransY", "baseTransZ", "baseRotX", "baseRotY", "baseRotZ")

#: The 20 ball joints in state order, with their parent ball joint (None = the base).
BALL_JOINTS: tuple[tuple[str, str | None], ...] = (
    ("pelvis", None),
    ("torso", "pelvis"),
    ("neck", "torso"),
    ("head", "neck"),
    ("linnerShoulder", "torso"),
    ("lShoulder", "linnerShoulder"),
    ("lElbow", "lShoulder"),
    ("lWrist", "lElbow"),
    ("rinnerShoulder", "torso"),
    ("rShoulder", "rinnerShoulder"),
    ("rElbow", "rShoulder"),
    ("rWrist", "rElbow"),
    ("lHip", "pelvis"),
    ("lKnee", "lHip"),
    ("lAnkle", "lKnee"),
    ("lToe", "lAnkle"),
    ("rHip", "pelvis"),
    ("rKnee", "rHip"),
    ("rAnkle", "rKnee"),
    ("rToe", "rAnkle"),
)

#: End frames (fixed to a ball joint's link): name -> (parent segment, offset as fraction of H).
END_FRAMES: dict[str, tuple[str, tuple[float, float, float]]] = {
    "headTop": ("head", (0.0, 0.0, 0.130)),          # chin to vertex 0.130 H
    "eyes": ("head", (0.045, 0.0, 0.066)),           # eye height 0.936 H
    "lHand": ("lWrist", (0.0, 0.0, -0.050)),         # palm centre, about half the hand
    "rHand": ("rWrist", (0.0, 0.0, -0.050)),
    "lFingertip": ("lWrist", (0.0, 0.0, -0.108)),    # hand length 0.108 H
    "rFingertip": ("rWrist", (0.0, 0.0, -0.108)),
    "lToeTip": ("lToe", (0.040, 0.0, 0.0)),
    "rToeTip": ("rToe", (0.040, 0.0, 0.0)),
    "lHeel": ("lAnkle", (-0.032, 0.0, -0.039)),      # heel under and behind the ankle
    "rHeel": ("rAnkle", (-0.032, 0.0, -0.039)),
}

#: The 9 key joints of the evaluation.
KEY_JOINTS = ("pelvis", "lWrist", "rWrist", "lElbow", "rElbow", "lKnee", "rKnee", "lAnkle", "rAnkle")
#: Index of the right wrist in ``KEY_JOINTS``.
KEY_WRIST = KEY_JOINTS.index("rWrist")

# Offsets of each ball joint from its parent at the zero pose, as fractions of H.
# The base carries the pelvis joint, placed 0.02 H above the hip joints (hip height 0.530 H).
_PELVIS_HEIGHT = 0.550
_OFFSETS_OVER_H: dict[str, tuple[float, float, float]] = {
    "torso": (0.0, 0.0, 0.100),                        # lumbar joint
    "neck": (0.0, 0.0, 0.180),                         # base of the neck (C7), 0.830 H
    "head": (0.0, 0.0, 0.040),                         # skull base, 0.870 H = chin height
    "linnerShoulder": (0.0, 0.020, 0.160),             # sterno-clavicular joint
    "lShoulder": (0.0, 0.259 / 2 - 0.020, 0.008),      # acromion 0.818 H, width 0.259 H
    "lElbow": (0.0, 0.0, -0.186),                      # upper arm
    "lWrist": (0.0, 0.0, -0.146),                      # forearm
    "lHip": (0.0, 0.191 / 2, -0.020),                  # hip joint 0.530 H, width 0.191 H
    "lKnee": (0.0, 0.0, -0.245),                       # thigh
    "lAnkle": (0.0, 0.0, -0.246),                      # shank
    "lToe": (0.075, 0.0, -0.030),                      # ball of the foot
}


def _mirror(offset: tuple[float, float, float]) -> tuple[float, float, float]:
    return (offset[0], -offset[1], offset[2])


for _name in list(_OFFSETS_OVER_H):
    if _name.startswith("l"):
        _right = "r" + _name[1:]
        _OFFSETS_OVER_H[_right] = _mirror(_OFFSETS_OVER_H[_name])


def pelvis_height(height_m: float) -> float:
    """Height of the pelvis joint (the base origin) above the floor when standing."""
    return _PELVIS_HEIGHT * height_m


def segment_offsets(height_m: float = DEFAULT_HEIGHT_M) -> dict[str, tuple[float, float, float]]:
    """Offset (m) of every ball joint but the pelvis from its parent, for a body of this height."""
    if not (0.5 <= height_m <= 2.5):
        raise ValueError(f"body height {height_m} m is outside 0.5-2.5 m; give the height in metres")
    return {name: tuple(f * height_m for f in off) for name, off in _OFFSETS_OVER_H.items()}


def scale_for_height(height_m: float = DEFAULT_HEIGHT_M) -> dict[str, float]:
    """Values of the fixed ``<segment>TransX/Y/Z`` joints for a body of this standing height."""
    values = {}
    for name, off in segment_offsets(height_m).items():
        for axis, value in zip("XYZ", off):
            values[f"{name}Trans{axis}"] = value
    return values


def end_frame_offsets(height_m: float = DEFAULT_HEIGHT_M) -> dict[str, tuple[str, tuple[float, float, float]]]:
    return {name: (parent, tuple(f * height_m for f in off)) for name, (parent, off) in END_FRAMES.items()}


@dataclass(frozen=True)
class Limits:
    """Range of motion of one ball joint, radians, for RotX, RotY, RotZ."""

    x: tuple[float, float]
    y: tuple[float, float]
    z: tuple[float, float]


def _deg(lo: float, hi: float) -> tuple[float, float]:
    return (math.radians(lo), math.radians(hi))


# Ranges of motion (degrees) after the normal ranges of the AAOS / Kendall tables, widened a
# little for mocap noise. Axes at the zero pose: X forward, Y left, Z up. A positive RotY
# tips a segment that points up (trunk, neck) forward and one that points down (thigh,
# shank, arm) backward: so trunk flexion, knee flexion and ankle plantarflexion are
# positive, hip, shoulder and elbow flexion negative. A positive RotX lifts the left
# limbs outward (abduction).
_LIMITS_LEFT: dict[str, Limits] = {
    "pelvis": Limits(_deg(-40, 40), _deg(-40, 90), _deg(-60, 60)),
    "torso": Limits(_deg(-40, 40), _deg(-30, 90), _deg(-50, 50)),
    "neck": Limits(_deg(-40, 40), _deg(-50, 60), _deg(-70, 70)),
    "head": Limits(_deg(-30, 30), _deg(-40, 40), _deg(-40, 40)),
    "linnerShoulder": Limits(_deg(-20, 30), _deg(-20, 20), _deg(-20, 20)),
    "lShoulder": Limits(_deg(-45, 180), _deg(-180, 60), _deg(-90, 90)),
    "lElbow": Limits(_deg(-10, 10), _deg(-155, 5), _deg(-90, 90)),
    "lWrist": Limits(_deg(-30, 30), _deg(-80, 80), _deg(-90, 90)),
    "lHip": Limits(_deg(-30, 50), _deg(-125, 30), _deg(-45, 45)),
    "lKnee": Limits(_deg(-5, 5), _deg(-5, 160), _deg(-30, 30)),
    "lAnkle": Limits(_deg(-30, 30), _deg(-30, 50), _deg(-30, 30)),
    "lToe": Limits(_deg(-5, 5), _deg(-70, 40), _deg(-5, 5)),
}


def joint_limits() -> dict[str, Limits]:
    """Limits of all 20 ball joints; right side mirrors left (X and Z change sign)."""
    limits = {}
    for name, lim in _LIMITS_LEFT.items():
        limits[name] = lim
        if name.startswith("l"):
            limits["r" + name[1:]] = Limits(
                (-lim.x[1], -lim.x[0]), lim.y, (-lim.z[1], -lim.z[0])
            )
    return limits


def moving_joint_names() -> list[str]:
    """The 66 moving joints in state order."""
    names = list(BASE_JOINTS)
    for seg, _ in BALL_JOINTS:
        names += [f"{seg}Rot{a}" for a in "XYZ"]
    return names
