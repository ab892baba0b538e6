"""The room: support surfaces, objects, plane features and placement validity."""

from .features import GRID, cell_centres, fits, free_space_sdf, objects_on, plane_features, valid_mask, yaw_of
from .model import Footprint, ObjectSpec, Obstacle, Scene, SceneError, Surface, load_scene, scene_from_dict, shipped_scene_path

__all__ = ["GRID", "Footprint", "ObjectSpec", "Obstacle", "Scene", "SceneError", "Surface",
           "cell_centres", "fits", "free_space_sdf", "load_scene", "objects_on", "plane_features",
           "scene_from_dict", "shipped_scene_path", "valid_mask", "yaw_of"]
