"""Canonical table-setting spots: plate in front of a seat, cup at its upper right, shared
items in the middle (the usual table-setting convention)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .model import Scene, Surface

PLATE_EDGE_GAP_M = 0.02      # gap between plate rim and table edge
CUP_FORWARD_M = 0.10         # cup centre ahead of the plate centre (seen from the seat)
CUP_RIGHT_M = 0.16           # ... and to its right
IDENTITY_QUAT = np.array([0.0, 0.0, 0.0, 1.0])


@dataclass(frozen=True)
class Seat:
    """A seat at a table, in the table's surface frame."""

    index: int
    edge_uv: np.ndarray      # nearest point on the table edge
    forward_uv: np.ndarray   # unit vector from the seat into the table
    right_uv: np.ndarray     # the seated person's right

    def spot(self, forward_m: float, right_m: float = 0.0) -> np.ndarray:
        return self.edge_uv + forward_m * self.forward_uv + right_m * self.right_uv


def seats(surface: Surface) -> list[Seat]:
    half = np.asarray(surface.size) / 2.0
    out = []
    for i, seat_xy in enumerate(surface.seats):
        uv = surface.to_surface(np.asarray(seat_xy))
        # The edge the seat faces: the axis along which the seat lies furthest outside.
        excess = np.abs(uv) - half
        axis = int(np.argmax(excess))
        forward = np.zeros(2)
        forward[axis] = -np.sign(uv[axis])
        edge = np.clip(uv, -half, half)
        edge[axis] = np.sign(uv[axis]) * half[axis]
        right = np.array([forward[1], -forward[0]])
        out.append(Seat(i, edge, forward, right))
    return out


def plate_spot(surface: Surface, seat: Seat, plate_radius: float) -> np.ndarray:
    return seat.spot(plate_radius + PLATE_EDGE_GAP_M)


def cup_spot(surface: Surface, seat: Seat, plate_radius: float) -> np.ndarray:
    return seat.spot(plate_radius + PLATE_EDGE_GAP_M + CUP_FORWARD_M, CUP_RIGHT_M)


def pose_at(surface: Surface, uv: np.ndarray) -> np.ndarray:
    """A (7,) object pose standing upright at surface point uv."""
    return np.concatenate([surface.to_world(uv), IDENTITY_QUAT])


def set_table(scene: Scene, table: str = "table") -> dict[str, np.ndarray]:
    """Poses of a fully set table: a plate and a cup per seat, jug and bowl in the middle.

    Objects that find no spot (more objects than seats) are put on the shelves in a row.
    """
    surface = scene.surface(table)
    poses: dict[str, np.ndarray] = {}
    table_seats = seats(surface)
    plates = [o for o in scene.objects if o.type == "plate"]
    cups = [o for o in scene.objects if o.type == "cup"]
    for seat, plate in zip(table_seats, plates):
        poses[plate.body_name] = pose_at(surface, plate_spot(surface, seat, plate.footprint.radius))
    for seat, cup, plate in zip(table_seats, cups, plates):
        poses[cup.body_name] = pose_at(surface, cup_spot(surface, seat, plate.footprint.radius))
    middle = [o for o in scene.objects if o.type in ("jug", "bowl")]
    for k, obj in enumerate(middle):
        offset = (k - (len(middle) - 1) / 2.0) * 0.30
        poses[obj.body_name] = pose_at(surface, np.array([offset, 0.0]))
    shelves = [s for s in scene.surfaces if s.kind != "table"]
    rest = [o for o in scene.objects if o.body_name not in poses]
    for k, obj in enumerate(rest):
        shelf = shelves[k % len(shelves)]
        slot = k // len(shelves)
        u = -shelf.size[0] / 2 + 0.15 + 0.25 * slot
        poses[obj.body_name] = pose_at(shelf, np.array([u, 0.0]))
    return poses
