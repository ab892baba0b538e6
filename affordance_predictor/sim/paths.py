"""Walking paths around the furniture: grid search, shortcutting, smoothing, timing."""

from __future__ import annotations

import heapq
import math
from dataclasses import dataclass

import numpy as np

from ..motion.frames import lerp_angle, wrap_angle
from ..scene import Scene
from .profiles import minimum_jerk

FPS = 120.0
SHORT_WALK_M = 0.8   # shorter walks are side steps with a turn, not a walk along a path


class PathError(RuntimeError):
    pass


class WalkPlanner:
    """Plans collision-free walking paths in a room on a grid (5 cm cells by default)."""

    def __init__(self, scene: Scene, clearance_m: float = 0.28, cell_m: float = 0.05):
        self.scene = scene
        self.cell = cell_m
        self.nx = int(math.ceil(scene.room_size[0] / cell_m))
        self.ny = int(math.ceil(scene.room_size[1] / cell_m))
        xs = (np.arange(self.nx) + 0.5) * cell_m
        ys = (np.arange(self.ny) + 0.5) * cell_m
        gx, gy = np.meshgrid(xs, ys, indexing="ij")
        pts = np.stack([gx, gy], -1)
        free = ((gx > clearance_m) & (gx < scene.room_size[0] - clearance_m)
                & (gy > clearance_m) & (gy < scene.room_size[1] - clearance_m))
        for ob in scene.obstacles:
            c, s = math.cos(ob.yaw), math.sin(ob.yaw)
            d = pts - np.asarray(ob.center)
            local = np.stack([c * d[..., 0] + s * d[..., 1], -s * d[..., 0] + c * d[..., 1]], -1)
            q = np.abs(local) - np.asarray(ob.size) / 2
            dist = np.linalg.norm(np.maximum(q, 0), axis=-1) + np.minimum(q.max(-1), 0)
            free &= dist > clearance_m
        self.free = free

    def _cell(self, xy) -> tuple[int, int]:
        i = int(np.clip(xy[0] / self.cell, 0, self.nx - 1))
        j = int(np.clip(xy[1] / self.cell, 0, self.ny - 1))
        return i, j

    def is_free(self, xy) -> bool:
        return bool(self.free[self._cell(xy)])

    def _nearest_free(self, cell: tuple[int, int]) -> tuple[int, int]:
        if self.free[cell]:
            return cell
        idx = np.argwhere(self.free)
        k = np.argmin(((idx - np.asarray(cell)) ** 2).sum(1))
        return tuple(idx[k])

    def _line_free(self, a: np.ndarray, b: np.ndarray) -> bool:
        n = max(2, int(np.linalg.norm(b - a) / (self.cell * 0.5)) + 1)
        for t in np.linspace(0.0, 1.0, n):
            if not self.is_free(a + t * (b - a)):
                return False
        return True

    def plan(self, start_xy, goal_xy) -> np.ndarray:
        """Polyline (K, 2) from start to goal; the end points are kept even if inflated-blocked."""
        start_xy, goal_xy = np.asarray(start_xy, float), np.asarray(goal_xy, float)
        if np.linalg.norm(goal_xy - start_xy) < 1e-6:
            return np.stack([start_xy, goal_xy])
        if self._line_free(start_xy, goal_xy):
            return np.stack([start_xy, goal_xy])
        s, g = self._nearest_free(self._cell(start_xy)), self._nearest_free(self._cell(goal_xy))
        dist = {s: 0.0}
        prev: dict = {}
        heap = [(0.0, 0.0, s)]
        steps = [(di, dj, math.hypot(di, dj)) for di in (-1, 0, 1) for dj in (-1, 0, 1) if di or dj]
        while heap:
            _, d, c = heapq.heappop(heap)
            if c == g:
                break
            if d > dist.get(c, math.inf):
                continue
            for di, dj, w in steps:
                n = (c[0] + di, c[1] + dj)
                if not (0 <= n[0] < self.nx and 0 <= n[1] < self.ny) or not self.free[n]:
                    continue
                nd = d + w
                if nd < dist.get(n, math.inf):
                    dist[n] = nd
                    prev[n] = c
                    heapq.heappush(heap, (nd + math.hypot(n[0] - g[0], n[1] - g[1]), nd, n))
        if g not in dist:
            raise PathError(f"no walking path from {start_xy} to {goal_xy} in {self.scene.name}")
        cells = [g]
        while cells[-1] != s:
            cells.append(prev[cells[-1]])
        cells.reverse()
        pts = [start_xy] + [(np.asarray(c) + 0.5) * self.cell for c in cells] + [goal_xy]
        # Shortcut: keep a point only when the straight line to a later one is blocked.
        out = [pts[0]]
        i = 0
        while i < len(pts) - 1:
            j = len(pts) - 1
            while j > i + 1 and not self._line_free(pts[i], pts[j]):
                j -= 1
            out.append(pts[j])
            i = j
        return np.asarray(out)


def smooth_polyline(poly: np.ndarray, spacing_m: float = 0.02, corner_m: float = 0.35) -> np.ndarray:
    """Resample a polyline densely and round its corners with a moving average."""
    seg = np.linalg.norm(np.diff(poly, axis=0), axis=1)
    total = float(seg.sum())
    if total < 1e-6:
        return poly[:1].copy()
    s = np.concatenate([[0.0], np.cumsum(seg)])
    n = max(2, int(total / spacing_m) + 1)
    si = np.linspace(0.0, total, n)
    pts = np.stack([np.interp(si, s, poly[:, 0]), np.interp(si, s, poly[:, 1])], -1)
    w = int(corner_m / spacing_m)
    if w >= 2 and n > 2 * w:
        kernel = np.ones(2 * w + 1) / (2 * w + 1)
        # Point-reflected padding keeps the end points and the end tangents.
        padded = np.concatenate([2 * pts[0] - pts[w:0:-1], pts, 2 * pts[-1] - pts[-2:-w - 2:-1]])
        pts = np.stack([np.convolve(padded[:, k], kernel, mode="valid") for k in range(2)], -1)
    return pts


@dataclass
class Walk:
    """A timed walk at FPS: pelvis ground position and heading per frame."""

    xy: np.ndarray      # (T, 2)
    yaw: np.ndarray     # (T,)
    speed: np.ndarray   # (T,) m/s

    @property
    def frames(self) -> int:
        return len(self.yaw)


def time_walk(path: np.ndarray, yaw_start: float, yaw_end: float, speed_mps: float,
              accel_mps2: float = 1.3, lateral_accel_mps2: float = 1.0, turn_rate_rps: float = 1.9) -> Walk:
    """Time-parametrise a dense path: accelerate, slow in bends, stop; turn towards yaw_end."""
    seg = np.linalg.norm(np.diff(path, axis=0), axis=1) if len(path) > 1 else np.zeros(0)
    s = np.concatenate([[0.0], np.cumsum(seg)])
    total = float(s[-1])
    if total < 0.05:
        # Turn on the spot.
        turn = abs(wrap_angle(yaw_end - yaw_start))
        n = max(2, int(FPS * max(0.3, turn / turn_rate_rps)))
        tau = np.linspace(0.0, 1.0, n)
        return Walk(np.repeat(path[-1:], n, 0), lerp_angle(yaw_start, yaw_end, minimum_jerk(tau)),
                    np.zeros(n))
    if total < SHORT_WALK_M:
        return _short_walk(path, s, total, yaw_start, yaw_end, speed_mps, turn_rate_rps)
    tangent = np.arctan2(np.gradient(path[:, 1]), np.gradient(path[:, 0]))
    # Large turns happen mostly on the spot before and after walking (<= 60 deg while moving).
    start_turn = wrap_angle(tangent[0] - yaw_start)
    end_turn = wrap_angle(yaw_end - tangent[-1])
    limit = math.radians(75)
    pre = post = None
    if abs(start_turn) > limit:
        mid = tangent[0] - math.copysign(limit, start_turn)
        pre = time_walk(path[:1], yaw_start, mid, speed_mps, turn_rate_rps=turn_rate_rps)
        yaw_start = mid
    if abs(end_turn) > limit:
        mid = tangent[-1] + math.copysign(limit, end_turn)
        post = time_walk(path[-1:], mid, yaw_end, speed_mps, turn_rate_rps=turn_rate_rps)
        yaw_end = mid
    main = _time_path(path, s, seg, total, tangent, yaw_start, yaw_end, speed_mps, accel_mps2,
                      lateral_accel_mps2)
    parts = [w for w in (pre, main, post) if w is not None]
    return Walk(np.concatenate([w.xy for w in parts]), np.concatenate([w.yaw for w in parts]),
                np.concatenate([w.speed for w in parts]))


def _short_walk(path, s, total, yaw_start, yaw_end, speed_mps, turn_rate_rps) -> Walk:
    """A step or two to the side: turn from yaw_start to yaw_end while shifting along the path."""
    turn = abs(wrap_angle(yaw_end - yaw_start))
    duration = max(2.0 * total / (0.6 * speed_mps), turn / turn_rate_rps, 0.5)
    n = max(2, int(duration * FPS) + 1)
    tau = minimum_jerk(np.linspace(0.0, 1.0, n))
    si = tau * total
    xy = np.stack([np.interp(si, s, path[:, 0]), np.interp(si, s, path[:, 1])], -1)
    speed = np.gradient(si) * FPS
    return Walk(xy, lerp_angle(yaw_start, yaw_end, tau), speed)


def _time_path(path, s, seg, total, tangent, yaw_start, yaw_end, speed_mps, accel_mps2,
               lateral_accel_mps2) -> Walk:
    tangent = np.unwrap(tangent)
    curvature = np.abs(np.gradient(tangent) / np.maximum(np.gradient(s), 1e-6))
    v_max = np.minimum(speed_mps, np.sqrt(lateral_accel_mps2 / np.maximum(curvature, 1e-6)))
    v_max = np.maximum(v_max, 0.35)
    # Forward / backward passes: v^2 <= v0^2 + 2 a ds.
    v = v_max.copy()
    v[0] = 0.0
    for i in range(1, len(v)):
        v[i] = min(v[i], math.sqrt(v[i - 1] ** 2 + 2 * accel_mps2 * seg[i - 1]))
    v[-1] = 0.0
    for i in range(len(v) - 2, -1, -1):
        v[i] = min(v[i], math.sqrt(v[i + 1] ** 2 + 2 * accel_mps2 * seg[i]))
    v_mid = np.maximum(0.5 * (v[1:] + v[:-1]), 0.05)
    t = np.concatenate([[0.0], np.cumsum(seg / v_mid)])
    n = max(2, int(t[-1] * FPS) + 1)
    ti = np.arange(n) / FPS
    si = np.interp(ti, t, s)
    xy = np.stack([np.interp(si, s, path[:, 0]), np.interp(si, s, path[:, 1])], -1)
    heading = np.interp(si, s, tangent)
    # Blend from the start heading into the path and out of it to the end heading.
    blend_in = np.clip(si / min(0.6, total / 2), 0.0, 1.0)
    blend_out = np.clip((total - si) / min(0.7, total / 2), 0.0, 1.0)
    a = minimum_jerk(blend_in)
    b = minimum_jerk(blend_out)
    # heading is continuous (unwrapped), and so are the two constant corrections.
    yaw = heading + wrap_angle(yaw_start - heading[0]) * (1.0 - a) + wrap_angle(yaw_end - heading[-1]) * (1.0 - b)
    speed = np.interp(ti, t, v)
    return Walk(xy, yaw, speed)
