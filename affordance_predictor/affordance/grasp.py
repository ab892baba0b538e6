"""Graspability task: tensors, losses (Gaussian NLL, vMF NLL + distance MSE), the baseline."""

from __future__ import annotations

import torch
import torch.nn.functional as F

from ..data.history import grasp_inputs
from ..scene import Scene
from .dataset import Arrays
from .densities import gaussian_log_prob, vmf_log_prob
from .grasp_model import GraspNet, ObjectScorer

DISTANCE_WEIGHT = 100.0        # vMF: weight of the distance MSE (m^2) beside the direction NLL
WRIST = 4                      # index of the right wrist in the selected history points


def grasp_tensors(arrays: Arrays, scene: Scene) -> dict[str, torch.Tensor]:
    # The model inputs, built as online (``data.history.grasp_inputs``).
    x = grasp_inputs(arrays["hist"], arrays["objects"], arrays["otype"], len(scene.object_types),
                     arrays.data.get("gaze"), arrays.data.get("gaze_eyes"), arrays.data.get("gaze_on"))
    target = torch.from_numpy(arrays["target_object"])
    rows = torch.arange(len(target))
    objects, otypes = x["objects"], x["otypes"]                                     # (B, O, 3), (B, O, n)
    return {
        "hist": x["hist"],
        "object_pos": objects[rows, target],
        "otype": otypes[rows, target],
        "offset": torch.from_numpy(arrays["wrist"]) - objects[rows, target],          # wrist - object
        "objects": objects,
        "otypes": otypes,
        "target_object": target,
        "object_surface": torch.from_numpy(arrays["object_surface"])[rows, target],
        "tte": torch.from_numpy(arrays["tte"]),
        "gaze": x["gaze"], "gaze_eyes": x["gaze_eyes"], "gaze_on": x["gaze_on"],
    }


def _gaussian_nll(offset: torch.Tensor, out: dict) -> torch.Tensor:
    """Per-sample NLL of world offsets (B, 3) under a Gaussian head's output: the miss from its
    mean, in the frame of its standard deviations (``GraspNet.density_frame``)."""
    miss = GraspNet.density_frame(offset - out["mu"], out)
    return -gaussian_log_prob(miss, torch.zeros_like(miss), out["log_sigma"])


def grasp_loss(model: GraspNet, batch: dict):
    out = model(batch["hist"], batch["object_pos"], batch["otype"])
    if model.config.head == "gaussian":
        nll = _gaussian_nll(batch["offset"], out)
        return nll.mean(), {"nll": float(nll.detach().mean())}
    dist = torch.linalg.norm(batch["offset"], dim=-1)
    direction = batch["offset"] / dist.clamp_min(1e-6)[:, None]
    nll = -vmf_log_prob(direction, out["direction"], out["kappa"])
    mse = (out["distance"] - dist) ** 2
    return nll.mean() + DISTANCE_WEIGHT * mse.mean(), {"nll": float(nll.detach().mean())}


def object_loss(model: ObjectScorer, batch: dict):
    logits = model(batch["hist"], batch["objects"], batch["otypes"], batch.get("gaze"), batch.get("gaze_on"),
                   batch.get("gaze_eyes"))
    loss = F.cross_entropy(logits, batch["target_object"])
    return loss, {"ce": float(loss.detach())}


@torch.no_grad()
def predict_offset(model: GraspNet, batch: dict) -> tuple[torch.Tensor, dict]:
    model.eval()
    out = model(batch["hist"], batch["object_pos"], batch["otype"])
    return GraspNet.point(out), out


def grasp_nll(model: GraspNet, batch: dict) -> torch.Tensor:
    """Per-sample NLL of the model's own density (direction only for vMF)."""
    _, out = predict_offset(model, batch)
    if model.config.head == "gaussian":
        return _gaussian_nll(batch["offset"], out)
    dist = torch.linalg.norm(batch["offset"], dim=-1)
    return -vmf_log_prob(batch["offset"] / dist[:, None], out["direction"], out["kappa"])


class GraspBaseline:
    """The paper's baseline: the mean wrist distance per object type and surface, along the
    current object-to-wrist direction."""

    def __init__(self, train: dict):
        self.table: dict[tuple[int, int], float] = {}
        dist = torch.linalg.norm(train["offset"], dim=-1)
        otype = train["otype"].argmax(-1)
        for key in set(zip(otype.tolist(), train["object_surface"].tolist())):
            mask = (otype == key[0]) & (train["object_surface"] == key[1])
            self.table[key] = float(dist[mask].mean())
        self.fallback = float(dist.mean())

    def predict(self, batch: dict) -> torch.Tensor:
        wrist_now = batch["hist"][:, -1, WRIST]
        direction = F.normalize(wrist_now - batch["object_pos"], dim=-1)
        otype = batch["otype"].argmax(-1).tolist()
        surf = batch["object_surface"].tolist()
        d = torch.tensor([self.table.get((o, s), self.fallback) for o, s in zip(otype, surf)])
        return direction * d[:, None]


def build_grasp_model(kind: str, config: dict):
    from ..models import build_model

    if not kind.startswith("grasp"):
        raise ValueError(f"unknown model kind {kind!r}")
    return build_model(kind, config)


