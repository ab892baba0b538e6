"""Goal-optimisation benchmark: the reference L-BFGS against the fast Gauss-Newton path.

    python benchmarks/bench_goal.py [--models DIR] [--data DIR] [--cycles 200] [--threads 1] [--stance]
                                    [--kernels c|c32|torch] [--no-reuse]

Both solve the same objective (alpha1 ||delta||^2 + alpha2 ||FK_rWrist(x_T) - p*||^2) through the
same VRED network (GRU width 256, 30 steps) on the same inputs: 1 s histories from the held-out
people, the goal being the true wrist position 1.5 s later. The reference is torch.optim.LBFGS
(strong Wolfe, 10 iterations, cold start). Prints p50/p99 cycle time and the final objectives.
"""

from __future__ import annotations

import argparse
import os
from pathlib import Path

import numpy as np
import torch

from affordance_predictor.body import HumanBody
from affordance_predictor.motion.data import HISTORY, HORIZON, load_20hz, session_people
from affordance_predictor.motion.frames import reference, to_local
from affordance_predictor.models import load_vred
from affordance_predictor.motion import kernels
from affordance_predictor.motion.goal import CHORD_STEPS, CONTROL_PROFILES, CONTROLS, ITERATIONS, RTOL, GoalConfig, GoalOptimizer
from affordance_predictor.online.cycle import TORCH_THREADS
from affordance_predictor.resources import weights_dir


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--models", type=Path, default=weights_dir())
    parser.add_argument("--data", type=Path, default=Path("data/default"))
    parser.add_argument("--cycles", type=int, default=200)
    parser.add_argument("--threads", type=int, default=TORCH_THREADS,
                        help=f"torch CPU threads of both solvers (default {TORCH_THREADS}, the node's)")
    parser.add_argument("--iterations", type=int, default=ITERATIONS,
                        help="most linearisations (adjoint passes) of the fast path")
    parser.add_argument("--chord-steps", type=int, default=CHORD_STEPS, help="accepted updates per linearisation")
    parser.add_argument("--rtol", type=float, default=RTOL,
                        help="the fast path stops when a fresh linearisation predicts less than this fraction "
                             "of the objective left to gain")
    parser.add_argument("--stance", action="store_true",
                        help="also pull the base to its true position at 1.5 s (the stance term, alpha3)")
    parser.add_argument("--budget-ms", type=float, default=0.0,
                        help="time budget of each fast solve, as the predictor node's solve_budget_ms (0 = none)")
    parser.add_argument("--kernels", choices=kernels.CHOICES, default="c",
                        help="the network's passes in the C loops (motion/_kernels.c, where built; c: with float16 "
                             "weights where the CPU has F16C, c32: float32 weights) or in TorchScript")
    parser.add_argument("--no-reuse", action="store_true",
                        help="warm solves linearise afresh instead of starting from the previous cycle's G")
    parser.add_argument("--controls", choices=CONTROL_PROFILES, default=CONTROLS,
                        help="weights of ||delta_t||^2 over the horizon (both solvers)")
    parser.add_argument("--set", action="append", default=[], metavar="NAME=VALUE",
                        help="another solver setting (motion.goal.GoalConfig, as the node's parameters), "
                             "e.g. --set alpha1=2.0")
    args = parser.parse_args()
    os.environ["AFFORDANCE_KERNELS"] = args.kernels
    torch.set_num_threads(args.threads)
    model = load_vred(args.models / "motion_vred.pt")
    body = HumanBody.from_urdf()
    config = GoalConfig(controls=args.controls, max_iterations=args.iterations).assign(args.set)
    opt = GoalOptimizer(model, body, config)
    _, test = session_people(args.data)
    q = np.concatenate(list(load_20hz(args.data, test).values()))
    rng = np.random.default_rng(0)
    # Runs of consecutive 20 Hz cycles, as the predictor node sees them (it warm-starts).
    run = 50
    starts = rng.choice(len(q) - HISTORY - HORIZON - run, size=max(1, args.cycles // run), replace=False)
    ref_t, fast_t, cold_t, ref_obj, fast_obj, cold_obj, zero_obj = [], [], [], [], [], [], []
    warmed_up = False
    budget = args.budget_ms / 1e3 if args.budget_ms > 0 else None
    cuts = 0
    for s0 in starts:
        prev = None
        for s in range(s0, s0 + run):
            w = q[s:s + HISTORY + HORIZON]
            r = reference(w[HISTORY - 1:HISTORY])
            local = to_local(w[None], r)[0]
            hist = torch.from_numpy(local[:HISTORY]).float()
            goal = opt.fk(torch.from_numpy(local[-1:]).float())[0, 0]       # the true wrist at 1.5 s
            stance = torch.from_numpy(local[-1, :2]).float() if args.stance else None
            if not warmed_up:                                                # warm-up, not timed
                opt.solve_lbfgs(hist, goal, stance=stance)
                opt.solve_fast(hist, goal, iterations=args.iterations, chord_steps=args.chord_steps, rtol=args.rtol, stance=stance)
                warmed_up = True
            a = opt.solve_lbfgs(hist, goal, stance=stance)
            warm = None if prev is None else torch.cat([prev.delta[1:], prev.delta[-1:]])
            jacobian = None if prev is None or args.no_reuse else (prev.index, prev.jacobian)
            b = opt.solve_fast(hist, goal, warm, iterations=args.iterations, chord_steps=args.chord_steps, rtol=args.rtol,
                               budget_s=budget, stance=stance, jacobian0=jacobian)
            c = opt.solve_fast(hist, goal, None, iterations=args.iterations, chord_steps=args.chord_steps, rtol=args.rtol,
                               budget_s=budget, stance=stance)
            cuts += b.cut
            prev = b
            ref_t.append(a.seconds)
            fast_t.append(b.seconds)
            cold_t.append(c.seconds)
            ref_obj.append(a.objective)
            fast_obj.append(b.objective)
            cold_obj.append(c.objective)
            zero = opt.predict(hist)[None]
            target = opt._target(goal, stance)
            res = opt._residual(zero, None, stance is not None)
            zero_obj.append(float(opt.objective(torch.zeros(1, HORIZON, 66), res, target[None])[0]))
    ref_t, fast_t, cold_t = np.array(ref_t) * 1e3, np.array(fast_t) * 1e3, np.array(cold_t) * 1e3
    ref_obj, fast_obj, cold_obj = np.array(ref_obj), np.array(fast_obj), np.array(cold_obj)
    print(f"{len(ref_t)} cycles ({len(starts)} runs of {run} consecutive 20 Hz cycles), {os.cpu_count()} CPU cores, torch threads {args.threads}, "
          f"VRED hidden {model.config.hidden}, horizon {model.config.horizon}, controls {args.controls}, "
          f"{'wrist goal and stance' if args.stance else 'wrist goal'}, network passes in "
          f"{ {'c16': 'C, float16 weights', 'c32': 'C, float32 weights', 'torch': 'TorchScript'}[kernels.precision()]}, "
          f"{'a fresh linearisation each cycle' if args.no_reuse else 'the previous linearisation reused'}")
    print(f"fast path: at most {args.iterations} linearisations, {args.chord_steps} updates each, rtol {args.rtol:g}, "
          f"budget {f'{args.budget_ms:g} ms' if budget else 'none'} (warm solves cut by it: {cuts})")
    print(f"{'solver':32s} {'p50 ms':>8s} {'p99 ms':>8s} {'mean objective':>15s}")
    print(f"{'delta = 0 (no optimisation)':32s} {'':>8s} {'':>8s} {np.mean(zero_obj):15.5f}")
    print(f"{'reference L-BFGS (10 it, Wolfe)':32s} {np.percentile(ref_t, 50):8.1f} {np.percentile(ref_t, 99):8.1f} "
          f"{ref_obj.mean():15.5f}")
    print(f"{'fast, warm start (as the node)':32s} {np.percentile(fast_t, 50):8.1f} "
          f"{np.percentile(fast_t, 99):8.1f} {fast_obj.mean():15.5f}")
    print(f"{'fast, cold start':32s} {np.percentile(cold_t, 50):8.1f} {np.percentile(cold_t, 99):8.1f} "
          f"{cold_obj.mean():15.5f}")
    print(f"median objective: reference {np.median(ref_obj):.6f}, fast warm {np.median(fast_obj):.6f}, "
          f"fast cold {np.median(cold_obj):.6f}")
    ratio = fast_obj / np.maximum(ref_obj, 1e-12)
    print(f"speed-up (p50, warm): {np.percentile(ref_t, 50) / np.percentile(fast_t, 50):.1f}x; "
          f"warm fast/reference objective: mean {ratio.mean():.4f}, median {np.median(ratio):.4f}, "
          f"fast <= 1.01 x reference in {np.mean(ratio <= 1.01) * 100:.1f} % of cycles (worst {ratio.max():.3f})")


if __name__ == "__main__":
    main()
