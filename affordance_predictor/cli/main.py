"""``affordance-predictor``: the umbrella command with one sub-command per task."""

from __future__ import annotations

import argparse
import importlib
import sys

# sub-command -> (module under affordance_predictor.cli, one-line help)
COMMANDS = {
    "demo": ("demo", "run the end-to-end demo on the shipped defaults"),
    "body": ("body_cmd", "write the human URDF, or print the body model's links and joints"),
    "scene": ("scene_cmd", "check a scene file and render its plane features to a PNG"),
    "simulate": ("simulate_cmd", "generate a MoGaze-format table-setting dataset"),
    "dataset-stats": ("stats_cmd", "counts, multi-modality and kinematics of a dataset, and a top-down PNG"),
    "train": ("train_cmd", "train the placeability, graspability or motion models"),
    "evaluate": ("evaluate_cmd", "evaluate models on the held-out people (tables and plots)"),
    "record-bag": ("bag_cmd", "write a session as a rosbag2 (MCAP) directory"),
    "view-bag": ("view_cmd", "draw what RViz/Foxglove show for one cycle of a bag (the viewer topics) to a PNG"),
}


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="affordance-predictor",
        description="Anticipate grasps, placements and full-body motion of a person at a table.")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    sub.required = True
    for name, (module, help_text) in COMMANDS.items():
        mod = importlib.import_module(f"affordance_predictor.cli.{module}")
        p = sub.add_parser(name, help=help_text, description=help_text)
        mod.add_arguments(p)
        p.set_defaults(_run=mod.run)
    return parser


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        return int(args._run(args) or 0)
    except (FileNotFoundError, ValueError, KeyError, RuntimeError, OSError) as exc:
        print(f"affordance-predictor {args.command}: error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
