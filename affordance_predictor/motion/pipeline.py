"""Training of the VRED motion model on the training people."""

from __future__ import annotations

import json
from dataclasses import asdict
from pathlib import Path

import numpy as np
import torch

from ..training import TrainConfig, fit, save_checkpoint
from .data import HISTORY, load_20hz, session_people, windows
from ..models import load_vred  # noqa: F401 (the loader, for the training and evaluation callers)
from .model import VRED, VREDConfig

MOTION_EPOCHS = 12
# VRED's seed, chosen on validation loss: seeds 0, 1, 2, 3 gave 0.5065, 0.5014, 0.5058, 0.5009.
MOTION_SEED = 3


def motion_loss(model: VRED, batch: dict):
    hist, fut = batch["window"][:, :HISTORY], batch["window"][:, HISTORY:]
    pred = model(hist)
    err = (pred - fut) / model.pos_std
    loss = (err ** 2).mean()
    return loss, {"mse": float(loss.detach())}


def train_motion(data: Path, out: Path, epochs: int = MOTION_EPOCHS, seed: int = MOTION_SEED, device: str = "cpu",
                 resume: bool = False, log=print) -> dict:
    train_people, _ = session_people(data)
    q = load_20hz(data, train_people)
    tr, va = [], []
    for person, traj in q.items():
        cut = int(len(traj) * 0.9)             # the last 10 % of each session validates
        tr.append(windows(traj, 4, 0, cut))
        va.append(windows(traj, 8, cut))
    train = torch.from_numpy(np.concatenate(tr)).float()
    val = torch.from_numpy(np.concatenate(va)).float()
    cfg = VREDConfig()
    torch.manual_seed(seed)               # before the build, so the initial weights are seeded too
    model = VRED(cfg)
    hist = train[:, :HISTORY].reshape(-1, cfg.state)
    vel = torch.diff(train, dim=1).reshape(-1, cfg.state)
    model.set_normalisation(hist.mean(0), hist.std(0), vel.std(0))
    log(f"motion: {len(train)} training / {len(val)} validation windows (people {train_people})")
    out.mkdir(parents=True, exist_ok=True)
    path = out / "motion_vred.pt"
    tcfg = TrainConfig(epochs=epochs, batch_size=128, lr=1e-3, weight_decay=0.0, seed=seed, device=device)
    result = fit(model, motion_loss, {"window": train}, {"window": val}, tcfg,
                 checkpoint=path.with_name("motion_vred.state.pt"), kind="motion_vred", model_config=asdict(cfg),
                 resume=resume)
    save_checkpoint(path, "motion_vred", asdict(cfg), model.state_dict(), train_config=asdict(tcfg),
                    best_val=result["best_val"], history=result["history"])
    log(f"  {path.name}: best validation loss {result['best_val']:.5f} in {result['seconds']:.0f} s")
    (out / "motion_training.json").write_text(json.dumps({"seconds": result["seconds"], "epochs": epochs}, indent=1))
    return {"vred": result["seconds"]}

