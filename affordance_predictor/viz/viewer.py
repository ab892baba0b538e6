"""What RViz or Foxglove show, drawn with matplotlib from the messages the nodes publish.

A bag goes through the suite's cycles (``evaluation.bag_eval.OnlineSuite``, the nodes' own
code); at the chosen moment the messages of ``/predicted_motion/markers``,
``/predicted_motion/links``, ``/affordance/place/markers`` and ``/human_description`` are built
by the nodes' builders and drawn: the room, the skeleton now and predicted (coloured by time),
the swept link spheres, the placeability discs with the goal, and the person's URDF visuals.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from ..affordance.report import save_figure  # noqa: E402


def _points(marker) -> np.ndarray:
    return np.array([[p.x, p.y, p.z] for p in marker.points]).reshape(-1, 3)


def _pick(suite, bag: Path, at_s: float | None):
    """(window, place, grasp, prediction) of the cycle at ``at_s`` s into the bag, or of the
    first cycle that predicts a placement conditioned on its goal about 1 s ahead."""
    from ..bags.io import read_bag_messages

    t0 = None
    for _topic, t_ns, msg in read_bag_messages(bag):
        t0 = t_ns if t0 is None else t0
        if not suite.feed(_topic, msg):
            continue
        out = suite.cycle()
        if out is None:
            continue
        window, place, grasp, pred = out
        elapsed = (t_ns - t0) * 1e-9
        if at_s is not None:
            if elapsed >= at_s:
                return out
        elif place.estimate is not None and pred.used and pred.step is not None and 15 <= pred.step <= 25:
            return out
    raise ValueError(f"{bag}: no cycle {'at %.1f s' % at_s if at_s is not None else 'with a conditioned placement'}"
                     " (give --at SECONDS within the bag)")


def render_viewer(bag: Path, scene, models: Path, out: Path, at_s: float | None = None) -> dict:
    """Draw the viewer topics of one cycle of ``bag`` into ``out`` (PNG); returns what was drawn."""
    from std_msgs.msg import Header

    from ..body import HumanBody
    from ..body.description import description_urdf
    from ..evaluation.bag_eval import OnlineSuite, load_bag
    from ..ros.messages import cloud_to_arrays, place_markers
    from ..ros.views import PredictionViews

    body = HumanBody.from_urdf()
    scale = load_bag(bag, body, scene)["scale"]
    body.set_scale({k: v for k, v in scale.items() if k in body.scale})
    suite = OnlineSuite(scene, models, body=body)
    window, place, _grasp, pred = _pick(suite, bag, at_s)
    views = PredictionViews(suite.body)
    header = Header(frame_id="world")
    links = views.links(pred.prediction.future)
    markers = views.markers(header, links, window.q[-1], pred.prediction.conditioned)
    cloud = cloud_to_arrays(views.cloud(header, links))
    yaws = [float(np.arctan2(s.world_T_surface[1, 0], s.world_T_surface[0, 0])) for s in scene.surfaces]
    placed = place_markers(header, place.estimate.components, yaws, place.estimate.goal) if place.estimate else None
    urdf = ET.fromstring(description_urdf(suite.body))
    by_ns = {m.ns: m for m in markers.markers[1:] if m.ns != "predicted_key_joints"}

    fig = plt.figure(figsize=(13, 6.2), constrained_layout=True)
    ax = fig.add_subplot(1, 2, 1, projection="3d")
    for s in scene.surfaces:
        c, sn = np.cos(s.yaw), np.sin(s.yaw)
        hu, hv = s.size[0] / 2, s.size[1] / 2
        corners = np.array([[-hu, -hv], [hu, -hv], [hu, hv], [-hu, hv], [-hu, -hv]]) @ np.array([[c, sn], [-sn, c]])
        corners += np.asarray(s.center)
        ax.plot(corners[:, 0], corners[:, 1], np.full(5, s.height), color="tab:brown", lw=1.2, alpha=0.7)
    now = by_ns["skeleton_now"]
    seg = _points(now).reshape(-1, 2, 3)
    for a, b in seg:
        ax.plot(*np.stack([a, b]).T, color="k", lw=2.2)
    predicted = by_ns["skeleton_predicted"]
    seg = _points(predicted).reshape(-1, 2, 3)
    colours = [(c.r, c.g, c.b) for c in predicted.colors[::2]]
    for (a, b), colour in zip(seg, colours):
        ax.plot(*np.stack([a, b]).T, color=colour, lw=1.2)
    last = cloud["t"] > cloud["t"].max() - 1e-6
    ax.scatter(cloud["x"][last], cloud["y"][last], cloud["z"][last], s=(cloud["radius"][last] * 400) ** 2 / 40,
               color="tab:red", alpha=0.25, depthshade=False)
    if placed is not None:
        for m in placed.markers[1:]:
            if m.ns == "place_density" and m.color.a > 0.15:       # kernels with some weight
                yaw = 2 * np.arctan2(m.pose.orientation.z, m.pose.orientation.w)
                th = np.linspace(0, 2 * np.pi, 40)
                ell = np.stack([m.scale.x / 2 * np.cos(th), m.scale.y / 2 * np.sin(th)], 1)
                ell = ell @ np.array([[np.cos(yaw), np.sin(yaw)], [-np.sin(yaw), np.cos(yaw)]])
                ax.plot(m.pose.position.x + ell[:, 0], m.pose.position.y + ell[:, 1], np.full(40, m.pose.position.z),
                        color=(m.color.r, m.color.g, m.color.b), alpha=min(1.0, m.color.a + 0.2))
            elif m.ns == "place_goal":
                ax.scatter([m.pose.position.x], [m.pose.position.y], [m.pose.position.z], color="r", s=60)
    centre = _points(now).mean(axis=0)
    ax.set_xlim(centre[0] - 1.3, centre[0] + 1.3)
    ax.set_ylim(centre[1] - 1.3, centre[1] + 1.3)
    ax.set_zlim(0.0, 2.0)
    ax.set_box_aspect((1, 1, 0.77))
    ax.view_init(elev=24, azim=-60)
    ax.set_title("/predicted_motion/markers (black: now; colour: 0.25 … 1.5 s ahead),\n"
                 "/predicted_motion/links at 1.5 s (red), /affordance/place/markers (blue, goal red)", fontsize=9)

    ax2 = fig.add_subplot(1, 2, 2, projection="3d")
    # /human_description: its capsules, posed at the newest sample with its own kinematics.
    import pinocchio as pin

    described = HumanBody(pin.buildModelFromXML(ET.tostring(urdf, encoding="unicode")), source="description")
    q_now = window.q[-1]
    names = [ln.get("name") for ln in urdf.iter("link") if ln.find("visual") is not None]
    placements = {n: described.placements(q_now[None], n)[0] for n in names}
    visuals = 0
    for link in urdf.iter("link"):
        for vis in link.findall("visual"):
            geom = vis.find("geometry")[0]
            origin = vis.find("origin")
            xyz = np.array([float(v) for v in origin.get("xyz").split()])
            rpy = np.array([float(v) for v in origin.get("rpy").split()])
            pose = placements[link.get("name")] @ pin.SE3(pin.rpy.rpyToMatrix(*rpy), xyz).homogeneous
            r = float(geom.get("radius"))
            if geom.tag == "cylinder":
                h = float(geom.get("length"))
                th, zz = np.meshgrid(np.linspace(0, 2 * np.pi, 12), np.array([-h / 2, h / 2]))
                pts = np.stack([r * np.cos(th), r * np.sin(th), zz, np.ones_like(th)], -1) @ pose.T
            else:
                u, v = np.meshgrid(np.linspace(0, 2 * np.pi, 12), np.linspace(0, np.pi, 7))
                pts = np.stack([r * np.cos(u) * np.sin(v), r * np.sin(u) * np.sin(v), r * np.cos(v),
                                np.ones_like(u)], -1) @ pose.T
            ax2.plot_surface(pts[..., 0], pts[..., 1], pts[..., 2], color=(0.85, 0.7, 0.55), alpha=0.9, lw=0)
            visuals += 1
    pelvis = placements[names[0]][:3, 3]
    ax2.set_xlim(pelvis[0] - 0.8, pelvis[0] + 0.8)
    ax2.set_ylim(pelvis[1] - 0.8, pelvis[1] + 0.8)
    ax2.set_zlim(0.0, 1.9)
    ax2.set_box_aspect((1, 1, 1.19))
    ax2.view_init(elev=15, azim=-60)
    ax2.set_title(f"/human_description: {visuals} visuals of the measured body, posed by /mocap/skeleton", fontsize=9)
    save_figure(fig, out, dpi=90)
    plt.close(fig)
    return {"stamp": window.stamp, "conditioned": pred.prediction.conditioned, "goal": pred.goal.kind
            if pred.goal is not None else None, "step": pred.step, "visuals": visuals,
            "links": int(len(np.unique(cloud["link"]))), "place kernels": 0 if placed is None
            else len(place.estimate.components)}
