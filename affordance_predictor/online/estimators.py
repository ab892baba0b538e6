"""The affordance estimators as the nodes run them, one window at a time.

Inputs are numpy arrays (a 20 Hz window of history links, object poses); outputs are numpy
arrays and plain dataclasses that the ROS layer turns into messages. Model inputs come from
the builders of ``data.history``, the ones training uses.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import torch

from ..affordance.densities import mdn_log_prob
from ..affordance.grasp_model import OBJECT_GAZE_FILE
from ..affordance.place_model import DEFAULT_MODEL_FILE, PLACE_GAZE_FILE, SURFACE_GAZE_FILE
from ..body import HumanBody
from ..data.history import (GAZE_HISTORY, HISTORY_LINKS, WRIST, gaze_inputs, grasp_inputs, place_hist_input,
                            place_history, place_inputs, place_surface_row, stack_rows)
from ..models import CheckpointError, load_model, require
from ..scene import Scene, cell_centres, valid_mask

CARRY_RADIUS_M = 0.35
#: How far above a surface an object counts as standing on it, for the carried object.
CARRY_Z_TOL_M = 0.03
#: A track moves when it moved more than ``MOVING_M`` over its last ``MOVING_STEPS`` steps (20 Hz)
#: and more than ``STOPPING_M`` over the last one (the generated object tracks jitter by 0.8 mm,
#: sigma; an object put down is still at the next tick; 5 mm is the evaluation's rest, too).
MOVING_M = 0.01
MOVING_STEPS = 5
STOPPING_M = 0.005
#: A standing object that moved less than this, and turned less than ``TURNED_RAD``, since the
#: placeability rows were made leaves them as they are (the generated object tracks jitter by
#: 0.8 mm, sigma).
MOVED_M = 0.005
TURNED_RAD = np.deg2rad(2.0)
#: How the published place point is made (``PlaceEstimator``, the place node's point_estimate).
POINT_ESTIMATES = ("expected", "surface", "mode")
#: Spacing of the points searched for the nearest free spot when the place point is taken (m).
FREE_SPOT_STEP_M = 0.02


def _moved(made: tuple[str, dict[str, np.ndarray]], obj: str, others: dict[str, np.ndarray]) -> bool:
    """Whether the rows made for ``made`` (carried object, the others' poses) are out of date."""
    made_obj, made_others = made
    if made_obj != obj or made_others.keys() != others.keys():
        return True
    for name, pose in others.items():
        old = made_others[name]
        if np.linalg.norm(pose[:3] - old[:3]) > MOVED_M:
            return True
        # Angle between two unit quaternions: 2 acos |<q1, q2>|.
        if 2.0 * np.arccos(min(1.0, abs(float(np.dot(pose[3:7], old[3:7]))))) > TURNED_RAD:
            return True
    return False


def optional_model(models: Path, name: str, kind: str):
    """The checkpoint ``name`` of the models folder, or None where the folder has none."""
    path = Path(models) / name
    return load_model(path, kind) if path.is_file() else None


def for_gaze(plain, with_gaze, has_gaze: bool):
    """The model for a window: ``with_gaze`` (the one that reads the eye gaze) where the window
    has gaze and the models folder has such a model, else ``plain``."""
    return with_gaze if has_gaze and with_gaze is not None else plain


def _head_logits(plain, with_gaze, gaze: np.ndarray | None, gaze_eyes: np.ndarray | None, *inputs, **more
                 ) -> torch.Tensor:
    """A candidate head's logits on ``inputs`` (and keywords ``more``): from ``with_gaze`` (the
    head that reads the eye gaze) where the window has gaze (40, 3) and there is such a head,
    else from ``plain`` (``for_gaze``)."""
    head = for_gaze(plain, with_gaze, gaze is not None)
    if head is plain:
        return plain(*inputs, **more)
    g = gaze_inputs(gaze[None], gaze_eyes[None], None, 1)
    return with_gaze(*inputs, g["gaze"], g["gaze_on"], g["gaze_eyes"], **more)


def _clamped(surface, radius: float, uv: np.ndarray) -> np.ndarray | None:
    """The point of ``surface`` nearest to ``uv`` whose distance from every edge is at least
    ``radius`` (u, v), or None where the surface is too small for that."""
    half = np.asarray(surface.size, dtype=float) / 2.0 - radius - 1e-9
    if (half < 0.0).any():
        return None
    return np.clip(np.asarray(uv, dtype=float), -half, half)


def _free_spot(scene: Scene, surface, spec, uv: np.ndarray, poses: dict[str, np.ndarray]) -> np.ndarray | None:
    """The point of ``surface`` nearest to ``uv`` where the object ``spec`` fits (``valid_mask``),
    or None where it fits nowhere: ``uv`` itself, else the point nearest to it clear of the
    edges when nothing stands there, else the nearest point of a ``FREE_SPOT_STEP_M`` grid."""
    inner = _clamped(surface, spec.footprint.bounding_radius, uv)
    if inner is not None and valid_mask(scene, surface, spec, poses, inner[None])[0]:
        return uv if np.array_equal(inner, uv) else inner.astype(uv.dtype)
    su, sv = surface.size
    u = np.arange(-su / 2 + FREE_SPOT_STEP_M / 2, su / 2, FREE_SPOT_STEP_M)
    v = np.arange(-sv / 2 + FREE_SPOT_STEP_M / 2, sv / 2, FREE_SPOT_STEP_M)
    grid = np.stack(np.meshgrid(u, v), -1).reshape(-1, 2)
    ok = grid[valid_mask(scene, surface, spec, poses, grid)]
    if not len(ok):
        return None
    return ok[int(np.argmin(((ok - uv) ** 2).sum(-1)))].astype(uv.dtype)


def nearest_free_spot(scene: Scene, surface, obj: str, uv: np.ndarray, poses: dict[str, np.ndarray]) -> np.ndarray:
    """``uv`` when the object ``obj`` fits there (``valid_mask``), else the nearest point where
    it fits (``_free_spot``; ``uv`` itself where it fits nowhere). Of the points where the object
    can stand, the nearest to the expected point has the least expected squared error."""
    uv = np.asarray(uv)
    spot = _free_spot(scene, surface, scene.object(obj), uv, poses)
    return uv if spot is None else spot


def nearest_spot(scene: Scene, obj: str, xy: np.ndarray, poses: dict[str, np.ndarray], probs: np.ndarray
                 ) -> tuple[int, np.ndarray]:
    """The surface and the point (u, v) on it where ``obj`` can stand that is nearest to the world
    point ``xy`` (x, y; ``_free_spot`` on every surface). Of surfaces that offer a point
    as near (within ``FREE_SPOT_STEP_M``, as the levels of a shelf do), the most likely by
    ``probs`` (S,). With ``xy`` the mixture's mean over all surfaces this point has the least
    expected squared error (x, y) of all points where the object can stand: E||p - y||^2 =
    ||p - E y||^2 + E||y - E y||^2."""
    spec = scene.object(obj)
    xy = np.asarray(xy, dtype=float)
    # No point of a surface is nearer than its point nearest to xy clear of its edges: search the
    # surfaces in that order, and stop once that bound is beyond the nearest point found.
    bounds = []
    for i, surface in enumerate(scene.surfaces):
        inner = _clamped(surface, spec.footprint.bounding_radius, surface.to_surface(xy))
        if inner is not None:
            bounds.append((float(np.linalg.norm(surface.to_world(inner)[:2] - xy)), i))
    found = []
    for bound, i in sorted(bounds):
        if found and bound > min(f[0] for f in found) + FREE_SPOT_STEP_M:
            break
        surface = scene.surfaces[i]
        uv = _free_spot(scene, surface, spec, surface.to_surface(xy), poses)
        if uv is not None:
            found.append((float(np.linalg.norm(surface.to_world(uv)[:2] - xy)), i, uv))
    if not found:
        best = int(np.argmax(probs))
        return best, scene.surfaces[best].to_surface(xy)
    nearest = min(f[0] for f in found)
    _, best, uv = max((f for f in found if f[0] <= nearest + FREE_SPOT_STEP_M), key=lambda f: probs[f[1]])
    return best, uv


def carried_object(scene: Scene, poses: dict[str, np.ndarray], wrist: np.ndarray,
                   track: Callable[[str], np.ndarray | None] | None = None) -> str | None:
    """The object held in the right hand: close to the wrist, and off every surface; or, where
    ``track`` gives an object's recent poses ((N, >=3) at 20 Hz, oldest first; ``Window.track``),
    at a surface's height but moving (``_moving``) after it was off every surface within the
    track: slid onto a shelf level, a carried object stays within a board's height for up to a
    second before it stands. A standing object the hand reaches past, has just let go of, or
    starts to slide off its level is not held (yet): it has not left the surface."""
    near = []
    for name, pose in poses.items():
        d = float(np.linalg.norm(pose[:3] - wrist))
        if d < CARRY_RADIUS_M:
            near.append((d, name))
    # The nearest first (equal distances in the poses' order): only objects near the hand are
    # looked up on the surfaces.
    for _, name in sorted(near, key=lambda e: e[0]):
        if scene.surface_of(poses[name], z_tol=CARRY_Z_TOL_M) is None:
            return name
        positions = None if track is None else track(name)
        if _moving(positions) and any(scene.surface_of(p, z_tol=CARRY_Z_TOL_M) is None for p in positions[::2]):
            return name
    return None


def _moving(positions: np.ndarray | None) -> bool:
    """Whether a track is moving: more than ``MOVING_M`` from its newest point over its last
    ``MOVING_STEPS`` steps, and more than ``STOPPING_M`` over its last one. False without a
    track."""
    if positions is None:
        return False
    recent = np.asarray(positions, dtype=np.float64)[-MOVING_STEPS - 1:, :3]
    d2 = np.sum((recent - recent[-1]) ** 2, axis=1)
    return float(d2.max()) > MOVING_M ** 2 and float(d2[-2]) > STOPPING_M ** 2


def warm_up_window(scene: Scene, body: HumanBody) -> tuple[np.ndarray, np.ndarray, dict[str, np.ndarray]]:
    """A synthetic input for a start-up cycle: the neutral body standing 0.5 m in front of the
    first surface for 1 s, and every object upright at a surface centre. Running each model
    once on it at start-up allocates what the first real cycle would (so that cycle is not
    slow and the process's memory does not jump when data arrives)."""
    first = scene.surfaces[0]
    q = np.repeat(body.neutral()[None], 20, 0)
    centre = first.to_world(np.zeros((1, 2)))[0]
    q[:, 0], q[:, 1] = centre[0] - 0.5 - first.size[0] / 2, centre[1]
    links = body.positions(q, HISTORY_LINKS)
    poses = {}
    for i, o in enumerate(scene.objects):
        s = scene.surfaces[i % len(scene.surfaces)]
        xy = s.to_world(np.zeros((1, 2)))[0]
        poses[o.body_name] = np.array([xy[0], xy[1], s.height, 0.0, 0.0, 0.0, 1.0])
    return q, links, poses


def warm_up_gaze(scene: Scene, links: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """A synthetic gaze window for the start-up cycle of the models that read the gaze: 2 s of
    the newest eyes of ``links`` (``warm_up_window``) looking at the first surface's centre."""
    eyes = np.asarray(links[-1, HISTORY_LINKS.index("eyes")], dtype=np.float64)
    first = scene.surfaces[0]
    to = np.array([*first.to_world(np.zeros(2))[:2], first.height]) - eyes
    n = GAZE_HISTORY
    return np.repeat((to / np.linalg.norm(to))[None], n, 0), np.repeat(eyes[None], n, 0)


@dataclass
class PlaceEstimate:
    components: np.ndarray      # (S*K, 7): x, y, z, weight, sigma_u, sigma_v, surface
    goal: np.ndarray            # (3,) wrist goal p*
    place_point: np.ndarray     # (3,) where the object will stand: by default the nearest point where it
                                #      can stand to the mixture's mean over all surfaces (``nearest_spot``)
    surface: int                # the surface of the place point: the most likely one, unless the point
                                #      nearest to the mean over all surfaces lies on another
    surface_probs: np.ndarray   # (S,)
    heatmap: np.ndarray         # (H, W) density on that surface, sums to 1
    heatmap_resolution: float   # m per cell


class PlaceEstimator:
    def __init__(self, scene: Scene, models: Path, model_name: str = DEFAULT_MODEL_FILE,
                 point: str = "expected"):
        if point not in POINT_ESTIMATES:
            raise ValueError(f"point must be one of {POINT_ESTIMATES}, not {point!r}")
        self.scene = scene
        self.mdn = load_model(require(models, model_name), "place_mdn")
        #: The MDN for windows with eye gaze (``PLACE_GAZE_FILE``), where the models folder has one.
        self.gaze_mdn = optional_model(models, PLACE_GAZE_FILE, "place_mdn")
        self.scorer = load_model(require(models, "place_surface.pt"), "place_surface")
        #: The surface head for windows with eye gaze, where the models folder has one.
        self.gaze_scorer = optional_model(models, SURFACE_GAZE_FILE, "place_surface")
        self.point = point
        self._rows_cache: tuple | None = None

    def inputs(self, links: np.ndarray, carried_track: np.ndarray, poses: dict[str, np.ndarray], obj: str
               ) -> dict[str, torch.Tensor]:
        """The model inputs for every surface (one row each): ``data.history.place_inputs``.
        What it knows of the surfaces (``place_surface_row``) changes only when another object
        moves, so those tensors are kept and only the history is new. They are made again when
        the carried object changes, an object appears or goes, or one moves by more than
        ``MOVED_M`` or turns by more than ``TURNED_RAD`` from where it was when they were made
        (tracking noise of a standing object must not remake them every tick). Plane maps are
        made only for a model that reads them."""
        hist = np.repeat(place_history(links, carried_track)[None], len(self.scene.surfaces), 0)
        others = {n: np.asarray(p, np.float64) for n, p in poses.items() if n != obj}
        if self._rows_cache is None or _moved(self._rows_cache[0], obj, others):
            maps = any(m is not None and m.config.plane != "none" for m in (self.mdn, self.gaze_mdn))
            rows = [place_surface_row(self.scene, poses, obj, i, plane=maps)
                    for i in range(len(self.scene.surfaces))]
            self._rows_cache = ((obj, others), place_inputs({"hist": hist, **stack_rows(rows)}, self.scene))
            return dict(self._rows_cache[1])
        return {**self._rows_cache[1], "hist": place_hist_input(hist)}

    def warm_up(self, q: np.ndarray, links: np.ndarray, poses: dict[str, np.ndarray]) -> None:
        """One estimate on a synthetic window (``warm_up_window``), and one with a synthetic gaze
        where there are models that read it (``warm_up_gaze``); nothing of them is kept."""
        obj = self.scene.objects[0].body_name
        track = np.repeat(poses[obj][None], len(links), 0)
        self.estimate(links, track, poses, obj)
        if self.gaze_mdn is not None or self.gaze_scorer is not None:
            self.estimate(links, track, poses, obj, *warm_up_gaze(self.scene, links))
        self._rows_cache = None

    @torch.no_grad()
    def estimate(self, links: np.ndarray, carried_track: np.ndarray, poses: dict[str, np.ndarray], obj: str,
                 gaze: np.ndarray | None = None, gaze_eyes: np.ndarray | None = None,
                 context: tuple[int, int] = (-1, -1)) -> PlaceEstimate:
        """The estimate; ``gaze`` and ``gaze_eyes`` (40, 3), the window's eye gaze, when there is
        a gaze stream; ``context``: the surface the object was picked up from and that of the
        last placement (indices, -1: not known; ``online.cycle.TaskContext``)."""
        x = self.inputs(links, carried_track, poses, obj)                          # one row per surface
        logits_s = _head_logits(self.scorer, self.gaze_scorer, gaze, gaze_eyes, x["hist"][:1], x["otype"][:1],
                                x["surface"], free=x["free"][None],
                                context=torch.tensor([context], dtype=torch.int64))
        probs = torch.softmax(logits_s, -1)[0]                                     # (S,)
        mdn = for_gaze(self.mdn, self.gaze_mdn, gaze is not None)
        g = {}
        if gaze is not None and mdn.config.gaze:
            # The window's gaze for every surface's row.
            one = gaze_inputs(gaze[None], gaze_eyes[None], None, 1)
            n = len(x["hist"])
            g = {"gaze": one["gaze"].expand(n, -1, -1), "gaze_on": one["gaze_on"].expand(n),
                 "gaze_eyes": one["gaze_eyes"].expand(n, -1, -1)}
        logits, mu, log_sigma = mdn(x["hist"], x["otype"], x["surface"], x["plane"], x["radius"], x["others"], **g)
        w = torch.softmax(logits, -1) * probs[:, None]                             # (S, K)
        comps = []
        for s_idx, surface in enumerate(self.scene.surfaces):
            xyz = surface.to_world(mu[s_idx].numpy())
            sig = torch.exp(log_sigma[s_idx]).numpy()
            for k in range(mu.shape[1]):
                comps.append([*xyz[k], float(w[s_idx, k]), sig[k, 0], sig[k, 1], s_idx])
        if self.point == "expected":
            # Over all surfaces: the mixture's mean (x, y), moved to the nearest spot where the
            # object can stand (``nearest_spot``).
            kw = torch.softmax(logits, -1)                                          # (S, K)
            means = (kw[..., None] * mu).sum(1).numpy()                             # (S, 2) per surface u, v
            xy = np.array([sf.to_world(means[i])[:2] for i, sf in enumerate(self.scene.surfaces)])
            best, uv = nearest_spot(self.scene, obj, (probs.numpy()[:, None] * xy).sum(0), poses, probs.numpy())
        else:
            best = int(probs.argmax())
            kw = torch.softmax(logits[best], -1)
            uv = (mu[best, int(kw.argmax())] if self.point == "mode" else (kw[:, None] * mu[best]).sum(0)).numpy()
            uv = nearest_free_spot(self.scene, self.scene.surfaces[best], obj, uv, poses)
        surface = self.scene.surfaces[best]
        place_point = surface.to_world(uv)
        # The wrist goal: where the wrist is when the carried object stands at the place point.
        goal = place_point + (links[-1, WRIST] - carried_track[-1, :3])
        grid = cell_centres(surface, 24)
        pts = torch.from_numpy(grid.reshape(-1, 2)).float()
        dens = torch.exp(mdn_log_prob(pts, logits[best:best + 1].expand(len(pts), -1),
                                      mu[best:best + 1].expand(len(pts), -1, -1),
                                      log_sigma[best:best + 1].expand(len(pts), -1, -1))).numpy()
        heat = (dens / max(dens.sum(), 1e-12)).reshape(24, 24)
        return PlaceEstimate(np.asarray(comps, dtype=np.float32), goal, place_point, best, probs.numpy(), heat,
                             surface.size[0] / 24)


@dataclass
class GraspEstimate:
    points: np.ndarray          # (O, 3) predicted wrist point per object (world)
    params: np.ndarray          # (O, 5) dir_x dir_y dir_z kappa distance (vMF) or (O, 1) sigma (Gaussian)
    weights: np.ndarray         # (O,) probability that each object is grasped next
    objects: list[str]
    goal: np.ndarray            # (3,)


class GraspEstimator:
    def __init__(self, scene: Scene, models: Path, head: str = "gaussian"):
        self.scene = scene
        self.net = load_model(require(models, f"grasp_{head}.pt"), "grasp_net")
        self.scorer = load_model(require(models, "grasp_object.pt"), "grasp_object")
        #: The object head for windows with eye gaze, where the models folder has one.
        self.gaze_scorer = optional_model(models, OBJECT_GAZE_FILE, "grasp_object")
        self.types = scene.object_types
        self.head = head

    def warm_up(self, q: np.ndarray, links: np.ndarray, poses: dict[str, np.ndarray]) -> None:
        """One estimate on a synthetic window (``warm_up_window``), and one with a synthetic gaze
        where there is an object head that reads it (``warm_up_gaze``)."""
        self.estimate(links, poses)
        if self.gaze_scorer is not None:
            self.estimate(links, poses, *warm_up_gaze(self.scene, links))

    def inputs(self, links: np.ndarray, poses: dict[str, np.ndarray]) -> tuple[list[str], dict[str, torch.Tensor]]:
        """The objects in view and the model inputs (``data.history.grasp_inputs``), batch of one."""
        names = [o.body_name for o in self.scene.objects if o.body_name in poses]
        objs = np.stack([poses[n][:3] for n in names])[None]                            # (1, O, 3)
        otype = np.array([[self.types.index(self.scene.object(n).type) for n in names]])
        return names, grasp_inputs(np.asarray(links)[None], objs, otype, len(self.types))

    @torch.no_grad()
    def estimate(self, links: np.ndarray, poses: dict[str, np.ndarray], gaze: np.ndarray | None = None,
                 gaze_eyes: np.ndarray | None = None) -> GraspEstimate:
        """The estimate; ``gaze`` and ``gaze_eyes`` (40, 3), the window's eye gaze, when there is
        a gaze stream."""
        names, x = self.inputs(links, poses)
        logits = _head_logits(self.scorer, self.gaze_scorer, gaze, gaze_eyes, x["hist"], x["objects"], x["otypes"])
        weights = torch.softmax(logits, -1)[0]
        objs, otype = x["objects"][0], x["otypes"][0]                                   # (O, 3), (O, n)
        out = self.net(x["hist"].expand(len(names), -1, -1, -1), objs, otype)
        points = objs + type(self.net).point(out)
        if self.head == "gaussian":
            params = torch.exp(out["log_sigma"]).mean(-1, keepdim=True)
        else:
            params = torch.cat([out["direction"], out["kappa"][:, None], out["distance"][:, None]], -1)
        best = int(weights.argmax())
        return GraspEstimate(points.numpy(), params.numpy(), weights.numpy(), names, points[best].numpy())


__all__ = ["CheckpointError", "GraspEstimate", "GraspEstimator", "PlaceEstimate", "PlaceEstimator",
           "carried_object", "warm_up_window"]
