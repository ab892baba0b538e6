"""``affordance-predictor simulate``: generate a MoGaze-format table-setting dataset."""

from __future__ import annotations

import argparse
import json
import os
import time
from concurrent.futures import ProcessPoolExecutor, as_completed
from pathlib import Path


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--out", type=Path, required=True, help="output folder (created)")
    p.add_argument("--participants", type=int, default=5, help="number of people (default 5)")
    p.add_argument("--minutes", type=float, default=25.0, help="minutes of recording per person (default 25)")
    p.add_argument("--seed", type=int, default=0, help="random seed (everything is deterministic from it)")
    p.add_argument("--scene", type=Path, default=None, help="scene file (default: the shipped default room)")
    p.add_argument("--jobs", type=int, default=min(2, os.cpu_count() or 1), help="worker processes")
    p.add_argument("--rooms", type=int, default=0,
                   help="draw this many procedural rooms (scene.procedural) and write one dataset folder per room, "
                        "OUT/room_00, OUT/room_01, ..., each with its scene.yaml and its own people (seed "
                        "SEED + room index); 0 = one dataset in the --scene room")
    p.add_argument("--room-seed", type=int, default=0, help="random seed of the procedural rooms")
    p.add_argument("--clear-boards", action="store_true",
                   help="take objects out of a shelf level, and put them in, level with its board, moving them up "
                        "or down only in front of the shelf (without it the move between the reach and carry "
                        "postures may take an object through the board above or below; the shipped weights were "
                        "trained on data made without it)")


def _one(scene_path: str | None, person, minutes: float, seed: int, out: str, clear_boards: bool = False) -> dict:
    import torch

    from ..data import write_session
    from ..scene import load_scene
    from ..sim.session import simulate_session

    torch.set_num_threads(1)
    scene = load_scene(scene_path)
    t0 = time.perf_counter()
    session = simulate_session(scene, person, minutes, seed, clear_boards=clear_boards)
    write_session(out, session)
    return {"person": person.index, "frames": session.frames, "actions": len(session.actions),
            "seconds": time.perf_counter() - t0}


def run(args: argparse.Namespace) -> int:
    from ..scene import load_scene

    if args.participants < 1 or args.minutes <= 0:
        raise ValueError("--participants must be >= 1 and --minutes > 0")
    if args.rooms < 0:
        raise ValueError("--rooms must be >= 0")
    if args.rooms and args.scene is not None:
        raise ValueError("--rooms draws its own rooms: leave --scene out")
    if not args.rooms:
        return _dataset(args, load_scene(args.scene), args.out, args.seed, str(args.scene) if args.scene else None)
    import numpy as np

    from ..scene.procedural import random_scene
    from ..viz.room import render_rooms

    rng = np.random.default_rng(args.room_seed)
    scenes = [random_scene(rng, f"room_{args.room_seed}_{r:02d}") for r in range(args.rooms)]
    args.out.mkdir(parents=True, exist_ok=True)
    render_rooms(scenes[:12], args.out / "rooms.png")
    print(layout_summary(scenes))
    for r, scene in enumerate(scenes):
        out = args.out / f"room_{r:02d}"
        print(f"{out}: {scene.name}, {scene.room_size[0]:.1f} x {scene.room_size[1]:.1f} m, "
              f"{len(scene.surfaces)} surfaces")
        _dataset(args, scene, out, args.seed + r, str(out / "scene.yaml"))
    print(f"the first {min(12, len(scenes))} rooms: {args.out / 'rooms.png'}")
    return 0


def layout_summary(scenes) -> str:
    """The spread of the room layouts: room size, table size, height and yaw, storage levels."""
    import numpy as np

    tables = [next(s for s in sc.surfaces if s.kind == "table") for sc in scenes]
    levels = [s.height for sc in scenes for s in sc.surfaces if s.kind != "table"]
    rows = [("room x (m)", [sc.room_size[0] for sc in scenes]), ("room y (m)", [sc.room_size[1] for sc in scenes]),
            ("table height (m)", [t.height for t in tables]), ("table long side (m)", [max(t.size) for t in tables]),
            ("table yaw (deg)", [float(np.degrees(t.yaw)) % 180 for t in tables]),
            ("support surfaces per room", [len(sc.surfaces) for sc in scenes]),
            ("storage level heights (m)", levels)]
    lines = [f"{len(scenes)} rooms:"]
    for name, values in rows:
        v = np.asarray(values, dtype=float)
        lines.append(f"  {name:26s} min {v.min():6.2f}  median {np.median(v):6.2f}  max {v.max():6.2f}")
    return "\n".join(lines)


def _dataset(args: argparse.Namespace, scene, out: Path, seed: int, scene_path: str | None) -> int:
    """One dataset folder: ``scene`` (saved as its scene.yaml) and ``--participants`` people of
    ``seed``; the workers load the scene from ``scene_path`` (None: the shipped room)."""
    from tqdm import tqdm

    from ..sim.person import sample_people

    people = sample_people(args.participants, seed)
    out.mkdir(parents=True, exist_ok=True)
    scene.save(out / "scene.yaml")
    # How the people were made, where it is not the default (so a folder says it of itself).
    made = {"clear_boards": True} if args.clear_boards else {}
    (out / "people.json").write_text(json.dumps([{**p.to_dict(), **made} for p in people], indent=1))
    t0 = time.perf_counter()
    results = []
    with ProcessPoolExecutor(max_workers=max(1, args.jobs)) as pool:
        futures = [pool.submit(_one, scene_path, p, args.minutes, seed, str(out), args.clear_boards) for p in people]
        for fut in tqdm(as_completed(futures), total=len(futures), desc="people", unit="person"):
            results.append(fut.result())
    results.sort(key=lambda r: r["person"])
    total = time.perf_counter() - t0
    n_moves = sum(r["actions"] for r in results) // 2
    for r in results:
        print(f"  p{r['person']}: {r['frames'] / 120 / 60:.1f} min, {r['actions'] // 2} grasp-place sequences "
              f"({r['seconds']:.1f} s)")
    print(f"wrote {len(results)} sessions to {out}: {n_moves} grasp-place sequences in {total:.1f} s")
    return 0
