"""``affordance-predictor scene``: validate a scene file and render plane features."""

from __future__ import annotations

import argparse
from pathlib import Path


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--scene", type=Path, default=None, help="scene file (default: the shipped room)")
    p.add_argument("--surface", default="table", help="surface to render")
    p.add_argument("--out", type=Path, default=Path("out/plane_features.png"), help="PNG to write")


def run(args: argparse.Namespace) -> int:
    from ..scene import load_scene
    from ..scene.layout import set_table
    from ..viz.plane import render_plane_features

    scene = load_scene(args.scene)
    print(f"{scene.source}: {len(scene.surfaces)} surfaces, {len(scene.objects)} objects")
    for s in scene.surfaces:
        print(f"  [{s.index}] {s.name:14s} {s.kind:6s} h={s.height:.2f} m  {s.size[0]:.2f} x {s.size[1]:.2f} m")
    poses = set_table(scene)
    args.out.parent.mkdir(parents=True, exist_ok=True)
    render_plane_features(scene, scene.surface(args.surface), poses, args.out)
    print(f"wrote {args.out}")
    return 0
