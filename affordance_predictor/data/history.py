"""The history window every model reads, and one input builder per model.

A window is 1 s of history at 20 Hz (20 steps, every 6th 120 Hz mocap frame) ending at the
newest sample. Training (``data.windows``, ``affordance.dataset``, ``motion.contact``,
``motion.stance``), the evaluations and the online cycle (``online.cycle``) all turn a window
into model inputs through the builders below, so the tensors a model sees online are the ones
it was trained on (``test/test_inputs.py`` checks it).
"""

from __future__ import annotations

from typing import Mapping

import numpy as np
import torch
import torch.nn.functional as F

from ..scene import GRID, Scene, objects_on, plane_features, valid_mask

MOCAP_HZ = 120                # frames per second of the recordings and bags
RATE_HZ = 20.0                # the cycle rate of the nodes and the models' step
STEP_S = 1.0 / RATE_HZ        # 0.05 s between two steps of a window or a prediction
STEP = 6                      # 120 Hz frames per 20 Hz step
HISTORY = 20                  # steps of history (1 s)
HORIZON = 30                  # steps of prediction (1.5 s)

#: Links whose positions make up the skeleton part of a history window.
HISTORY_LINKS = ("pelvis", "torso", "head", "eyes", "lShoulder", "rShoulder", "lElbow", "rElbow",
                 "lWrist", "rWrist", "lKnee", "rKnee", "lAnkle", "rAnkle")
#: Index of the right wrist (the hand that grasps and places) in ``HISTORY_LINKS``.
WRIST = HISTORY_LINKS.index("rWrist")
#: Index of the carried object in a placeability window (after the skeleton links).
CARRIED = len(HISTORY_LINKS)
# History the models read: 10 steps (every 0.1 s over 1 s) of pelvis, head, eyes, right
# shoulder, right wrist and (place only) the carried object, out of the window's 20 x 15.
POINTS = (0, 2, 3, 5, WRIST)
STRIDE = 2
MAX_OTHERS = 12               # objects on one surface the placeability model sees
#: Steps of eye-gaze history (2 s at 20 Hz): the gaze lands on a landmark well before the
#: contact and may be on the path at the moment, so the gaze models look further back.
GAZE_HISTORY = 40


def select_history(hist: torch.Tensor, carried: bool) -> torch.Tensor:
    """(B, 20, P, 3) window -> (B, 10, 5 or 6, 3) model input."""
    points = list(POINTS) + ([CARRIED] if carried else [])
    return hist[:, STRIDE - 1::STRIDE][:, :, points].contiguous()


def window_times(newest: float, steps: int = HISTORY, dt: float = STEP_S) -> np.ndarray:
    """The sample times of a window that ends at ``newest``: (steps,)."""
    return newest - dt * np.arange(steps - 1, -1, -1)


def gaze_inputs(gaze: np.ndarray | None, eyes: np.ndarray | None, gaze_on: np.ndarray | None, batch: int
                ) -> dict[str, torch.Tensor]:
    """Gaze windows (B, 40, 3) of unit world directions, the eyes at the same times (B, 40, 3)
    and their presence (B,) -> the models' ``gaze`` and ``gaze_eyes`` (B, 20, 3), every
    ``STRIDE``-th step ending at the newest, and ``gaze_on`` (B,); without gaze, zeros (the
    models then ignore it)."""
    steps = GAZE_HISTORY // STRIDE
    if gaze is None:
        return {"gaze": torch.zeros(batch, steps, 3), "gaze_eyes": torch.zeros(batch, steps, 3),
                "gaze_on": torch.zeros(batch)}
    g = torch.as_tensor(np.asarray(gaze, np.float32))[:, STRIDE - 1::STRIDE].contiguous()
    e = torch.as_tensor(np.asarray(eyes, np.float32))[:, STRIDE - 1::STRIDE].contiguous()
    on = torch.ones(batch) if gaze_on is None else torch.as_tensor(np.asarray(gaze_on, np.float32))
    return {"gaze": g, "gaze_eyes": e, "gaze_on": on}


def one_hot_types(type_index, n_types: int) -> torch.Tensor:
    return F.one_hot(torch.as_tensor(np.asarray(type_index), dtype=torch.int64), n_types).float()


# ---------------------------------------------------------------------- scene tables
def surface_table(scene: Scene) -> np.ndarray:
    """(S, 7): centre x, y, yaw, height, size u, size v, is_table."""
    return np.array([[s.center[0], s.center[1], s.yaw, s.height, s.size[0], s.size[1], float(s.kind == "table")]
                     for s in scene.surfaces], dtype=np.float32)


def others_table(scene: Scene, surface, poses, exclude: str | None = None) -> np.ndarray:
    """(MAX_OTHERS, 3): u, v, footprint radius of the objects on a surface (radius 0 pads)."""
    others = np.zeros((MAX_OTHERS, 3), dtype=np.float32)
    for k, fp in enumerate(objects_on(scene, surface, poses, exclude=exclude)[:MAX_OTHERS]):
        others[k] = (fp.uv[0], fp.uv[1], fp.spec.footprint.bounding_radius)
    return others


# ---------------------------------------------------------------------- placeability
#: Spacing of the grid on which ``free_share`` tries the carried object (m).
FREE_STEP_M = 0.04


def free_share(scene: Scene, surface, spec, poses) -> float:
    """The share of ``surface`` (the centres of a ``FREE_STEP_M`` grid) where the object ``spec``
    would fit now, clear of the edges and of the other objects on it: people put things where
    there is room, so a full shelf level is rarely the target (the surface head reads it)."""
    su, sv = surface.size
    u = np.arange(-su / 2 + FREE_STEP_M / 2, su / 2, FREE_STEP_M)
    v = np.arange(-sv / 2 + FREE_STEP_M / 2, sv / 2, FREE_STEP_M)
    grid = np.stack(np.meshgrid(u, v), -1).reshape(-1, 2)
    return float(valid_mask(scene, surface, spec, poses, grid).mean()) if len(grid) else 0.0


def place_history(links: np.ndarray, carried: np.ndarray) -> np.ndarray:
    """(20, L, 3) links and (20, >=3) carried-object track -> (20, L + 1, 3) float32 window."""
    return np.concatenate([np.asarray(links, np.float32), np.asarray(carried, np.float32)[:, None, :3]], 1)


def place_surface_row(scene: Scene, poses: Mapping[str, np.ndarray], obj: str, surface_index: int,
                      plane: bool = True) -> dict:
    """What the placeability model knows of surface ``surface_index`` for the carried object
    ``obj``: its plane features, the other objects on it, the object's type and size. It
    changes only when another object moves, so the online cycle keeps it between ticks.
    ``plane=False`` leaves the plane maps zero, for a model that reads none (they are most of
    the cost)."""
    surface = scene.surfaces[surface_index]
    spec = scene.object(obj)
    return {"otype": scene.object_types.index(spec.type), "surface": surface_index,
            "plane": (plane_features(scene, surface, poses, exclude=obj) if plane
                      else np.zeros((4, GRID, GRID), np.float32)),
            "others": others_table(scene, surface, poses, exclude=obj),
            "radius": np.float32(spec.footprint.bounding_radius),
            "free": np.float32(free_share(scene, surface, spec, poses))}


def place_row(scene: Scene, links: np.ndarray, carried: np.ndarray, poses: Mapping[str, np.ndarray], obj: str,
              surface_index: int) -> dict:
    """One placeability sample as arrays: the window of the carried object ``obj`` and
    ``place_surface_row`` of surface ``surface_index``."""
    return {"hist": place_history(links, carried), **place_surface_row(scene, poses, obj, surface_index)}


def place_hist_input(hist: np.ndarray) -> torch.Tensor:
    """Stacked ``place_history`` windows (B, 20, L + 1, 3) -> the models' history (B, 10, 6, 3)."""
    return select_history(torch.as_tensor(np.asarray(hist, np.float32)), carried=True)


def place_inputs(rows: Mapping[str, np.ndarray], scene: Scene) -> dict[str, torch.Tensor]:
    """Stacked ``place_row`` arrays (B, ...) -> the tensors of ``PlaceMDN`` and ``SurfaceScorer``."""
    surfaces = torch.from_numpy(surface_table(scene))
    idx = torch.as_tensor(np.asarray(rows["surface"]), dtype=torch.int64)
    return {**gaze_inputs(rows.get("gaze"), rows.get("gaze_eyes"), rows.get("gaze_on"), len(idx)),
            "hist": place_hist_input(rows["hist"]),
            "otype": one_hot_types(rows["otype"], len(scene.object_types)),
            "surface": surfaces[idx], "surface_idx": idx,
            "plane": torch.as_tensor(np.asarray(rows["plane"], np.float32)),
            "radius": torch.as_tensor(np.asarray(rows["radius"], np.float32)),
            "others": torch.as_tensor(np.asarray(rows["others"], np.float32)),
            "free": torch.as_tensor(np.asarray(rows["free"], np.float32))}


def stack_rows(rows: list[dict]) -> dict[str, np.ndarray]:
    return {k: np.stack([np.asarray(r[k]) for r in rows]) for k in rows[0]}


# ---------------------------------------------------------------------- graspability
def grasp_inputs(links: np.ndarray, objects: np.ndarray, otype: np.ndarray, n_types: int,
                 gaze: np.ndarray | None = None, gaze_eyes: np.ndarray | None = None,
                 gaze_on: np.ndarray | None = None) -> dict[str, torch.Tensor]:
    """Windows (B, 20, L, 3), object positions (B, O, 3), type indices (B, O) and optionally
    gaze windows (``gaze_inputs``) -> the tensors of ``GraspNet`` / ``ObjectScorer``: hist
    (B, 10, 5, 3), objects, otypes (B, O, n), gaze, gaze_eyes, gaze_on."""
    return {**gaze_inputs(gaze, gaze_eyes, gaze_on, len(np.asarray(links))),
            "hist": select_history(torch.as_tensor(np.asarray(links, np.float32)), carried=False),
            "objects": torch.as_tensor(np.asarray(objects, np.float32)),
            "otypes": one_hot_types(otype, n_types)}


# ---------------------------------------------------------------------- time to contact, stance
FOOTPRINT_MARGIN_M = 0.15    # a goal this far outside a footprint still belongs to it
FOOTPRINT_DIM = 7


def footprint_features(scene: Scene, goal: np.ndarray, yaw: np.ndarray) -> np.ndarray:
    """(N, 3) world goals, (N,) headings -> (N, 7): the goal on the footprint of the furniture
    under it (u, v in m), the footprint's half extents, the cosine and sine of its yaw relative
    to the heading, and 1; all zeros where no furniture is under the goal.

    The furniture is the surface whose footprint (grown by ``FOOTPRINT_MARGIN_M``) holds the
    goal's x, y and whose top is nearest below the goal (levels of a shelf share the footprint)."""
    goal = np.atleast_2d(np.asarray(goal, dtype=float))
    yaw = np.broadcast_to(np.asarray(yaw, dtype=float), goal.shape[:1])
    out = np.zeros((len(goal), FOOTPRINT_DIM), np.float32)
    best_gap = np.full(len(goal), np.inf)
    for s in scene.surfaces:
        uv = s.to_surface(goal[:, :2])
        gap = np.abs(goal[:, 2] - s.height)
        take = (s.edge_sdf(uv) <= FOOTPRINT_MARGIN_M) & (gap < best_gap)
        if not take.any():
            continue
        best_gap[take] = gap[take]
        rel = s.yaw - yaw[take]
        out[take] = np.stack([uv[take, 0], uv[take, 1], np.full(take.sum(), s.size[0] / 2),
                              np.full(take.sum(), s.size[1] / 2), np.cos(rel), np.sin(rel), np.ones(take.sum())], 1)
    return out


def footprint_tables(scenes: list[Scene]) -> np.ndarray:
    """(R, S, 7) the surfaces of several rooms for ``room_footprint_features``: centre x, y, yaw,
    height, size u, size v, and 1 (0 pads rooms with fewer surfaces)."""
    width = max(len(sc.surfaces) for sc in scenes)
    out = np.zeros((len(scenes), width, 7))
    for r, sc in enumerate(scenes):
        for k, s in enumerate(sc.surfaces):
            out[r, k] = (s.center[0], s.center[1], s.yaw, s.height, s.size[0], s.size[1], 1.0)
    return out


def room_footprint_features(tables: np.ndarray, room: np.ndarray, goal: np.ndarray, yaw: np.ndarray) -> np.ndarray:
    """``footprint_features`` of each goal in its own room, in one pass: ``tables`` from
    ``footprint_tables``, ``room`` (N,) its index per goal (or one index for all), goals (N, 3),
    headings (N,)."""
    goal = np.atleast_2d(np.asarray(goal, dtype=float))
    t = tables[np.broadcast_to(np.asarray(room), goal.shape[:1])]                   # (N, S, 7)
    c, sn = np.cos(t[..., 2]), np.sin(t[..., 2])
    dx, dy = goal[:, None, 0] - t[..., 0], goal[:, None, 1] - t[..., 1]
    uv = np.stack([c * dx + sn * dy, -sn * dx + c * dy], -1)                         # (N, S, 2)
    d = np.abs(uv) - t[..., 4:6] / 2.0
    sdf = np.linalg.norm(np.maximum(d, 0.0), axis=-1) + np.minimum(d.max(-1), 0.0)
    gap = np.where((sdf <= FOOTPRINT_MARGIN_M) & (t[..., 6] > 0), np.abs(goal[:, None, 2] - t[..., 3]), np.inf)
    best = gap.argmin(-1)                                        # the first of equal gaps, as the loop
    rows = np.arange(len(goal))
    found = np.isfinite(gap[rows, best])
    rel = t[rows, best, 2] - np.asarray(yaw, dtype=float)
    out = np.stack([uv[rows, best, 0], uv[rows, best, 1], t[rows, best, 4] / 2, t[rows, best, 5] / 2,
                    np.cos(rel), np.sin(rel), np.ones(len(goal))], 1)
    return np.where(found[:, None], out, 0.0).astype(np.float32)


def cue_inputs(links: np.ndarray, goal: np.ndarray, yaw: np.ndarray, carrying: np.ndarray,
               scene: Scene | None = None) -> dict[str, torch.Tensor]:
    """Windows (B, 20, L, 3), world goals (B, 3), headings (B,) and carrying flags (B,) -> the
    tensors of ``ContactTimeNet``; with ``scene`` also the goal's ``footprint`` (``StanceNet``)."""
    goal = np.asarray(goal, np.float32)
    yaw = np.asarray(yaw, np.float32)
    out = {"hist": select_history(torch.as_tensor(np.asarray(links, np.float32)), carried=False),
           "goal": torch.from_numpy(goal), "yaw": torch.from_numpy(yaw),
           "carrying": torch.as_tensor(np.asarray(carrying, np.float32))}
    if scene is not None:
        # The vectorised form of ``footprint_features`` (the same numbers, test_rooms).
        out["footprint"] = torch.from_numpy(room_footprint_features(footprint_tables([scene]), 0, goal, yaw))
    return out


# ---------------------------------------------------------------------- path
#: Horizon steps (1-based) whose base the path model corrects (``motion.path_model``).
PATH_STEPS = (10, 20, 30)
#: Base coordinates of the motion state: x, y, yaw.
PATH_BASE = (0, 1, 5)
#: The base's coordinates at the start of a pose (x, y, z and three rotations): all of a pose the
#: path model reads (``path_inputs``), ``PATH_BASE`` among them.
PATH_BASE_COLUMNS = 6


def _in_heading(c, s, dx, dy) -> list:
    """A world offset (dx, dy) in the frame of a heading with cosine ``c`` and sine ``s``
    (numpy or torch): the two rotated components."""
    return [c * dx + s * dy, -s * dx + c * dy]


def local_surfaces(tables: np.ndarray, ref: np.ndarray) -> np.ndarray:
    """Surface tables (B, S, 7) (``surface_table`` rows) seen from references (B, 3) = x, y,
    yaw -> (B, S, 8): centre x, y in the reference frame, cosine and sine of the surface's yaw
    relative to the heading, size u, v, height, is_table."""
    c, s = np.cos(ref[:, 2])[:, None], np.sin(ref[:, 2])[:, None]
    dx, dy = tables[..., 0] - ref[:, 0:1], tables[..., 1] - ref[:, 1:2]
    rel = tables[..., 2] - ref[:, 2:3]
    return np.stack([*_in_heading(c, s, dx, dy), np.cos(rel), np.sin(rel), tables[..., 4], tables[..., 5],
                     tables[..., 3], tables[..., 6]], -1).astype(np.float32)


def path_inputs(hist_local: np.ndarray, vred_local: np.ndarray, ref: np.ndarray, scene: Scene | None = None,
                gaze: np.ndarray | None = None, gaze_eyes: np.ndarray | None = None,
                gaze_on: np.ndarray | None = None, tables: np.ndarray | None = None,
                mask: np.ndarray | None = None) -> dict[str, torch.Tensor]:
    """Local histories (B, 20, 66), VRED's local predictions (B, 30, 66) (or their first
    ``PATH_BASE_COLUMNS`` columns: all that is read of them), their references
    (B, 3), the room (``scene``, or per-sample surface ``tables`` (B, S, 7) with ``mask`` (B, S)
    for rooms of several sizes) and the gaze windows (B, 40, 3) with the eyes -> the tensors
    of ``PathNet``: hist (B, 20, 6), vred (B, 3, 3), gaze (B, 20, 6) (directions and eyes in the
    reference frame, every ``STRIDE``-th step), gaze_on (B,), surfaces (B, S, 8), mask (B, S)."""
    ref = np.asarray(ref, dtype=np.float64)
    b = len(ref)
    if tables is None:
        tables = np.broadcast_to(surface_table(scene)[None], (b, len(scene.surfaces), 7))
        mask = np.ones((b, len(scene.surfaces)), bool)
    g = gaze_inputs(gaze, gaze_eyes, gaze_on, b)
    c = torch.from_numpy(np.cos(ref[:, 2])).float()[:, None]
    s = torch.from_numpy(np.sin(ref[:, 2])).float()[:, None]
    d, e = g["gaze"], g["gaze_eyes"]
    ex = e[..., 0] - torch.from_numpy(ref[:, 0:1]).float()
    ey = e[..., 1] - torch.from_numpy(ref[:, 1:2]).float()
    on = g["gaze_on"][:, None, None]
    local = torch.stack([*_in_heading(c, s, d[..., 0], d[..., 1]), d[..., 2], *_in_heading(c, s, ex, ey), e[..., 2]],
                        -1) * on
    steps = np.asarray(PATH_STEPS) - 1
    return {"hist": torch.as_tensor(np.asarray(hist_local, np.float32)[:, :, :PATH_BASE_COLUMNS]),
            "vred": torch.as_tensor(np.asarray(vred_local, np.float32)[:, steps][:, :, PATH_BASE]),
            "gaze": local, "gaze_on": g["gaze_on"],
            "surfaces": torch.from_numpy(local_surfaces(np.asarray(tables, np.float64), ref)),
            "mask": torch.as_tensor(np.asarray(mask, bool))}
