"""New-room benchmark: the published affordances on bags from procedural rooms no model saw.

    python benchmarks/bench_rooms.py [--rooms 6] [--room-seed 9001] [--seed 9100] [--minutes 3]
                                     [--start 60] [--duration 90] [--models DIR] [--out DIR] [--motion]
                                     [--no-gaze] [--clear-boards]

It generates ``--rooms`` procedural rooms from a room seed (``simulate --rooms N --room-seed S``,
one person each), records a bag of each person (``record-bag``), and scores the place and grasp
cycles on every tick with ``evaluate``, in the room's own scene file: the online place estimate
(surface not given: MSE, valid rate, how often the most likely surface is the true one) by time
to the placement, and the published grasp point and how often its most likely object is the
one grasped next. Nobody trained on a room of a seed that is not in the Makefile
(``data/rooms``, ``data/rooms2`` ... ``data/rooms13`` are room seeds 1 to 13), so these rows
are what a user in a new room gets. Without ``--motion`` the predictor runs unconditioned
(``max_iterations=0``): the affordance cycles do not read its output, so their numbers are the
same and the run is faster; with it, it also prints ours / VRED per room (every tick 1.5 s ahead,
and the wrist at the next contact). ``--no-gaze`` leaves the bags' eye gaze out (the heads without
gaze); ``--clear-boards`` makes the people with ``simulate --clear-boards``. The evaluations go
to ``OUT/eval`` (``OUT/eval_no_gaze``): two runs at once need two ``--out`` folders (links to
one run's ``data`` and ``bags`` reuse them).
"""

from __future__ import annotations

import argparse
import csv
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

BIN = Path(sys.executable).parent
#: The room seeds of the Makefile's training rooms (``make data-rooms``, ``data-rooms2`` ... ``data-rooms13``).
TRAINING_ROOM_SEEDS = {1: "data/rooms", 2: "data/rooms2", 3: "data/rooms3", 4: "data/rooms4", 5: "data/rooms5",
                       6: "data/rooms6", 7: "data/rooms7", 8: "data/rooms8", 9: "data/rooms9",
                       10: "data/rooms10", 11: "data/rooms11", 12: "data/rooms12", 13: "data/rooms13"}
PLACE_MSE = "placeability MSE (m^2, expected point)"
NEXT_OBJECT = "next object right (most likely)"


def _run(*args: str) -> None:
    done = subprocess.run([str(a) for a in args], capture_output=True, text=True)
    if done.returncode != 0:
        raise SystemExit(f"{' '.join(map(str, args))} failed:\n{done.stderr[-2000:]}")


def _table(path: Path) -> list[dict]:
    with open(path) as f:
        return list(csv.DictReader(f))


def motion_ratios(out: Path, name: str) -> tuple[float, float, float]:
    """Ours / VRED from one room's ``evaluate`` tables: the 9 key joints and the right wrist 1.5 s
    ahead (every scored tick), and the right wrist at the moment of the next contact."""
    last = {(r["prediction"], r["joints"]): float(r["1500 ms"]) for r in _table(out / f"{name}_motion.csv")}
    contact = {r["prediction"]: float(r["right wrist at contact (m)"]) for r in _table(out / f"{name}_at_contact.csv")}
    return (last["ours", "9 key joints (sum)"] / last["VRED", "9 key joints (sum)"],
            last["ours", "right wrist"] / last["VRED", "right wrist"], contact["ours"] / contact["VRED"])


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--rooms", type=int, default=6)
    p.add_argument("--room-seed", type=int, default=9001, help="room seed (not 1-13: the training rooms)")
    p.add_argument("--seed", type=int, default=9100, help="seed of the people")
    p.add_argument("--minutes", type=float, default=3.0, help="minutes generated per room")
    p.add_argument("--start", type=float, default=60.0, help="bag start in the session (s)")
    p.add_argument("--duration", type=float, default=90.0, help="bag length (s)")
    p.add_argument("--models", type=Path, default=None, help="weights folder (default: shipped)")
    p.add_argument("--out", type=Path, default=None, help="keep the data, bags and tables here")
    p.add_argument("--motion", action="store_true", help="also run the goal solves (motion tables; slower)")
    p.add_argument("--no-gaze", action="store_true", help="leave the bags' eye gaze out (the heads without gaze)")
    p.add_argument("--clear-boards", action="store_true",
                   help="generate the rooms' people with simulate --clear-boards (objects kept clear of shelf boards)")
    p.add_argument("--set", action="append", default=[], metavar="NAME=VALUE",
                   help="a predictor setting for every room's evaluation (evaluate --set), repeatable")
    args = p.parse_args()
    if args.room_seed in TRAINING_ROOM_SEEDS:
        raise SystemExit(f"room seed {args.room_seed} is {TRAINING_ROOM_SEEDS[args.room_seed]}, which the models "
                         "trained on: pick another")

    work = args.out or Path(tempfile.mkdtemp(prefix="bench_rooms_"))
    data = work / "data"
    if not data.exists():
        _run(BIN / "affordance-predictor", "simulate", "--out", data, "--rooms", args.rooms,
             "--room-seed", args.room_seed, "--seed", args.seed, "--participants", 1, "--minutes", args.minutes,
             *(["--clear-boards"] if args.clear_boards else []))
    # The same evaluate options for every room.
    extra = [] if args.motion else ["--set", "max_iterations=0"]
    extra += ["--no-gaze"] if args.no_gaze else []
    extra += [a for item in args.set for a in ("--set", item)]
    extra += ["--models", args.models] if args.models else []
    rows, by_time, motion = [], {}, []
    for room in sorted(data.glob("room_*")):
        bag = work / "bags" / room.name
        if not bag.exists():
            _run(BIN / "affordance-predictor", "record-bag", room, "--person", 1, "--start", args.start,
                 "--duration", args.duration, "--out", bag)
        out = work / ("eval_no_gaze" if args.no_gaze else "eval") / room.name
        _run(BIN / "evaluate", bag, "--scene", room / "scene.yaml", "--out", out, *extra)
        aff = {r["metric"]: r for r in _table(out / f"{room.name}_affordances.csv")}
        rows.append((room.name, float(aff[PLACE_MSE]["value"]), int(aff[PLACE_MSE]["samples"]),
                     float(aff["valid-placement rate"]["value"]), float(aff["grasp MSE (m^2)"]["value"]),
                     float(aff[NEXT_OBJECT]["value"])))
        if args.motion:
            motion.append((room.name, *motion_ratios(out, room.name)))
        for r in _table(out / f"{room.name}_place_by_time.csv"):
            b = by_time.setdefault(r["time to placement (s)"], [])
            b.append((int(r["cycles"]), float(r["place MSE (m^2)"]), float(r["surface right"])))

    print(f"rooms of room seed {args.room_seed}, people of seed {args.seed}, {args.duration:g} s bags from "
          f"{args.start:g} s ({work})")
    print(f"{'room':10s} {'place MSE m^2':>14s} {'ticks':>6s} {'valid':>6s} {'grasp MSE m^2':>14s} "
          f"{'next object':>12s}")
    for name, mse, n, valid, grasp, right in rows:
        print(f"{name:10s} {mse:14.4f} {n:6d} {valid:6.3f} {grasp:14.4f} {right:12.3f}")
    a = np.array([r[1:] for r in rows], dtype=float)
    w = a[:, 1] / a[:, 1].sum()
    print(f"{'mean':10s} {a[:, 0].mean():14.4f} {int(a[:, 1].sum()):6d} {a[:, 2].mean():6.3f} {a[:, 3].mean():14.4f}"
          f" {a[:, 4].mean():12.3f}   (per tick: place {float((w * a[:, 0]).sum()):.4f})")
    print("\nby time to the placement, all rooms (ticks, place MSE m^2, most likely surface right):")
    for label, parts in by_time.items():
        n = np.array([x[0] for x in parts], dtype=float)
        mse = float((n * [x[1] for x in parts]).sum() / n.sum())
        right = float((n * [x[2] for x in parts]).sum() / n.sum())
        print(f"  {label:>8s} s {int(n.sum()):6d} {mse:10.4f} {right:8.3f}")
    if motion:
        print("\nours / VRED, 1.5 s ahead on every scored tick, and the right wrist at the next contact:")
        print(f"{'room':10s} {'9 key joints':>13s} {'right wrist':>12s} {'at contact':>11s}")
        for name, *r in motion:
            print(f"{name:10s} {r[0]:13.3f} {r[1]:12.3f} {r[2]:11.3f}")
        m = np.array([r[1:] for r in motion], dtype=float).mean(0)
        print(f"{'mean':10s} {m[0]:13.3f} {m[1]:12.3f} {m[2]:11.3f}")


if __name__ == "__main__":
    main()
