"""The tracked person for viewers and planners: a URDF with visuals, and the links and bones a
prediction is drawn and checked with.

``description_urdf(body)`` writes the body *as measured*: the segment lengths (the prismatic
``…Trans…`` joints, locked in ``HumanBody``) become fixed joint origins, every moving joint
keeps its name (so ``/mocap/skeleton`` or ``/predicted_motion`` drive it, e.g. through
``robot_state_publisher``), every link is prefixed (``human_``) so it cannot clash with a
robot's own links, and the root is ``<prefix>root`` (publish ``frame_id`` -> ``human_root``
as an identity transform). Each segment gets a capsule (a cylinder with a sphere at its joint)
along every bone that leaves it.

``view_links(body)`` are the links a planner checks: one per body segment (where its joint
sits) and the end frames (hands, head top, toes, heels, eyes), each with a radius that covers
the segment's capsule around that point. ``bones(body)`` are the index pairs between them.
Everything is read from the body's Pinocchio model, so a MoGaze URDF works as well as ours.
"""

from __future__ import annotations

from dataclasses import dataclass
from xml.sax.saxutils import quoteattr

import numpy as np
import pinocchio as pin

from .model import HumanBody

DEFAULT_PREFIX = "human_"
#: Capsule radius (m) of a segment, by the end of its link's name (longest match first), from
#: typical adult limb girths (upper arm ~0.3 m around, thigh ~0.5 m, trunk ~0.9 m).
RADII = (("innerShoulder", 0.05), ("pelvis", 0.10), ("torso", 0.12), ("neck", 0.05), ("head", 0.09),
         ("Shoulder", 0.05), ("Elbow", 0.04), ("Wrist", 0.035), ("Hand", 0.035), ("Fingertip", 0.03),
         ("Hip", 0.08), ("Knee", 0.055), ("Ankle", 0.045), ("Heel", 0.04), ("ToeTip", 0.03), ("Toe", 0.035),
         ("eyes", 0.09), ("headTop", 0.09))
DEFAULT_RADIUS = 0.04
_EPS = 1e-9


def radius_of(link: str) -> float:
    """The capsule radius of a link (``RADII``)."""
    for suffix, r in sorted(RADII, key=lambda x: -len(x[0])):
        if link.endswith(suffix):
            return r
    return DEFAULT_RADIUS


@dataclass(frozen=True)
class _Joint:
    name: str
    parent: int            # joint index of the parent (0 = the root)
    kind: str              # "revolute" or "prismatic"
    axis: np.ndarray
    origin: pin.SE3        # placement in the parent joint's frame (segment lengths included)
    link: str              # its (unprefixed) child link
    lower: float
    upper: float


@dataclass(frozen=True)
class _Fixed:
    name: str              # the fixed joint
    link: str              # the end frame
    joint: int             # the moving joint it hangs on
    origin: pin.SE3


def _axis(jmodel) -> tuple[str, np.ndarray]:
    short = jmodel.shortname()
    for tag, kind in (("JointModelR", "revolute"), ("JointModelP", "prismatic")):
        if short in (tag + "X", tag + "Y", tag + "Z"):
            return kind, np.eye(3)["XYZ".index(short[-1])]
    if short in ("JointModelRevoluteUnaligned", "JointModelPrismaticUnaligned"):
        kind = "revolute" if "Revolute" in short else "prismatic"
        return kind, np.asarray(jmodel.extract().axis, dtype=float)
    raise ValueError(f"joint type {short} cannot be written as a 1-DoF URDF joint")


def _structure(body: HumanBody) -> tuple[list[_Joint], list[_Fixed]]:
    model = body.model
    frames = list(model.frames)
    joints = []
    for j in range(1, model.njoints):
        # The joint's own link: the body frame right after its joint frame.
        link = next(f.name for f in frames if f.type == pin.FrameType.BODY and f.parentJoint == j
                    and frames[f.parentFrame].type == pin.FrameType.JOINT
                    and frames[f.parentFrame].name == model.names[j])
        kind, axis = _axis(model.joints[j])
        iq = model.joints[j].idx_q
        joints.append(_Joint(model.names[j], int(model.parents[j]), kind, axis, model.jointPlacements[j], link,
                             float(model.lowerPositionLimit[iq]), float(model.upperPositionLimit[iq])))
    locked = set(body.scale_joint_names)
    fixed = []
    for f in frames:
        parent = frames[f.parentFrame]
        if (f.type == pin.FrameType.BODY and parent.type == pin.FrameType.FIXED_JOINT and parent.name not in locked
                and parent.name != "universe" and f.parentJoint > 0):
            fixed.append(_Fixed(parent.name, f.name, int(f.parentJoint), f.placement))
    return joints, fixed


def _segments(joints: list[_Joint]) -> tuple[set[int], dict[int, int]]:
    """The joints whose link is a segment's (no child joint sits at the same point: the rotation
    chain of a ball joint ends there), and for every joint the segment-end joint whose link
    carries its point (down its co-located chain)."""
    same_point = {jt.parent for jt in joints if np.linalg.norm(jt.origin.translation) < _EPS}
    ends = {i for i in range(1, len(joints) + 1) if i not in same_point}
    children: dict[int, list[int]] = {}
    for i, jt in enumerate(joints, start=1):
        children.setdefault(jt.parent, []).append(i)
    segment_of = {}
    for j in range(1, len(joints) + 1):
        k = j
        while k not in ends:
            k = next(c for c in children[k] if np.linalg.norm(joints[c - 1].origin.translation) < _EPS)
        segment_of[j] = k
    return ends, segment_of


def _bones(joints: list[_Joint], fixed: list[_Fixed], segment_of: dict[int, int]) -> list[tuple[int, str, np.ndarray]]:
    """Every bone as (segment-end joint it leaves, the link it ends at, its offset in that
    segment's frame): to each child segment and to each end frame."""
    out = []
    for j, jt in enumerate(joints, start=1):
        if np.linalg.norm(jt.origin.translation) > _EPS and jt.parent > 0:
            out.append((segment_of[jt.parent], joints[segment_of[j] - 1].link, np.asarray(jt.origin.translation)))
    for f in fixed:
        if np.linalg.norm(f.origin.translation) > _EPS:
            out.append((segment_of[f.joint], f.link, np.asarray(f.origin.translation)))
    return out


def view_links(body: HumanBody) -> list[tuple[str, float]]:
    """(link, radius) of every segment and end frame, in model order."""
    joints, fixed = _structure(body)
    ends, _ = _segments(joints)
    out = [(joints[j - 1].link, radius_of(joints[j - 1].link)) for j in sorted(ends)
           if joints[j - 1].kind == "revolute"]
    out += [(f.link, radius_of(f.link)) for f in fixed if np.linalg.norm(f.origin.translation) > _EPS]
    return out


def bones(body: HumanBody) -> list[tuple[int, int]]:
    """Index pairs into ``view_links`` (parent segment, child segment or end frame)."""
    joints, fixed = _structure(body)
    index = {n: i for i, (n, _) in enumerate(view_links(body))}
    _, segment_of = _segments(joints)
    pairs = []
    for seg, link, _ in _bones(joints, fixed, segment_of):
        a = joints[seg - 1].link
        if a in index and link in index:
            pairs.append((index[a], index[link]))
    return pairs


def _xyz_rpy(m: pin.SE3) -> str:
    xyz = " ".join(f"{v:.6f}" for v in m.translation)
    rpy = " ".join(f"{v:.6f}" for v in pin.rpy.matrixToRpy(m.rotation))
    return f'<origin xyz="{xyz}" rpy="{rpy}"/>'


def _towards(v: np.ndarray) -> str:
    """The origin of a cylinder from 0 to ``v`` (URDF cylinders lie along their z axis)."""
    length = float(np.linalg.norm(v))
    z = v / length
    rot = pin.Quaternion.FromTwoVectors(np.array([0.0, 0.0, 1.0]), z).matrix()
    return _xyz_rpy(pin.SE3(rot, v / 2.0))


def description_urdf(body: HumanBody, prefix: str = DEFAULT_PREFIX, name: str = "human") -> str:
    """The URDF of ``body`` at its current segment lengths (see the module docstring)."""
    joints, fixed = _structure(body)
    ends, segment_of = _segments(joints)
    bones_of: dict[int, list[np.ndarray]] = {}
    for seg, _, offset in _bones(joints, fixed, segment_of):
        bones_of.setdefault(seg, []).append(offset)
    root = f"{prefix}root"
    parts = [f'<?xml version="1.0"?>\n<robot name={quoteattr(name)}>\n',
             "  <!-- The tracked person with the measured segment lengths as fixed joint origins. Moving joints keep\n"
             "       the names of /mocap/skeleton and /predicted_motion; links are prefixed. -->\n",
             f'  <material name="{prefix}skin"><color rgba="0.85 0.7 0.55 1"/></material>\n',
             f'  <link name="{root}"/>\n']
    for j, jt in enumerate(joints, start=1):
        link = prefix + jt.link
        visuals = ""
        if j in ends and jt.kind == "revolute":
            r = radius_of(jt.link)
            visuals += (f'    <visual><origin xyz="0 0 0" rpy="0 0 0"/><geometry><sphere radius="{r:.3f}"/>'
                        f'</geometry><material name="{prefix}skin"/></visual>\n')
            for v in bones_of.get(j, []):
                visuals += (f"    <visual>{_towards(v)}<geometry><cylinder radius=\"{r:.3f}\" "
                            f'length="{np.linalg.norm(v):.6f}"/></geometry><material name="{prefix}skin"/></visual>\n')
        parts.append(f'  <link name="{link}">\n{visuals}  </link>\n' if visuals else f'  <link name="{link}"/>\n')
        parent = root if jt.parent == 0 else prefix + joints[jt.parent - 1].link
        axis = " ".join(f"{v:g}" for v in jt.axis)
        parts.append(f'  <joint name="{jt.name}" type="{jt.kind}">\n    <parent link="{parent}"/>'
                     f'<child link="{link}"/>\n    {_xyz_rpy(jt.origin)}<axis xyz="{axis}"/>\n'
                     f'    <limit lower="{jt.lower:.6f}" upper="{jt.upper:.6f}" effort="1000" velocity="100"/>\n'
                     f"  </joint>\n")
    for f in fixed:
        parts.append(f'  <link name="{prefix}{f.link}"/>\n  <joint name="{prefix}{f.name}" type="fixed">\n'
                     f'    <parent link="{prefix}{joints[f.joint - 1].link}"/><child link="{prefix}{f.link}"/>\n'
                     f"    {_xyz_rpy(f.origin)}\n  </joint>\n")
    parts.append("</robot>\n")
    return "".join(parts)
