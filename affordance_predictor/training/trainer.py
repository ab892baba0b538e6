"""``fit``: mini-batch training of any module with a loss function, seeded and resumable.

The trainer knows nothing about the model: it gets ``loss_fn(model, batch) -> (loss, metrics)``
and dicts of tensors. Each epoch it writes a checkpoint (config, weights, optimizer state,
history, and the best weights by validation loss), so an interrupted run resumes.
"""

from __future__ import annotations

import math
import time
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Callable

import torch

from ..models.checkpoint import load_checkpoint, save_checkpoint


@dataclass
class TrainConfig:
    epochs: int = 40
    batch_size: int = 256
    lr: float = 1e-3
    weight_decay: float = 1e-5
    seed: int = 0
    device: str = "cpu"
    lr_min_ratio: float = 0.05        # cosine decay down to lr * ratio


def _batches(n: int, size: int, generator: torch.Generator):
    order = torch.randperm(n, generator=generator)
    for a in range(0, n, size):
        yield order[a:a + size]


def evaluate_loss(model, loss_fn, data: dict, batch_size: int = 1024) -> float:
    model.eval()
    n = len(next(iter(data.values())))
    total = 0.0
    with torch.no_grad():
        for a in range(0, n, batch_size):
            batch = {k: v[a:a + batch_size] for k, v in data.items()}
            loss, _ = loss_fn(model, batch)
            total += float(loss) * len(next(iter(batch.values())))
    return total / max(n, 1)


def fit(model: torch.nn.Module, loss_fn: Callable, train: dict, val: dict | None, cfg: TrainConfig,
        checkpoint: str | Path | None = None, kind: str = "model", model_config: dict | None = None,
        resume: bool = False, progress: bool = True, extra: dict | None = None) -> dict:
    """Train; returns {"history": [...], "best_val": float, "seconds": float}."""
    from tqdm import tqdm

    torch.manual_seed(cfg.seed)
    device = torch.device(cfg.device)
    model.to(device)
    train = {k: v.to(device) for k, v in train.items()}
    val = {k: v.to(device) for k, v in val.items()} if val else None
    params = [p for p in model.parameters() if p.requires_grad]
    opt = torch.optim.AdamW(params, lr=cfg.lr, weight_decay=cfg.weight_decay)
    sched = torch.optim.lr_scheduler.CosineAnnealingLR(opt, T_max=max(cfg.epochs, 1), eta_min=cfg.lr * cfg.lr_min_ratio)
    gen = torch.Generator().manual_seed(cfg.seed)
    history, start, best_val, best_state = [], 0, math.inf, None
    if resume and checkpoint and Path(checkpoint).is_file():
        ckpt = load_checkpoint(checkpoint, kind)
        model.load_state_dict(ckpt["state_dict"])
        opt.load_state_dict(ckpt["optimizer"])
        sched.load_state_dict(ckpt["scheduler"])
        gen.set_state(ckpt["generator"])
        history, start = ckpt["history"], ckpt["epoch"]
        best_val, best_state = ckpt.get("best_val", math.inf), ckpt.get("best_state_dict")
    n = len(next(iter(train.values())))
    t0 = time.perf_counter()
    bar = tqdm(range(start, cfg.epochs), desc=kind, unit="epoch", disable=not progress, initial=start,
               total=cfg.epochs)
    for epoch in bar:
        model.train()
        total, count = 0.0, 0
        for idx in _batches(n, cfg.batch_size, gen):
            batch = {k: v[idx] for k, v in train.items()}
            loss, _ = loss_fn(model, batch)
            opt.zero_grad(set_to_none=True)
            loss.backward()
            torch.nn.utils.clip_grad_norm_(params, 5.0)
            opt.step()
            total += float(loss.detach()) * len(idx)
            count += len(idx)
        sched.step()
        row = {"epoch": epoch + 1, "train_loss": total / max(count, 1)}
        if val:
            row["val_loss"] = evaluate_loss(model, loss_fn, val)
            if row["val_loss"] < best_val:
                best_val = row["val_loss"]
                best_state = {k: v.detach().cpu().clone() for k, v in model.state_dict().items()}
        history.append(row)
        bar.set_postfix({k: f"{v:.4f}" for k, v in row.items() if k != "epoch"})
        if checkpoint:
            save_checkpoint(checkpoint, kind, model_config or {}, model.state_dict(), optimizer=opt.state_dict(),
                            scheduler=sched.state_dict(), generator=gen.get_state(), epoch=epoch + 1,
                            history=history, train_config=asdict(cfg), best_val=best_val,
                            best_state_dict=best_state, **(extra or {}))
    if best_state is not None:
        model.load_state_dict(best_state)
    model.to("cpu")
    return {"history": history, "best_val": best_val, "seconds": time.perf_counter() - t0}
