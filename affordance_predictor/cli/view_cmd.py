"""``affordance-predictor view-bag``: what RViz/Foxglove show for one cycle of a bag, as a PNG."""

from __future__ import annotations

import argparse
from pathlib import Path


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("bag", type=Path, help="rosbag2 directory (or .mcap file) with the mocap topics")
    p.add_argument("--out", type=Path, default=Path("out/viewer.png"), help="PNG to write")
    p.add_argument("--at", type=float, default=None,
                   help="seconds into the bag (default: the first placement predicted about 1 s ahead)")
    p.add_argument("--scene", type=Path, default=None, help="scene file (default: the shipped room)")
    p.add_argument("--models", type=Path, default=None, help="weights folder (default: the shipped weights)")


def run(args: argparse.Namespace) -> int:
    from ..resources import weights_dir
    from ..scene import load_scene
    from ..viz.viewer import render_viewer

    drawn = render_viewer(args.bag, load_scene(args.scene), args.models or weights_dir(), args.out, args.at)
    print(f"wrote {args.out}: " + ", ".join(f"{k} {v}" for k, v in drawn.items()))
    return 0
