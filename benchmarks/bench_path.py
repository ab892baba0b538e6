"""Path-model benchmark: the time of one correction (``predict_path``, one window) of each
path-model checkpoint given, in turn and twice, at one torch thread as the nodes run it.

    .venv/bin/python benchmarks/bench_path.py A.pt B.pt [--calls 2000] [--gaze]

Prints p50 / p99 per checkpoint and round. A mean of path models runs its members in one
batched pass, so a member more costs much less than a model more; this measures what it costs.
Without ``--gaze`` the window has no eye gaze (as the path model without gaze sees it).
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np
import torch

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from affordance_predictor.data.history import GAZE_HISTORY  # noqa: E402
from affordance_predictor.models import load_model  # noqa: E402
from affordance_predictor.motion.path_model import predict_path  # noqa: E402
from affordance_predictor.scene import load_scene  # noqa: E402


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("checkpoints", type=Path, nargs="+", help="motion_path checkpoints (a model or a mean)")
    p.add_argument("--calls", type=int, default=2000, help="timed corrections per checkpoint and round")
    p.add_argument("--rounds", type=int, default=2, help="rounds over the checkpoints, in turn")
    p.add_argument("--gaze", action="store_true", help="give the window an eye gaze")
    args = p.parse_args(argv)
    torch.set_num_threads(1)
    scene = load_scene(None)
    rng = np.random.default_rng(0)
    hist, future = 0.1 * rng.normal(size=(20, 66)), 0.1 * rng.normal(size=(30, 66))
    ref = np.array([1.0, 2.0, 0.3])
    gaze = eyes = None
    if args.gaze:
        gaze = np.tile([1.0, 0.0, 0.0], (GAZE_HISTORY, 1))
        eyes = np.tile([1.0, 2.0, 1.6], (GAZE_HISTORY, 1))
    models = {path: load_model(path, "motion_path") for path in args.checkpoints}
    for r in range(args.rounds):
        for path, model in models.items():
            for _ in range(50):                          # warm up
                predict_path(model, scene, hist, future, ref, gaze, eyes)
            times = []
            for _ in range(args.calls):
                t0 = time.perf_counter()
                predict_path(model, scene, hist, future, ref, gaze, eyes)
                times.append(time.perf_counter() - t0)
            members = len(getattr(model, "members", [model]))
            print(f"round {r + 1}  {path}  ({members} member{'s' if members > 1 else ''}): "
                  f"p50 {1e3 * np.median(times):.3f} ms, p99 {1e3 * np.percentile(times, 99):.3f} ms")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
