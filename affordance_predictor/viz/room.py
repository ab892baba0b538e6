"""Top-down view of the room, and a 3-D stick figure of the body."""

from __future__ import annotations

from pathlib import Path
from typing import Mapping, Sequence

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.patches import Polygon  # noqa: E402

from ..scene import Scene  # noqa: E402

# Bones of the stick figure (pairs of links of the shipped body).
BONES = [("pelvis", "torso"), ("torso", "neck"), ("neck", "head"), ("head", "headTop"),
         ("torso", "linnerShoulder"), ("linnerShoulder", "lShoulder"), ("lShoulder", "lElbow"),
         ("lElbow", "lWrist"), ("lWrist", "lHand"), ("torso", "rinnerShoulder"),
         ("rinnerShoulder", "rShoulder"), ("rShoulder", "rElbow"), ("rElbow", "rWrist"), ("rWrist", "rHand"),
         ("pelvis", "lHip"), ("lHip", "lKnee"), ("lKnee", "lAnkle"), ("lAnkle", "lToe"), ("lToe", "lToeTip"),
         ("pelvis", "rHip"), ("rHip", "rKnee"), ("rKnee", "rAnkle"), ("rAnkle", "rToe"), ("rToe", "rToeTip")]


def _rect(center, yaw, size) -> np.ndarray:
    c, s = np.cos(yaw), np.sin(yaw)
    hu, hv = size[0] / 2, size[1] / 2
    corners = np.array([[-hu, -hv], [hu, -hv], [hu, hv], [-hu, hv]])
    rot = np.array([[c, -s], [s, c]])
    return corners @ rot.T + np.asarray(center)


def draw_room(ax, scene: Scene, poses: Mapping[str, np.ndarray] | None = None) -> None:
    ax.add_patch(Polygon(_rect((scene.room_size[0] / 2, scene.room_size[1] / 2), 0.0, scene.room_size),
                         closed=True, fill=False, lw=2, color="k"))
    for s in scene.surfaces:
        ax.add_patch(Polygon(_rect(s.center, s.yaw, s.size), closed=True, alpha=0.15,
                             color="tab:brown" if s.kind == "table" else "tab:gray"))
    for s in scene.surfaces:
        if s.kind == "table":
            for seat in s.seats:
                ax.plot(*seat, marker="s", color="tab:brown", ms=8, alpha=0.5)
    colors = {"plate": "tab:blue", "cup": "tab:red", "jug": "tab:purple", "bowl": "tab:green"}
    for spec in scene.objects:
        if poses and spec.body_name in poses:
            p = poses[spec.body_name]
            ax.add_patch(plt.Circle((p[0], p[1]), spec.footprint.bounding_radius,
                                    color=colors.get(spec.type, "k"), alpha=0.6))
    ax.set_aspect("equal")
    ax.set_xlim(-0.1, scene.room_size[0] + 0.1)
    ax.set_ylim(-0.1, scene.room_size[1] + 0.1)
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")


def draw_body_3d(ax, body, q: np.ndarray, color: str = "k", alpha: float = 1.0) -> None:
    links = sorted({name for bone in BONES for name in bone})
    p = dict(zip(links, body.positions(q, links)[0]))
    for a, b in BONES:
        seg = np.stack([p[a], p[b]])
        ax.plot(seg[:, 0], seg[:, 1], seg[:, 2], color=color, alpha=alpha, lw=2)


def render_overview(scene: Scene, poses: Mapping[str, np.ndarray], body, poses_q: Sequence[np.ndarray],
                    out: str | Path) -> None:
    """Room from above with the set table, and the body in a few states in 3-D."""
    fig = plt.figure(figsize=(12, 5.5), constrained_layout=True)
    ax = fig.add_subplot(1, 2, 1)
    draw_room(ax, scene, poses)
    for q in poses_q:
        pel = body.positions(q, ["pelvis"])[0, 0]
        ax.plot(pel[0], pel[1], "ko")
    ax.set_title(f"{scene.name}: surfaces, seats and the set table")
    ax3 = fig.add_subplot(1, 2, 2, projection="3d")
    for k, q in enumerate(poses_q):
        draw_body_3d(ax3, body, q, color=plt.cm.viridis(k / max(1, len(poses_q) - 1)))
    ax3.set_box_aspect((1, 1, 1))
    centre = np.mean([body.positions(q, ["pelvis"])[0, 0] for q in poses_q], axis=0)
    for setter, c in zip((ax3.set_xlim, ax3.set_ylim), centre[:2]):
        setter(c - 1.0, c + 1.0)
    ax3.set_zlim(0, 2.0)
    ax3.set_title("body model (66 DoF, MoGaze layout)")
    fig.savefig(out, dpi=100)
    plt.close(fig)


def render_session_topdown(view, stats: dict, out: str | Path) -> None:
    """One session from above: the pelvis path, grasp points and place points."""
    from ..data.history import HISTORY_LINKS, WRIST

    session, scene = view.session, view.scene
    fig, ax = plt.subplots(figsize=(7.5, 7.5), constrained_layout=True)
    draw_room(ax, scene, view.poses_at(0))
    pelvis = view.links[::4, HISTORY_LINKS.index("pelvis")]
    ax.plot(pelvis[:, 0], pelvis[:, 1], lw=0.4, color="0.4", alpha=0.7, label="pelvis path")
    wrist = view.links[:, WRIST]
    grasps = np.array([wrist[e.frame, :2] for e in stats["events"] if e.kind == "grasp"])
    places = np.array([p for _, _, p in stats["place_points"]])
    if len(grasps):
        ax.scatter(grasps[:, 0], grasps[:, 1], s=10, marker="x", color="tab:red", label="wrist at grasp")
    if len(places):
        ax.scatter(places[:, 0], places[:, 1], s=10, marker="o", facecolors="none", color="tab:blue",
                   label="object at place")
    ax.legend(loc="upper right", fontsize=8)
    ax.set_title(f"person {session.person}: {session.frames / session.fps / 60:.1f} min, "
                 f"{len(places)} placements")
    fig.savefig(out, dpi=110)
    plt.close(fig)


def render_rooms(scenes: Sequence[Scene], out: str | Path, columns: int = 4) -> None:
    """Top views of several rooms side by side (procedural layouts), each with its table set."""
    from ..scene.layout import set_table

    rows = (len(scenes) + columns - 1) // columns
    fig, axes = plt.subplots(rows, columns, figsize=(3.2 * columns, 3.0 * rows), squeeze=False)
    for ax, scene in zip(axes.flat, scenes):
        draw_room(ax, scene, set_table(scene))
        levels = sorted(s.height for s in scene.surfaces if s.kind != "table")
        ax.set_title(f"{scene.name}\n{scene.room_size[0]:.1f} x {scene.room_size[1]:.1f} m, levels "
                     + ", ".join(f"{h:.2f}" for h in levels), fontsize=7)
        ax.tick_params(labelsize=6)
        ax.set_xlabel("")
        ax.set_ylabel("")
    for ax in list(axes.flat)[len(scenes):]:
        ax.axis("off")
    fig.tight_layout()
    fig.savefig(out, dpi=110)
    plt.close(fig)
