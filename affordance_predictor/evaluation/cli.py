"""evaluate: score the suite on recorded bags, offline in lock-step (deterministic) and, with --live, through the running nodes.

    evaluate BAG [BAG ...] [--models DIR] [--out DIR] [--stride 2] [--live [--use-running]]

Offline, every 20 Hz tick of the bag runs the nodes' computations on exactly the samples the
nodes would see, so two runs give identical numbers. With --live it also starts
``affordance_suite`` with use_sim_time:=true (or, with --use-running, uses nodes already
running that way), replays the bag in lock-step (each tick waits for the predictor's
answer), records what came back in an output bag and scores it next to the offline numbers.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path


def main(argv=None) -> int:
    p = argparse.ArgumentParser(prog="evaluate", description=__doc__.splitlines()[0],
                                formatter_class=argparse.RawDescriptionHelpFormatter,
                                epilog="\n".join(__doc__.splitlines()[4:]))
    p.add_argument("bags", type=Path, nargs="+", help="rosbag2 directories (or .mcap files)")
    p.add_argument("--models", type=Path, default=None, help="weights folder (default: shipped)")
    p.add_argument("--scene", type=Path, default=None, help="scene file (default: the shipped room)")
    p.add_argument("--out", type=Path, default=Path("out/bag_eval"), help="tables, plots and output bags")
    p.add_argument("--stride", type=int, default=2, help="score every STRIDE-th 50 ms tick (all ticks run)")
    p.add_argument("--no-gaze", action="store_true",
                   help="offline: leave the bag's /mocap/gaze out (as for a stream without eye gaze)")
    p.add_argument("--attribution", action="store_true",
                   help="offline: also the wrist at the next contact and every tick's error with the true time to "
                        "the next contact, and with the true goal point, in place of the estimates (what each "
                        "costs; two more solves a tick)")
    p.add_argument("--live", action="store_true",
                   help="also replay each bag in lock-step through the running suite and score its answers")
    p.add_argument("--use-running", action="store_true",
                   help="with --live: use nodes already running with use_sim_time:=true instead of starting them")
    p.add_argument("--set", action="append", default=[], metavar="NAME=VALUE",
                   help="a predictor setting other than its default (any solver parameter of predictor_node, "
                        "as config/affordance_predictor.yaml lists them: alpha3, path_weight, place_turn, "
                        "goal_release_s, contact_slack_s ...), e.g. --set "
                        "alpha3=0; with --live it is passed to the started suite as a parameter too")
    args = p.parse_args(argv)
    from ..motion.goal import GoalConfig

    try:
        config = GoalConfig().assign(args.set)
    except ValueError as exc:
        p.error(str(exc))
    if args.use_running and not args.live:
        p.error("--use-running needs --live")
    from ..bags import BagError
    from ..resources import weights_dir
    from ..scene import load_scene
    from .bag_eval import evaluate_bag, score_live

    scene = load_scene(args.scene)
    try:
        for bag in args.bags:
            offline = evaluate_bag(bag, scene, args.models or weights_dir(), args.out, stride=args.stride,
                                   config=config, use_gaze=not args.no_gaze, attribution=args.attribution)
            if args.live:
                from ..ros.lockstep import run_live

                live = run_live(bag, args.models, args.scene, use_running=args.use_running, settings=args.set)
                score_live(bag, scene, live, offline, args.out)
    except BagError as exc:
        print(f"evaluate: error: {exc}", file=sys.stderr)
        return 2
    except (TimeoutError, RuntimeError) as exc:
        print(f"evaluate: error: {exc}", file=sys.stderr)
        return 1
    print(f"tables, plots and prediction bags in {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
