"""``HumanBody``: forward kinematics and Jacobians of a MoGaze-style human URDF on Pinocchio.

The URDF's joints fall in two groups: the *moving* joints (the state, 66 for the MoGaze
layout) and the *scale* joints (prismatic ``<segment>Trans{X,Y,Z}`` that hold segment
lengths, fixed per person). The scale joints are locked at their values with
``pinocchio.buildReducedModel``, so every query runs on a model whose configuration is
exactly the state vector. ``set_scale`` rebuilds that reduced model.
"""

from __future__ import annotations

import ctypes

import re
from importlib import resources
from pathlib import Path
from typing import Iterable, Mapping, Sequence

import numpy as np
import pinocchio as pin

from . import skeleton

_SCALE_JOINT = re.compile(r"^(?!base).+Trans[XYZ]$")


def shipped_urdf_path() -> Path:
    """Path of the human URDF shipped with the package."""
    return Path(str(resources.files("affordance_predictor") / "resources" / "human.urdf"))


#: Suffix given to a link that has its joint's name (MoGaze's URDF), so that names are unique.
LINK_SUFFIX = "_link"


def _with_standard_frames(model: pin.Model) -> pin.Model:
    """The model with unique frame names and the links and end frames our code asks for.

    MoGaze's own URDF (humoro ``data/human.urdf``) names every link like the joint above it
    (``rWristRotZ`` is both) and has no fixed joints. Pinocchio's reduction stops on such
    duplicates, so a link that has its joint's name gets ``LINK_SUFFIX``. Where the model lacks
    a segment link (``rWrist``), it is added at that segment's last rotation joint
    (``rWristRotZ``); where it lacks an end frame (``rHand``, ``eyes``, ``lHeel``, ...), it is
    added at the skeleton's offset for the default height (the segment lengths of a URDF like
    MoGaze's arrive later, with the data)."""
    joint_names = {model.names[j] for j in range(1, model.njoints)}
    model = model.copy()
    for i, frame in enumerate(model.frames):
        if frame.type == pin.FrameType.BODY and frame.name in joint_names:
            model.frames[i].name = frame.name + LINK_SUFFIX
    have = {f.name for f in model.frames}
    for segment, _parent in skeleton.BALL_JOINTS:
        joint = f"{segment}RotZ"
        if segment not in have and joint in joint_names:
            jid = model.getJointId(joint)
            parent = model.getFrameId(joint, pin.FrameType.JOINT)
            model.addFrame(pin.Frame(segment, jid, parent, pin.SE3.Identity(), pin.FrameType.BODY))
    have = {f.name for f in model.frames}
    missing = [n for n, (seg, _) in skeleton.END_FRAMES.items() if n not in have and seg in have]
    if missing:
        height = skeleton.DEFAULT_HEIGHT_M
        for name in missing:
            seg, offset = skeleton.END_FRAMES[name]
            fid = model.getFrameId(seg, pin.FrameType.BODY)
            parent = model.frames[fid]
            placement = parent.placement * pin.SE3(np.eye(3), np.asarray(offset) * height)
            model.addFrame(pin.Frame(name, parent.parentJoint, fid, placement, pin.FrameType.BODY))
    return model


def _return_freed_memory() -> None:
    """Hand the heap's free pages back to the system (glibc ``malloc_trim``). A rebuilt reduced
    model frees the old one (about 10 MB); without this the process keeps those pages, so a
    node's memory would jump when the person's segment lengths first arrive."""
    try:
        ctypes.CDLL("libc.so.6").malloc_trim(0)
    except (OSError, AttributeError):
        pass        # not glibc: nothing to do


class HumanBody:
    """A human body model: state = the moving joints, scale = the fixed segment joints."""

    def __init__(self, full_model: pin.Model, scale: Mapping[str, float] | None = None,
                 source: str = "<model>"):
        self.source = source
        full_model = _with_standard_frames(full_model)
        self._full = full_model
        names = [full_model.names[j] for j in range(1, full_model.njoints)]
        for j in range(1, full_model.njoints):
            if full_model.joints[j].nq != 1:
                raise ValueError(
                    f"{source}: joint {full_model.names[j]!r} has {full_model.joints[j].nq} "
                    "configuration values; a MoGaze-style body has only 1-DoF joints "
                    "(write 'continuous' joints as 'revolute' with wide limits)")
        self.scale_joint_names: list[str] = [n for n in names if _SCALE_JOINT.match(n)]
        moving = [n for n in names if not _SCALE_JOINT.match(n)]
        if not moving:
            raise ValueError(f"{source}: no moving joints found")
        # State order: MoGaze's where the URDF has exactly its joints, else Pinocchio's.
        mogaze = skeleton.moving_joint_names()
        self.joint_names: list[str] = mogaze if sorted(moving) == sorted(mogaze) else moving
        self._scale = {n: 0.0 for n in self.scale_joint_names}
        defaults = skeleton.scale_for_height(skeleton.DEFAULT_HEIGHT_M)
        self._scale.update({n: v for n, v in defaults.items() if n in self._scale})
        self._build_reduced()
        if scale:
            self.set_scale(scale)

    # ------------------------------------------------------------------ construction
    @classmethod
    def from_urdf(cls, path: str | Path | None = None) -> "HumanBody":
        """Load a MoGaze-style URDF (None = the shipped model at the default height)."""
        path = shipped_urdf_path() if path is None else Path(path)
        if not path.is_file():
            raise FileNotFoundError(f"URDF not found: {path}; give the path of a MoGaze-style .urdf")
        try:
            model = pin.buildModelFromUrdf(str(path))
        except (RuntimeError, ValueError) as exc:
            raise ValueError(f"{path}: not a loadable URDF ({exc})") from exc
        return cls(model, source=str(path))

    @classmethod
    def for_height(cls, height_m: float) -> "HumanBody":
        """The shipped body scaled to this standing height (Drillis & Contini proportions)."""
        from .urdf import human_urdf

        model = pin.buildModelFromXML(human_urdf(height_m))
        return cls(model, scale=skeleton.scale_for_height(height_m), source=f"human({height_m:.2f} m)")

    def _build_reduced(self) -> None:
        q_ref = pin.neutral(self._full)
        lock_ids = []
        for name in self.scale_joint_names:
            jid = self._full.getJointId(name)
            q_ref[self._full.joints[jid].idx_q] = self._scale[name]
            lock_ids.append(jid)
        self.model = pin.buildReducedModel(self._full, lock_ids, q_ref) if lock_ids else self._full.copy()
        self.data = self.model.createData()
        # Index in Pinocchio's configuration of each state joint: q_pin[pin_index] = q_state.
        self.pin_index = np.array([self.model.joints[self.model.getJointId(n)].idx_q
                                   for n in self.joint_names], dtype=int)
        # By name, a body frame before a joint frame of the same name (MoGaze's URDF names every
        # link like its joint).
        rank = {pin.FrameType.BODY: 0, pin.FrameType.OP_FRAME: 1, pin.FrameType.JOINT: 2}
        frames = sorted(range(len(self.model.frames)), key=lambda i: -rank.get(self.model.frames[i].type, 3))
        self._frame_ids = {self.model.frames[i].name: i for i in frames}
        self.lower = np.asarray(self.model.lowerPositionLimit, dtype=float)[self.pin_index]
        self.upper = np.asarray(self.model.upperPositionLimit, dtype=float)[self.pin_index]

    # ------------------------------------------------------------------ scale
    @property
    def scale(self) -> dict[str, float]:
        return dict(self._scale)

    def set_scale(self, values: Mapping[str, float]) -> None:
        """Set segment-length joints (name -> metres); unknown names raise a KeyError."""
        unknown = sorted(set(values) - set(self._scale))
        if unknown:
            raise KeyError(f"unknown scale joints {unknown[:5]}; this body's are like "
                           f"{self.scale_joint_names[:3]}")
        for name, value in values.items():
            value = float(value)
            if not np.isfinite(value):
                raise ValueError(f"scale joint {name} = {value} is not finite")
            self._scale[name] = value
        self._build_reduced()
        _return_freed_memory()

    # ------------------------------------------------------------------ queries
    @property
    def nq(self) -> int:
        return len(self.joint_names)

    @property
    def link_names(self) -> list[str]:
        """Names of all body links and end frames (any of them may be asked for)."""
        return [f.name for f in self.model.frames if f.type == pin.FrameType.BODY]

    def frame_id(self, link: str) -> int:
        fid = self._frame_ids.get(link)
        if fid is None or self.model.frames[fid].type not in (pin.FrameType.BODY, pin.FrameType.JOINT):
            raise KeyError(f"unknown link {link!r} in {self.source}; known links include "
                           f"{[n for n in self.link_names if '_' not in n][:12]}")
        return fid

    def neutral(self) -> np.ndarray:
        """Zero pose standing on the floor: (66,)."""
        q = np.zeros(self.nq)
        if "baseTransZ" in self.joint_names:
            q[self.joint_names.index("baseTransZ")] = self.standing_base_height()
        return q

    def standing_base_height(self) -> float:
        """baseTransZ at which the zero pose stands with its heels on the floor."""
        q = np.zeros(self.nq)
        heel = [n for n in ("lHeel", "rHeel", "lAnkle") if n in self._frame_ids]
        if not heel:
            return 0.0
        return -float(self.positions(q[None], heel[:1])[0, 0, 2])

    def _as_batch(self, q: np.ndarray) -> np.ndarray:
        q = np.asarray(q, dtype=float)
        if q.ndim == 1:
            q = q[None]
        if q.ndim != 2 or q.shape[1] != self.nq:
            raise ValueError(f"q must have shape (N, {self.nq}); got {q.shape}")
        return q

    def to_pinocchio(self, q: np.ndarray) -> np.ndarray:
        """States (N, nq) in state order -> Pinocchio configurations (N, nq)."""
        q = self._as_batch(q)
        q_pin = np.empty_like(q)
        q_pin[:, self.pin_index] = q
        return q_pin

    def positions(self, q: np.ndarray, links: Sequence[str] | str) -> np.ndarray:
        """World positions of links: q (N, nq) -> (N, len(links), 3), metres."""
        links = [links] if isinstance(links, str) else list(links)
        q = self.to_pinocchio(q)
        fids = [self.frame_id(name) for name in links]
        out = np.empty((q.shape[0], len(fids), 3))
        model, data = self.model, self.data
        for n in range(q.shape[0]):
            pin.forwardKinematics(model, data, q[n])
            for k, fid in enumerate(fids):
                out[n, k] = pin.updateFramePlacement(model, data, fid).translation
        return out

    def placements(self, q: np.ndarray, link: str) -> np.ndarray:
        """Homogeneous world poses of one link: (N, 4, 4)."""
        q = self.to_pinocchio(q)
        fid = self.frame_id(link)
        out = np.empty((q.shape[0], 4, 4))
        for n in range(q.shape[0]):
            pin.forwardKinematics(self.model, self.data, q[n])
            out[n] = pin.updateFramePlacement(self.model, self.data, fid).homogeneous
        return out

    def jacobians(self, q: np.ndarray, link: str) -> np.ndarray:
        """Translational Jacobian d(position of link in world)/dq: (N, 3, nq)."""
        q = self.to_pinocchio(q)
        fid = self.frame_id(link)
        out = np.empty((q.shape[0], 3, self.nq))
        for n in range(q.shape[0]):
            jac = pin.computeFrameJacobian(self.model, self.data, q[n], fid,
                                           pin.ReferenceFrame.LOCAL_WORLD_ALIGNED)
            out[n] = jac[:3, self.pin_index]
        return out

    def clip_to_limits(self, q: np.ndarray) -> np.ndarray:
        return np.clip(q, self.lower, self.upper)

    def state_indices(self, names: Iterable[str]) -> list[int]:
        index = {n: i for i, n in enumerate(self.joint_names)}
        missing = [n for n in names if n not in index]
        if missing:
            raise KeyError(f"unknown joints {missing[:5]}")
        return [index[n] for n in names]
