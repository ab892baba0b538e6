"""The human body model: a MoGaze-style URDF, Pinocchio kinematics and a torch FK path."""

from .model import HumanBody, shipped_urdf_path
from .skeleton import KEY_JOINTS, KEY_WRIST, moving_joint_names, scale_for_height
from .torch_fk import TorchFK

__all__ = ["HumanBody", "TorchFK", "KEY_JOINTS", "KEY_WRIST", "moving_joint_names", "scale_for_height",
           "shipped_urdf_path"]
