"""Procedural rooms: table-setting rooms drawn from household furniture figures.

A room is a table for four with its seats, and two or three pieces of storage against the
walls: shelves (two to four levels) and sideboards (one top). The figures are the household
ones of ``HUMAN_MOTION_FACTS.md`` ("Objects and furniture"):

* rooms ~3 × 3 to ~6 × 5 m; here 4.0–6.0 × 3.5–5.0 m, the part of that range where a table
  for four, its seats, two or three pieces of storage and the walking clearance all fit;
* a table 0.72–0.76 m high, 1.2–1.6 × 0.8–0.9 m (or square, 0.9–1.1 m a side), at any angle;
* shelves 0.3–0.4 m deep, levels every 0.3–0.4 m from 0.3 m up (the top level here at most
  1.5 m, the highest level the default room has, so that every generated person reaches it);
* sideboards 0.8–0.9 m high and 0.4–0.5 m deep;
* walking clearance ≥ 0.6–0.9 m beside furniture: here 0.9 m around the table (the seats are
  in it) and 0.8 m in front of each piece of storage;
* plates Ø 0.25–0.28 m, cups Ø ~0.08 m and 0.09–0.10 m high, jugs Ø 0.12–0.15 m and 0.20–0.25 m
  high, bowls Ø 0.15–0.20 m and 0.06–0.08 m high (four plates, four cups, a jug and a bowl).

``random_room(rng)`` returns the scene as the mapping a scene file holds (``scene_from_dict``
reads it); ``room_problems`` lists what is wrong with a room's layout, and every drawn room
has none.
"""

from __future__ import annotations

import math

import numpy as np

from .model import Scene, scene_from_dict

ROOM_X_M = (4.0, 6.0)
ROOM_Y_M = (3.5, 5.0)
TABLE_HEIGHT_M = (0.72, 0.76)
TABLE_RECT_M = ((1.2, 1.6), (0.8, 0.9))
TABLE_SQUARE_M = (0.9, 1.1)
SHELF_DEPTH_M = (0.30, 0.40)
SHELF_WIDTH_M = (0.7, 1.4)
SHELF_FIRST_M = (0.30, 0.50)
SHELF_STEP_M = (0.30, 0.40)
SHELF_TOP_MAX_M = 1.5
SIDEBOARD_HEIGHT_M = (0.80, 0.90)
SIDEBOARD_DEPTH_M = (0.40, 0.50)
SIDEBOARD_WIDTH_M = (0.9, 1.6)
TABLE_CLEARANCE_M = 0.9          # around the table: the seats and a walkway
STORAGE_CLEARANCE_M = 0.8        # in front of a piece of storage: where the person stands
SEAT_OUT_M = 0.25                # a seat's distance outside the table edge
WALL_GAP_M = 0.02                # storage stands this far from its wall
OBSTACLE_MARGIN_M = 0.02         # the obstacle footprint is the furniture plus this all round
#: Objects: (type, count, radius range, height range) from the household sizes.
OBJECTS = (("plate", 4, (0.125, 0.14), (0.02, 0.02)), ("cup", 4, (0.038, 0.042), (0.09, 0.10)),
           ("jug", 1, (0.06, 0.075), (0.20, 0.25)), ("bowl", 1, (0.075, 0.10), (0.06, 0.08)))
TRIES = 2000


def _corners(center, yaw: float, size) -> np.ndarray:
    c, s = math.cos(yaw), math.sin(yaw)
    hu, hv = size[0] / 2, size[1] / 2
    local = np.array([[-hu, -hv], [hu, -hv], [hu, hv], [-hu, hv]])
    return local @ np.array([[c, -s], [s, c]]).T + np.asarray(center, dtype=float)


def _overlap(a: np.ndarray, b: np.ndarray) -> bool:
    """Whether two convex polygons (corners, (N, 2)) overlap (separating axes)."""
    for poly in (a, b):
        for i in range(len(poly)):
            edge = poly[(i + 1) % len(poly)] - poly[i]
            axis = np.array([-edge[1], edge[0]])
            pa, pb = a @ axis, b @ axis
            if pa.max() <= pb.min() or pb.max() <= pa.min():
                return False
    return True


def _inside(poly: np.ndarray, room) -> bool:
    return bool((poly >= 0.0).all() and (poly[:, 0] <= room[0]).all() and (poly[:, 1] <= room[1]).all())


def _storage(rng, kind: str, room) -> dict:
    """A piece of storage against a random wall: its footprint and levels."""
    if kind == "shelf":
        width, depth = rng.uniform(*SHELF_WIDTH_M), rng.uniform(*SHELF_DEPTH_M)
        heights = [rng.uniform(*SHELF_FIRST_M)]
        while len(heights) < 4:
            nxt = heights[-1] + rng.uniform(*SHELF_STEP_M)
            if nxt > SHELF_TOP_MAX_M:
                break
            heights.append(nxt)
        keep = int(rng.integers(2, len(heights) + 1)) if len(heights) > 2 else len(heights)
        heights = heights[:keep]
    else:
        width, depth = rng.uniform(*SIDEBOARD_WIDTH_M), rng.uniform(*SIDEBOARD_DEPTH_M)
        heights = [rng.uniform(*SIDEBOARD_HEIGHT_M)]
    wall = int(rng.integers(4))          # 0: y = 0, 1: x = size_x, 2: y = size_y, 3: x = 0
    along = room[0] if wall in (0, 2) else room[1]
    t = rng.uniform(width / 2 + 0.1, along - width / 2 - 0.1)
    off = WALL_GAP_M + depth / 2
    # The surface frame's v axis points from the wall into the room (its u along the wall).
    center, yaw = {0: ((t, off), 0.0), 1: ((room[0] - off, t), 90.0), 2: ((t, room[1] - off), 180.0),
                   3: ((off, t), 270.0)}[wall]
    return {"kind": kind, "center": [float(center[0]), float(center[1])], "yaw_deg": yaw,
            "size": [float(width), float(depth)], "heights": [float(h) for h in heights]}


def _table(rng, room) -> dict:
    if rng.random() < 0.6:
        size = [rng.uniform(*TABLE_RECT_M[0]), rng.uniform(*TABLE_RECT_M[1])]
    else:
        side = rng.uniform(*TABLE_SQUARE_M)
        size = [side, side]
    yaw = float(rng.uniform(0.0, 180.0))
    reach = math.hypot(size[0], size[1]) / 2 + TABLE_CLEARANCE_M
    center = [float(rng.uniform(reach * 0.5, room[0] - reach * 0.5)),
              float(rng.uniform(reach * 0.5, room[1] - reach * 0.5))]
    return {"center": center, "yaw_deg": yaw, "size": [float(s) for s in size],
            "height": float(rng.uniform(*TABLE_HEIGHT_M))}


def _seats(table: dict) -> list[list[float]]:
    """Four seats: two outside each long edge (a rectangular table), one outside each edge (a
    square one), ``SEAT_OUT_M`` from it."""
    hu, hv = table["size"][0] / 2, table["size"][1] / 2
    if abs(hu - hv) < 1e-9:
        local = [(0.0, -hv - SEAT_OUT_M), (0.0, hv + SEAT_OUT_M), (-hu - SEAT_OUT_M, 0.0), (hu + SEAT_OUT_M, 0.0)]
    else:
        local = [(-hu / 2, -hv - SEAT_OUT_M), (hu / 2, -hv - SEAT_OUT_M), (-hu / 2, hv + SEAT_OUT_M),
                 (hu / 2, hv + SEAT_OUT_M)]
    yaw = math.radians(table["yaw_deg"])
    c, s = math.cos(yaw), math.sin(yaw)
    return [[float(table["center"][0] + c * u - s * v), float(table["center"][1] + s * u + c * v)] for u, v in local]


def _clearance(piece: dict, out: float) -> np.ndarray:
    """The footprint of a piece with the clearance it needs: all round for the table, in front
    (towards the room) for storage."""
    if "heights" not in piece:
        size = (piece["size"][0] + 2 * out, piece["size"][1] + 2 * out)
        return _corners(piece["center"], math.radians(piece["yaw_deg"]), size)
    yaw = math.radians(piece["yaw_deg"])
    # Storage: extend the footprint by ``out`` along +v (into the room).
    shift = np.array([-math.sin(yaw), math.cos(yaw)]) * out / 2
    return _corners(np.asarray(piece["center"]) + shift, yaw, (piece["size"][0], piece["size"][1] + out))


def room_problems(raw: dict) -> list[str]:
    """What is wrong with a room mapping from ``random_room``: furniture outside the room, in
    another piece's clearance, seats outside the room; empty when it is sound."""
    room = (raw["room"]["size_x"], raw["room"]["size_y"])
    pieces = raw["_pieces"]
    problems = []
    for p in pieces:
        if not _inside(_corners(p["center"], math.radians(p["yaw_deg"]), p["size"]), room):
            problems.append(f"{p['name']} is not inside the room")
    for i, a in enumerate(pieces):
        for b in pieces[i + 1:]:
            for x, y in ((a, b), (b, a)):
                out = TABLE_CLEARANCE_M if "heights" not in x else STORAGE_CLEARANCE_M
                if _overlap(_clearance(x, out), _corners(y["center"], math.radians(y["yaw_deg"]), y["size"])):
                    problems.append(f"{y['name']} stands in the clearance of {x['name']}")
    table = next(p for p in pieces if "heights" not in p)
    if not _inside(_clearance(table, TABLE_CLEARANCE_M), room):
        problems.append("the table's clearance (seats and walkway) leaves the room")
    for seat in _seats(table):
        if not (0.3 < seat[0] < room[0] - 0.3 and 0.3 < seat[1] < room[1] - 0.3):
            problems.append(f"seat {seat} is too close to a wall")
    return problems


def random_room(rng: np.random.Generator, name: str = "procedural_room") -> dict:
    """A random table-setting room (module docstring) as a scene-file mapping, with its
    furniture under ``_pieces`` (dropped by ``scene_mapping``)."""
    for _ in range(TRIES):
        room = (float(rng.uniform(*ROOM_X_M)), float(rng.uniform(*ROOM_Y_M)))
        kinds = ["shelf"] + (["shelf"] if rng.random() < 0.7 else []) + (["sideboard"] if rng.random() < 0.6 else [])
        if len(kinds) == 1:
            kinds.append("sideboard")
        storage = [_storage(rng, k, room) for k in kinds]
        table = _table(rng, room)
        table["name"] = "table"
        counts: dict[str, int] = {}
        for piece in storage:
            counts[piece["kind"]] = counts.get(piece["kind"], 0) + 1
            piece["name"] = f"{piece['kind']}{counts[piece['kind']]}"
        raw = _mapping(name, room, table, storage, rng)
        if not room_problems(raw):
            return raw
    raise RuntimeError(f"no room found in {TRIES} draws")


def _mapping(name: str, room, table: dict, storage: list[dict], rng) -> dict:
    surfaces = [{"name": "table", "kind": "table", "center": table["center"], "yaw_deg": table["yaw_deg"],
                 "height": table["height"], "size": table["size"], "seats": _seats(table)}]
    obstacles = [{"name": "table", "center": table["center"], "yaw_deg": table["yaw_deg"], "size": table["size"]}]
    for piece in storage:
        for k, h in enumerate(piece["heights"], start=1):
            surfaces.append({"name": f"{piece['name']}_{k}", "kind": "shelf" if piece["kind"] == "shelf" else "sideboard",
                             "center": piece["center"], "yaw_deg": piece["yaw_deg"], "height": round(h, 3),
                             "size": piece["size"]})
        obstacles.append({"name": piece["name"], "center": piece["center"], "yaw_deg": piece["yaw_deg"],
                          "size": [piece["size"][0] + 2 * OBSTACLE_MARGIN_M,
                                   piece["size"][1] + 2 * OBSTACLE_MARGIN_M]})
    objects = []
    for otype, count, radius, height in OBJECTS:
        r, h = float(rng.uniform(*radius)), float(rng.uniform(*height))
        for k in range(1, count + 1):
            objects.append({"name": otype, "id": k, "type": otype, "height": round(h, 3),
                            "footprint": {"shape": "circle", "radius": round(r, 3)}})
    return {"name": name, "room": {"size_x": room[0], "size_y": room[1]}, "surfaces": surfaces,
            "obstacles": obstacles, "objects": objects, "_pieces": [table] + storage}


def scene_mapping(raw: dict) -> dict:
    """The scene-file mapping of a ``random_room`` (without its ``_pieces``)."""
    return {k: v for k, v in raw.items() if not k.startswith("_")}


def random_scene(rng: np.random.Generator, name: str = "procedural_room") -> Scene:
    """``random_room`` as a ``Scene``."""
    return scene_from_dict(scene_mapping(random_room(rng, name)), name)
