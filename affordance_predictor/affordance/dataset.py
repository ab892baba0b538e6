"""Array datasets for the affordance models, built from MoGaze-format sessions and cached.

Place samples (one per placement and time before it) and grasp samples (one per grasp and
time before it) are turned into plain arrays in the world frame; the models move them into
their own frames (surface or object) in torch, so every candidate surface or object can be
scored from the same history.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..data import find_sessions, load_session
from ..data.cache import cache_file, read_cache, write_cache
from ..data.history import HISTORY_LINKS, MAX_OTHERS, free_share, others_table, place_row, surface_table  # noqa: F401
from ..data.windows import PLACE_TRAIN_TIMES_S, SessionView, grasp_samples, place_samples
from ..scene import Scene

CACHE_VERSION = 8
GRASP_TIMES_S = (0.5, 0.75, 1.0, 1.25, 1.5)


def object_types(scene: Scene) -> list[str]:
    return scene.object_types


@dataclass
class Arrays:
    """A dict of equally long numpy arrays with a few helpers."""

    data: dict[str, np.ndarray]

    def __len__(self) -> int:
        return len(next(iter(self.data.values())))

    def __getitem__(self, key: str) -> np.ndarray:
        return self.data[key]

    def subset(self, mask: np.ndarray) -> "Arrays":
        return Arrays({k: v[mask] for k, v in self.data.items()})

    def people(self, people) -> "Arrays":
        return self.subset(np.isin(self.data["person"], list(people)))


def _place_arrays(view: SessionView) -> dict[str, list]:
    scene = view.scene
    out: dict[str, list] = {k: [] for k in ("hist", "otype", "surface", "target", "plane", "others", "radius",
                                            "free", "free_all", "tte", "person", "event", "object", "gaze",
                                            "gaze_eyes", "gaze_on", "came_from", "last_placed")}
    names = [o.body_name for o in scene.objects]
    for s in place_samples(view):
        # The model's inputs, built as the online cycle builds them (``data.history.place_row``).
        poses = view.poses_at(s["frame"])
        row = place_row(scene, s["skeleton"], s["carried"], poses, s["object"], s["surface"])
        for k, v in row.items():
            out[k].append(v)
        # The room left on every candidate surface, for the surface head (``free_share``).
        spec = scene.object(s["object"])
        out["free_all"].append(np.array([free_share(scene, sf, spec, poses) for sf in scene.surfaces], np.float32))
        out["target"].append(s["target_uv"])
        out["tte"].append(s["tte_s"])
        out["person"].append(s["person"])
        out["event"].append(s["event_frame"])
        out["object"].append(names.index(s["object"]))
        for k in ("gaze", "gaze_eyes", "gaze_on", "came_from", "last_placed"):
            out[k].append(s[k])
    return out


def _grasp_arrays(view: SessionView) -> dict[str, list]:
    scene = view.scene
    types = object_types(scene)
    names = [o.body_name for o in scene.objects]
    obj_types = np.array([types.index(o.type) for o in scene.objects])
    out: dict[str, list] = {k: [] for k in ("hist", "target_object", "objects", "object_surface", "wrist",
                                            "object_pos", "otype", "tte", "person", "event", "gaze", "gaze_eyes",
                                            "gaze_on")}
    for s in grasp_samples(view, GRASP_TIMES_S):
        objs = np.stack([s["objects_now"][n] for n in names])                         # (O, 3)
        surf = np.array([(lambda sf: -1 if sf is None else sf.index)(scene.surface_of(p, z_tol=0.05))
                         for p in objs])
        out["hist"].append(s["skeleton"])
        out["target_object"].append(names.index(s["object"]))
        out["objects"].append(objs)
        out["object_surface"].append(surf)
        out["wrist"].append(s["wrist_at_grasp"])
        out["object_pos"].append(s["object_pos"])
        out["otype"].append(obj_types)
        out["tte"].append(s["tte_s"])
        out["person"].append(s["person"])
        out["event"].append(s["event_frame"])
        for k in ("gaze", "gaze_eyes", "gaze_on"):
            out[k].append(s[k])
    return out


def load_arrays(folder: str | Path, scene: Scene, kind: str, progress: bool = True) -> Arrays:
    """Place or grasp arrays of every session in a folder (cached in FOLDER/cache/)."""
    from tqdm import tqdm

    folder = Path(folder)
    if kind not in ("place", "grasp"):
        raise ValueError(f"kind must be 'place' or 'grasp', not {kind!r}")
    cache = cache_file(folder, kind, CACHE_VERSION, scene.to_dict(), list(HISTORY_LINKS), list(PLACE_TRAIN_TIMES_S),
                       list(GRASP_TIMES_S))
    kept = read_cache(cache)
    if kept is not None:
        return Arrays(kept)
    merged: dict[str, list] = {}
    for person, take in tqdm(find_sessions(folder), desc=f"{kind} samples", unit="session", disable=not progress):
        view = SessionView.build(load_session(folder, person, take), scene)
        part = _place_arrays(view) if kind == "place" else _grasp_arrays(view)
        for k, v in part.items():
            merged.setdefault(k, []).extend(v)
    arrays = {k: np.asarray(v, dtype=np.float32 if k not in ("otype", "surface", "person", "event", "object",
                                                              "target_object", "object_surface", "came_from",
                                                              "last_placed") else np.int64)
              for k, v in merged.items()}
    write_cache(cache, arrays)
    return Arrays(arrays)
