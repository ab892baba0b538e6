"""Cycle benchmark: the nodes' own cycles (``online.cycle``) on a shipped bag, one after another.

    python benchmarks/bench_cycle.py [--bag bags/p4_table_and_shelves] [--budget-ms 0]

The bag's messages go through the nodes' buffers in lock-step order, as in ``evaluate``; every
sample that starts a cycle runs the place, grasp and predictor cycles (the node's torch thread
count), and this prints p50 / p99 / max of each cycle's compute time, the predictor's solve
time and iterations on conditioned cycles, and how many solves a budget would have cut. No
ROS: what the cycles cost, apart from messages and executors (``bench_suite.py`` measures those).
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np
import torch

from affordance_predictor.bags import read_bag_messages
from affordance_predictor.evaluation.bag_eval import OnlineSuite
from affordance_predictor.motion.goal import GoalConfig
from affordance_predictor.online.cycle import GRASP, PLACE, TORCH_THREADS
from affordance_predictor.online.window import lockstep_order
from affordance_predictor.resources import weights_dir
from affordance_predictor.scene import load_scene

ROOT = Path(__file__).resolve().parents[1]


def _row(name: str, ms: list[float]) -> str:
    a = np.asarray(ms)
    if not len(a):
        return f"{name:34s} {'-':>6s}"
    return (f"{name:34s} {len(a):6d} {np.percentile(a, 50):8.2f} {np.percentile(a, 99):8.2f} {a.max():8.2f} "
            f"{a.mean():8.2f}")


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--bag", type=Path, default=ROOT / "bags" / "p4_table_and_shelves")
    p.add_argument("--models", type=Path, default=weights_dir())
    p.add_argument("--budget-ms", type=float, default=0.0,
                   help="the predictor's solve budget (0 = none, as offline; the node's default is 20)")
    p.add_argument("--set", action="append", default=[], metavar="NAME=VALUE", help="another solver setting")
    p.add_argument("--max-cycles", type=int, default=0, help="stop after this many cycles (0 = the whole bag)")
    args = p.parse_args()
    torch.set_num_threads(TORCH_THREADS)
    config = GoalConfig().assign(args.set)
    suite = OnlineSuite(load_scene(), args.models, config)
    suite.predictor.budget_s = args.budget_ms / 1e3 if args.budget_ms > 0 else None
    times = {"window (buffers + FK)": [], "place cycle": [], "grasp cycle": [], "predictor cycle": [],
             "predictor, conditioned": [], "predictor, unconditioned": []}
    iterations, cuts, n = [], 0, 0
    for topic, _, msg in lockstep_order(read_bag_messages(args.bag)):
        if not suite.feed(topic, msg):
            continue
        t0 = time.perf_counter()
        window = suite.buffers.window()
        t1 = time.perf_counter()
        if window is None:
            continue
        goal = suite.board.goal_for(window.stamp, config.goal_timeout_s)
        out = suite.predictor.run(window, goal)
        t2 = time.perf_counter()
        place = suite.place.run(window)
        t3 = time.perf_counter()
        grasp = suite.grasp.run(window)
        t4 = time.perf_counter()
        suite.board.post(PLACE, window.stamp, place.goal)
        suite.board.post(GRASP, window.stamp, grasp.goal)
        times["window (buffers + FK)"].append((t1 - t0) * 1e3)
        times["predictor cycle"].append((t2 - t1) * 1e3)
        times["predictor, conditioned" if out.used else "predictor, unconditioned"].append((t2 - t1) * 1e3)
        if place.estimate is not None:
            times["place cycle"].append((t3 - t2) * 1e3)
        if grasp.estimate is not None:
            times["grasp cycle"].append((t4 - t3) * 1e3)
        if out.used:
            iterations.append(out.prediction.iterations)
            cuts += out.prediction.cut
        n += 1
        if args.max_cycles and n >= args.max_cycles:
            break
    print(f"{args.bag.name}: {n} cycles, torch threads {TORCH_THREADS}, solve budget "
          f"{f'{args.budget_ms:g} ms' if args.budget_ms > 0 else 'none'}")
    print(f"{'compute time (ms)':34s} {'count':>6s} {'p50':>8s} {'p99':>8s} {'max':>8s} {'mean':>8s}")
    for name, ms in times.items():
        print(_row(name, ms))
    if iterations:
        print(f"conditioned cycles: {len(iterations)} of {n}; linearisations p50 {np.median(iterations):.0f}, "
              f"max {max(iterations)}; solves cut by the budget: {cuts}")


if __name__ == "__main__":
    main()
