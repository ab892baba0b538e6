"""What the person does next: which object to move, where to put it, where to stand.

Setting the table moves objects from the shelves to their conventional spots (a plate in
front of a seat, a cup at its upper right, jug and bowl near the middle); clearing moves
them back to free shelf spots; now and then an object is moved on the table or between
shelves. Every target is checked against the current layout, so nothing is ever put where
another object stands.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..scene import ObjectSpec, Scene, Surface, fits
from ..scene.layout import cup_spot, plate_spot, pose_at, seats

MARGIN_M = 0.015   # clearance to other objects when choosing a spot


@dataclass
class Move:
    obj: ObjectSpec
    source: Surface
    target: Surface
    target_uv: np.ndarray      # object base centre on the target surface
    kind: str                  # "set", "clear", "rearrange"


def _jitter(rng, uv, sigma=(0.02, 0.015)):
    return uv + rng.normal(0.0, sigma)


def random_shelf_spot(scene: Scene, spec: ObjectSpec, poses, rng, shelves=None, tries: int = 60):
    shelves = shelves or [s for s in scene.surfaces if s.kind != "table"]
    r = spec.footprint.bounding_radius
    for _ in range(tries):
        shelf = shelves[rng.integers(len(shelves))]
        half_u, half_v = shelf.size[0] / 2 - r, shelf.size[1] / 2 - r
        if half_u <= 0 or half_v < 0:
            continue
        uv = np.array([rng.uniform(-half_u, half_u), rng.uniform(-half_v, half_v) * 0.6])
        if fits(scene, shelf, spec, uv, poses, MARGIN_M):
            return shelf, uv
    return None


def initial_layout(scene: Scene, rng) -> dict[str, np.ndarray]:
    """All objects on random free shelf spots."""
    poses: dict[str, np.ndarray] = {}
    for spec in sorted(scene.objects, key=lambda o: -o.footprint.bounding_radius):
        found = random_shelf_spot(scene, spec, poses, rng, tries=500)
        if found is None:
            raise RuntimeError(f"{scene.source}: the shelves cannot hold all objects")
        shelf, uv = found
        poses[spec.body_name] = pose_at(shelf, uv)
    return poses


def table_target(scene: Scene, spec: ObjectSpec, poses, rng, table: Surface):
    """A conventional table spot for this object that is free now, or None."""
    seat_list = seats(table)
    plates = [o for o in scene.objects if o.type == "plate"]
    plate_r = plates[0].footprint.radius if plates else 0.13
    candidates = []
    if spec.type == "plate":
        candidates = [plate_spot(table, s, spec.footprint.radius) for s in seat_list]
    elif spec.type == "cup":
        with_plate, without = [], []
        for s in seat_list:
            spot = plate_spot(table, s, plate_r)
            has_plate = any(np.linalg.norm(table.to_surface(poses[o.body_name][:2]) - spot) < 0.06
                            and abs(poses[o.body_name][2] - table.height) < 0.03 for o in plates)
            (with_plate if has_plate else without).append(cup_spot(table, s, plate_r))
        candidates = with_plate if with_plate and rng.random() < 0.85 else with_plate + without
    else:
        for _ in range(8):
            candidates.append(np.array([rng.uniform(-0.3, 0.3), rng.uniform(-0.07, 0.07)]))
    order = rng.permutation(len(candidates))
    for k in order:
        uv = _jitter(rng, candidates[k])
        if fits(scene, table, spec, uv, poses, MARGIN_M):
            return uv
    return None


def surface_under(scene: Scene, pose) -> Surface:
    s = scene.surface_of(pose)
    if s is None:
        raise RuntimeError(f"object at {pose[:3]} stands on no surface")
    return s


def next_move(scene: Scene, poses, phase: str, rng) -> Move | None:
    """The next move of a setting or clearing phase; None when the phase is finished."""
    table = next(s for s in scene.surfaces if s.kind == "table")
    on_table = [o for o in scene.objects if surface_under(scene, poses[o.body_name]) is table]
    off_table = [o for o in scene.objects if o not in on_table]
    if phase == "set":
        if rng.random() < 0.35 and on_table:
            spec = on_table[rng.integers(len(on_table))]
            uv = table_target(scene, spec, poses, rng, table)
            if uv is not None:
                return Move(spec, table, table, uv, "rearrange")
        # Plates first, then cups, then the shared items, with some personal disorder.
        rank = {"plate": 0, "cup": 1, "jug": 2, "bowl": 2}
        todo = sorted(off_table, key=lambda o: rank.get(o.type, 3) + rng.uniform(0, 1.6))
        for spec in todo:
            uv = table_target(scene, spec, poses, rng, table)
            if uv is not None:
                return Move(spec, surface_under(scene, poses[spec.body_name]), table, uv, "set")
        return None
    if not on_table:
        return None
    if rng.random() < 0.3 and off_table:
        spec = off_table[rng.integers(len(off_table))]
        source = surface_under(scene, poses[spec.body_name])
        found = random_shelf_spot(scene, spec, poses, rng,
                                  [s for s in scene.surfaces if s.kind != "table" and s is not source])
        if found:
            return Move(spec, source, found[0], found[1], "rearrange")
    spec = on_table[rng.integers(len(on_table))]
    found = random_shelf_spot(scene, spec, poses, rng)
    if found is None:
        return None
    return Move(spec, table, found[0], found[1], "clear")


def stand_spot(scene: Scene, surface: Surface, uv: np.ndarray, distance_m: float, planner, rng
               ) -> tuple[np.ndarray, float]:
    """Where to stand (pelvis x, y) and which way to face to reach surface point uv.

    The person stands in front of the nearest free edge, a little to the left of the point so
    that it lies in front of the right shoulder.
    """
    half = np.asarray(surface.size) / 2
    edges = []
    for axis in (0, 1):
        for sign in (-1.0, 1.0):
            normal = np.zeros(2)
            normal[axis] = sign                        # outward, surface frame
            edge_uv = np.asarray(uv, dtype=float).copy()
            edge_uv[axis] = sign * half[axis]
            other = 1 - axis
            edge_uv[other] = np.clip(edge_uv[other], -half[other] + 0.1, half[other] - 0.1)
            depth = half[axis] - sign * uv[axis]        # distance of the point from this edge
            edges.append((depth, edge_uv, normal))
    edges.sort(key=lambda e: e[0] + rng.uniform(0, 0.05))
    c, s = math.cos(surface.yaw), math.sin(surface.yaw)
    rot = np.array([[c, -s], [s, c]])
    for depth, edge_uv, normal in edges:
        n_world = rot @ normal
        facing = math.atan2(-n_world[1], -n_world[0])
        left = np.array([-math.sin(facing), math.cos(facing)])
        edge_world = surface.to_world(edge_uv)[:2]
        spot = edge_world + n_world * (distance_m + rng.uniform(-0.03, 0.03)) + left * rng.uniform(0.08, 0.16)
        probe = edge_world + n_world * (distance_m + 0.15)
        if planner.is_free(probe) and 0.3 < spot[0] < scene.room_size[0] - 0.3 and 0.3 < spot[1] < scene.room_size[1] - 0.3:
            return spot, facing + rng.normal(0.0, math.radians(6))
    raise RuntimeError(f"no place to stand in front of {surface.name} at {uv}")
