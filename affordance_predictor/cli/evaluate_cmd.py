"""``affordance-predictor evaluate place|grasp``: tables and figures on the held-out people."""

from __future__ import annotations

import argparse
from pathlib import Path


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("what", choices=("place", "grasp", "motion"), help="which models to evaluate")
    p.add_argument("--data", type=Path, default=Path("data/default"), help="dataset folder (MoGaze layout)")
    p.add_argument("--models", type=Path, default=None, help="checkpoint folder (default: the shipped weights)")
    p.add_argument("--out", type=Path, default=Path("out/eval"), help="folder for tables and plots")
    p.add_argument("--threads", type=int, default=2, help="CPU threads for torch")
    p.add_argument("--people", choices=("held-out", "all"), default="held-out",
                   help="test the held-out people (all but the first three), or every person "
                        "(a dataset from a seed no model saw)")
    p.add_argument("--max-events", type=int, default=None,
                   help="motion: only the first N events of each held-out person (a quick check)")
    p.add_argument("--set", action="append", default=[], metavar="NAME=VALUE",
                   help="motion: a solver setting other than its default (as the predictor_node parameters), "
                        "e.g. --set alpha3=0")


def run(args: argparse.Namespace) -> int:
    import torch

    from ..resources import weights_dir

    torch.set_num_threads(args.threads)
    models = args.models or weights_dir()
    out = args.out / args.what
    if args.what == "place":
        from ..affordance.evaluate import evaluate_place

        evaluate_place(args.data, models, out, people=args.people)
    elif args.what == "grasp":
        from ..affordance.evaluate import evaluate_grasp

        evaluate_grasp(args.data, models, out, people=args.people)
    else:
        from ..motion.evaluate import evaluate_motion
        from ..motion.goal import GoalConfig

        try:
            config = GoalConfig().assign(args.set)
        except ValueError as exc:
            print(f"affordance-predictor evaluate: error: {exc}")
            return 2
        evaluate_motion(args.data, models, out, max_events=args.max_events, config=config, people=args.people)
    print(f"tables and plots in {out}")
    return 0
