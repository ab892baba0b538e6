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


def _one(scene_path: str | None, person, minutes: float, seed: int, out: str) -> dict:
    import torch

    from ..data import write_session
    from ..scene import load_scene
    from ..sim.session import simulate_session

    torch.set_num_threads(1)
    scene = load_scene(scene_path)
    t0 = time.perf_counter()
    session = simulate_session(scene, person, minutes, seed)
    write_session(out, session)
    return {"person": person.index, "frames": session.frames, "actions": len(session.actions),
            "seconds": time.perf_counter() - t0}


def run(args: argparse.Namespace) -> int:
    from tqdm import tqdm

    from ..scene import load_scene
    from ..sim.person import sample_people

    if args.participants < 1 or args.minutes <= 0:
        raise ValueError("--participants must be >= 1 and --minutes > 0")
    scene = load_scene(args.scene)
    people = sample_people(args.participants, args.seed)
    args.out.mkdir(parents=True, exist_ok=True)
    scene.save(args.out / "scene.yaml")
    (args.out / "people.json").write_text(json.dumps([p.to_dict() for p in people], indent=1))
    t0 = time.perf_counter()
    results = []
    scene_path = str(args.scene) if args.scene else None
    with ProcessPoolExecutor(max_workers=max(1, args.jobs)) as pool:
        futures = [pool.submit(_one, scene_path, p, args.minutes, args.seed, str(args.out)) for p in people]
        for fut in tqdm(as_completed(futures), total=len(futures), desc="people", unit="person"):
            results.append(fut.result())
    results.sort(key=lambda r: r["person"])
    total = time.perf_counter() - t0
    n_moves = sum(r["actions"] for r in results) // 2
    for r in results:
        print(f"  p{r['person']}: {r['frames'] / 120 / 60:.1f} min, {r['actions'] // 2} grasp-place sequences "
              f"({r['seconds']:.1f} s)")
    print(f"wrote {len(results)} sessions to {args.out}: {n_moves} grasp-place sequences in {total:.1f} s")
    return 0
