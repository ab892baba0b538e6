"""Checkpoints that carry their config: {kind, config, state_dict, ...}, loaded with
``torch.load(weights_only=True)`` so a file can never run code."""

from __future__ import annotations

from pathlib import Path
from typing import Any, Callable

import torch


class CheckpointError(RuntimeError):
    """A checkpoint is missing, corrupt or of the wrong kind."""


def save_checkpoint(path: str | Path, kind: str, config: dict, state_dict: dict, **extra: Any) -> None:
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_suffix(path.suffix + ".tmp")
    torch.save({"format": 1, "kind": kind, "config": config, "state_dict": state_dict, **extra}, tmp)
    tmp.replace(path)                 # never leave a half-written checkpoint behind


def load_trained(path: str | Path, kind: str, build: Callable[[dict], torch.nn.Module]) -> torch.nn.Module:
    """A model of ``kind`` rebuilt by ``build(config)`` from its checkpoint, in eval mode."""
    ckpt = load_checkpoint(path, kind)
    model = build(ckpt["config"])
    model.load_state_dict(ckpt["state_dict"])
    model.eval()
    return model


def load_checkpoint(path: str | Path, kind: str | None = None) -> dict:
    path = Path(path)
    if not path.is_file():
        raise CheckpointError(f"checkpoint not found: {path}; train one with 'affordance-predictor train ...' "
                              "or use the shipped weights")
    try:
        ckpt = torch.load(path, map_location="cpu", weights_only=True)
    except Exception as exc:  # noqa: BLE001 - torch raises many types for bad files
        raise CheckpointError(f"{path}: not a readable checkpoint ({type(exc).__name__}: {exc}); "
                              "re-create it with the train command") from exc
    if not isinstance(ckpt, dict) or "state_dict" not in ckpt or "config" not in ckpt:
        raise CheckpointError(f"{path}: not an affordance_predictor checkpoint (no config/state_dict)")
    if kind is not None and ckpt.get("kind") != kind:
        raise CheckpointError(f"{path}: holds a {ckpt.get('kind')!r} model, expected {kind!r}")
    return ckpt
