"""Placeability task: tensors, losses, the heuristic baseline, validity and predictions."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import torch
import torch.nn.functional as F

from ..data.history import CARRIED, POINTS, STRIDE, place_inputs, select_history, surface_table  # noqa: F401
from ..scene import Scene, cell_centres
from .dataset import Arrays
from .densities import bilinear_sample, mdn_log_prob, mdn_mean, mdn_mode_kernel
from .place_model import DEFAULT_MODEL_FILE, DEFAULT_VARIANT, MapAutoencoder, PlaceConfig, PlaceMDN, SurfaceScorer  # noqa: F401

PENALTY_WEIGHT = 20.0
VALID_MARGIN_M = 0.0
VARIANTS = {
    "mlp": PlaceConfig(plane="none"),
    "conv": PlaceConfig(plane="conv"),
    "conv_penalty": PlaceConfig(plane="conv", penalty=PENALTY_WEIGHT),
    "transfer": PlaceConfig(plane="transfer"),
    "transfer_penalty": PlaceConfig(plane="transfer", penalty=PENALTY_WEIGHT),
    # Beyond the paper: kernel means kept off the objects already on the surface. (Seen turned
    # to the person, ``PlaceConfig.frame``, the shipped variant on twenty-four rooms was better in
    # Table I in every held-out room, and worse for the published point on the bags: README.)
    "transfer_penalty_free": PlaceConfig(plane="transfer", penalty=PENALTY_WEIGHT, free_space=True),
    "mlp_penalty_free": PlaceConfig(plane="none", penalty=PENALTY_WEIGHT, free_space=True),
    # Beyond the paper: also where the eye gaze meets the surface (``frames.place_gaze_features``).
    "mlp_penalty_free_gaze": PlaceConfig(plane="none", penalty=PENALTY_WEIGHT, free_space=True, gaze=True),
    # Beyond the paper: also the objects already on the surface, read as a set
    # (``PlaceConfig.others_set``), and the kernel means as offsets from the point of the surface
    # nearest to the carried object (``PlaceConfig.anchor``); with and without the gaze. Better in
    # Table I in every room and for the published point on most bags, not shipped: docs/rooms.md.
    "mlp_objects": PlaceConfig(plane="none", penalty=PENALTY_WEIGHT, free_space=True, others_set=True,
                               anchor="on_surface"),
    "mlp_objects_gaze": PlaceConfig(plane="none", penalty=PENALTY_WEIGHT, free_space=True, others_set=True,
                                    anchor="on_surface", gaze=True),
}


def variant_config(name: str, n_types: int) -> PlaceConfig:
    if name not in VARIANTS:
        raise ValueError(f"unknown placeability variant {name!r}; choose from {list(VARIANTS)}")
    return replace(VARIANTS[name], n_types=n_types)


def place_tensors(arrays: Arrays, scene: Scene) -> dict[str, torch.Tensor]:
    """The model inputs (``data.history.place_inputs``, as online) plus the targets."""
    return {**place_inputs(arrays.data, scene), "target": torch.from_numpy(arrays["target"]),
            "tte": torch.from_numpy(arrays["tte"]), "free_all": torch.from_numpy(arrays["free_all"]),
            "context": torch.from_numpy(np.stack([arrays["came_from"], arrays["last_placed"]], 1).astype(np.int64))}


def valid(uv: torch.Tensor, batch: dict, margin: float = VALID_MARGIN_M) -> torch.Tensor:
    """Whether the object fits at surface points uv (B, 2) or (B, K, 2): inside, clear of others."""
    squeeze = uv.dim() == 2
    uv = uv[:, None] if squeeze else uv
    r = batch["radius"][:, None]
    half = batch["surface"][:, None, 4:6] / 2.0
    inside = ((uv.abs() <= half - r[..., None]).all(-1))
    others = batch["others"]                                                  # (B, M, 3)
    d = torch.linalg.norm(uv[:, :, None, :] - others[:, None, :, :2], dim=-1)  # (B, K, M)
    clear = ((d >= r[..., None] + others[:, None, :, 2] + margin) | (others[:, None, :, 2] <= 0)).all(-1)
    ok = inside & clear
    return ok[:, 0] if squeeze else ok


def sdf_penalty(logits, mu, batch) -> torch.Tensor:
    """Sum over kernels of weight x how far the kernel mean lies inside an invalid region (m)."""
    sdf = bilinear_sample(batch["plane"][:, 3], mu, batch["surface"][:, 4:6])          # (B, K)
    violation = F.relu(batch["radius"][:, None] - sdf)
    return (torch.softmax(logits, -1) * violation).sum(-1)


def mdn_loss(model: PlaceMDN, batch: dict):
    logits, mu, log_sigma = model(batch["hist"], batch["otype"], batch["surface"], batch["plane"], batch["radius"],
                                  batch["others"], batch.get("gaze"), batch.get("gaze_on"), batch.get("gaze_eyes"))
    nll = -mdn_log_prob(batch["target"], logits, mu, log_sigma)
    loss = nll.mean()
    if model.config.penalty > 0:
        loss = loss + model.config.penalty * sdf_penalty(logits, mu, batch).mean()
    return loss, {"nll": float(nll.detach().mean())}


def occupancy_after(batch: dict, grid: int = 24) -> torch.Tensor:
    """Occupancy map with the object added at its true place: (B, H, W)."""
    b = len(batch["target"])
    su, sv = batch["surface"][:, 4], batch["surface"][:, 5]
    t = (torch.arange(grid, dtype=torch.float32) + 0.5) / grid - 0.5
    u = t[None, None, :] * su[:, None, None]
    v = t[None, :, None] * sv[:, None, None]
    d2 = (u - batch["target"][:, 0, None, None]) ** 2 + (v - batch["target"][:, 1, None, None]) ** 2
    disk = (d2 < batch["radius"][:, None, None] ** 2).float()
    return torch.maximum(batch["plane"][:, 0], disk.expand(b, grid, grid))


def ae_loss(model: MapAutoencoder, batch: dict):
    pred = model(batch["plane"], batch["otype"])
    loss = F.mse_loss(pred, occupancy_after(batch))
    return loss, {"mse": float(loss.detach())}


def candidate_surfaces(tensors: dict, scene: Scene) -> dict:
    """``tensors`` with each window's candidate surfaces: the table of its room, "surfaces"
    (B, S, 7), the room left on each, "surface_free" (B, S, from "free_all"), and
    "surface_mask" (B, S), all true (``pad_candidates`` pads rooms to one width)."""
    table = torch.from_numpy(surface_table(scene))
    b = len(tensors["surface_idx"])
    rest = {k: v for k, v in tensors.items() if k != "free_all"}
    return {**rest, "surfaces": table[None].expand(b, -1, -1), "surface_free": tensors["free_all"],
            "surface_mask": torch.ones(b, len(table), dtype=torch.bool)}


def pad_candidates(parts: list[dict]) -> list[dict]:
    """Windows of rooms with different numbers of surfaces, padded to the widest: a padded
    candidate repeats the room's first surface and is masked out."""
    width = max(p["surfaces"].shape[1] for p in parts)
    out = []
    for p in parts:
        b, s = p["surface_mask"].shape
        if s < width:
            p = {**p, "surfaces": torch.cat([p["surfaces"], p["surfaces"][:, :1].expand(b, width - s, 7)], 1),
                 "surface_free": torch.cat([p["surface_free"], torch.zeros(b, width - s)], 1),
                 "surface_mask": torch.cat([p["surface_mask"], torch.zeros(b, width - s, dtype=torch.bool)], 1)}
        out.append(p)
    return out


def surface_loss(model: SurfaceScorer, batch: dict):
    """Cross-entropy of the true surface among each window's own candidates (``candidate_surfaces``)."""
    logits = model(batch["hist"], batch["otype"], batch["surfaces"], batch.get("gaze"), batch.get("gaze_on"),
                   batch.get("gaze_eyes"), mask=batch["surface_mask"], free=batch.get("surface_free"),
                   context=batch.get("context"))
    loss = F.cross_entropy(logits, batch["surface_idx"])
    return loss, {"ce": float(loss.detach())}


@torch.no_grad()
def predict(model: PlaceMDN, batch: dict, batch_size: int = 2048) -> dict[str, torch.Tensor]:
    model.eval()
    outs = {"logits": [], "mu": [], "log_sigma": []}
    n = len(batch["target"])
    for a in range(0, n, batch_size):
        sl = {k: v[a:a + batch_size] for k, v in batch.items()}
        logits, mu, log_sigma = model(sl["hist"], sl["otype"], sl["surface"], sl["plane"], sl["radius"],
                                      sl["others"], sl.get("gaze"), sl.get("gaze_on"), sl.get("gaze_eyes"))
        outs["logits"].append(logits)
        outs["mu"].append(mu)
        outs["log_sigma"].append(log_sigma)
    out = {k: torch.cat(v) for k, v in outs.items()}
    out["mean"] = mdn_mean(out["logits"], out["mu"])
    out["mode"] = mdn_mode_kernel(out["logits"], out["mu"])
    out["nll"] = -mdn_log_prob(batch["target"], out["logits"], out["mu"], out["log_sigma"])
    return out


def heuristic_baseline(batch: dict, scene: Scene, resolution: int = 48) -> torch.Tensor:
    """The paper's baseline: the valid point of the surface closest to the person (pelvis)."""
    from .frames import to_surface_frame

    pelvis = to_surface_frame(batch["hist"][:, -1, 0], batch["surface"])[:, :2]           # (B, 2)
    out = torch.empty_like(pelvis)
    for s_idx in batch["surface_idx"].unique().tolist():
        rows = (batch["surface_idx"] == s_idx).nonzero()[:, 0]
        surface = scene.surfaces[s_idx]
        cand = torch.from_numpy(cell_centres(surface, resolution).reshape(-1, 2)).float()   # (C, 2)
        for a in range(0, len(rows), 256):
            r = rows[a:a + 256]
            sub = {k: batch[k][r] for k in ("radius", "surface", "others")}
            ok = valid(cand[None].expand(len(r), -1, -1), sub)                             # (b, C)
            d = torch.linalg.norm(cand[None] - pelvis[r][:, None], dim=-1)
            d = torch.where(ok, d, torch.full_like(d, float("inf")))
            best = d.argmin(-1)
            out[r] = cand[best]
    return out


def build_place_model(kind: str, config: dict):
    from ..models import build_model

    if not kind.startswith("place"):
        raise ValueError(f"unknown model kind {kind!r}")
    return build_model(kind, config)


def squared_error(pred: torch.Tensor, target: torch.Tensor) -> torch.Tensor:
    return ((pred - target) ** 2).sum(-1)
