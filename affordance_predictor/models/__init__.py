"""Checkpoints and the one registry that rebuilds every model kind the project trains.

A checkpoint carries its ``kind`` and config beside the weights; ``load_model`` rebuilds the
model from them. The runtime (``online/``, ``ros/``) loads its models here and nowhere else,
so it needs no training code.
"""

from __future__ import annotations

from pathlib import Path
from typing import Callable

from torch import nn

from .checkpoint import CheckpointError, load_checkpoint, load_trained, save_checkpoint


def _place(kind: str) -> Callable[[dict], nn.Module]:
    from ..affordance.place_model import (AutoencoderConfig, MapAutoencoder, PlaceConfig, PlaceMDN, SurfaceConfig,
                                          SurfaceEnsemble, SurfaceScorer)

    def surface(c: dict) -> nn.Module:
        # An ensemble's config lists its members' configs (``SurfaceEnsemble``).
        if "members" in c:
            return SurfaceEnsemble([SurfaceConfig(**m) for m in c["members"]])
        return SurfaceScorer(SurfaceConfig(**c))

    return {"place_mdn": lambda c: PlaceMDN(PlaceConfig(**c)),
            "place_autoencoder": lambda c: MapAutoencoder(AutoencoderConfig(**c)),
            "place_surface": surface}[kind]


def _grasp(kind: str) -> Callable[[dict], nn.Module]:
    from ..affordance.grasp_model import GraspConfig, GraspNet, ObjectConfig, ObjectScorer

    return {"grasp_net": lambda c: GraspNet(GraspConfig(**c)),
            "grasp_object": lambda c: ObjectScorer(ObjectConfig(**c))}[kind]


def _motion(kind: str) -> Callable[[dict], nn.Module]:
    if kind == "motion_vred":
        from ..motion.model import VRED, VREDConfig

        return lambda c: VRED(VREDConfig(**c))
    if kind == "motion_contact":
        from ..motion.contact_model import ContactConfig, ContactTimeNet

        return lambda c: ContactTimeNet(ContactConfig(**c))
    if kind == "motion_path":
        from ..motion.path_model import build_path_model

        return build_path_model
    from ..motion.stance_model import StanceConfig, StanceNet

    return lambda c: StanceNet(StanceConfig(**c))


#: Checkpoint kind -> a function that returns the builder ``config dict -> module``.
KINDS: dict[str, Callable[[str], Callable[[dict], nn.Module]]] = {
    "place_mdn": _place, "place_autoencoder": _place, "place_surface": _place,
    "grasp_net": _grasp, "grasp_object": _grasp,
    "motion_vred": _motion, "motion_contact": _motion, "motion_stance": _motion, "motion_path": _motion,
}


def build_model(kind: str, config: dict) -> nn.Module:
    """A fresh (untrained) model of a registered kind."""
    if kind not in KINDS:
        raise ValueError(f"unknown model kind {kind!r}; known: {sorted(KINDS)}")
    return KINDS[kind](kind)(config)


def load_model(path: str | Path, kind: str | None = None) -> nn.Module:
    """The model in checkpoint ``path``, rebuilt from its kind and config, in eval mode; with
    ``kind`` the file must hold that kind."""
    ckpt = load_checkpoint(path, kind)
    if ckpt.get("kind") not in KINDS:
        raise CheckpointError(f"{path}: holds an unknown model kind {ckpt.get('kind')!r}; known: {sorted(KINDS)}")
    model = build_model(ckpt["kind"], ckpt["config"])
    model.load_state_dict(ckpt["state_dict"])
    model.eval()
    return model


def load_vred(path: str | Path) -> nn.Module:
    return load_model(path, "motion_vred")


def load_contact(path: str | Path) -> nn.Module:
    return load_model(path, "motion_contact")


def load_stance(path: str | Path) -> nn.Module:
    return load_model(path, "motion_stance")


def require(models: str | Path, name: str) -> Path:
    """``models / name``, or a CheckpointError that says how to get it."""
    path = Path(models) / name
    if not path.is_file():
        raise CheckpointError(f"model weights {path} not found; set the models_dir parameter to a folder with "
                              f"{name} (train with 'affordance-predictor train ...') or use the shipped weights")
    return path


__all__ = ["CheckpointError", "KINDS", "build_model", "load_checkpoint", "load_contact", "load_model", "load_stance",
           "load_trained", "load_vred", "require", "save_checkpoint"]
