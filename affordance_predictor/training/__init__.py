"""A small, model-agnostic trainer and safe checkpoints."""

from ..models.checkpoint import CheckpointError, load_checkpoint, load_trained, save_checkpoint
from .trainer import TrainConfig, fit

__all__ = ["CheckpointError", "TrainConfig", "fit", "load_checkpoint", "load_trained", "save_checkpoint"]
