"""FK benchmark: Pinocchio vs the torch path on the same random states.

    python benchmarks/bench_fk.py [--states 10000] [--threads 2]

Prints the maximum difference over all links and the throughput (states per second) of
each path: Pinocchio (one forwardKinematics per state, all frames), torch batched (float64,
all links, and the 9 key joints), and torch forward + backward for the right wrist.
"""

from __future__ import annotations

import argparse
import os
import time

import numpy as np
import torch

from affordance_predictor.body import KEY_JOINTS, HumanBody, TorchFK


def timed(fn, repeats: int = 3) -> tuple[float, object]:
    best, out = float("inf"), None
    for _ in range(repeats):
        t0 = time.perf_counter()
        out = fn()
        best = min(best, time.perf_counter() - t0)
    return best, out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--states", type=int, default=10_000)
    parser.add_argument("--threads", type=int, default=2)
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()
    torch.set_num_threads(args.threads)

    body = HumanBody.from_urdf()
    rng = np.random.default_rng(args.seed)
    q = rng.uniform(body.lower, body.upper, size=(args.states, body.nq))
    q[:, :3] = rng.uniform(-2, 2, size=(args.states, 3))
    links = body.link_names
    n = args.states
    print(f"{n} random states, {len(links)} links, {os.cpu_count()} CPU cores, torch threads {args.threads}")

    t_pin, ref = timed(lambda: body.positions(q, links), repeats=1)
    t_pin_key, ref_key = timed(lambda: body.positions(q, KEY_JOINTS), repeats=1)
    fk_all = TorchFK(body, links)
    fk_key = TorchFK(body, KEY_JOINTS)
    qt = torch.from_numpy(q)
    with torch.no_grad():
        t_all, ours = timed(lambda: fk_all(qt).numpy())
        t_key, ours_key = timed(lambda: fk_key(qt).numpy())
    fk_wrist = TorchFK(body, ["rWrist"])

    def fwd_bwd():
        x = qt.clone().requires_grad_(True)
        fk_wrist(x).sum().backward()
        return x.grad

    t_grad, _ = timed(fwd_bwd)
    single = torch.from_numpy(q[:1])
    t_single, _ = timed(lambda: [fk_wrist(single) for _ in range(200)], repeats=3)

    print(f"max |torch - Pinocchio| over all links: {np.abs(ours - ref).max():.3e} m "
          f"(key joints {np.abs(ours_key - ref_key).max():.3e} m)")
    rows = [
        ("Pinocchio, all links", t_pin),
        ("Pinocchio, 9 key joints", t_pin_key),
        ("torch float64 batched, all links", t_all),
        ("torch float64 batched, 9 key joints", t_key),
        ("torch fwd+bwd batched, right wrist", t_grad),
    ]
    print(f"{'path':40s} {'seconds':>9s} {'states/s':>12s}")
    for name, t in rows:
        print(f"{name:40s} {t:9.3f} {n / t:12.0f}")
    print(f"{'torch single state, right wrist':40s} {t_single / 200 * 1e3:8.3f} ms per call")


if __name__ == "__main__":
    main()
