"""The person's own timing: a correction of the time-to-contact models learnt online.

People differ in pace, and the time-to-contact models, trained on many generated people,
answer for an average one: a person who puts things down briskly is expected late on every
placement. ``ContactTiming`` watches the object tracks of each window for the contacts they
show (an object leaving its resting place: a grasp; coming to rest: a placement, as the bag
evaluation's ``bag_contacts`` finds them, within the last ``TRACK_S``), compares them with
what the models expected on the cycles before, and keeps, per kind of contact, the mean of
those misses shrunk towards none (``prior`` contacts' worth of zero). The predictor subtracts
it from the models' time to contact. It starts at zero for every person and every timeline.
"""

from __future__ import annotations

from collections import deque

import numpy as np

from .window import Window

#: The two kinds of contact (``online.cycle`` uses these).
PLACE, GRASP = "place", "grasp"

#: An object within this of one spot is at rest there (``bag_contacts`` uses the same 5 mm).
REST_M = 0.005
#: ... for at least this long before it leaves (a grasp) or after it arrives (a placement).
STILL_S = 0.5
#: And it moved at least this far within the window: a carry, not mocap jitter.
CARRIED_M = 0.05
#: How much of each object's track (its newest pose on each cycle) a contact is looked for in:
#: a window's span.
TRACK_S = 0.95
#: A cycle's expectation counts for a contact when it came at most this long before it (the
#: horizon) and its goal lay within ``NEAR_M`` of the object (a wrong goal's time says nothing
#: of the person's pace).
BEFORE_S = 1.5
NEAR_M = 0.3
#: A contact needs this many such cycles to count (one seen late in a goal's life says little).
MIN_CYCLES = 5
#: The correction is the mean over this many newest contacts of a kind, so that it follows a
#: person who speeds up or tires, or another person, over a long session.
KEEP_CONTACTS = 50
#: How much later than the contact the object tracks show lies what the models learnt to expect,
#: the hand's arrival (medians on the generated training people, 1260 contacts each): the hand
#: arrives 0.075 s after the object comes to rest within 5 mm, and 0.033 s after a grasp's
#: contact (the object leaving, 0.217 s after the arrival, less the 0.25 s hold). The person's
#: miss is measured against that, so a person timed like the training people is left alone.
MODEL_AFTER_S = {PLACE: 0.075, GRASP: 0.033}


class ContactTiming:
    """Per-kind correction (s) of the expected time to contact, learnt from the contacts seen.

    ``record`` keeps each cycle's model time and goal; ``observe`` reads a window's object
    tracks, and each contact found there adds the median miss of the cycles that expected it
    (model time less the true time; a grasp's true time is the object leaving less ``hold_s``,
    as the goal step adds it back; both plus ``MODEL_AFTER_S``, where the models' own target
    lies). ``correction(kind)`` is the sum of the newest ``KEEP_CONTACTS`` misses over
    (their count + ``prior``), clipped to +-``max_s``; ``max_s`` = 0 switches it off. For a model
    time under ``taper_s`` it is taken in proportion to that time (``correction(kind, model_s)``):
    near the contact the models see the hand at the object, and the whole shift would put the
    goal step where the hand cannot be yet (or already has been)."""

    def __init__(self, prior: float = 2.0, max_s: float = 0.3, hold_s: float = 0.25, taper_s: float = 1.0):
        self.prior, self.max_s, self.hold_s, self.taper_s = prior, max_s, hold_s, taper_s
        self.reset()

    def reset(self) -> None:
        """Forget everything (a new timeline, or another person)."""
        self._cycles: deque = deque()                 # (stamp, kind, model time, goal point)
        self.misses: dict[str, deque] = {PLACE: deque(maxlen=KEEP_CONTACTS), GRASP: deque(maxlen=KEEP_CONTACTS)}
        self._seen: dict[str, tuple[str, float]] = {}  # object -> (kind, time) of its last contact
        self._contacts: deque = deque(maxlen=16)      # times of the newest contacts seen (any object)
        self._tracks: dict[str, deque] = {}           # object -> (stamp, position) of each cycle
        self.stamp = -np.inf

    def correction(self, kind: str, model_s: float | None = None) -> float:
        """The shift (s) to take off a model time of ``kind``; with ``model_s`` (the model's time)
        tapered to none at the contact below ``taper_s``."""
        misses = self.misses.get(kind, ())
        if self.max_s <= 0 or not misses:
            return 0.0
        shift = float(np.clip(sum(misses) / (len(misses) + self.prior), -self.max_s, self.max_s))
        if model_s is not None and self.taper_s > 0:
            shift *= min(1.0, max(float(model_s), 0.0) / self.taper_s)
        return shift

    def record(self, stamp: float, kind: str, model_s: float, point: np.ndarray) -> None:
        """A cycle's model time to contact (before the correction) for its goal ``point``."""
        self._cycles.append((stamp, kind, float(model_s), np.asarray(point, dtype=float)))

    def observe(self, window: Window) -> list[tuple[float, str, str]]:
        """The contacts the object tracks show for the first time, each object's track being its
        newest pose on each window of the last ``TRACK_S`` (cheaper than the window's own tracks,
        and only an object whose ends lie ``CARRIED_M`` apart is looked at): (time, kind,
        object); each is learnt from. Time going back forgets everything first."""
        if window.stamp < self.stamp:
            self.reset()
        self.stamp = window.stamp
        while self._cycles and self._cycles[0][0] < window.stamp - BEFORE_S - 1.5:
            self._cycles.popleft()
        found = []
        for name, pose in window.poses.items():
            track = self._tracks.setdefault(name, deque())
            if not track or window.stamp > track[-1][0]:
                track.append((window.stamp, np.array(pose[:3], dtype=float)))
            while track[0][0] < window.stamp - TRACK_S - 1e-6:
                track.popleft()
            if len(track) < 3 or float(np.linalg.norm(track[0][1] - track[-1][1])) <= CARRIED_M:
                continue
            times = np.array([t for t, _ in track])
            still = int(round(STILL_S / float(np.median(np.diff(times)))))
            if len(track) <= still:
                continue
            contact = _contact(np.stack([p for _, p in track]), times, still)
            if contact is None:
                continue
            when, kind, where = contact
            last = self._seen.get(name)
            if last is not None and last[0] == kind and abs(last[1] - when) < 1.0:
                continue                              # seen on an earlier window already
            self._seen[name] = (kind, when)
            self._learn(when, kind, where)
            self._contacts.append(when)
            found.append((when, kind, name))
        return found

    def _learn(self, when: float, kind: str, where: np.ndarray) -> None:
        before = [c for c in self._contacts if c < when]
        after = max(before) if before else -np.inf   # the cycles since the contact before it
        true_less = (self.hold_s if kind == GRASP else 0.0) - MODEL_AFTER_S[kind]
        misses = [model - (when - stamp - true_less) for stamp, k, model, point in self._cycles
                  if k == kind and after < stamp < when and when - stamp <= BEFORE_S
                  and float(np.linalg.norm(point - where)) <= NEAR_M]
        if len(misses) >= MIN_CYCLES:
            self.misses[kind].append(float(np.median(misses)))


def _crossing(d: np.ndarray, times: np.ndarray, i: int) -> float:
    """When distance ``d`` crossed ``REST_M`` between samples i - 1 and i (linearly): the 50 ms
    of a window's samples would otherwise put every grasp late and every placement late."""
    a, b = d[i - 1], d[i]
    share = 0.0 if b == a else float(np.clip((REST_M - a) / (b - a), 0.0, 1.0))
    return float(times[i - 1] + share * (times[i] - times[i - 1]))


def _contact(p: np.ndarray, times: np.ndarray, still: int) -> tuple[float, str, np.ndarray] | None:
    """A placement (the track ends at rest for ``still`` samples, having come from more than
    ``CARRIED_M`` away) or a grasp (it starts at rest for ``still`` samples and ends more than
    ``CARRIED_M`` away) in one object's (N, 3) positions, with its time and place; else None."""
    to_end = np.linalg.norm(p - p[-1], axis=1)
    if to_end[0] > CARRIED_M and np.all(to_end[-still - 1:] <= REST_M):
        first = int(np.nonzero(to_end > REST_M)[0][-1]) + 1          # first sample at rest
        return _crossing(to_end, times, first), PLACE, p[-1]
    to_start = np.linalg.norm(p - p[0], axis=1)
    if to_start[-1] > CARRIED_M and np.all(to_start[:still + 1] <= REST_M):
        first = int(np.nonzero(to_start > REST_M)[0][0])               # first sample away
        return _crossing(to_start, times, first), GRASP, p[0]
    return None
