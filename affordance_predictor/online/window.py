"""From mocap samples to the window a cycle reads, and when a cycle runs.

``MocapBuffers`` holds the validated skeleton and object streams (one instance per process:
the nodes of the suite share it, and the bag evaluation feeds one from the bag). Cycles follow
the data, not a timer: the first skeleton sample of each 50 ms period of the *sample clock*
(its header stamp, in integer nanoseconds) starts one (``TickRule``). So the running nodes,
a lock-step replay and the offline evaluation run the same cycles on the same samples, and a
cycle starts the moment its sample arrives.
"""

from __future__ import annotations

import math
import threading
from collections import OrderedDict
from dataclasses import dataclass, field
from typing import Callable, Iterable, Iterator

import numpy as np

from ..bags.io import SKELETON_TOPIC
from ..body import HumanBody
from ..data.history import GAZE_HISTORY, HISTORY_LINKS, RATE_HZ, window_times
from .inputs import InputError, SkeletonValidator, TimedBuffer, validate_gaze, validate_pose

#: A sample more than a period before the newest (a looped bag, a reset clock) or more than
#: ``JUMP_AHEAD_S`` after it is off the timeline. It is refused, unless the samples off the
#: timeline go on, in order, with no sample on the timeline between them, for ``CONFIRM_S``:
#: then they are a new timeline and the buffers start again. So stray stamps, however many,
#: cannot wipe the history while the real stream goes on.
JUMP_AHEAD_S = 1.0
CONFIRM_S = 0.25
MAX_GAP_S = 0.2               # between two samples of a new timeline
#: Samples whose FK ``Kinematics`` keeps, per link set: the 2 s gaze window's 40 in 6 phases.
FK_MEMO = 256


def stamp_ns(sec: int, nanosec: int) -> int:
    return int(sec) * 1_000_000_000 + int(nanosec)


def stamp_seconds(sec: int, nanosec: int) -> float:
    return sec + nanosec * 1e-9


class TickRule:
    """A skeleton sample starts a cycle when it is the first one in a new period of the sample
    clock; ``__call__`` returns that period's index, or None."""

    def __init__(self, rate_hz: float = RATE_HZ):
        self.period_ns = int(round(1e9 / rate_hz))
        self.last: int | None = None

    def __call__(self, t_ns: int) -> int | None:
        k = t_ns // self.period_ns
        if self.last is not None and k <= self.last:
            return None
        self.last = k
        return k


def apply_scale(body: HumanBody, scale: dict[str, float]) -> bool:
    """Give ``body`` the segment lengths of ``scale`` (known names only); True if it changed."""
    current = body.scale            # a copy: read it once
    known = {k: v for k, v in scale.items() if k in current}
    if known and any(abs(current[k] - v) > 1e-6 for k, v in known.items()):
        body.set_scale(known)
        return True
    return False


class Kinematics:
    """FK (Pinocchio) of the history links for 20 Hz windows; the body scale may change."""

    def __init__(self, body: HumanBody):
        self.body = body
        self._cache: tuple[float, np.ndarray] | None = None
        self._eyes: tuple[float, np.ndarray] | None = None
        #: Per link set, the FK of recent samples by the sample's bytes (``_positions``).
        self._rows: dict[tuple, OrderedDict[bytes, np.ndarray]] = {}
        # Nodes of one process share this object from several threads; Pinocchio's data is not
        # thread-safe.
        self._lock = threading.Lock()

    def set_scale(self, scale: dict[str, float]) -> None:
        with self._lock:
            if apply_scale(self.body, scale):
                self._cache = self._eyes = None
                self._rows = {}

    def clear(self) -> None:
        """Forget the last computation (a new timeline)."""
        with self._lock:
            self._cache = self._eyes = None
            self._rows = {}

    def eyes(self, q: np.ndarray, key: float | None = None) -> np.ndarray:
        """(T, 66) -> (T, 3) positions of the eyes (the gaze's origin); cached by ``key`` too."""
        with self._lock:
            if key is not None and self._eyes is not None and self._eyes[0] == key:
                return self._eyes[1]
            out = self._positions(q, ("eyes",))[:, 0]
            if key is not None:
                self._eyes = (key, out)
            return out

    def _positions(self, q: np.ndarray, links: tuple[str, ...]) -> np.ndarray:
        """``body.positions(q, links)``, with FK only for samples not among the last
        ``FK_MEMO`` it was computed for (FK is a function of the sample alone, for a given body
        scale). Consecutive windows share most samples: at 120 Hz, one 20 Hz window is the one
        before it shifted by 5 to 7 samples, so some earlier window holds each of its samples."""
        q = np.ascontiguousarray(q, dtype=float)
        keys = [row.tobytes() for row in q]
        memo = self._rows.setdefault(links, OrderedDict())
        out = np.empty((len(q), len(links), 3))
        todo = []
        for i, k in enumerate(keys):
            row = memo.get(k)
            if row is None:
                todo.append(i)
            else:
                out[i] = row
                memo.move_to_end(k)
        if todo:
            out[todo] = self.body.positions(q[todo], links)
            for i in todo:
                memo[keys[i]] = out[i].copy()
            while len(memo) > FK_MEMO:
                memo.popitem(last=False)
        return out

    def links(self, q_window: np.ndarray, key: float | None = None) -> np.ndarray:
        """(T, 66) -> (T, L, 3); ``key`` (the newest stamp) lets nodes share one computation."""
        with self._lock:
            if key is not None and self._cache is not None and self._cache[0] == key:
                return self._cache[1]
            out = self._positions(q_window, HISTORY_LINKS)
            if key is not None:
                self._cache = (key, out)
            return out


@dataclass
class Window:
    """What one cycle reads: 1 s of history at 20 Hz ending at the newest skeleton sample."""

    stamp: float                        # newest skeleton sample (s, its header stamp)
    tick: int                           # the sample clock's period index of that sample
    q: np.ndarray                       # (20, 66) joint values
    links: np.ndarray                   # (20, L, 3) HISTORY_LINKS positions (world)
    times: np.ndarray                   # (20,) sample times
    poses: dict[str, np.ndarray]        # newest pose (7,) of each object seen
    scale: dict[str, float] = field(default_factory=dict)
    _track: Callable[[str, np.ndarray], np.ndarray | None] | None = None
    #: (40, 3) unit eye-gaze directions over the last 2 s (``GAZE_HISTORY`` steps at 20 Hz), and
    #: the eyes at the same times; None without a gaze stream (or not 2 s of it yet).
    gaze: np.ndarray | None = None
    gaze_eyes: np.ndarray | None = None

    def track(self, name: str) -> np.ndarray | None:
        """(20, 7) poses of object ``name`` at the window's times, or None if not covered."""
        return None if self._track is None else self._track(name, self.times)


class MocapBuffers:
    """Validated mocap streams (rclpy-free): the ROS layer converts each message and calls
    ``add_skeleton`` / ``add_pose`` (which raise ``InputError`` for a bad one); the bag
    evaluation does the same with the bag's messages."""

    def __init__(self, body: HumanBody, object_names: Iterable[str] = (), rate_hz: float = RATE_HZ):
        self.validator = SkeletonValidator(body.joint_names, body.scale_joint_names)
        self.skeleton = TimedBuffer(seconds=3.0)
        self.objects: dict[str, TimedBuffer] = {n: TimedBuffer(seconds=3.0) for n in object_names}
        self.object_last: dict[str, float] = {}
        #: The optional eye-gaze stream (``add_gaze``).
        self.gaze = TimedBuffer(seconds=3.0)
        self.gaze_last = -np.inf
        self.scale: dict[str, float] = {}
        self.kinematics = Kinematics(body)
        self.ticks = TickRule(rate_hz)
        #: The last sample that started a cycle: (tick index, stamp in s).
        self.trigger: tuple[int, float] | None = None
        #: Called with the tick index whenever a sample starts a cycle (the nodes wake up).
        self.listeners: list[Callable[[int], None]] = []
        #: Called with the jump (s, > 0) when time jumped back and the buffers were cleared.
        self.reset_listeners: list[Callable[[float], None]] = []
        self.timelines = 1                        # how many timelines were seen (1 + the jumps back)
        self._candidate: list[float] = []         # stamps of a possible new timeline
        self._period_s = 1.0 / rate_hz
        self._rate_hz = rate_hz

    def _off_timeline(self, stamp: float) -> None:
        """A sample off the timeline: an InputError, or, once such samples have gone on for
        ``CONFIRM_S`` with none on the timeline between them, a new timeline."""
        cand = self._candidate
        if not (cand and cand[-1] < stamp <= cand[-1] + MAX_GAP_S):
            cand.clear()
        cand.append(stamp)
        last = self.validator.last_stamp
        if cand[-1] - cand[0] < CONFIRM_S:
            where = f"{last - stamp:.3f} s before" if stamp < last else f"{stamp - last:.3f} s after"
            raise InputError(f"stamp {stamp:.6f} s is {where} the previous one ({last:.6f} s); a new timeline (a "
                             f"looped bag, a reset clock) is taken once such samples go on for {CONFIRM_S} s")
        self.reset()
        for listener in list(self.reset_listeners):
            listener(last - stamp)

    def reset(self) -> None:
        """Forget every sample: the next ones start a new timeline."""
        self.validator.last_stamp = -np.inf
        self.skeleton = TimedBuffer(seconds=self.skeleton.keep_s)
        self.objects = {n: TimedBuffer(seconds=b.keep_s) for n, b in self.objects.items()}
        self.object_last.clear()
        self.gaze = TimedBuffer(seconds=self.gaze.keep_s)
        self.gaze_last = -np.inf
        self.ticks = TickRule(self._rate_hz)
        self.trigger = None
        self.kinematics.clear()
        self._candidate = []
        self.timelines += 1

    def add_skeleton(self, names, positions, sec: int, nanosec: int) -> int | None:
        """Validate and buffer one skeleton sample; its tick index if it starts a cycle."""
        stamp = stamp_seconds(sec, nanosec)
        last = self.validator.last_stamp
        if math.isfinite(last) and math.isfinite(stamp) and not (
                last - self._period_s <= stamp <= last + JUMP_AHEAD_S):
            self._off_timeline(stamp)
        elif math.isfinite(stamp) and stamp > last:
            self._candidate = []                  # the timeline goes on
        sample = self.validator(names, positions, stamp)
        if sample.scale:
            self.scale = sample.scale
        self.skeleton.add(sample.stamp, sample.q)
        tick = self.ticks(stamp_ns(sec, nanosec))
        if tick is not None:
            self.trigger = (tick, sample.stamp)
            for listener in list(self.listeners):
                listener(tick)
        return tick

    def add_pose(self, name: str, position, quaternion, stamp: float) -> None:
        """Validate and buffer one pose of a known object (unknown names are ignored)."""
        if name not in self.objects:
            return
        pose = validate_pose(position, quaternion, stamp, self.object_last.get(name, -np.inf))
        self.object_last[name] = stamp
        self.objects[name].add(stamp, pose)

    def add_gaze(self, direction, stamp: float) -> None:
        """Validate and buffer one eye-gaze direction (unit vector, world)."""
        value = validate_gaze(direction, stamp, self.gaze_last)
        self.gaze_last = stamp
        self.gaze.add(stamp, value)

    def window(self, trigger: tuple[int, float] | None = None) -> Window | None:
        """The window ending at the last sample that started a cycle (or at ``trigger``, an
        earlier one: (tick, stamp)), from what had arrived up to that sample (so a sample
        arriving while a cycle runs changes nothing); None while there is less than 1 s of
        history."""
        trigger = self.trigger if trigger is None else trigger
        if trigger is None:
            return None
        tick, newest = trigger
        times = window_times(newest)
        q = self.skeleton.at(times, until=newest)
        if q is None:
            return None
        if self.scale:
            self.kinematics.set_scale(self.scale)
        poses = {}
        for name, buf in self.objects.items():
            pose = buf.newest_until(newest)
            if pose is not None:
                poses[name] = pose
        gaze_times = window_times(newest, GAZE_HISTORY)
        gaze = self.gaze.at(gaze_times, until=newest)
        gaze_q = self.skeleton.at(gaze_times, until=newest) if gaze is not None else None
        eyes = None if gaze_q is None else self.kinematics.eyes(gaze_q, key=newest)
        return Window(newest, tick, q, self.kinematics.links(q, key=newest), times, poses, dict(self.scale),
                      lambda name, t: self._object_track(name, t, newest),
                      None if eyes is None else np.asarray(gaze, dtype=float), eyes)

    def _object_track(self, name: str, times: np.ndarray, until: float) -> np.ndarray | None:
        buf = self.objects.get(name)
        return None if buf is None else buf.at(times, until=until)


def lockstep_order(messages: Iterable[tuple[str, int, object]]) -> Iterator[tuple[str, int, object]]:
    """Bag messages in the order a lock-step replay delivers them: within each group of equal
    log times, the skeleton sample last, so that a cycle it starts sees the objects of its frame."""
    group: list[tuple[str, int, object]] = []
    for item in messages:
        if group and item[1] != group[0][1]:
            yield from sorted(group, key=lambda m: m[0] == SKELETON_TOPIC)
            group = []
        group.append(item)
    yield from sorted(group, key=lambda m: m[0] == SKELETON_TOPIC)
