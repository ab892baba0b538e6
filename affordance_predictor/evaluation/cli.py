"""evaluate: score the suite's computations on recorded bags (lock-step, deterministic).

    evaluate BAG [BAG ...] [--models DIR] [--out DIR] [--stride 2]
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path


def main(argv=None) -> int:
    p = argparse.ArgumentParser(prog="evaluate", description=__doc__.splitlines()[0])
    p.add_argument("bags", type=Path, nargs="+", help="rosbag2 directories (or .mcap files)")
    p.add_argument("--models", type=Path, default=None, help="weights folder (default: shipped)")
    p.add_argument("--scene", type=Path, default=None, help="scene file (default: the shipped room)")
    p.add_argument("--out", type=Path, default=Path("out/bag_eval"), help="tables, plots and output bags")
    p.add_argument("--stride", type=int, default=2, help="score every STRIDE-th 50 ms tick (all ticks run)")
    args = p.parse_args(argv)
    from ..bags import BagError
    from ..resources import weights_dir
    from ..scene import load_scene
    from .bag_eval import evaluate_bag

    scene = load_scene(args.scene)
    try:
        for bag in args.bags:
            evaluate_bag(bag, scene, args.models or weights_dir(), args.out, stride=args.stride)
    except BagError as exc:
        print(f"evaluate: error: {exc}", file=sys.stderr)
        return 2
    print(f"tables, plots and prediction bags in {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
