"""Stance: where the person will stand when the hand reaches the goal.

The wrist goal alone bends one joint; the rest of the body follows only as far as the network
lets it. But most of the full-body error 1.5 s ahead is *where the body is*, not how the arm
is posed: people walk up to the furniture and stop in front of it, at reach distance, before
they put something down or pick it up. With the true base position at the end of the horizon
added to the true wrist goal, the body error of Table III at 1500 ms falls from 0.68 to 0.31 m
on placements (held-out people, measured with the fast solver).

``StanceNet`` regresses the base (pelvis) position x, y at contact, relative to the goal in
the person's heading frame, from what the time-to-contact model reads (the 1 s history seen
from the goal, whether an object is carried, the goal height) plus the footprint of the
furniture under the goal: the goal's position on it, its half extents and its orientation
relative to the heading. From that it can tell in front of which edge the person will stop,
and how far from it. Furniture with several levels (shelves) shares one footprint.

Training samples are every 0.1 s of the last ``LEAD_S`` before each grasp and placement of
the training people; the goal is the wrist at contact, jittered during training by about the
affordance models' error, and the label is taken relative to the jittered goal, so that a
predicted goal moves the stance with it.
"""

from __future__ import annotations

import json
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np
import torch
import torch.nn.functional as F
from torch import nn

from ..affordance.frames import history_dim, history_features
from ..affordance.place import select_history
from ..data.windows import SessionView
from ..scene.model import Scene
from ..training import TrainConfig, fit, load_trained, save_checkpoint
from .contact import (GOAL_JITTER_M, SAMPLE_EVERY, WRIST, goal_frame, sample_tensors, split_by_event,
                      training_views)
from .data import session_people

STANCE_EPOCHS = 40
LEAD_S = 2.0                 # samples from this long before a contact up to it
FOOTPRINT_MARGIN_M = 0.15    # a goal this far outside a footprint still belongs to it
FOOTPRINT_DIM = 7


@dataclass
class StanceConfig:
    steps: int = 10
    points: int = 5
    hidden: int = 128
    dropout: float = 0.1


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


class StanceNet(nn.Module):
    def __init__(self, config: StanceConfig):
        super().__init__()
        self.config = config
        h = config.hidden
        self.net = nn.Sequential(
            nn.Linear(history_dim(config.steps, config.points) + 2 + FOOTPRINT_DIM, h), nn.ReLU(),
            nn.Dropout(config.dropout), nn.Linear(h, h), nn.ReLU(), nn.Dropout(config.dropout), nn.Linear(h, 2))

    def forward(self, hist: torch.Tensor, goal: torch.Tensor, yaw: torch.Tensor, carrying: torch.Tensor,
                footprint: torch.Tensor) -> torch.Tensor:
        """hist (B, 10, 5, 3) world positions of the history points, goal (B, 3) world, yaw (B,)
        heading, carrying (B,) 0/1, footprint (B, 7) -> base x, y at contact (B, 2), world."""
        x = torch.cat([history_features(goal_frame(hist, goal, yaw)), carrying[:, None], goal[:, 2:3], footprint], 1)
        rel = self.net(x)                                   # heading frame, relative to the goal
        c, s = torch.cos(yaw), torch.sin(yaw)
        return goal[:, :2] + torch.stack([c * rel[:, 0] - s * rel[:, 1], s * rel[:, 0] + c * rel[:, 1]], 1)


@torch.no_grad()
def predict_stance(model: StanceNet, scene: Scene, links: np.ndarray, goal: np.ndarray, yaw: float,
                   carrying: bool) -> np.ndarray:
    """Base x, y (world) at contact, from a (20, L, 3) window of history links and a world goal."""
    hist = select_history(torch.from_numpy(np.asarray(links, dtype=np.float32)[None]), carried=False)
    g = np.asarray(goal, dtype=np.float32)[None]
    foot = torch.from_numpy(footprint_features(scene, g, np.array([yaw])))
    out = model.eval()(hist, torch.from_numpy(g), torch.tensor([float(yaw)]), torch.tensor([1.0 if carrying else 0.0]),
                       foot)
    return out[0].numpy().astype(float)


def stance_samples(view: SessionView, scene: Scene, every: int = SAMPLE_EVERY) -> dict[str, np.ndarray]:
    """Every ``every`` frames of the last ``LEAD_S`` before each contact: history, goal (wrist at
    contact), heading, carrying, base x, y at contact."""
    session = view.session
    lead = int(round(LEAD_S * 120))
    hist, goal, yaw, carrying, base, event_id = [], [], [], [], [], []
    for k, event in enumerate(view.events()):
        contact = event.frame
        for f in np.arange(max(0, contact - lead), contact + 1, every):
            win = view.window_frames(int(f))
            if win is None:
                continue
            hist.append(view.links[win])
            goal.append(view.links[contact, WRIST])
            yaw.append(session.q[f, 5])
            carrying.append(1.0 if event.kind == "place" else 0.0)
            base.append(session.q[contact, :2])
            event_id.append(k)
    if not hist:
        return {}
    hist_sel = select_history(torch.from_numpy(np.asarray(hist, dtype=np.float32)), carried=False).numpy()
    goal = np.asarray(goal, np.float32)
    yaw = np.asarray(yaw, np.float32)
    return {"hist": hist_sel, "goal": goal, "yaw": yaw, "carrying": np.asarray(carrying, np.float32),
            "base": np.asarray(base, np.float32), "event": np.asarray(event_id, np.int64)}


def load_stance_samples(data: Path, people) -> dict[int, dict[str, np.ndarray]]:
    return {person: stance_samples(view, scene) for person, view, scene in training_views(data, people)}


def stance_loss_for(scene: Scene):
    def stance_loss(model: StanceNet, batch: dict):
        goal = batch["goal"]
        foot = batch["footprint"]
        if model.training:
            goal = goal + GOAL_JITTER_M * torch.randn_like(goal)
            # The furniture under a jittered goal can change near an edge.
            foot = torch.from_numpy(footprint_features(scene, goal.numpy(), batch["yaw"].numpy()))
        pred = model(batch["hist"], goal, batch["yaw"], batch["carrying"], foot)
        err = pred - batch["base"]
        loss = F.smooth_l1_loss(pred, batch["base"], beta=0.05)
        return loss, {"mean error m": float(err.norm(dim=1).mean().detach())}

    return stance_loss


def _tensors(arrays: dict[str, np.ndarray], scene: Scene) -> dict[str, torch.Tensor]:
    t = sample_tensors(arrays)
    t["footprint"] = torch.from_numpy(footprint_features(scene, arrays["goal"], arrays["yaw"]))
    return t


@torch.no_grad()
def stance_errors(model: StanceNet, scene: Scene, arrays: dict[str, np.ndarray], jitter_m: float = 0.0,
                  seed: int = 0) -> dict[str, float]:
    """Mean distance (m) of the predicted base at contact from the true one, with the goal as
    given or moved by ``jitter_m`` per axis (about a predicted goal's error)."""
    model.eval()
    t = _tensors(arrays, scene)
    goal = t["goal"]
    if jitter_m:
        g = torch.Generator().manual_seed(seed)
        goal = goal + jitter_m * torch.randn(goal.shape, generator=g)
    foot = torch.from_numpy(footprint_features(scene, goal.numpy(), arrays["yaw"]))
    pred = model(t["hist"], goal, t["yaw"], t["carrying"], foot)
    d = (pred - t["base"]).norm(dim=1).numpy()
    return {"mean": float(d.mean()), "p90": float(np.percentile(d, 90))}


def train_stance(data: Path, out: Path, epochs: int = STANCE_EPOCHS, seed: int = 0, device: str = "cpu",
                 resume: bool = False, log=print) -> dict:
    from ..affordance.pipeline import dataset_scene

    scene = dataset_scene(data)
    train_people, _ = session_people(data)
    train, val = split_by_event(load_stance_samples(data, train_people), seed)
    log(f"stance: {len(train['base'])} training / {len(val['base'])} validation samples (people {train_people})")
    cfg = StanceConfig()
    torch.manual_seed(seed)
    model = StanceNet(cfg)
    out.mkdir(parents=True, exist_ok=True)
    path = out / "motion_stance.pt"
    tcfg = TrainConfig(epochs=epochs, batch_size=256, lr=1e-3, weight_decay=1e-4, seed=seed, device=device)
    result = fit(model, stance_loss_for(scene), _tensors(train, scene), _tensors(val, scene), tcfg,
                 checkpoint=path.with_name("motion_stance.state.pt"), kind="motion_stance",
                 model_config=asdict(cfg), resume=resume)
    save_checkpoint(path, "motion_stance", asdict(cfg), model.state_dict(), train_config=asdict(tcfg),
                    best_val=result["best_val"], history=result["history"])
    exact, jittered = stance_errors(model, scene, val), stance_errors(model, scene, val, GOAL_JITTER_M)
    log(f"  {path.name}: best validation loss {result['best_val']:.4f} in {result['seconds']:.0f} s; "
        f"base at contact off by {exact['mean']:.3f} m (p90 {exact['p90']:.3f}) with the true goal, "
        f"{jittered['mean']:.3f} m with the goal jittered by {GOAL_JITTER_M} m")
    (out / "stance_training.json").write_text(json.dumps({"seconds": result["seconds"], "epochs": epochs,
                                                         "validation": {"true goal": exact,
                                                                        "jittered goal": jittered}}, indent=1))
    return {"stance": result["seconds"]}


def load_stance(path: Path) -> StanceNet:
    return load_trained(path, "motion_stance", lambda config: StanceNet(StanceConfig(**config)))
