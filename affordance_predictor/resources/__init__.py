"""Package data: the human URDF, scene files and the shipped model weights."""

from importlib import resources
from pathlib import Path


def resource_path(name: str) -> Path:
    return Path(str(resources.files("affordance_predictor") / "resources" / name))


def weights_dir() -> Path:
    return resource_path("weights")
