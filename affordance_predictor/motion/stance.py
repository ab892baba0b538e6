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
from dataclasses import asdict
from pathlib import Path

import numpy as np
import torch
import torch.nn.functional as F

from ..data.history import WRIST, cue_inputs, footprint_features, footprint_tables, room_footprint_features
from ..data.windows import SessionView
from ..scene.model import Scene
from ..training import TrainConfig, fit, save_checkpoint
from .contact import GOAL_JITTER_M, SAMPLE_EVERY, sample_tensors, split_by_event, training_views
from .data import dataset_people, session_people
from ..models import load_stance  # noqa: F401 (the loader, for the training and evaluation callers)
from .stance_model import StanceConfig, StanceNet, predict_stance  # noqa: F401

STANCE_EPOCHS = 40
LEAD_S = 2.0                 # samples from this long before a contact up to it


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
    x = cue_inputs(np.asarray(hist), np.asarray(goal), np.asarray(yaw), np.asarray(carrying))
    return {**{k: v.numpy() for k, v in x.items()}, "base": np.asarray(base, np.float32),
            "event": np.asarray(event_id, np.int64)}


def load_stance_samples(data: Path, people) -> dict[int, dict[str, np.ndarray]]:
    return {person: stance_samples(view, scene) for person, view, scene in training_views(data, people)}


def _footprints(scene: Scene | list[Scene], room, goal: np.ndarray, yaw: np.ndarray) -> np.ndarray:
    """``footprint_features`` of each sample in its room: ``scene`` one room (``room`` 0) or a
    list of rooms that ``room`` (N,) indexes."""
    return room_footprint_features(footprint_tables(scene if isinstance(scene, list) else [scene]), room, goal, yaw)


def stance_loss_for(scene: Scene | list[Scene]):
    """The loss; with a list of scenes each batch carries "room", the index of each sample's scene."""
    tables = footprint_tables(scene if isinstance(scene, list) else [scene])

    def stance_loss(model: StanceNet, batch: dict):
        goal = batch["goal"]
        foot = batch["footprint"]
        if model.training:
            goal = goal + GOAL_JITTER_M * torch.randn_like(goal)
            # The furniture under a jittered goal can change near an edge.
            room = batch["room"].numpy() if "room" in batch else 0
            foot = torch.from_numpy(room_footprint_features(tables, room, goal.numpy(), batch["yaw"].numpy()))
        pred = model(batch["hist"], goal, batch["yaw"], batch["carrying"], foot)
        err = pred - batch["base"]
        loss = F.smooth_l1_loss(pred, batch["base"], beta=0.05)
        return loss, {"mean error m": float(err.norm(dim=1).mean().detach())}

    return stance_loss


def _tensors(arrays: dict[str, np.ndarray], scene: Scene | list[Scene]) -> dict[str, torch.Tensor]:
    t = sample_tensors(arrays)                    # with "room" where the samples come from several rooms
    t["footprint"] = torch.from_numpy(_footprints(scene, arrays.get("room", 0), arrays["goal"], arrays["yaw"]))
    return t


@torch.no_grad()
def stance_errors(model: StanceNet, scene: Scene | list[Scene], arrays: dict[str, np.ndarray], jitter_m: float = 0.0,
                  seed: int = 0) -> dict[str, float]:
    """Mean distance (m) of the predicted base at contact from the true one, with the goal as
    given or moved by ``jitter_m`` per axis (about a predicted goal's error)."""
    model.eval()
    t = _tensors(arrays, scene)
    goal = t["goal"]
    if jitter_m:
        g = torch.Generator().manual_seed(seed)
        goal = goal + jitter_m * torch.randn(goal.shape, generator=g)
    foot = torch.from_numpy(_footprints(scene, arrays.get("room", 0), goal.numpy(), arrays["yaw"]))
    pred = model(t["hist"], goal, t["yaw"], t["carrying"], foot)
    d = (pred - t["base"]).norm(dim=1).numpy()
    return {"mean": float(d.mean()), "p90": float(np.percentile(d, 90))}


def train_stance(data: Path, out: Path, epochs: int = STANCE_EPOCHS, seed: int = 0, device: str = "cpu",
                 resume: bool = False, log=print, rooms=()) -> dict:
    """The stance model on the training people of ``data`` and on every person of the dataset
    folders ``rooms`` (other rooms, each sample with its own room's furniture)."""
    from ..affordance.pipeline import dataset_scene

    scene = dataset_scene(data)
    train_people, _ = session_people(data)
    samples = load_stance_samples(data, train_people)
    if rooms:
        scenes = [scene] + [dataset_scene(Path(folder)) for folder in rooms]
        for arrays in samples.values():
            arrays["room"] = np.zeros(len(arrays["base"]), np.int64)
        for k, folder in enumerate(rooms, start=1):
            for p, arrays in load_stance_samples(Path(folder), dataset_people(Path(folder))).items():
                if arrays:
                    samples[1000 * k + p] = {**arrays, "room": np.full(len(arrays["base"]), k, np.int64)}
        scene = scenes
    train, val = split_by_event(samples, seed)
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


__all__ = ["StanceConfig", "StanceNet", "footprint_features", "load_stance", "predict_stance", "stance_samples",
           "train_stance"]
