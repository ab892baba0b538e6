"""``affordance-predictor record-bag``: a session as a rosbag2 (MCAP) directory."""

from __future__ import annotations

import argparse
from pathlib import Path


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("session_dir", type=Path, help="folder with pN_K_*.hdf5 (generated or MoGaze)")
    p.add_argument("--person", type=int, required=True)
    p.add_argument("--take", type=int, default=1)
    p.add_argument("--start", type=float, default=0.0, help="start time in the session (s)")
    p.add_argument("--duration", type=float, default=60.0, help="length (s)")
    p.add_argument("--objects-hz", type=float, default=30.0, help="rate of the object pose topics")
    p.add_argument("--scene", type=Path, default=None, help="scene file (default: SESSION_DIR/scene.yaml)")
    p.add_argument("--out", type=Path, required=True, help="new rosbag2 directory")


def run(args: argparse.Namespace) -> int:
    from ..bags import record_bag
    from ..body import HumanBody
    from ..data import load_session
    from ..scene import load_scene

    scene_path = args.scene or (args.session_dir / "scene.yaml")
    scene = load_scene(scene_path if scene_path.is_file() else None)
    session = load_session(args.session_dir, args.person, args.take, joint_names=HumanBody.from_urdf().joint_names)
    out = record_bag(session, scene, args.out, args.start, args.duration, objects_hz=args.objects_hz)
    size = sum(f.stat().st_size for f in out.iterdir()) / 1e6
    print(f"wrote {out} ({size:.1f} MB, {args.duration:.0f} s of person {args.person} from {args.start:.0f} s)")
    return 0
