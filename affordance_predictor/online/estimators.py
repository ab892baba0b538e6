"""Affordance estimators and the motion predictor as the nodes run them, one cycle at a time.

Inputs are numpy arrays (a 20 Hz joint window, object poses); outputs are numpy arrays
and plain dataclasses that the ROS layer turns into messages.
"""

from __future__ import annotations

import threading
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import torch
import torch.nn.functional as F

from ..affordance.dataset import others_table, surface_table
from ..affordance.densities import mdn_log_prob
from ..affordance.pipeline import load_model
from ..affordance.place import DEFAULT_MODEL_FILE, select_history
from ..body import HumanBody
from ..data.windows import HISTORY_LINKS
from ..motion.frames import point_to_local, point_to_world, reference, to_local, to_world
from ..motion.contact import goal_step, load_contact, time_to_contact
from ..motion.goal import ALPHA3, CONTROLS, ITERATIONS, GoalOptimizer
from ..motion.stance import load_stance, predict_stance
from ..motion.pipeline import load_vred
from ..scene import Scene, cell_centres, plane_features
from ..training import CheckpointError

WRIST = HISTORY_LINKS.index("rWrist")
CARRY_RADIUS_M = 0.35
#: A contact expected up to this long after the horizon still puts the goal on its last step:
#: the wrist is then nearly there (measured on the shipped bags, see the bag evaluation).
CONTACT_SLACK_S = 0.5


def require(models: Path, name: str) -> Path:
    path = Path(models) / name
    if not path.is_file():
        raise CheckpointError(f"model weights {path} not found; set the models_dir parameter to a folder with "
                              f"{name} (train with 'affordance-predictor train ...') or use the shipped weights")
    return path


def apply_scale(body: HumanBody, scale: dict[str, float]) -> bool:
    """Give ``body`` the segment lengths of ``scale`` (known names only); True if it changed."""
    known = {k: v for k, v in scale.items() if k in body.scale}
    if known and any(abs(body.scale[k] - v) > 1e-6 for k, v in known.items()):
        body.set_scale(known)
        return True
    return False


class Kinematics:
    """FK (Pinocchio) of the history links for 20 Hz windows; the body scale may change."""

    def __init__(self, body: HumanBody):
        self.body = body
        self._cache: tuple[float, np.ndarray] | None = None
        # Nodes of one process share this object from several threads; Pinocchio's data is not
        # thread-safe.
        self._lock = threading.Lock()

    def set_scale(self, scale: dict[str, float]) -> None:
        with self._lock:
            if apply_scale(self.body, scale):
                self._cache = None

    def links(self, q_window: np.ndarray, key: float | None = None) -> np.ndarray:
        """(T, 66) -> (T, L, 3); ``key`` (the newest stamp) lets nodes share one computation."""
        with self._lock:
            if key is not None and self._cache is not None and self._cache[0] == key:
                return self._cache[1]
            out = self.body.positions(q_window, HISTORY_LINKS)
            if key is not None:
                self._cache = (key, out)
            return out


def carried_object(scene: Scene, poses: dict[str, np.ndarray], wrist: np.ndarray) -> str | None:
    """The object held in the right hand: off every surface and close to the wrist."""
    best, best_d = None, CARRY_RADIUS_M
    for name, pose in poses.items():
        if scene.surface_of(pose, z_tol=0.03) is not None:
            continue
        d = float(np.linalg.norm(pose[:3] - wrist))
        if d < best_d:
            best, best_d = name, d
    return best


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


@dataclass
class PlaceEstimate:
    components: np.ndarray      # (S*K, 7): x, y, z, weight, sigma_u, sigma_v, surface
    goal: np.ndarray            # (3,) wrist goal p*
    place_point: np.ndarray     # (3,) expected object position on the most likely surface
    surface: int                # most likely surface
    surface_probs: np.ndarray   # (S,)
    heatmap: np.ndarray         # (H, W) density on the most likely surface, sums to 1
    heatmap_resolution: float   # m per cell


class PlaceEstimator:
    def __init__(self, scene: Scene, models: Path, model_name: str = DEFAULT_MODEL_FILE,
                 point: str = "expected"):
        self.scene = scene
        self.mdn = load_model(require(models, model_name))
        self.scorer = load_model(require(models, "place_surface.pt"))
        self.surfaces = torch.from_numpy(surface_table(scene))
        self.types = scene.object_types
        self.point = point
        self._planes_cache: tuple | None = None

    def _planes(self, poses: dict[str, np.ndarray], obj: str) -> tuple[torch.Tensor, torch.Tensor]:
        """Plane features and the other objects' footprints (``others_table``) of every surface
        without the carried object. They change only when another object moves (by 1 mm, or
        turns), so the last ones are reused."""
        key = (obj, tuple(sorted((n, *np.round(p, 3)) for n, p in poses.items() if n != obj)))
        if self._planes_cache is None or self._planes_cache[0] != key:
            planes = torch.from_numpy(np.stack([plane_features(self.scene, s, poses, exclude=obj)
                                                for s in self.scene.surfaces]))
            others = torch.from_numpy(np.stack([others_table(self.scene, s, poses, exclude=obj)
                                                for s in self.scene.surfaces]))
            self._planes_cache = (key, planes, others)
        return self._planes_cache[1], self._planes_cache[2]

    def warm_up(self, q: np.ndarray, links: np.ndarray, poses: dict[str, np.ndarray]) -> None:
        """One estimate on a synthetic window (``warm_up_window``); nothing of it is kept."""
        obj = self.scene.objects[0].body_name
        self.estimate(links, np.repeat(poses[obj][None], len(links), 0), poses, obj)
        self._planes_cache = None

    @torch.no_grad()
    def estimate(self, links: np.ndarray, carried_track: np.ndarray, poses: dict[str, np.ndarray], obj: str
                 ) -> PlaceEstimate:
        spec = self.scene.object(obj)
        n_s = len(self.scene.surfaces)
        hist = np.concatenate([links, carried_track[:, None, :3]], 1)[None]       # (1, 20, 15, 3)
        hist_t = select_history(torch.from_numpy(hist).float(), carried=True)
        otype = F.one_hot(torch.tensor([self.types.index(spec.type)]), len(self.types)).float()
        probs = torch.softmax(self.scorer(hist_t, otype, self.surfaces), -1)[0]  # (S,)
        planes, others = self._planes(poses, obj)
        radius = torch.full((n_s,), spec.footprint.bounding_radius)
        logits, mu, log_sigma = self.mdn(hist_t.expand(n_s, -1, -1, -1), otype.expand(n_s, -1), self.surfaces,
                                         planes, radius, others)
        w = torch.softmax(logits, -1) * probs[:, None]                             # (S, K)
        comps = []
        for s_idx, surface in enumerate(self.scene.surfaces):
            xyz = surface.to_world(mu[s_idx].numpy())
            sig = torch.exp(log_sigma[s_idx]).numpy()
            for k in range(mu.shape[1]):
                comps.append([*xyz[k], float(w[s_idx, k]), sig[k, 0], sig[k, 1], s_idx])
        best = int(probs.argmax())
        kw = torch.softmax(logits[best], -1)
        uv = (kw[:, None] * mu[best]).sum(0) if self.point == "expected" else mu[best, int(kw.argmax())]
        surface = self.scene.surfaces[best]
        place_point = surface.to_world(uv.numpy())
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
        self.net = load_model(require(models, f"grasp_{head}.pt"))
        self.scorer = load_model(require(models, "grasp_object.pt"))
        self.types = scene.object_types
        self.head = head

    def warm_up(self, q: np.ndarray, links: np.ndarray, poses: dict[str, np.ndarray]) -> None:
        """One estimate on a synthetic window (``warm_up_window``)."""
        self.estimate(links, poses)

    @torch.no_grad()
    def estimate(self, links: np.ndarray, poses: dict[str, np.ndarray]) -> GraspEstimate:
        names = [o.body_name for o in self.scene.objects if o.body_name in poses]
        objs = torch.from_numpy(np.stack([poses[n][:3] for n in names])).float()          # (O, 3)
        otype = F.one_hot(torch.tensor([self.types.index(self.scene.object(n).type) for n in names]),
                          len(self.types)).float()
        hist = select_history(torch.from_numpy(links[None]).float(), carried=False)       # (1, 10, 5, 3)
        weights = torch.softmax(self.scorer(hist, objs[None], otype[None]), -1)[0]
        out = self.net(hist.expand(len(names), -1, -1, -1), objs, otype)
        points = objs + type(self.net).point(out)
        if self.head == "gaussian":
            params = torch.exp(out["log_sigma"]).mean(-1, keepdim=True)
        else:
            params = torch.cat([out["direction"], out["kappa"][:, None], out["distance"][:, None]], -1)
        best = int(weights.argmax())
        return GraspEstimate(points.numpy(), params.numpy(), weights.numpy(), names, points[best].numpy())


@dataclass
class Prediction:
    future: np.ndarray          # (30, 66) world states
    conditioned: bool
    goal_step: int | None       # horizon step (1..30) the goal was put on, None if unconditioned
    objective: float
    iterations: int
    seconds: float
    cut: bool = False           # the optimiser's time budget ended its updates early


class MotionPredictor:
    """History in, goal-optimised 1.5 s trajectory out; warm-starts from the previous delta.

    The goal goes on the horizon step where the time-to-contact model expects the hand to
    reach it; a contact later than the horizon (plus ``contact_slack_s``) leaves the
    network's prediction unconditioned.
    """

    def __init__(self, body: HumanBody, models: Path, alpha1: float, alpha2: float, iterations: int = ITERATIONS,
                 contact_slack_s: float = CONTACT_SLACK_S, controls: str = CONTROLS, alpha3: float = ALPHA3,
                 scene=None):
        self.vred = load_vred(require(models, "motion_vred.pt"))
        self.contact = load_contact(require(models, "motion_contact.pt"))
        self.contact_slack_s = contact_slack_s
        self.body = body
        self.optimizer = GoalOptimizer(self.vred, body, alpha1, alpha2, controls, alpha3)
        #: The stance model needs the furniture: without a scene the goal is the wrist alone.
        self.scene = scene
        self.stance_model = load_stance(require(models, "motion_stance.pt")) if scene is not None else None
        self.iterations = iterations
        #: Real-time budget of one goal solve (s); None (offline, the default) for no limit.
        self.budget_s: float | None = None
        self._delta: torch.Tensor | None = None

    def warm_up(self, q: np.ndarray, links: np.ndarray, poses: dict[str, np.ndarray]) -> None:
        """A conditioned and an unconditioned cycle on a synthetic window (``warm_up_window``);
        the warm start is cleared afterwards."""
        goal = links[-1, WRIST] + np.array([0.3, 0.0, 0.0])
        self.time_to_contact(links, q, goal, carrying=False)
        stance = self.stance(links, q, goal, carrying=False)
        for _ in range(2):      # TorchScript optimises a function on its second call
            self.step(q, goal, self.optimizer.horizon, stance)
            self.step(q, None)
        self._delta = None

    def rebuild(self, alpha1: float, alpha2: float, controls: str = CONTROLS, alpha3: float = ALPHA3) -> None:
        self.optimizer = GoalOptimizer(self.vred, self.body, alpha1, alpha2, controls, alpha3)

    def stance(self, links: np.ndarray, q_window: np.ndarray, goal_world: np.ndarray, carrying: bool
               ) -> np.ndarray | None:
        """Where the base (x, y, world) will be when the hand reaches ``goal_world``; None without
        a scene or with the stance term off (alpha3 = 0)."""
        if self.stance_model is None or self.optimizer.alpha3 == 0:
            return None
        return predict_stance(self.stance_model, self.scene, links, goal_world, q_window[-1, 5], carrying)

    def time_to_contact(self, links: np.ndarray, q_window: np.ndarray, goal_world: np.ndarray,
                        carrying: bool) -> float:
        """Expected seconds until the right wrist reaches ``goal_world`` (capped at the model's cap)."""
        return time_to_contact(self.contact, links, goal_world, q_window[-1, 5], carrying)

    def goal_step(self, tau_s: float) -> int | None:
        """The horizon step (1..T) for a contact ``tau_s`` ahead, or None (see ``contact.goal_step``)."""
        return goal_step(tau_s, self.optimizer.horizon, self.contact_slack_s)

    def step(self, q_window: np.ndarray, goal_world: np.ndarray | None, goal_step: int | None = None,
             stance_world: np.ndarray | None = None) -> Prediction:
        """One cycle; ``goal_step`` (1..T, default T) is the step the goal applies to, and
        ``stance_world`` (base x, y at that step, from ``stance``) the base's target there."""
        ref = reference(q_window[-1:])
        hist = torch.from_numpy(to_local(q_window[None], ref)[0]).float()
        if goal_world is None:
            t0 = time.perf_counter()
            future = self.optimizer.predict(hist).numpy()
            self._delta = None
            return Prediction(to_world(future[None], ref)[0], False, None, 0.0, 0, time.perf_counter() - t0)
        goal = point_to_local(torch.from_numpy(np.asarray(goal_world, dtype=np.float32)[None]),
                              torch.from_numpy(ref).float())[0]
        warm = None
        if self._delta is not None:
            # The previous controls, one step on (the last step repeated).
            warm = torch.cat([self._delta[1:], self._delta[-1:]])
        step = self.optimizer.horizon if goal_step is None else goal_step
        stance = None
        if stance_world is not None and self.optimizer.alpha3 > 0:
            b = np.array([[stance_world[0], stance_world[1], 0.0]], dtype=np.float32)
            stance = point_to_local(torch.from_numpy(b), torch.from_numpy(ref).float())[0, :2]
        res = self.optimizer.solve_fast(hist, goal, warm, self.iterations, step=step, budget_s=self.budget_s,
                                        stance=stance)
        self._delta = res.delta
        return Prediction(to_world(res.future.numpy()[None], ref)[0], True, step, res.objective, res.iterations,
                          res.seconds, res.cut)


__all__ = ["CheckpointError", "GraspEstimator", "apply_scale", "Kinematics", "MotionPredictor", "PlaceEstimator",
           "carried_object", "point_to_world", "warm_up_window"]
