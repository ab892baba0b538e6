"""``affordance-predictor body``: the human body model."""

from __future__ import annotations

import argparse
from pathlib import Path


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--urdf", type=Path, default=None, help="MoGaze-style URDF to inspect (default: shipped)")
    p.add_argument("--write", type=Path, default=None, metavar="OUT",
                   help="write the project's URDF for --height to OUT instead")
    p.add_argument("--height", type=float, default=1.75, help="standing height in metres (with --write)")


def run(args: argparse.Namespace) -> int:
    if args.write is not None:
        from ..body.urdf import human_urdf

        args.write.write_text(human_urdf(args.height))
        print(f"wrote {args.write} (height {args.height:.2f} m)")
        return 0
    from ..body import HumanBody

    body = HumanBody.from_urdf(args.urdf)
    q = body.neutral()
    print(f"{body.source}: {body.nq} moving joints, {len(body.scale_joint_names)} scale joints")
    for link in [n for n in body.link_names if "_" not in n]:
        x, y, z = body.positions(q, [link])[0, 0]
        print(f"  {link:16s} {x:+.3f} {y:+.3f} {z:+.3f}")
    return 0
