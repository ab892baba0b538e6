"""Motion windows at 20 Hz from MoGaze-format sessions: 1 s of history, 1.5 s of future."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..body import HumanBody
from ..data import find_sessions, load_session
from ..data.events import split_people
from ..data.history import HISTORY, HORIZON, STEP  # noqa: F401 (the window constants, named once)
from .frames import reference, to_local


def dataset_people(data: Path) -> list[int]:
    """Every person of a dataset folder."""
    return sorted({p for p, _ in find_sessions(data)})


def session_people(data: Path) -> tuple[list[int], list[int]]:
    """The training and the held-out people of a dataset folder."""
    return split_people(dataset_people(data))


def load_20hz(data: Path, people) -> dict[int, np.ndarray]:
    """Joint trajectories at 20 Hz per person (in the shipped body's joint order)."""
    names = HumanBody.from_urdf().joint_names
    out = {}
    for person, take in find_sessions(data):
        if person in people:
            out[person] = load_session(data, person, take, joint_names=names).q[::STEP].copy()
    return out


def windows(q20: np.ndarray, stride: int = 2, start: int = 0, stop: int | None = None) -> np.ndarray:
    """(T, 66) -> (N, HISTORY + HORIZON, 66) local windows (reference = last history frame)."""
    stop = len(q20) if stop is None else stop
    idx = np.arange(start, stop - HISTORY - HORIZON + 1, stride)
    w = np.stack([q20[i:i + HISTORY + HORIZON] for i in idx])
    return to_local(w, reference(w[:, HISTORY - 1]))
