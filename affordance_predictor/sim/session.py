"""One recorded session of one person setting and clearing the table, at 120 Hz.

The session is built as channels on one timeline: the base and the feet come from the
walks (footsteps, heel-off, pelvis bob and sway), the upper body from posture keyframes
(reaching postures by whole-body IK, carry and rest postures, gaze) joined by
minimum-jerk profiles, the legs from analytic IK on the planted feet, and the carried
object from the right wrist. Everything is deterministic from the seed.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np
import torch

from ..body import HumanBody, TorchFK
from ..motion.frames import wrap_angle
from ..scene import Scene, fits
from ..scene.layout import pose_at
from .gait import LEFT, FootState, LegGeometry, leg_ik, max_pelvis_height, pelvis_rotation, standing_feet, walk_gait
from .paths import FPS, WalkPlanner, smooth_polyline, time_walk
from .person import PersonParams
from .profiles import minimum_jerk, skewed_minimum_jerk
from .reach import ReachSolver
from .rotations import yaw_quaternion
from .tasks import initial_layout, next_move, stand_spot

if TYPE_CHECKING:
    from .gaze import Gaze

# Where the wrist ends relative to an object at a grasp: (extra horizontal distance beyond the
# footprint radius, height above the object's base), metres.
GRASP_OFFSETS = {"cup": (0.055, 0.065), "plate": (0.035, 0.045), "jug": (0.07, 0.13), "bowl": (0.05, 0.075)}
UPPER = ("pelvis", "torso", "neck", "head", "linnerShoulder", "lShoulder", "lElbow", "lWrist",
         "rinnerShoulder", "rShoulder", "rElbow", "rWrist")
LEGS = ("lHip", "lKnee", "lAnkle", "rHip", "rKnee", "rAnkle")
MAX_IK_ERROR_M = 0.012
#: Third entry of the gaze's random seed (its stream is independent of the body's).
GAZE_STREAM = 0x6A7E
#: With ``clear_boards``: how far in front of a shelf level's front edge the object's side is
#: when it is drawn out or about to go in, and how much it is lifted off the board for it.
FRONT_CLEARANCE_M = 0.03
LIFT_OFF_M = 0.02
#: The neck and head columns of the upper-body posture (in ``UPPER`` order).
HEAD_COLS = slice(6, 12)


@dataclass
class Session:
    person: PersonParams
    scene_name: str
    q: np.ndarray                         # (T, 66) joint values in body.joint_names order
    joint_names: list[str]
    scale: dict[str, float]               # fixed segment-length joints
    objects: dict[str, np.ndarray]        # body name -> (T, 7) x y z qx qy qz qw
    segments: list[tuple[int, int, str]]  # (start, end, label or "null"), inclusive frames
    actions: list[dict] = field(default_factory=list)
    gaze: "Gaze | None" = None           # eye gaze (sim.gaze), written as MoGaze writes it

    @property
    def frames(self) -> int:
        return len(self.q)


@dataclass
class _Keyframe:
    frame: int
    upper: np.ndarray     # (36,) upper-body joint values
    crouch: float         # pelvis drop (m)
    accel_fraction: float = 0.5


class _Timeline:
    """Accumulates the base/feet channels walk by walk."""

    def __init__(self, xy, yaw, feet: FootState, legs: LegGeometry):
        self.legs = legs
        self.xy, self.yaw, self.feet = np.asarray(xy, float), float(yaw), feet
        self.chunks: dict[str, list[np.ndarray]] = {k: [] for k in (
            "xy", "yaw", "bob", "ankles", "feet_yaw", "feet_pitch", "on_ground", "swing", "env")}
        self.length = 0

    def stand_until(self, frame: int) -> None:
        n = frame - self.length
        if n <= 0:
            return
        ankles = np.concatenate([self.feet.xy, np.full((2, 1), self.legs.ankle_height)], -1)
        c = self.chunks
        c["xy"].append(np.repeat(self.xy[None], n, 0))
        c["yaw"].append(np.full(n, self.yaw))
        c["bob"].append(np.zeros(n))
        c["ankles"].append(np.repeat(ankles[None], n, 0))
        c["feet_yaw"].append(np.repeat(self.feet.yaw[None], n, 0))
        c["feet_pitch"].append(np.zeros((n, 2)))
        c["on_ground"].append(np.ones((n, 2), dtype=np.int8))
        c["swing"].append(np.zeros(n))
        c["env"].append(np.zeros(n))
        self.length = frame

    def walk(self, track, end_feet: FootState) -> tuple[int, int]:
        start = self.length
        c = self.chunks
        c["xy"].append(track.pelvis_xy)
        # Keep yaw continuous across walks (no jump at +-pi).
        yaw = self.yaw + np.unwrap(np.concatenate([[wrap_angle(self.yaw)], track.yaw]))[1:] - wrap_angle(self.yaw)
        c["yaw"].append(yaw)
        c["bob"].append(track.bob)
        c["ankles"].append(track.ankles)
        c["feet_yaw"].append(track.feet_yaw)
        c["feet_pitch"].append(track.feet_pitch)
        c["on_ground"].append(track.on_ground)
        # Left leg forward indicator: +1 at a left landing, -1 at a right one.
        first = track.landings[0][1] if track.landings else LEFT
        sign = 1.0 if first == LEFT else -1.0
        c["swing"].append(sign * np.cos(np.pi * track.clock))
        c["env"].append(track.envelope)
        self.length += len(track.yaw)
        self.xy, self.yaw, self.feet = track.pelvis_xy[-1].copy(), float(yaw[-1]), end_feet
        return start, self.length

    def arrays(self) -> dict[str, np.ndarray]:
        return {k: np.concatenate(v) for k, v in self.chunks.items()}


def front_of(surface, uv: np.ndarray, spot: np.ndarray, radius_m: float) -> np.ndarray:
    """The point (u, v) in front of ``surface`` straight out from ``uv`` towards where the person
    stands (``spot``, world x, y), with an object of ``radius_m`` just clear of the front edge."""
    half = np.asarray(surface.size, dtype=float) / 2.0
    person = surface.to_surface(np.asarray(spot, dtype=float))
    axis = int(np.argmax(np.abs(person) / half))         # the side of the rectangle that faces the person
    out = np.array(uv, dtype=float)
    out[axis] = math.copysign(half[axis] + radius_m + FRONT_CLEARANCE_M, person[axis])
    return out


def _first_clear(xy: np.ndarray, yaw: np.ndarray, held: list[np.ndarray], surface, radius_m: float) -> int | None:
    """The first frame of a walk (pelvis ``xy`` (N, 2), ``yaw`` (N,)) at which every point of
    ``held`` (body frame x, y) lies outside ``surface``'s rectangle, an object of ``radius_m``
    with ``FRONT_CLEARANCE_M`` to spare; None if none does."""
    c, s = np.cos(yaw), np.sin(yaw)
    ok = np.ones(len(xy), bool)
    for h in held:
        world = xy + np.stack([c * h[0] - s * h[1], s * h[0] + c * h[1]], -1)
        ok &= ~surface.contains(surface.to_surface(world), -(radius_m + FRONT_CLEARANCE_M))
    hits = np.flatnonzero(ok)
    return int(hits[0]) if len(hits) else None


class SessionBuilder:
    """Builds one session. ``clear_boards``: an object is taken off a storage level (a shelf
    level, a sideboard's top) and put onto one level with it, moving up or down only in front
    of it, once the person holds it clear of the shelf (otherwise the move between the reach and
    carry postures, in joint space, may take the object through the board above or below)."""

    def __init__(self, scene: Scene, person: PersonParams, seed: int, clear_boards: bool = False):
        self.scene = scene
        self.person = person
        self.clear_boards = clear_boards
        self.rng = np.random.default_rng([person.seed, seed])
        self.body = HumanBody.for_height(person.height_m)
        names = self.body.joint_names
        self.names = names
        self.upper_idx = np.array([names.index(f"{j}Rot{a}") for j in UPPER for a in "XYZ"])
        self.legs = LegGeometry.from_scale(self.body.scale, self.body)
        self.solver = ReachSolver(self.body, person.lean_preference)
        self.planner = WalkPlanner(scene)
        self.z_stand = self.body.standing_base_height() - 0.004
        self.stance_width = 0.191 * person.height_m * 0.9
        self.step_time = 60.0 / person.cadence_spm
        self.rest = self._posture({"rElbowRotY": -0.2, "lElbowRotY": -0.2, "rShoulderRotX": -0.08,
                                   "lShoulderRotX": 0.08, "rShoulderRotY": -0.05, "lShoulderRotY": -0.05})
        self.carry = self._posture({"rElbowRotY": -1.45, "lElbowRotY": -0.2, "rShoulderRotX": -0.12,
                                    "lShoulderRotX": 0.08, "rShoulderRotY": -0.35, "lShoulderRotY": -0.05,
                                    "rElbowRotZ": 0.3, "rWristRotX": -0.2})

    def _in_front(self, surface, uv: np.ndarray, spot, facing: float, reach, spec, eyes: np.ndarray):
        """(upper, crouch): the posture that holds an object standing at ``uv`` on ``surface``,
        reached with ``reach`` from ``spot``, straight out in front of the level (``front_of``)
        and ``LIFT_OFF_M`` above its board, the eyes as in ``eyes``; None where out of reach."""
        front = front_of(surface, uv, spot, spec.footprint.bounding_radius)
        shift = surface.to_world(front)[:2] - surface.to_world(uv)[:2]
        wrist = reach.wrist + np.array([shift[0], shift[1], LIFT_OFF_M])
        res = self.solver.solve(self._full(reach.q[self.upper_idx], spot, facing), wrist)
        if res.error_m > MAX_IK_ERROR_M:
            return None
        upper = res.q[self.upper_idx]
        upper[HEAD_COLS] = eyes[HEAD_COLS]
        return upper, res.crouch_m

    def _held(self, upper: np.ndarray, offset: np.ndarray) -> np.ndarray:
        """Where an object held with ``upper`` (the wrist-to-object ``offset`` of its grasp, body
        frame) is, in the frame of the standing person (x forward, y left): (x, y)."""
        wrist = self.body.positions(self._full(upper, np.zeros(2), 0.0), ["rWrist"])[0, 0]
        return wrist[:2] + np.asarray(offset[:2], dtype=float)

    def _posture(self, values: dict[str, float]) -> np.ndarray:
        q = np.zeros(len(self.names))
        for k, v in values.items():
            q[self.names.index(k)] = v
        return q[self.upper_idx]

    def _full(self, upper: np.ndarray, xy, yaw: float, crouch: float = 0.0) -> np.ndarray:
        q = np.zeros(len(self.names))
        q[0], q[1], q[2], q[5] = xy[0], xy[1], self.z_stand - crouch, yaw
        q[self.upper_idx] = upper
        return q

    # ------------------------------------------------------------------ building
    def build(self, minutes: float) -> Session:
        scene, rng = self.scene, self.rng
        poses = initial_layout(scene, rng)
        start_xy = np.array([scene.room_size[0] * 0.5, 0.6]) + rng.normal(0, 0.1, 2)
        if not self.planner.is_free(start_xy):
            start_xy = np.argwhere(self.planner.free)[0] * self.planner.cell
        yaw0 = rng.uniform(-math.pi, math.pi)
        tl = _Timeline(start_xy, yaw0, standing_feet(start_xy, yaw0, self.stance_width), self.legs)
        keys = [_Keyframe(0, self.rest.copy(), 0.0)]
        self.initial = {k: v.copy() for k, v in poses.items()}
        moves = []          # (body name, grasp contact, place contact, wrist->object offset in body frame, final pose)
        actions: list[dict] = []
        total = int(minutes * 60 * FPS)
        phase, failures = "set", 0
        next_walk = int(0.5 * FPS)
        while tl.length < total:
            move = next_move(scene, poses, phase, rng)
            if move is None or failures > 6:
                phase = "clear" if phase == "set" else "set"
                failures = 0
                continue
            result = self._do_move(move, poses, tl, keys, next_walk)
            if result is None:
                failures += 1
                continue
            failures = 0
            grasp, place, offset, next_walk = result
            poses[move.obj.body_name] = pose_at(move.target, place["target_uv"])
            place["object_pose"] = poses[move.obj.body_name].tolist()
            moves.append((move.obj.body_name, grasp["contact"], place["contact"], offset, poses[move.obj.body_name]))
            actions += [grasp, place]
        tl.stand_until(max(next_walk, keys[-1].frame) + int(0.5 * FPS))
        return self._assemble(tl, keys, moves, actions)

    def _walk(self, tl: _Timeline, start_frame: int, spot, facing) -> tuple[int, int]:
        tl.stand_until(start_frame)
        poly = self.planner.plan(tl.xy, spot)
        walk = time_walk(smooth_polyline(poly), tl.yaw, facing, self.person.walk_speed_mps)
        track, end_feet = walk_gait(walk, tl.feet, self.step_time, self.stance_width,
                                    self.person.walk_speed_mps, self.legs, self.rng)
        return tl.walk(track, end_feet)

    def _reach(self, keys, tl, walk_start, walk_end, target, start_upper, accel_fraction, spot, facing):
        """Add the keyframes of a reach; returns (reach start, contact, posture, crouch) or None."""
        rng, person = self.rng, self.person
        q_start = self._full(start_upper, spot, facing)
        res = self.solver.solve(q_start, target)
        if res.error_m > MAX_IK_ERROR_M:
            return None
        posture = self.solver.look_at(res.q, target)
        upper = posture[self.upper_idx]
        wrist0 = self.body.positions(q_start, ["rWrist"])[0, 0]
        dist = float(np.linalg.norm(target - wrist0))
        duration = _move_time(start_upper, upper,
                              person.reach_time_s * (0.75 + 0.6 * min(dist, 0.9)) * rng.uniform(0.9, 1.1))
        overlap = rng.uniform(0.25, 0.55)
        r0 = max(walk_start + int(0.3 * FPS), walk_end - int(overlap * FPS), keys[-1].frame + int(0.15 * FPS))
        contact = max(r0 + int(duration * FPS), walk_end + int(0.08 * FPS))
        # Gaze leads: the eyes (here the head) settle on the target 0.5-1.2 s before the hand
        # arrives (Land & Hayhoe 2001), turning there over about 0.3 s.
        gaze_upper = start_upper.copy()
        gaze_upper[HEAD_COLS] = self.solver.look_at(q_start, target)[self.upper_idx][HEAD_COLS]
        on_target = contact - int(rng.uniform(0.5, 1.2) * FPS)
        turn_start = on_target - int(0.3 * FPS)
        crouch_now = keys[-1].crouch
        if turn_start > keys[-1].frame and on_target < r0:
            keys.append(_Keyframe(turn_start, start_upper.copy(), crouch_now))
            keys.append(_Keyframe(on_target, gaze_upper, crouch_now))
        keys.append(_Keyframe(r0, gaze_upper, crouch_now))
        keys.append(_Keyframe(contact, upper, res.crouch_m, accel_fraction))
        return r0, contact, res

    def _do_move(self, move, poses, tl: _Timeline, keys, next_walk):
        rng, person = self.rng, self.person
        spec = move.obj
        obj_pose = poses[spec.body_name]
        src_uv = move.source.to_surface(obj_pose[:2])
        n_keys, n_len = len(keys), tl.length
        try:
            g_spot, g_face = stand_spot(self.scene, move.source, src_uv, person.stand_distance_m, self.planner, rng)
            p_spot, p_face = stand_spot(self.scene, move.target, move.target_uv, person.stand_distance_m,
                                        self.planner, rng)
        except RuntimeError:
            return None
        # Wrist target at the grasp: approach from the person's right shoulder side.
        right_shoulder = g_spot + 0.18 * np.array([math.sin(g_face), -math.cos(g_face)])
        approach = right_shoulder - obj_pose[:2]
        approach_yaw = math.atan2(approach[1], approach[0]) + rng.normal(0, math.radians(15))
        extra, height = GRASP_OFFSETS.get(spec.type, (0.05, 0.06))
        radius = spec.footprint.bounding_radius + extra
        wrist_target = np.array([obj_pose[0] + radius * math.cos(approach_yaw),
                                 obj_pose[1] + radius * math.sin(approach_yaw), obj_pose[2] + height])
        snapshot = {k: len(v) for k, v in tl.chunks.items()}, (tl.xy.copy(), tl.yaw, tl.feet)

        def undo():
            del keys[n_keys:]
            for k, n in snapshot[0].items():
                del tl.chunks[k][n:]
            tl.length = n_len
            tl.xy, tl.yaw, tl.feet = snapshot[1]
            return None

        ws, we = self._walk(tl, next_walk, g_spot, g_face)
        prev_upper = keys[-1].upper
        reach = self._reach(keys, tl, ws, we, wrist_target, prev_upper, 0.4, g_spot, g_face)
        if reach is None:
            return undo()
        r0, c_grasp, res_g = reach
        hold = int(rng.uniform(0.12, 0.22) * FPS)
        keys.append(_Keyframe(c_grasp + hold, keys[-1].upper.copy(), res_g.crouch_m))
        out_frames = 0
        if self.clear_boards and move.source.kind != "table":
            # Out of the shelf first, level with the board (then up or down in front of it).
            front = self._in_front(move.source, src_uv, g_spot, g_face, res_g, spec, keys[-1].upper)
            if front is None:
                return undo()
            upper_o, crouch_o = front
            out_frames = max(1, int(_move_time(keys[-1].upper, upper_o, rng.uniform(0.25, 0.4)) * FPS))
            keys.append(_Keyframe(c_grasp + hold + out_frames, upper_o, crouch_o))
        lift = int(_move_time(keys[-1].upper, self.carry, rng.uniform(0.45, 0.7) + 1.5 * keys[-1].crouch) * FPS)
        keys.append(_Keyframe(c_grasp + hold + out_frames + lift, self.carry.copy(), 0.0))
        # Object offset from the wrist in the body frame at the grasp.
        c, s = math.cos(-g_face), math.sin(-g_face)
        d = obj_pose[:3] - res_g.wrist
        offset = np.array([c * d[0] - s * d[1], s * d[0] + c * d[1], d[2]])
        grasp = {"type": "grasp", "object": spec.body_name, "object_type": spec.type, "kind": move.kind,
                 "surface": move.source.name, "start": int(r0), "contact": int(c_grasp),
                 "end": int(c_grasp + hold + out_frames + lift), "wrist_target": wrist_target.tolist(),
                 "object_pose": obj_pose.tolist(), "stand_xy": g_spot.tolist(), "facing": float(g_face)}

        walk2 = c_grasp + hold + out_frames + int((0.1 + (0.3 if res_g.crouch_m > 0.08 else 0.0)) * FPS)
        ws2, we2 = self._walk(tl, walk2, p_spot, p_face)
        if out_frames:
            # Level with the board until the body has taken the object clear of the shelf, then up
            # or down to the carry (the carry posture holds it where the shelf is, seen from there).
            held = [self._held(keys[-2].upper, offset), self._held(self.carry, offset)]
            clear = _first_clear(tl.chunks["xy"][-1], tl.chunks["yaw"][-1], held, move.source,
                                 spec.footprint.bounding_radius)
            if clear is None:
                # Never clear of it (a move between two levels of one shelf): no carry posture,
                # the object stays in front of the shelf until it goes in again.
                keys.pop()
                grasp["end"] = int(keys[-1].frame)
            elif ws2 + clear > keys[-2].frame:
                start = ws2 + clear
                carry_key = keys.pop()
                lift = carry_key.frame - keys[-1].frame
                keys.append(_Keyframe(start, keys[-1].upper.copy(), keys[-1].crouch))
                keys.append(_Keyframe(start + lift, carry_key.upper, carry_key.crouch))
                grasp["end"] = int(start + lift)
        target_xyz = move.target.to_world(move.target_uv)
        c2, s2 = math.cos(p_face), math.sin(p_face)
        offset_world = np.array([c2 * offset[0] - s2 * offset[1], s2 * offset[0] + c2 * offset[1], offset[2]])
        place_wrist = target_xyz - offset_world
        reach2 = self._reach(keys, tl, ws2, we2, place_wrist, keys[-1].upper, 0.45, p_spot, p_face)
        if reach2 is None:
            return undo()
        r1, c_place, res_p = reach2
        if self.clear_boards and move.target.kind != "table":
            # In front of the shelf first, level with the board, then straight in.
            front = self._in_front(move.target, move.target_uv, p_spot, p_face, res_p, spec, keys[-1].upper)
            if front is None:
                return undo()
            upper_i, crouch_i = front
            in_frames = max(1, int(_move_time(upper_i, keys[-1].upper, rng.uniform(0.25, 0.4)) * FPS))
            # Level with the board before the object, held as carried or as in front of the shelf,
            # comes over the shelf (the last frame of the walk with both clear), and at the latest
            # half way between the reach's start and its contact.
            held = [self._held(self.carry, offset), self._held(upper_i, offset)]
            walk_xy, walk_yaw = tl.chunks["xy"][-1], tl.chunks["yaw"][-1]
            rev = _first_clear(walk_xy[::-1], walk_yaw[::-1], held, move.target, spec.footprint.bounding_radius)
            last_clear = ws2 + len(walk_xy) - 1 - rev if rev is not None else ws2
            at = min(c_place - in_frames, last_clear, (keys[-2].frame + c_place) // 2)
            at = max(at, keys[-2].frame + 1)
            if not at < c_place:
                return undo()
            keys.insert(len(keys) - 1, _Keyframe(at, upper_i, crouch_i))
        # The object lands where the hand really put it (IK error is below a centimetre).
        landed_xy = res_p.wrist[:2] + offset_world[:2]
        target_uv = move.target.to_surface(landed_xy)
        if not fits(self.scene, move.target, spec, target_uv, poses, margin=0.0):
            return undo()
        release = int(rng.uniform(0.12, 0.2) * FPS)
        retract = int(_move_time(keys[-1].upper, self.rest, rng.uniform(0.5, 0.75) + 1.5 * res_p.crouch_m) * FPS)
        keys.append(_Keyframe(c_place + release, keys[-1].upper.copy(), res_p.crouch_m))
        keys.append(_Keyframe(c_place + release + retract, self.rest.copy(), 0.0))
        place = {"type": "place", "object": spec.body_name, "object_type": spec.type, "kind": move.kind,
                 "surface": move.target.name, "start": int(r1), "contact": int(c_place),
                 "end": int(c_place + release + retract), "wrist_target": place_wrist.tolist(),
                 "target_uv": target_uv, "stand_xy": p_spot.tolist(), "facing": float(p_face)}
        pause = rng.exponential(person.hesitation_s)
        next_walk = c_place + release + int((0.15 + (0.3 if res_p.crouch_m > 0.08 else 0.0) + pause) * FPS)
        return grasp, place, offset, next_walk

    # ------------------------------------------------------------------ assembly
    def _interpolate(self, keys: list[_Keyframe], n: int) -> tuple[np.ndarray, np.ndarray]:
        upper = np.empty((n, len(self.upper_idx)))
        crouch = np.empty(n)
        upper[: keys[0].frame + 1] = keys[0].upper
        crouch[: keys[0].frame + 1] = keys[0].crouch
        for a, b in zip(keys[:-1], keys[1:]):
            if b.frame <= a.frame:
                raise AssertionError("keyframes out of order")
            lo, hi = a.frame, min(b.frame, n - 1)
            tau = (np.arange(lo, hi + 1) - a.frame) / (b.frame - a.frame)
            s = minimum_jerk(tau) if b.accel_fraction == 0.5 else skewed_minimum_jerk(tau, b.accel_fraction)
            upper[lo:hi + 1] = a.upper + (b.upper - a.upper) * s[:, None]
            crouch[lo:hi + 1] = a.crouch + (b.crouch - a.crouch) * s
        last = keys[-1]
        if last.frame < n:
            upper[last.frame:] = last.upper
            crouch[last.frame:] = last.crouch
        return upper, crouch

    def _assemble(self, tl: _Timeline, keys, moves, actions) -> Session:
        ch = tl.arrays()
        n = tl.length
        names = self.names
        q = np.zeros((n, len(names)))
        upper, crouch = self._interpolate(keys, n)
        q[:, self.upper_idx] = upper
        # Arm swing opposite to the legs, less for an arm that reaches or carries.
        right_gain = np.ones(n)
        for action in actions:
            right_gain[max(0, action["start"] - int(0.3 * FPS)):action["end"]] = 0.0
        for _, c_g, c_p, _, _ in moves:
            right_gain[c_g:c_p] = np.minimum(right_gain[c_g:c_p], 0.15)
        kernel = np.ones(int(0.3 * FPS)) / int(0.3 * FPS)
        right_gain = np.convolve(np.pad(right_gain, len(kernel) // 2, mode="edge"), kernel, mode="valid")[:n]
        amp = self.person.arm_swing_rad * ch["env"]
        q[:, names.index("lShoulderRotY")] += amp * ch["swing"]
        q[:, names.index("rShoulderRotY")] -= amp * ch["swing"] * right_gain
        q[:, names.index("lElbowRotY")] -= 0.3 * amp * (1 + ch["swing"])
        q[:, names.index("pelvisRotZ")] -= math.radians(4) * ch["env"] * ch["swing"]
        q[:, names.index("torsoRotZ")] += math.radians(3) * ch["env"] * ch["swing"]
        q[:, 0:2] = ch["xy"]
        q[:, 5] = ch["yaw"]
        pel = names.index("pelvisRotX")
        rot = pelvis_rotation(q[:, 3:6], q[:, pel:pel + 3])
        z = self.z_stand - crouch + ch["bob"]
        pelvis_xyz = np.concatenate([ch["xy"], z[:, None]], -1)
        feasible = max_pelvis_height(pelvis_xyz, rot, ch["ankles"], self.legs)
        # Smooth the bound from below (a running minimum then a moving average) so the pelvis
        # never jerks, and never exceeds it.
        w = 13
        padded = np.pad(feasible, w, mode="edge")
        run_min = np.min(np.lib.stride_tricks.sliding_window_view(padded, 2 * w + 1), axis=-1)
        smooth = np.convolve(np.pad(run_min, w, mode="edge"), np.ones(2 * w + 1) / (2 * w + 1), mode="valid")
        pelvis_xyz[:, 2] = np.minimum(z, np.minimum(smooth, feasible))
        q[:, 2] = pelvis_xyz[:, 2]
        angles = leg_ik(pelvis_xyz, rot, ch["ankles"], ch["feet_yaw"], ch["feet_pitch"], self.legs)
        for f, side in enumerate("lr"):
            for j, joint in enumerate(("Hip", "Knee", "Ankle")):
                i = names.index(f"{side}{joint}RotX")
                q[:, i:i + 3] = angles[:, f, j]
            # Toes stay flat on the floor while the heel is off.
            q[:, names.index(f"{side}ToeRotY")] = -ch["feet_pitch"][:, f]
        q = np.clip(q, self.body.lower, self.body.upper)

        # Objects: static, except while carried, when they follow the wrist and the body's yaw.
        fk = TorchFK(self.body, ["rWrist"])
        objects = {}
        for spec in self.scene.objects:
            objects[spec.body_name] = np.repeat(self.initial[spec.body_name][None], n, 0)
        for name, c_g, c_p, offset, final in moves:
            with torch.no_grad():
                wrist = fk(torch.from_numpy(q[c_g:c_p + 1]))[:, 0].numpy()
            yaw = q[c_g:c_p + 1, 5]
            c, s = np.cos(yaw), np.sin(yaw)
            pos = wrist + np.stack([c * offset[0] - s * offset[1], s * offset[0] + c * offset[1],
                                    np.full_like(c, offset[2])], -1)
            track = objects[name]
            track[c_g:c_p + 1, :3] = pos
            track[c_g:c_p + 1, 3:] = yaw_quaternion(yaw - yaw[0])
            track[c_p + 1:] = final
        # Where the wrist really was at each contact (noise-free).
        contacts = np.array([a["contact"] for a in actions], dtype=int)
        if len(contacts):
            wrists = self.body.positions(q[contacts], ["rWrist"])[:, 0]
            for a, wpos in zip(actions, wrists):
                a["wrist"] = wpos.tolist()
                if a["type"] == "place":
                    a["target_uv"] = np.asarray(a["target_uv"]).tolist()

        q = add_mocap_noise(q, self.rng, self.body)
        for name in objects:
            objects[name] = objects[name] + np.concatenate(
                [smooth_noise(self.rng, (n, 3), 0.0008, 6), np.zeros((n, 4))], -1)
        segments = segments_from_moves([(c_g, c_p, name) for name, c_g, c_p, _, _ in moves], n)
        return Session(self.person, self.scene.name, q, list(names), self.body.scale, objects, segments, actions)


def _move_time(a: np.ndarray, b: np.ndarray, base_s: float, peak_rate_rps: float = 3.5) -> float:
    """Duration of a minimum-jerk posture change: at least ``base_s``, and long enough that no
    joint turns faster than ``peak_rate_rps`` at the speed peak (1.875 x the mean rate)."""
    return max(base_s, 1.875 * float(np.abs(b - a).max()) / peak_rate_rps)


def smooth_noise(rng: np.random.Generator, shape, sigma: float, corr_frames: int) -> np.ndarray:
    """Gaussian noise low-passed over ``corr_frames`` (optical mocap fits are smooth)."""
    white = rng.normal(0.0, 1.0, (shape[0] + 2 * corr_frames,) + tuple(shape[1:]))
    kernel = np.hanning(2 * corr_frames + 1)
    kernel /= np.sqrt((kernel ** 2).sum())
    out = np.apply_along_axis(lambda x: np.convolve(x, kernel, mode="valid"), 0, white)
    return sigma * out[: shape[0]]


def add_mocap_noise(q: np.ndarray, rng: np.random.Generator, body: HumanBody) -> np.ndarray:
    # Residual jitter of a marker-based skeleton fit: ~1 mm at the segments.
    noise = smooth_noise(rng, q.shape, math.radians(0.05), 6)
    noise[:, :3] = smooth_noise(rng, (len(q), 3), 0.0005, 6)
    return np.clip(q + noise, body.lower, body.upper)


def segments_from_moves(moves: list[tuple[int, int, str]], n: int) -> list[tuple[int, int, str]]:
    """MoGaze segmentation: carried-object segments and 'null' segments between them."""
    segments = []
    cursor = 0
    for c_g, c_p, name in sorted(moves):
        if c_g > cursor:
            segments.append((cursor, c_g - 1, "null"))
        segments.append((c_g, c_p, name))
        cursor = c_p + 1
    if cursor < n:
        segments.append((cursor, n - 1, "null"))
    return segments


def simulate_session(scene: Scene, person: PersonParams, minutes: float, seed: int = 0,
                     gaze: bool = True, clear_boards: bool = False) -> Session:
    """One session; with ``gaze`` also the eye gaze (``sim.gaze``), drawn from a random stream
    of its own so that the body motion of a seed does not depend on it. ``clear_boards``: see
    ``SessionBuilder``."""
    builder = SessionBuilder(scene, person, seed, clear_boards)
    session = builder.build(minutes)
    if gaze:
        from .gaze import simulate_gaze

        rng = np.random.default_rng([person.seed, seed, GAZE_STREAM])
        session.gaze = simulate_gaze(scene, builder.body, session.q, session.actions, rng)
    return session
