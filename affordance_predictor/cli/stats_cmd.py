"""``affordance-predictor dataset-stats``: what a generated (or MoGaze) dataset holds."""

from __future__ import annotations

import argparse
from collections import Counter
from pathlib import Path

import numpy as np

from ..data.gaze import first_fixation


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("dataset", type=Path, help="folder with pN_K_*.hdf5 files")
    p.add_argument("--scene", type=Path, default=None,
                   help="scene file (default: DATASET/scene.yaml, else the shipped room)")
    p.add_argument("--png", type=Path, default=None, help="top-down figure of one session (default: DATASET/session.png)")
    p.add_argument("--person", type=int, default=None, help="person shown in the figure (default: the first)")


def _percentiles(values, unit: str) -> str:
    v = np.asarray(values, dtype=float)
    if not len(v):
        return "n/a"
    p5, p50, p95 = np.percentile(v, [5, 50, 95])
    return f"median {p50:.2f} {unit} (5-95 %: {p5:.2f}-{p95:.2f}), n={len(v)}"


#: How far above and below a board an object must be, inside the shelf, to count as taken through it (m).
BOARD_MARGIN_M = 0.02


def through_boards(scene, positions: np.ndarray, skip=()) -> list[str]:
    """The shelf levels whose board a carried object's positions (N, >= 3: x, y, z of its base,
    in order) pass through: within one stretch inside the level's rectangle the object is both
    more than ``BOARD_MARGIN_M`` above the board and as much below it. Levels in ``skip`` (the
    carry's source and target) are left out; tables have nothing above or below to pass."""
    positions = np.asarray(positions, dtype=float)
    crossed = []
    for level in scene.surfaces:
        if level.kind == "table" or level in skip:
            continue
        inside = level.contains(level.to_surface(positions[:, :2]))
        above = positions[:, 2] > level.height + BOARD_MARGIN_M
        below = positions[:, 2] < level.height - BOARD_MARGIN_M
        # Stretches inside: cut where the object is outside the rectangle.
        cuts = np.flatnonzero(np.diff(inside.astype(int))) + 1
        for part in np.split(np.arange(len(positions)), cuts):
            if len(part) and inside[part[0]] and above[part].any() and below[part].any():
                crossed.append(level.name)
                break
    return crossed


def session_stats(view) -> dict:
    """Counts and kinematic figures of one session (a ``SessionView``)."""
    from ..data.history import HISTORY_LINKS, WRIST

    session, scene = view.session, view.scene
    events = view.events()
    wrist = view.links[:, WRIST]
    pelvis = view.links[:, HISTORY_LINKS.index("pelvis")]
    # Reach speed: the wrist relative to the pelvis, so walking does not count as reaching.
    wrist_speed = np.linalg.norm(np.gradient(wrist - pelvis, axis=0), axis=1) * session.fps
    pelvis_speed = np.linalg.norm(np.gradient(pelvis[:, :2], axis=0), axis=1) * session.fps
    out = {"events": events, "place_counts": Counter(), "grasp_counts": Counter(), "place_points": [],
           "carry_s": [], "reach_peak_mps": [], "walk_peak_mps": [], "through_boards": []}
    for e in events:
        track = session.objects.get(e.obj)
        if track is None:
            continue
        spec_type = scene.object(e.obj).type
        if e.kind == "place":
            final = track[min(e.frame + 1, session.frames - 1)]
            surface = scene.surface_of(final, z_tol=0.05)
            name = surface.name if surface else "none"
            out["place_counts"][(spec_type, name)] += 1
            out["place_points"].append((spec_type, name, final[:2]))
            out["carry_s"].append((e.segment[1] - e.segment[0]) / session.fps)
            source = scene.surface_of(track[max(e.segment[0] - 1, 0)], z_tol=0.05)
            out["through_boards"].append(through_boards(scene, track[e.segment[0]:e.segment[1] + 1, :3],
                                                        [x for x in (source, surface) if x is not None]))
        else:
            before = track[max(e.frame - 1, 0)]
            surface = scene.surface_of(before, z_tol=0.05)
            out["grasp_counts"][(spec_type, surface.name if surface else "none")] += 1
            # Peak wrist speed over the last second before contact (the reach).
            a = max(0, e.frame - int(session.fps))
            out["reach_peak_mps"].append(float(wrist_speed[a:e.frame + 1].max()))
    # Walking bouts: maximal runs with pelvis speed above 0.3 m/s.
    moving = pelvis_speed > 0.3
    edges = np.flatnonzero(np.diff(moving.astype(int)))
    bounds = np.concatenate([[0], edges + 1, [len(moving)]])
    for a, b in zip(bounds[:-1], bounds[1:]):
        if moving[a] and b - a > session.fps * 0.8:
            out["walk_peak_mps"].append(float(pelvis_speed[a:b].max()))
    out["wrist_speed"] = wrist_speed
    out["gaze"] = gaze_leads(session, events) if session.gaze is not None else []
    return out


#: Published eye-hand timing (HUMAN_MOTION_FACTS.md), printed next to the data's.
GAZE_FACTS = ("eyes on the next object ~0.6 s, at times ~1 s, before manipulation (Land et al. 1999; "
              "Land & Hayhoe 2001); gaze shifts to the next target ~0.1 s after the previous contact "
              "(Bowman et al. 2009)")


def gaze_leads(session, events, tolerance_deg: float = 10.0) -> list[dict]:
    """For each grasp and placement: how long before it the gaze first landed on its landmark
    (the object where it is grasped, where it is put down), after the previous event, within
    ``tolerance_deg``; and how long after the previous event that was."""
    gaze = session.gaze
    out = []
    prev = 0
    for e in events:
        track = session.objects.get(e.obj)
        if track is None or e.frame <= prev:
            prev = max(prev, e.frame)
            continue
        point = track[min(e.frame + (1 if e.kind == "place" else 0), session.frames - 1), :3]
        first = first_fixation(gaze["origin"], gaze["direction"], point, prev, e.frame, tolerance_deg, gaze["valid"])
        out.append({"kind": e.kind, "lead_s": None if first is None else (e.frame - first) / session.fps,
                    "after_previous_s": None if first is None or prev == 0 else (first - prev) / session.fps})
        prev = e.frame
    return out


def _modes(points: list[np.ndarray], radius: float = 0.08) -> int:
    """Number of placement clusters: greedy leader clustering with this radius."""
    leaders: list[np.ndarray] = []
    for p in points:
        if all(np.linalg.norm(p - q) > radius for q in leaders):
            leaders.append(p)
    return len(leaders)


def run(args: argparse.Namespace) -> int:
    from tqdm import tqdm

    from ..data import find_sessions, load_session
    from ..data.windows import SessionView
    from ..scene import load_scene
    from ..viz.room import render_session_topdown

    scene_path = args.scene or (args.dataset / "scene.yaml" if (args.dataset / "scene.yaml").is_file() else None)
    scene = load_scene(scene_path)
    sessions = find_sessions(args.dataset)
    stats, minutes = [], 0.0
    first_view = None
    for person, take in tqdm(sessions, desc="sessions", unit="session"):
        view = SessionView.build(load_session(args.dataset, person, take), scene)
        minutes += view.session.frames / view.session.fps / 60
        st = session_stats(view)
        stats.append(st)
        if first_view is None and (args.person is None or args.person == person):
            first_view, first_stats = view, st
    places = sum((s["place_counts"] for s in stats), Counter())
    grasps = sum((s["grasp_counts"] for s in stats), Counter())
    n = sum(places.values())
    print(f"{args.dataset}: {len(sessions)} sessions, {minutes:.1f} min, {n} grasp-place sequences "
          f"({n / max(minutes, 1e-9):.1f} per minute)")
    print("\nplacements per object type and target surface:")
    for (otype, surf), count in sorted(places.items()):
        pts = [p for s in stats for t, sname, p in s["place_points"] if t == otype and sname == surf]
        print(f"  {otype:6s} -> {surf:14s} {count:5d}   modes (8 cm clusters): {_modes(pts)}")
    print("\ngrasps per object type and source surface:")
    for (otype, surf), count in sorted(grasps.items()):
        print(f"  {otype:6s} <- {surf:14s} {count:5d}")
    print("\nkinematics:")
    print("  peak wrist speed per reach (relative to the pelvis):", _percentiles([v for s in stats for v in s["reach_peak_mps"]], "m/s"))
    print("  peak walking speed per bout:", _percentiles([v for s in stats for v in s["walk_peak_mps"]], "m/s"))
    print("  carry duration:", _percentiles([v for s in stats for v in s["carry_s"]], "s"))
    crossed = [c for s in stats for c in s["through_boards"]]
    if any(x.kind != "table" for x in scene.surfaces):
        print(f"  carries that take the object through a shelf board (not its source or target level, "
              f"by more than {100 * BOARD_MARGIN_M:.0f} cm inside the shelf): {sum(map(bool, crossed))} of {len(crossed)}")
    leads = [g for s in stats for g in s["gaze"]]
    if leads:
        print("\neye gaze (first within 10 degrees of the landmark, after the previous grasp or placement):")
        for kind in ("grasp", "place"):
            mine = [g for g in leads if g["kind"] == kind]
            landed = [g["lead_s"] for g in mine if g["lead_s"] is not None]
            share = np.mean(np.asarray(landed) >= 0.6) if landed else float("nan")
            print(f"  lead before the {kind}: " + _percentiles(landed, "s")
                  + f"; on the landmark >= 0.6 s before: {100 * share:.0f} %; never on it: {len(mine) - len(landed)}")
        after = [g["after_previous_s"] for g in leads if g["after_previous_s"] is not None]
        print("  landed after the previous event:", _percentiles(after, "s"))
        print(f"  published: {GAZE_FACTS}")
    png = args.png or args.dataset / "session.png"
    render_session_topdown(first_view, first_stats, png)
    print(f"\ntop-down view of person {first_view.session.person} -> {png}")
    return 0
