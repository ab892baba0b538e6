"""Writes the project's MoGaze-style human URDF.

The shipped file ``resources/human.urdf`` is the output of :func:`human_urdf` for the default
height; ``python -m affordance_predictor.body.urdf OUT`` re-creates it (a test checks that the
shipped file is current). Every ball joint ``s`` is the chain

    parent link -> sTransX -> sTransY -> sTransZ -> sRotX -> sRotY -> sRotZ -> link ``s``

where the prismatic ``Trans`` joints hold the segment offset (fixed per person) and the
revolute ``Rot`` joints move. The floating base is the chain ``baseTransX/Y/Z``,
``baseRotX/Y/Z`` from ``world`` to the link ``base``, on which the pelvis joint sits.
"""

from __future__ import annotations

import argparse
import math
from pathlib import Path
from xml.sax.saxutils import quoteattr

from .skeleton import (
    BALL_JOINTS,
    DEFAULT_HEIGHT_M,
    end_frame_offsets,
    joint_limits,
    pelvis_height,
    segment_offsets,
)

_AXES = {"X": "1 0 0", "Y": "0 1 0", "Z": "0 0 1"}
# Segment masses (fraction of 70 kg body mass, Dempster via Winter); only the tree matters for
# kinematics, but a URDF with inertias loads in every tool.
_MASS = {"pelvis": 0.142, "torso": 0.355, "neck": 0.02, "head": 0.061, "Shoulder": 0.028,
         "Elbow": 0.016, "Wrist": 0.006, "Hip": 0.1, "Knee": 0.0465, "Ankle": 0.0145, "Toe": 0.002}


def _mass(segment: str) -> float:
    for key, frac in _MASS.items():
        if segment.endswith(key) or segment == key:
            return frac * 70.0
    return 0.5


def _link(name: str, mass: float = 0.0) -> str:
    if mass <= 0.0:
        return f'  <link name="{name}"/>\n'
    i = 0.01 * mass
    return (
        f'  <link name="{name}">\n'
        f'    <inertial><mass value="{mass:.4f}"/><origin xyz="0 0 0"/>'
        f'<inertia ixx="{i:.5f}" iyy="{i:.5f}" izz="{i:.5f}" ixy="0" ixz="0" iyz="0"/></inertial>\n'
        f'  </link>\n'
    )


def _joint(name: str, kind: str, parent: str, child: str, axis: str, lower: float, upper: float,
           xyz: str = "0 0 0") -> str:
    return (
        f'  <joint name="{name}" type="{kind}">\n'
        f'    <parent link="{parent}"/><child link="{child}"/>\n'
        f'    <origin xyz="{xyz}" rpy="0 0 0"/><axis xyz="{axis}"/>\n'
        f'    <limit lower="{lower:.6f}" upper="{upper:.6f}" effort="1000" velocity="100"/>\n'
        f'  </joint>\n'
    )


def human_urdf(height_m: float = DEFAULT_HEIGHT_M, name: str = "human") -> str:
    """The URDF text of a body of this standing height (zero pose: upright, facing +x)."""
    offsets = segment_offsets(height_m)
    limits = joint_limits()
    parts = [f'<?xml version="1.0"?>\n<robot name={quoteattr(name)}>\n',
             f"  <!-- MoGaze-style human body, standing height {height_m:.3f} m. -->\n",
             _link("world")]

    parent = "world"
    for i, joint in enumerate(("baseTransX", "baseTransY", "baseTransZ")):
        child = f"base_t{'xyz'[i]}"
        parts += [_link(child), _joint(joint, "prismatic", parent, child, _AXES["XYZ"[i]], -20.0, 20.0)]
        parent = child
    for i, joint in enumerate(("baseRotX", "baseRotY", "baseRotZ")):
        child = "base" if i == 2 else f"base_r{'xyz'[i]}"
        # The heading (baseRotZ) is kept continuous (unwrapped) over a session, so its range is
        # effectively unbounded; roll and pitch stay within +-pi.
        lim = 1000.0 if i == 2 else math.pi
        parts += [_link(child), _joint(joint, "revolute", parent, child, _AXES["XYZ"[i]], -lim, lim)]
        parent = child

    for segment, seg_parent in BALL_JOINTS:
        parent = "base" if seg_parent is None else seg_parent
        if seg_parent is not None:
            for axis, value in zip("XYZ", offsets[segment]):
                child = f"{segment}_t{axis.lower()}"
                # The limit brackets the value for any adult scale (±3 m).
                parts += [_link(child),
                          _joint(f"{segment}Trans{axis}", "prismatic", parent, child, _AXES[axis], -3.0, 3.0)]
                parent = child
        lim = limits[segment]
        for axis, (lo, hi) in zip("XYZ", (lim.x, lim.y, lim.z)):
            child = segment if axis == "Z" else f"{segment}_r{axis.lower()}"
            mass = _mass(segment) if axis == "Z" else 0.0
            parts += [_link(child, mass),
                      _joint(f"{segment}Rot{axis}", "revolute", parent, child, _AXES[axis], lo, hi)]
            parent = child

    for frame, (seg, off) in end_frame_offsets(height_m).items():
        xyz = " ".join(f"{v:.6f}" for v in off)
        parts += [_link(frame),
                  f'  <joint name="{frame}_fixed" type="fixed">\n'
                  f'    <parent link="{seg}"/><child link="{frame}"/>\n'
                  f'    <origin xyz="{xyz}" rpy="0 0 0"/>\n  </joint>\n']
    parts.append("</robot>\n")
    return "".join(parts)


def default_standing_base_z(height_m: float = DEFAULT_HEIGHT_M) -> float:
    """``baseTransZ`` of a person of this height standing upright with flat feet."""
    return pelvis_height(height_m)


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description="Write the MoGaze-style human URDF.")
    parser.add_argument("out", type=Path, help="output .urdf path")
    parser.add_argument("--height", type=float, default=DEFAULT_HEIGHT_M, help="standing height (m)")
    args = parser.parse_args(argv)
    args.out.write_text(human_urdf(args.height))
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
