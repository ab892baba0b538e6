"""Plane features of a support surface and the placement-validity test.

For a surface and the current object poses, :func:`plane_features` returns the paper's
four 24 x 24 maps over the surface extent:

0. occupancy: 1 where a cell centre lies inside an object's footprint, else 0;
1. u: the surface-frame x coordinate of each cell centre (m);
2. v: the surface-frame y coordinate of each cell centre (m);
3. SDF: signed distance (m) to the border of the free region, positive in free space,
   negative inside objects. The free region is the surface rectangle minus all footprints;
   the value is min(distance to the surface edge, distance to every footprint), exact
   for non-overlapping objects away from concave corners.

Rows index v, columns index u (image convention, row 0 at v = -size_v/2).
Object poses are (7,) arrays x, y, z, qx, qy, qz, qw of the centre of the object's base.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Mapping

import numpy as np

from .model import ObjectSpec, Scene, Surface, _box_sdf

GRID = 24


def yaw_of(quaternion_xyzw: np.ndarray) -> float:
    x, y, z, w = quaternion_xyzw
    return math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))


@dataclass(frozen=True)
class PlacedFootprint:
    """An object's footprint in a surface frame."""

    spec: ObjectSpec
    uv: np.ndarray      # (2,)
    yaw: float          # relative to the surface frame

    def sdf(self, uv: np.ndarray) -> np.ndarray:
        d = np.asarray(uv, dtype=float) - self.uv
        fp = self.spec.footprint
        if fp.shape == "circle":
            return np.linalg.norm(d, axis=-1) - fp.radius
        c, s = math.cos(self.yaw), math.sin(self.yaw)
        local = np.stack([c * d[..., 0] + s * d[..., 1], -s * d[..., 0] + c * d[..., 1]], -1)
        return _box_sdf(local, np.asarray(fp.size) / 2.0)


def objects_on(scene: Scene, surface: Surface, poses: Mapping[str, np.ndarray],
               exclude: str | None = None, z_tol: float = 0.03) -> list[PlacedFootprint]:
    """Footprints of the objects standing on this surface (by body name), in its frame."""
    placed = []
    for spec in scene.objects:
        if spec.body_name == exclude or spec.body_name not in poses:
            continue
        pose = np.asarray(poses[spec.body_name], dtype=float)
        if abs(pose[2] - surface.height) > z_tol:
            continue
        uv = surface.to_surface(pose[:2])
        # Counted while any part of it overlaps the surface.
        if surface.edge_sdf(uv) > spec.footprint.bounding_radius:
            continue
        placed.append(PlacedFootprint(spec, uv, yaw_of(pose[3:7]) - surface.yaw))
    return placed


def free_space_sdf(surface: Surface, placed: list[PlacedFootprint], uv: np.ndarray) -> np.ndarray:
    """Signed distance of surface points to the border of the free region: (...,)."""
    uv = np.asarray(uv, dtype=float)
    to_edge = -surface.edge_sdf(uv)
    if not placed:
        return to_edge
    # Inside a footprint the value is that of the deepest footprint containing the point.
    nearest = np.min(np.stack([fp.sdf(uv) for fp in placed]), axis=0)
    return np.where(nearest < 0.0, nearest, np.minimum(to_edge, nearest))


def cell_centres(surface: Surface, grid: int = GRID) -> np.ndarray:
    """Cell-centre coordinates in the surface frame: (grid, grid, 2), [row=v, col=u]."""
    su, sv = surface.size
    u = (np.arange(grid) + 0.5) / grid * su - su / 2.0
    v = (np.arange(grid) + 0.5) / grid * sv - sv / 2.0
    uu, vv = np.meshgrid(u, v)
    return np.stack([uu, vv], -1)


def plane_features(scene: Scene, surface: Surface, poses: Mapping[str, np.ndarray],
                   exclude: str | None = None, grid: int = GRID) -> np.ndarray:
    """The four plane maps of one surface: (4, grid, grid) float32."""
    uv = cell_centres(surface, grid)
    placed = objects_on(scene, surface, poses, exclude)
    occupancy = np.zeros((grid, grid))
    for fp in placed:
        occupancy = np.maximum(occupancy, (fp.sdf(uv) < 0.0).astype(float))
    sdf = free_space_sdf(surface, placed, uv)
    return np.stack([occupancy, uv[..., 0], uv[..., 1], sdf]).astype(np.float32)


def fits(scene: Scene, surface: Surface, spec: ObjectSpec, uv: np.ndarray,
         poses: Mapping[str, np.ndarray], margin: float = 0.01) -> bool:
    """Whether ``spec`` can stand at surface point ``uv``: inside the surface, clear of others.

    The object itself (by body name) is ignored among the poses, so a carried object's old
    pose does not block it. Box footprints use their bounding circle (conservative).
    """
    return bool(valid_mask(scene, surface, spec, poses, np.asarray(uv, dtype=float)[None], margin)[0])


def valid_mask(scene: Scene, surface: Surface, spec: ObjectSpec, poses: Mapping[str, np.ndarray],
               uv: np.ndarray, margin: float = 0.01) -> np.ndarray:
    """Vectorised :func:`fits` over points uv (..., 2) -> bool (...)."""
    radius = spec.footprint.bounding_radius
    uv = np.asarray(uv, dtype=float)
    ok = surface.edge_sdf(uv) <= -radius
    for fp in objects_on(scene, surface, poses, exclude=spec.body_name):
        ok &= fp.sdf(uv) >= radius + margin
    return ok
