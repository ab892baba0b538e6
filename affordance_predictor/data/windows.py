"""Training samples cut from sessions: placeability and graspability windows, motion at 20 Hz.

All windows are 1 s of history at 20 Hz (20 steps, every 6th 120 Hz frame) ending at the
sample time. Positions stay in the world frame here; each model expresses them in its own
frame (surface, object or body).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import torch

from ..body import HumanBody, TorchFK
from ..scene import Scene
from .events import Event, events_from_segments
from .history import GAZE_HISTORY, HISTORY, HISTORY_LINKS, MOCAP_HZ, STEP, WRIST
from .mogaze import DatasetError, RecordedSession

#: The times before a placement that Table I scores (4 s ... 0.5 s, every 1/8 s).
PLACE_TIMES_S = tuple(np.round(np.arange(0.5, 4.0001, 0.125), 3))
#: The times the placeability models train on: those, then every 1/2 s from 4.5 s to 9 s before
#: the placement. A node estimates the place on every tick of a carry, and most carries are
#: longer than 4 s (generated default room: median 4.3 s, 60 % over 4 s, 99 % under 6.8 s).
PLACE_TRAIN_TIMES_S = PLACE_TIMES_S + tuple(np.round(np.arange(4.5, 9.0001, 0.5), 3))
GRASP_TIME_S = 1.0


@dataclass
class SessionView:
    """A session with its body (scaled from the file) and the history-link positions cached."""

    session: RecordedSession
    scene: Scene
    body: HumanBody
    links: np.ndarray          # (T, L, 3) positions of HISTORY_LINKS at 120 Hz

    @classmethod
    def build(cls, session: RecordedSession, scene: Scene, body: HumanBody | None = None) -> "SessionView":
        body = body or HumanBody.from_urdf()
        if session.scale:
            known = {k: v for k, v in session.scale.items() if k in body.scale}
            body.set_scale(known)
        if session.joint_names != body.joint_names:
            try:
                order = [session.joint_names.index(n) for n in body.joint_names]
            except ValueError as exc:
                raise DatasetError(f"{session.source}: joint {exc} of the body model is not in the data") from exc
            session.q, session.joint_names = session.q[:, order], list(body.joint_names)
        fk = TorchFK(body, HISTORY_LINKS)
        out = []
        with torch.no_grad():
            for a in range(0, session.frames, 20000):
                out.append(fk(torch.from_numpy(session.q[a:a + 20000])).numpy())
        return cls(session, scene, body, np.concatenate(out) if out else np.zeros((0, len(HISTORY_LINKS), 3)))

    def gaze_window(self, end_frame: int) -> tuple[np.ndarray, np.ndarray, float]:
        """The eye gaze of the ``GAZE_HISTORY`` steps ending at ``end_frame``: world directions
        (40, 3), the eyes at the same frames (40, 3) and 1.0; zeros and 0.0 when the session has
        no gaze, or it is not valid at every step, or the session is not that long yet."""
        frames = end_frame - STEP * np.arange(GAZE_HISTORY - 1, -1, -1)
        none = np.zeros((GAZE_HISTORY, 3), np.float32)
        gaze = getattr(self.session, "gaze", None)
        if gaze is None or frames[0] < 0:
            return none, none, 0.0
        # A loaded session holds a dict (``RecordedSession.gaze``), a generated one ``sim.gaze.Gaze``.
        direction, valid = ((gaze["direction"], gaze["valid"]) if isinstance(gaze, dict)
                            else (gaze.direction, None))
        if valid is not None and not valid[frames].all():
            return none, none, 0.0
        eyes = self.links[frames, HISTORY_LINKS.index("eyes")]
        return direction[frames].astype(np.float32), eyes.astype(np.float32), 1.0

    def poses_at(self, frame: int) -> dict[str, np.ndarray]:
        return {name: track[frame] for name, track in self.session.objects.items()}

    def window_frames(self, end_frame: int) -> np.ndarray | None:
        frames = end_frame - STEP * np.arange(HISTORY - 1, -1, -1)
        return frames if frames[0] >= 0 else None

    def events(self) -> list[Event]:
        return events_from_segments(self.session.segments)


def place_samples(view: SessionView, times_s=PLACE_TRAIN_TIMES_S) -> list[dict]:
    """One sample per placement and time before it, while the object is being carried."""
    scene, session = view.scene, view.session
    samples = []
    last_placed = -1        # the surface of the placement before (any object), -1: none yet
    for event in view.events():
        if event.kind != "place" or event.obj not in session.objects:
            continue
        final = session.objects[event.obj][min(event.frame + 1, session.frames - 1)]
        surface = scene.surface_of(final, z_tol=0.05)
        before, last_placed = last_placed, (-1 if surface is None else surface.index)
        if surface is None:
            continue
        # Where the object stood before this carry (online: ``online.cycle.TaskContext``).
        source = scene.surface_of(session.objects[event.obj][max(event.segment[0] - 1, 0)], z_tol=0.05)
        spec = scene.object(event.obj)
        uv = surface.to_surface(final[:2])
        for t in times_s:
            end = event.frame - int(round(t * MOCAP_HZ))
            frames = view.window_frames(end)
            if frames is None or end < event.segment[0]:
                continue    # not carried yet at that time
            samples.append({
                "person": session.person, "event_frame": event.frame, "frame": end, "tte_s": float(t),
                "object": event.obj, "object_type": spec.type, "surface": surface.index,
                "came_from": -1 if source is None else source.index, "last_placed": before,
                "target_uv": uv.astype(np.float32),
                "skeleton": view.links[frames].astype(np.float32),                      # (20, L, 3)
                "carried": session.objects[event.obj][frames, :3].astype(np.float32),   # (20, 3)
                **dict(zip(("gaze", "gaze_eyes", "gaze_on"), view.gaze_window(end))),
            })
    return samples


def grasp_samples(view: SessionView, times_s=(GRASP_TIME_S,)) -> list[dict]:
    """One sample per grasp and time before it, with the right hand empty."""
    session = view.session
    events = view.events()
    samples = []
    last_place = {}
    for event in events:
        if event.kind == "place":
            last_place[event.obj] = event.frame
    prev_place = -1
    for event in events:
        if event.kind == "place":
            prev_place = event.frame
            continue
        if event.obj not in session.objects:
            continue
        spec = view.scene.object(event.obj)
        wrist = view.links[event.frame, WRIST]
        for t in times_s:
            end = event.frame - int(round(t * MOCAP_HZ))
            frames = view.window_frames(end)
            if frames is None or end <= prev_place:
                continue    # the hand still held the previous object
            objects = {name: track[end] for name, track in session.objects.items()}
            samples.append({
                "person": session.person, "event_frame": event.frame, "frame": end, "tte_s": float(t),
                "object": event.obj, "object_type": spec.type,
                "object_pos": session.objects[event.obj][event.frame, :3].astype(np.float32),
                "wrist_at_grasp": wrist.astype(np.float32),
                "skeleton": view.links[frames].astype(np.float32),
                "objects_now": {k: v[:3].astype(np.float32) for k, v in objects.items()},
                **dict(zip(("gaze", "gaze_eyes", "gaze_on"), view.gaze_window(end))),
            })
    return samples


def motion_sequence(session: RecordedSession, step: int = STEP) -> np.ndarray:
    """The joint trajectory at 20 Hz: (T // 6, J)."""
    return session.q[::step].copy()
