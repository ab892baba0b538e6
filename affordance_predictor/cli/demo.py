"""``affordance-predictor demo``: the end-to-end path on the shipped defaults.

Today it loads the shipped body and room, checks Pinocchio against the torch FK path on
random states, and renders the plane features of the set table; each later stage (data,
models, nodes, bag evaluation) adds itself here.
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--out", type=Path, default=Path("out/demo"), help="folder for the demo's outputs")
    p.add_argument("--seed", type=int, default=0)


def run(args: argparse.Namespace) -> int:
    import torch

    from ..body import KEY_JOINTS, HumanBody, TorchFK
    from ..scene import load_scene
    from ..scene.layout import set_table
    from ..viz.plane import render_plane_features

    args.out.mkdir(parents=True, exist_ok=True)
    body = HumanBody.from_urdf()
    rng = np.random.default_rng(args.seed)
    q = body.neutral() + rng.normal(0.0, 0.3, size=(500, body.nq))
    fk = TorchFK(body, KEY_JOINTS)
    t0 = time.perf_counter()
    ref = body.positions(q, KEY_JOINTS)
    t1 = time.perf_counter()
    ours = fk(torch.from_numpy(q)).numpy()
    t2 = time.perf_counter()
    print(f"[1/2] body model: {body.nq} joints; FK of {len(q)} states, 9 key joints: "
          f"Pinocchio {t1 - t0:.3f} s, torch {t2 - t1:.3f} s, max difference {np.abs(ref - ours).max():.2e} m")

    scene = load_scene()
    poses = set_table(scene)
    png = args.out / "table_plane_features.png"
    render_plane_features(scene, scene.surface("table"), poses, png)
    print(f"[2/2] scene '{scene.name}': {len(scene.surfaces)} surfaces, {len(scene.objects)} objects; "
          f"plane features of the set table -> {png}")
    return 0
