"""The room: support surfaces (with their frames and extents) and the objects in it.

A scene file (YAML or JSON) looks like::

    name: default_room
    room: {size_x: 4.0, size_y: 4.0}
    surfaces:
      - {name: table, kind: table, center: [2.0, 2.0], yaw_deg: 0, height: 0.74,
         size: [1.4, 0.85], seats: [[1.65, 1.45], ...]}
    obstacles:                     # furniture footprints for walking (optional)
      - {name: big_shelf, center: [..], yaw_deg: .., size: [.., ..]}
    objects:
      - {name: cup, id: 1, type: cup, footprint: {shape: circle, radius: 0.04}, height: 0.095}

A surface frame ``world_T_surface`` has its origin at the centre of the surface top, x along
the surface's first size axis (u), y along the second (v), z up.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path
from typing import Any, Mapping

import numpy as np
import yaml


class SceneError(ValueError):
    """A scene file is malformed; the message names the file and the field."""


@dataclass(frozen=True)
class Footprint:
    shape: str                       # "circle" or "box"
    radius: float = 0.0              # circle
    size: tuple[float, float] = (0.0, 0.0)  # box: along the object's x and y

    @property
    def bounding_radius(self) -> float:
        if self.shape == "circle":
            return self.radius
        return 0.5 * math.hypot(*self.size)


@dataclass(frozen=True)
class ObjectSpec:
    name: str
    id: int
    type: str
    footprint: Footprint
    height: float

    @property
    def body_name(self) -> str:
        """The MoGaze rigid-body name: ``"<name> <id>"``."""
        return f"{self.name} {self.id}"

    @property
    def topic_name(self) -> str:
        """The name used in ``/mocap/objects/<name>/pose`` (ROS names allow no spaces)."""
        return f"{self.name}_{self.id}"


@dataclass(frozen=True)
class Surface:
    name: str
    kind: str
    center: tuple[float, float]
    yaw: float                        # rad
    height: float                     # m, z of the top
    size: tuple[float, float]         # extent along u and v (m)
    seats: tuple[tuple[float, float], ...] = ()
    index: int = 0

    @property
    def world_T_surface(self) -> np.ndarray:
        c, s = math.cos(self.yaw), math.sin(self.yaw)
        return np.array([[c, -s, 0.0, self.center[0]],
                         [s, c, 0.0, self.center[1]],
                         [0.0, 0.0, 1.0, self.height],
                         [0.0, 0.0, 0.0, 1.0]])

    def to_surface(self, xy_in_world: np.ndarray) -> np.ndarray:
        """World x, y (..., 2) -> surface u, v (..., 2)."""
        c, s = math.cos(self.yaw), math.sin(self.yaw)
        d = np.asarray(xy_in_world, dtype=float)[..., :2] - np.asarray(self.center)
        return np.stack([c * d[..., 0] + s * d[..., 1], -s * d[..., 0] + c * d[..., 1]], -1)

    def to_world(self, uv_in_surface: np.ndarray) -> np.ndarray:
        """Surface u, v (..., 2) -> world x, y, z (..., 3) on the surface top."""
        c, s = math.cos(self.yaw), math.sin(self.yaw)
        uv = np.asarray(uv_in_surface, dtype=float)
        x = self.center[0] + c * uv[..., 0] - s * uv[..., 1]
        y = self.center[1] + s * uv[..., 0] + c * uv[..., 1]
        return np.stack([x, y, np.full_like(x, self.height)], -1)

    def edge_sdf(self, uv: np.ndarray) -> np.ndarray:
        """Signed distance to the surface's rectangle, negative inside: (...,)."""
        half = np.asarray(self.size) / 2.0
        return _box_sdf(np.asarray(uv, dtype=float), half)

    def contains(self, uv: np.ndarray, margin: float = 0.0) -> np.ndarray:
        return self.edge_sdf(uv) <= -margin


@dataclass(frozen=True)
class Obstacle:
    name: str
    center: tuple[float, float]
    yaw: float
    size: tuple[float, float]


@dataclass
class Scene:
    name: str
    room_size: tuple[float, float]
    surfaces: list[Surface]
    objects: list[ObjectSpec]
    obstacles: list[Obstacle] = field(default_factory=list)
    source: str = "<memory>"

    def surface(self, name: str) -> Surface:
        for s in self.surfaces:
            if s.name == name:
                return s
        raise KeyError(f"no surface {name!r} in {self.source}; surfaces: {[s.name for s in self.surfaces]}")

    def object(self, body_name: str) -> ObjectSpec:
        for o in self.objects:
            if body_name in (o.body_name, o.topic_name):
                return o
        raise KeyError(f"no object {body_name!r} in {self.source}; objects: {[o.body_name for o in self.objects]}")

    @property
    def object_types(self) -> list[str]:
        return sorted({o.type for o in self.objects})

    def surface_of(self, position_in_world: np.ndarray, z_tol: float = 0.03) -> Surface | None:
        """The surface an object's base at this position stands on, or None."""
        p = np.asarray(position_in_world, dtype=float)
        for s in self.surfaces:
            if abs(p[2] - s.height) <= z_tol and s.contains(s.to_surface(p[:2])):
                return s
        return None

    def to_dict(self) -> dict[str, Any]:
        return {
            "name": self.name,
            "room": {"size_x": self.room_size[0], "size_y": self.room_size[1]},
            "surfaces": [{"name": s.name, "kind": s.kind, "center": list(s.center),
                          "yaw_deg": math.degrees(s.yaw), "height": s.height, "size": list(s.size),
                          **({"seats": [list(p) for p in s.seats]} if s.seats else {})}
                         for s in self.surfaces],
            "obstacles": [{"name": o.name, "center": list(o.center), "yaw_deg": math.degrees(o.yaw),
                           "size": list(o.size)} for o in self.obstacles],
            "objects": [{"name": o.name, "id": o.id, "type": o.type, "height": o.height,
                         "footprint": ({"shape": "circle", "radius": o.footprint.radius}
                                       if o.footprint.shape == "circle"
                                       else {"shape": "box", "size": list(o.footprint.size)})}
                        for o in self.objects],
        }

    def save(self, path: str | Path) -> None:
        path = Path(path)
        text = json.dumps(self.to_dict(), indent=2) if path.suffix == ".json" else yaml.safe_dump(
            self.to_dict(), sort_keys=False)
        path.write_text(text)


def _box_sdf(p: np.ndarray, half: np.ndarray) -> np.ndarray:
    d = np.abs(p) - half
    outside = np.linalg.norm(np.maximum(d, 0.0), axis=-1)
    inside = np.minimum(np.max(d, axis=-1), 0.0)
    return outside + inside


# ---------------------------------------------------------------------------- loading
def shipped_scene_path(name: str = "default_room") -> Path:
    return Path(str(resources.files("affordance_predictor") / "resources" / f"{name}.yaml"))


class _Reader:
    """Reads fields with errors that name the file and the field path."""

    def __init__(self, source: str):
        self.source = source

    def fail(self, where: str, what: str) -> SceneError:
        return SceneError(f"{self.source}: field '{where}': {what}")

    def get(self, d: Mapping, key: str, where: str, default: Any = ...) -> Any:
        if not isinstance(d, Mapping):
            raise self.fail(where, f"expected a mapping, got {type(d).__name__}")
        if key not in d:
            if default is ...:
                raise self.fail(f"{where}.{key}" if where else key, "missing")
            return default
        return d[key]

    def number(self, d: Mapping, key: str, where: str, default: Any = ..., positive: bool = False) -> float:
        value = self.get(d, key, where, default)
        path = f"{where}.{key}" if where else key
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
            raise self.fail(path, f"expected a finite number, got {value!r}")
        if positive and value <= 0:
            raise self.fail(path, f"must be > 0, got {value}")
        return float(value)

    def pair(self, d: Mapping, key: str, where: str, default: Any = ..., positive: bool = False) -> tuple[float, float]:
        value = self.get(d, key, where, default)
        path = f"{where}.{key}" if where else key
        if (not isinstance(value, (list, tuple)) or len(value) != 2
                or not all(isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)
                           for v in value)):
            raise self.fail(path, f"expected a list of two numbers, got {value!r}")
        if positive and min(value) <= 0:
            raise self.fail(path, f"both values must be > 0, got {value}")
        return (float(value[0]), float(value[1]))

    def text(self, d: Mapping, key: str, where: str, default: Any = ...) -> str:
        value = self.get(d, key, where, default)
        if not isinstance(value, str) or not value:
            raise self.fail(f"{where}.{key}", f"expected a non-empty string, got {value!r}")
        return value


def scene_from_dict(raw: Any, source: str = "<memory>") -> Scene:
    r = _Reader(source)
    if not isinstance(raw, Mapping):
        raise SceneError(f"{source}: a scene file must hold a mapping at the top level")
    room = r.get(raw, "room", "")
    room_size = (r.number(room, "size_x", "room", positive=True), r.number(room, "size_y", "room", positive=True))

    raw_surfaces = r.get(raw, "surfaces", "")
    if not isinstance(raw_surfaces, list) or not raw_surfaces:
        raise r.fail("surfaces", "expected a non-empty list")
    surfaces = []
    for i, s in enumerate(raw_surfaces):
        w = f"surfaces[{i}]"
        seats = r.get(s, "seats", w, [])
        if not isinstance(seats, list):
            raise r.fail(f"{w}.seats", "expected a list of [x, y] points")
        surfaces.append(Surface(
            name=r.text(s, "name", w), kind=r.text(s, "kind", w, "shelf"),
            center=r.pair(s, "center", w), yaw=math.radians(r.number(s, "yaw_deg", w, 0.0)),
            height=r.number(s, "height", w, positive=True), size=r.pair(s, "size", w, positive=True),
            seats=tuple(r.pair({"seat": p}, "seat", f"{w}.seats[{k}]") for k, p in enumerate(seats)),
            index=i))
    names = [s.name for s in surfaces]
    if len(set(names)) != len(names):
        raise r.fail("surfaces", f"surface names must be unique, got {names}")

    obstacles = []
    for i, o in enumerate(r.get(raw, "obstacles", "", [])):
        w = f"obstacles[{i}]"
        obstacles.append(Obstacle(r.text(o, "name", w), r.pair(o, "center", w),
                                  math.radians(r.number(o, "yaw_deg", w, 0.0)), r.pair(o, "size", w, positive=True)))

    raw_objects = r.get(raw, "objects", "")
    if not isinstance(raw_objects, list) or not raw_objects:
        raise r.fail("objects", "expected a non-empty list")
    objects = []
    for i, o in enumerate(raw_objects):
        w = f"objects[{i}]"
        fp = r.get(o, "footprint", w)
        shape = r.text(fp, "shape", f"{w}.footprint")
        if shape == "circle":
            footprint = Footprint("circle", radius=r.number(fp, "radius", f"{w}.footprint", positive=True))
        elif shape == "box":
            footprint = Footprint("box", size=r.pair(fp, "size", f"{w}.footprint", positive=True))
        else:
            raise r.fail(f"{w}.footprint.shape", f"expected 'circle' or 'box', got {shape!r}")
        oid = r.get(o, "id", w)
        if isinstance(oid, bool) or not isinstance(oid, int):
            raise r.fail(f"{w}.id", f"expected an integer, got {oid!r}")
        objects.append(ObjectSpec(r.text(o, "name", w), oid, r.text(o, "type", w), footprint,
                                  r.number(o, "height", w, positive=True)))
    bodies = [o.body_name for o in objects]
    if len(set(bodies)) != len(bodies):
        raise r.fail("objects", f"object name + id must be unique, got {bodies}")
    return Scene(r.text(raw, "name", "", "scene"), room_size, surfaces, objects, obstacles, source)


def load_scene(path: str | Path | None = None) -> Scene:
    """Load a scene file (YAML or JSON); None = the shipped default room."""
    path = shipped_scene_path() if path is None else Path(path)
    if not path.is_file():
        raise SceneError(f"scene file not found: {path}; pass a YAML/JSON scene file "
                         "(the shipped ones are in affordance_predictor/resources/)")
    try:
        text = path.read_text()
        raw = json.loads(text) if path.suffix == ".json" else yaml.safe_load(text)
    except (yaml.YAMLError, json.JSONDecodeError, UnicodeDecodeError) as exc:
        raise SceneError(f"{path}: cannot parse: {exc}") from exc
    return scene_from_dict(raw, str(path))
