"""Validation of incoming mocap samples and the history buffers the estimators read.

Every check raises ``InputError`` with a message that says what was wrong; the nodes count
and log them (throttled) and keep running.
"""

from __future__ import annotations

import math
import threading
from collections import deque
from dataclasses import dataclass

import numpy as np

from ..data.history import window_times  # noqa: F401 (the window's sample times, named once)


class InputError(ValueError):
    pass


@dataclass
class SkeletonSample:
    stamp: float            # s
    q: np.ndarray           # (66,) in the body's joint order
    scale: dict[str, float]


def _short(name, limit: int = 40) -> str:
    """A name for a log line: hostile names may be long or odd."""
    text = str(name)
    return text if len(text) <= limit else text[:limit] + f"... ({len(text)} characters)"


class SkeletonValidator:
    """Checks a JointState-like (names, positions, stamp) against the body model."""

    def __init__(self, joint_names: list[str], scale_names: list[str]):
        self.joint_names = list(joint_names)
        self.index = {n: i for i, n in enumerate(joint_names)}
        self.scale_names = set(scale_names)
        self.last_stamp = -math.inf

    def __call__(self, names, positions, stamp: float) -> SkeletonSample:
        # Cheap checks first, so that a hostile message costs little: its size is bounded by
        # what the body model can name, and nothing below is worse than linear in it.
        limit = len(self.index) + len(self.scale_names)
        if len(names) > limit or len(positions) > limit:
            raise InputError(f"{len(names)} joint names and {len(positions)} positions: more than the body "
                             f"model's {limit} joints")
        names, positions = list(names), list(positions)
        if names == getattr(self, "_last_names", None):
            return self._fast(positions, stamp)      # same layout as the last good message
        if len(names) != len(positions):
            raise InputError(f"{len(names)} joint names but {len(positions)} positions")
        if len(set(names)) != len(names):
            seen, dup = set(), []
            for n in names:
                if n in seen:
                    dup.append(n)
                seen.add(n)
            raise InputError(f"duplicated joint names {[_short(n) for n in dup[:5]]}")
        unknown = [n for n in names if n not in self.index and n not in self.scale_names]
        if unknown:
            raise InputError(f"unknown joints {[_short(n) for n in unknown[:5]]} (not in the body model)")
        missing = [n for n in self.joint_names if n not in set(names)]
        if missing:
            raise InputError(f"missing joints {missing[:5]} ({len(missing)} of {len(self.joint_names)})")
        values = np.asarray(positions, dtype=float)
        if not np.isfinite(values).all():
            bad = [n for n, v in zip(names, values) if not math.isfinite(v)]
            raise InputError(f"non-finite values for {bad[:5]}")
        if not math.isfinite(stamp) or stamp <= 0:
            raise InputError(f"invalid stamp {stamp}")
        if stamp <= self.last_stamp:
            raise InputError(f"stamp {stamp:.6f} s is not after the previous one ({self.last_stamp:.6f} s)")
        q = np.empty(len(self.joint_names))
        scale = {}
        for n, v in zip(names, values):
            i = self.index.get(n)
            if i is None:
                scale[n] = float(v)
            else:
                q[i] = v
        self.last_stamp = stamp
        # Remember the layout: later messages with the same names only need the value checks.
        self._last_names = names
        self._order = np.array([self.index.get(n, -1) for n in names])
        self._moving = self._order >= 0
        self._scale_names = [n for n in names if n not in self.index]
        return SkeletonSample(stamp, q, scale)

    def _fast(self, positions, stamp: float) -> SkeletonSample:
        if len(positions) != len(self._order):
            raise InputError(f"{len(self._order)} joint names but {len(positions)} positions")
        values = np.asarray(positions, dtype=float)
        if not np.isfinite(values).all():
            bad = [n for n, v in zip(self._last_names, values) if not math.isfinite(v)]
            raise InputError(f"non-finite values for {bad[:5]}")
        if not math.isfinite(stamp) or stamp <= self.last_stamp:
            raise InputError(f"stamp {stamp:.6f} s is not after the previous one ({self.last_stamp:.6f} s)")
        q = np.empty(len(self.joint_names))
        q[self._order[self._moving]] = values[self._moving]
        self.last_stamp = stamp
        return SkeletonSample(stamp, q, dict(zip(self._scale_names, values[~self._moving].tolist())))


def validate_pose(position, quaternion, stamp: float, last_stamp: float) -> np.ndarray:
    """-> (7,) x y z qx qy qz qw, or InputError. (Plain floats: this runs at 120 Hz per object.)"""
    values = [float(v) for v in position] + [float(v) for v in quaternion]
    if not all(math.isfinite(v) for v in values):
        raise InputError("non-finite position or orientation")
    norm = math.sqrt(sum(v * v for v in values[3:]))
    if abs(norm - 1.0) > 0.01:
        raise InputError(f"quaternion norm {norm:.3f} is not 1")
    if not math.isfinite(stamp) or stamp <= last_stamp:
        raise InputError(f"stamp {stamp:.6f} s is not after the previous one ({last_stamp:.6f} s)")
    return np.array(values[:3] + [v / norm for v in values[3:]])


def validate_gaze(direction, stamp: float, last_stamp: float) -> np.ndarray:
    """-> (3,) unit gaze direction, or InputError (a direction must be finite and of length 1
    within 5 %, stamped after the previous one)."""
    values = [float(v) for v in direction]
    if not all(math.isfinite(v) for v in values):
        raise InputError("non-finite gaze direction")
    norm = math.sqrt(sum(v * v for v in values))
    if abs(norm - 1.0) > 0.05:
        raise InputError(f"gaze direction has length {norm:.3f}; /mocap/gaze carries a unit vector")
    if not math.isfinite(stamp) or stamp <= last_stamp:
        raise InputError(f"stamp {stamp:.6f} s is not after the previous one ({last_stamp:.6f} s)")
    return np.array([v / norm for v in values])


class TimedBuffer:
    """The newest (stamp, value) pairs of one stream, bounded in time and count, with lookup
    of the samples nearest to given times."""

    def __init__(self, seconds: float = 3.0, max_samples: int = 4000):
        self.stamps: deque[float] = deque(maxlen=max_samples)
        self.values: deque = deque(maxlen=max_samples)
        self.keep_s = seconds
        self._lock = threading.Lock()      # written by the input thread, read by the cycles

    def add(self, stamp: float, value) -> None:
        with self._lock:
            self.stamps.append(stamp)
            self.values.append(value)
            while self.stamps and stamp - self.stamps[0] > self.keep_s:
                self.stamps.popleft()
                self.values.popleft()

    def __len__(self) -> int:
        return len(self.stamps)

    @property
    def newest_stamp(self) -> float | None:
        return self.stamps[-1] if self.stamps else None

    @property
    def newest(self):
        return self.values[-1] if self.values else None

    def newest_until(self, until: float):
        """The newest value stamped at or before ``until``, or None."""
        with self._lock:
            for i in range(len(self.stamps) - 1, -1, -1):
                if self.stamps[i] <= until:
                    return self.values[i]
        return None

    def at(self, times: np.ndarray, tolerance: float = 0.05, until: float | None = None) -> np.ndarray | None:
        """Values nearest to each time (stacked), or None if the buffer does not cover them;
        with ``until`` only samples stamped at or before it count (what had arrived by then)."""
        with self._lock:
            if not self.stamps:
                return None
            stamps = np.fromiter(self.stamps, float, len(self.stamps))
            if until is not None:
                stamps = stamps[:int(np.searchsorted(stamps, until, side="right"))]
                if not len(stamps):
                    return None
            if times[0] < stamps[0] - tolerance or times[-1] > stamps[-1] + tolerance:
                return None
            return np.stack([self.values[i] for i in nearest_indices(stamps, times)])


def nearest_indices(stamps: np.ndarray, times: np.ndarray) -> np.ndarray:
    """Index of the sample nearest to each time, in sorted stamps: (len(times),)."""
    idx = np.clip(np.searchsorted(stamps, times), 0, len(stamps) - 1)
    prev = np.clip(idx - 1, 0, len(stamps) - 1)
    return np.where(np.abs(stamps[prev] - times) < np.abs(stamps[idx] - times), prev, idx)


