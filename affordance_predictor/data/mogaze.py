"""Reading and writing sessions in the MoGaze file layout.

Per person N and take K, in one folder:

* ``pN_K_human_data.hdf5``: dataset ``data`` (frames, 66) at 120 Hz, joint values in the order
  of its attribute ``description``; attributes ``startframe``, ``keys_fixed``, ``values_fixed``
  (the fixed segment-length joints). The attributes sit on the dataset ``data``, where the
  MoGaze tools (humoro's ``Trajectory``) write and read them; files from older versions of this
  package hold them on the file and are still read, with a warning.
* ``pN_K_object_data.hdf5``: group ``bodies``, one dataset per rigid body ``"<name> <id>"``,
  (frames, 7) = x, y, z, qx, qy, qz, qw.
* ``pN_K_segmentations.hdf5``: dataset ``segments`` of (start, end, label) records (label 32
  bytes), as humoro's ``SegmentManager`` writes them; label is the moving object's name or
  ``null``.
* ``pN_K_gaze_data.hdf5`` (eye gaze, optional): dataset ``gaze``, one row per frame (time,
  confidence, then the gaze vector in the eye tracker's frame in columns 2–4), attribute
  ``calibration`` (qx qy qz qw) on it; the tracker is the rigid body ``goggles <id>`` of the
  object file. The world direction is R(goggles) R(calibration) v, as humoro's player turns it
  (``sim.gaze.world_direction``); the loader hands it over as ``RecordedSession.gaze``.
* ``pN_K_ground_truth.json`` (our generator only): person, and per action the type, object,
  surfaces, frames and contact poses.
"""

from __future__ import annotations

import json
import re
import warnings
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import h5py
import numpy as np

from .gaze import GOGGLES, is_goggles, world_direction

FPS = 120.0
_NAME = re.compile(r"^p(\d+)_(\d+)_human_data\.hdf5$")


class DatasetError(ValueError):
    """A dataset file is missing or malformed; the message says which and what to do."""


@dataclass
class RecordedSession:
    person: int
    take: int
    q: np.ndarray                         # (T, J) joint values
    joint_names: list[str]
    scale: dict[str, float]
    objects: dict[str, np.ndarray]        # body name -> (T, 7)
    segments: list[tuple[int, int, str]]
    ground_truth: dict[str, Any] | None = None
    #: Eye gaze when the folder has it: "origin" (T, 3) eyes (the goggles), "direction" (T, 3)
    #: unit world direction, "valid" (T,) bool.
    gaze: dict[str, np.ndarray] | None = None
    startframe: int = 0
    fps: float = FPS
    source: str = ""
    extra: dict = field(default_factory=dict)

    @property
    def frames(self) -> int:
        return len(self.q)


def _paths(folder: Path, person: int, take: int) -> dict[str, Path]:
    stem = folder / f"p{person}_{take}"
    return {"human": Path(f"{stem}_human_data.hdf5"), "objects": Path(f"{stem}_object_data.hdf5"),
            "segments": Path(f"{stem}_segmentations.hdf5"), "truth": Path(f"{stem}_ground_truth.json"),
            "gaze": Path(f"{stem}_gaze_data.hdf5")}



def write_session(folder: str | Path, session, person: int | None = None, take: int = 1) -> dict[str, Path]:
    """Write a generated ``Session`` (or a ``RecordedSession``) in the MoGaze layout."""
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    person = person if person is not None else session.person.index
    paths = _paths(folder, person, take)
    with h5py.File(paths["human"], "w") as f:
        data = f.create_dataset("data", data=np.asarray(session.q, dtype=np.float64))
        data.attrs["description"] = np.array([n.encode() for n in session.joint_names])
        data.attrs["startframe"] = 0
        keys = sorted(session.scale)
        if keys:
            data.attrs["keys_fixed"] = np.array([k.encode() for k in keys])
            data.attrs["values_fixed"] = np.array([session.scale[k] for k in keys], dtype=np.float64)
    gaze = getattr(session, "gaze", None)
    with h5py.File(paths["objects"], "w") as f:
        group = f.create_group("bodies")
        for name, track in session.objects.items():
            group.create_dataset(name, data=np.asarray(track, dtype=np.float64))
        if gaze is not None and hasattr(gaze, "goggles"):
            group.create_dataset(GOGGLES, data=np.asarray(gaze.goggles, dtype=np.float64))
    if gaze is not None and hasattr(gaze, "vector"):
        rows = np.zeros((len(gaze.vector), 5))
        rows[:, 0] = np.arange(len(gaze.vector)) / FPS
        rows[:, 1] = 1.0
        rows[:, 2:5] = gaze.vector
        with h5py.File(paths["gaze"], "w") as f:
            f.create_dataset("gaze", data=rows).attrs["calibration"] = np.asarray(gaze.calibration, dtype=np.float64)
    too_long = [lab for _, _, lab in session.segments if len(lab.encode()) > 32]
    if too_long:
        raise DatasetError(f"segment labels longer than 32 bytes cannot be written in the MoGaze layout: "
                           f"{too_long[:3]}")
    seg_dtype = np.dtype([("start", np.int64), ("end", np.int64), ("label", "S32")])
    rows = np.array([(a, b, lab.encode()) for a, b, lab in session.segments], dtype=seg_dtype)
    with h5py.File(paths["segments"], "w") as f:
        f.create_dataset("segments", data=rows)
    truth = getattr(session, "actions", None)
    if truth is not None:
        person_info = session.person.to_dict() if hasattr(session.person, "to_dict") else {}
        paths["truth"].write_text(json.dumps({"person": person_info, "scene": getattr(session, "scene_name", ""),
                                              "fps": FPS, "actions": truth}, indent=1))
    return paths


def _decode(values) -> list[str]:
    return [v.decode() if isinstance(v, bytes) else str(v) for v in np.asarray(values).ravel()]


def _read_segments(path: Path, frames: int) -> list[tuple[int, int, str]]:
    with h5py.File(path, "r") as f:
        if "segments" not in f:
            raise DatasetError(f"{path}: no dataset 'segments'; expected (startframe, endframe, label) rows")
        raw = f["segments"][()]
    out = []
    if raw.dtype.names:
        for row in raw:
            out.append((int(row[0]), int(row[1]), _decode([row[2]])[0]))
    else:
        arr = np.asarray(raw)
        if arr.ndim != 2 or arr.shape[1] != 3:
            raise DatasetError(f"{path}: 'segments' has shape {arr.shape}; expected (K, 3)")
        for a, b, lab in arr:
            out.append((int(float(_decode([a])[0])), int(float(_decode([b])[0])), _decode([lab])[0]))
    for a, b, lab in out:
        if not (0 <= a <= b < frames + 1):
            raise DatasetError(f"{path}: segment ({a}, {b}, {lab}) lies outside the {frames} frames of the session")
    return out


def load_session(folder: str | Path, person: int, take: int = 1, joint_names: list[str] | None = None
                 ) -> RecordedSession:
    """Read one session; ``joint_names`` (e.g. a body's) are checked against the file's."""
    folder = Path(folder)
    paths = _paths(folder, person, take)
    for key in ("human", "objects", "segments"):
        if not paths[key].is_file():
            raise DatasetError(f"missing {paths[key].name} in {folder}; generate data with "
                               "'affordance-predictor simulate --out DIR' or point to a MoGaze folder")
    try:
        with h5py.File(paths["human"], "r") as f:
            if "data" not in f:
                raise DatasetError(f"{paths['human']}: no dataset 'data'")
            q = np.asarray(f["data"][()], dtype=np.float64)
            attrs = f["data"].attrs
            if "description" not in attrs and "description" in f.attrs:
                warnings.warn(f"{paths['human']}: the joint names and segment lengths are attributes of the file, "
                              "as older versions of affordance_predictor wrote them; MoGaze's tools read them from "
                              "the dataset 'data' (write the session again to convert it)", stacklevel=2)
                attrs = f.attrs
            if "description" not in attrs:
                raise DatasetError(f"{paths['human']}: attribute 'description' (joint names) of the dataset 'data' "
                                   "is missing; a MoGaze human file keeps description, startframe, keys_fixed "
                                   "and values_fixed on 'data'")
            names = _decode(attrs["description"])
            start = int(attrs.get("startframe", 0))
            keys = _decode(attrs.get("keys_fixed", []))
            values = np.asarray(attrs.get("values_fixed", []), dtype=float).ravel()
    except OSError as exc:
        raise DatasetError(f"{paths['human']}: not a readable HDF5 file ({exc})") from exc
    if q.ndim != 2 or q.shape[1] != len(names):
        raise DatasetError(f"{paths['human']}: 'data' has shape {q.shape} but 'description' names "
                           f"{len(names)} joints")
    if not np.isfinite(q).all():
        bad = int((~np.isfinite(q)).any(axis=1).sum())
        raise DatasetError(f"{paths['human']}: {bad} frames hold NaN or inf joint values")
    if len(keys) != len(values):
        raise DatasetError(f"{paths['human']}: keys_fixed and values_fixed differ in length")
    if joint_names is not None:
        unknown = sorted(set(names) - set(joint_names))
        missing = sorted(set(joint_names) - set(names))
        if unknown or missing:
            raise DatasetError(f"{paths['human']}: joints do not match the body model "
                               f"(unknown: {unknown[:5]}, missing: {missing[:5]})")
        order = [names.index(n) for n in joint_names]
        q, names = q[:, order], list(joint_names)
    objects, goggles = {}, None
    with h5py.File(paths["objects"], "r") as f:
        if "bodies" not in f:
            raise DatasetError(f"{paths['objects']}: no group 'bodies'")
        for name, ds in f["bodies"].items():
            track = np.asarray(ds[()], dtype=np.float64)
            if track.ndim != 2 or track.shape[1] != 7:
                raise DatasetError(f"{paths['objects']}: body {name!r} has shape {track.shape}; expected (frames, 7)")
            if len(track) != len(q):
                raise DatasetError(f"{paths['objects']}: body {name!r} has {len(track)} frames, the skeleton {len(q)}")
            if is_goggles(name):
                goggles = track          # the eye tracker: the gaze's origin, not an object
            else:
                objects[name] = track
    segments = _read_segments(paths["segments"], len(q))
    truth = json.loads(paths["truth"].read_text()) if paths["truth"].is_file() else None
    gaze = _read_gaze(paths["gaze"], goggles, len(q)) if paths["gaze"].is_file() else None
    return RecordedSession(person, take, q, names, dict(zip(keys, values.tolist())), objects, segments, truth,
                           gaze, start, FPS, str(folder))


def _read_gaze(path: Path, goggles: np.ndarray | None, frames: int) -> dict[str, np.ndarray]:
    """The world gaze of a gaze file and the goggles track (MoGaze's layout)."""
    if goggles is None:
        raise DatasetError(f"{path}: there is a gaze file but no 'goggles <id>' body in the object file; the gaze "
                           "vector is in the eye tracker's frame and needs the tracker's pose")
    try:
        with h5py.File(path, "r") as f:
            if "gaze" not in f:
                raise DatasetError(f"{path}: no dataset 'gaze'")
            rows = np.asarray(f["gaze"][()], dtype=np.float64)
            if "calibration" not in f["gaze"].attrs:
                raise DatasetError(f"{path}: the dataset 'gaze' has no attribute 'calibration' (a quaternion)")
            calibration = np.asarray(f["gaze"].attrs["calibration"], dtype=np.float64).ravel()
    except OSError as exc:
        raise DatasetError(f"{path}: not a readable HDF5 file ({exc})") from exc
    if rows.ndim != 2 or rows.shape[1] < 5 or calibration.shape != (4,):
        raise DatasetError(f"{path}: 'gaze' has shape {rows.shape} and calibration {calibration.shape}; expected "
                           "(frames, >= 5) with the vector in columns 2-4, and a quaternion")
    rows = rows[:frames]                      # MoGaze's gaze files may hold one row more
    if len(rows) < frames:
        rows = np.concatenate([rows, np.repeat(rows[-1:], frames - len(rows), 0)])
    vector = rows[:, 2:5]
    valid = np.isfinite(vector).all(1) & (np.linalg.norm(np.nan_to_num(vector), axis=1) > 1e-9)
    vector = np.where(valid[:, None], vector, np.array([0.0, 0.0, 1.0]))
    return {"origin": goggles[:, :3].copy(), "direction": world_direction(goggles, vector, calibration),
            "valid": valid}


def find_sessions(folder: str | Path) -> list[tuple[int, int]]:
    """(person, take) of every ``pN_K_human_data.hdf5`` in a folder, sorted."""
    folder = Path(folder)
    if not folder.is_dir():
        raise DatasetError(f"dataset folder not found: {folder}; generate one with "
                           "'affordance-predictor simulate --out DIR'")
    found = sorted((int(m.group(1)), int(m.group(2))) for p in folder.iterdir() if (m := _NAME.match(p.name)))
    if not found:
        raise DatasetError(f"no pN_K_human_data.hdf5 files in {folder}")
    return found
