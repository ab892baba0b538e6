"""``affordance-predictor demo``: the end-to-end path on the shipped defaults.

1. the body model (Pinocchio vs the torch FK path) and the room's plane features;
2. a small generated dataset (2 people x 3 min, seed 1) and its statistics;
3. the shipped weights evaluated on it: placeability, graspability and Table III;
4. the node suite on real DDS topics, fed 12 s of that recording in real time;
5. the shipped bags scored in lock-step against their own future (``evaluate``): offline
   on both, and the first one also replayed tick by tick through the running suite (``--live``).
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--out", type=Path, default=Path("out/demo"), help="folder for the demo's outputs")
    p.add_argument("--seed", type=int, default=1)
    p.add_argument("--skip-ros", action="store_true", help="skip step 4 (the live node suite)")


def run(args: argparse.Namespace) -> int:
    import torch

    from ..body import KEY_JOINTS, HumanBody, TorchFK
    from ..scene import load_scene
    from ..scene.layout import set_table
    from ..viz.plane import render_plane_features
    from .main import main as cli

    from ..ros.lockstep import use_player_profile

    # Step 5 plays a bag in lock-step in this process, after step 4 has used DDS here already.
    use_player_profile()
    t_start = time.perf_counter()
    torch.set_num_threads(2)
    args.out.mkdir(parents=True, exist_ok=True)
    body = HumanBody.from_urdf()
    rng = np.random.default_rng(args.seed)
    q = body.neutral() + rng.normal(0.0, 0.3, size=(500, body.nq))
    ours = TorchFK(body, KEY_JOINTS)(torch.from_numpy(q)).detach().numpy()
    print(f"[1/5] body model: {body.nq} joints; torch FK vs Pinocchio on 500 random states: max difference "
          f"{np.abs(body.positions(q, KEY_JOINTS) - ours).max():.1e} m")
    scene = load_scene()
    render_plane_features(scene, scene.surface("table"), set_table(scene), args.out / "table_plane_features.png")
    print(f"      plane features of the set table -> {args.out / 'table_plane_features.png'}")

    data = args.out / "data"
    print("[2/5] generating 2 people x 3 min of table setting ...", flush=True)
    cli(["simulate", "--out", str(data), "--participants", "2", "--minutes", "3", "--seed", str(args.seed)])
    cli(["dataset-stats", str(data), "--png", str(args.out / "session.png")])

    print("[3/5] the shipped models on this recording (person 1 trains nothing; person 2 is scored) ...")
    for what in ("place", "grasp", "motion"):
        cli(["evaluate", what, "--data", str(data), "--out", str(args.out / "eval")])

    if not args.skip_ros:
        print("[4/5] the node suite on DDS topics, fed 12 s of the recording in real time ...", flush=True)
        from ..ros.stream import live_suite

        live_suite(data, scene)
    print("[5/5] the shipped bags, scored in lock-step against their own future ...", flush=True)
    from ..evaluation.cli import main as evaluate_bags

    bags = sorted(Path(__file__).resolve().parents[2].joinpath("bags").glob("p*_*"))
    if bags:
        common = ["--out", str(args.out / "bags"), "--stride", "4"]
        if args.skip_ros:
            evaluate_bags([str(b) for b in bags] + common)
        else:
            evaluate_bags([str(bags[0]), "--live"] + common)
            if bags[1:]:
                evaluate_bags([str(b) for b in bags[1:]] + common)
    else:
        print("      (no bags/ folder next to the package: skipped)")
    print(f"demo finished in {time.perf_counter() - t_start:.0f} s; outputs in {args.out}")
    return 0
