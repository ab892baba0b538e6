"""Bag evaluation in lock-step: every 50 ms tick of a bag runs the same online computations as
the nodes (carried-object detection, placeability or graspability goal, goal-conditioned
prediction with warm starts), on exactly the samples the nodes would see, with no wall clock
in the loop, so two runs give identical numbers. The predictions are written to an output bag
and scored against the bag's own future skeleton.
"""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import torch  # noqa: E402

from ..affordance.report import write_table  # noqa: E402
from ..bags.io import BagError, read_bag_messages  # noqa: E402
from ..body import KEY_JOINTS, HumanBody  # noqa: E402
from ..online.estimators import GraspEstimator, Kinematics, MotionPredictor, PlaceEstimator, carried_object  # noqa: E402
from ..online.inputs import nearest_indices as _nearest, window_times  # noqa: E402
from ..scene import fits  # noqa: E402

HORIZONS_MS = (250, 500, 750, 1000, 1250, 1500)
ROWS = ("zero velocity", "VRED", "ours", "oracle goal")


def load_bag(path: Path, body: HumanBody, scene) -> dict:
    """Skeleton (stamps, q, scale) and object tracks (stamps, poses) from a bag."""
    names = {o.topic_name: o.body_name for o in scene.objects}
    stamps, qs, scale = [], [], {}
    obj: dict[str, tuple[list, list]] = {}
    index = {n: i for i, n in enumerate(body.joint_names)}
    for topic, _, msg in read_bag_messages(path):
        t = msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9
        if topic == "/mocap/skeleton":
            q = np.empty(len(index))
            seen = 0
            for n, v in zip(msg.name, msg.position):
                i = index.get(n)
                if i is None:
                    scale[n] = float(v)
                else:
                    q[i] = v
                    seen += 1
            if seen != len(index):
                raise BagError(f"{path}: a /mocap/skeleton message lacks {len(index) - seen} of the body's joints")
            stamps.append(t)
            qs.append(q)
        elif topic.startswith("/mocap/objects/"):
            key = topic.split("/")[3]
            if key in names:
                p, o = msg.pose.position, msg.pose.orientation
                s, v = obj.setdefault(names[key], ([], []))
                s.append(t)
                v.append([p.x, p.y, p.z, o.x, o.y, o.z, o.w])
    if len(stamps) < 120 * 3:
        raise BagError(f"{path}: only {len(stamps)} skeleton messages; a bag of at least 3 s is needed")
    return {"t": np.array(stamps), "q": np.array(qs), "scale": scale,
            "objects": {k: (np.array(s), np.array(v)) for k, (s, v) in obj.items()}}


GOAL_GATE_M = 1.2


def evaluate_bag(path: Path, scene, models: Path, out: Path, stride: int = 2, alpha1: float = 1.0,
                 alpha2: float = 30.0, goal_gate_m: float = GOAL_GATE_M, log=print) -> dict:
    from tqdm import tqdm

    torch.set_num_threads(2)
    body = HumanBody.from_urdf()
    bag = load_bag(path, body, scene)
    body.set_scale({k: v for k, v in bag["scale"].items() if k in body.scale})
    kin = Kinematics(body)
    place, grasp = PlaceEstimator(scene, models), GraspEstimator(scene, models)
    ours, plain = MotionPredictor(body, models, alpha1, alpha2), MotionPredictor(body, models, alpha1, alpha2)
    oracle = MotionPredictor(body, models, alpha1, alpha2)
    t, q = bag["t"], bag["q"]
    ticks = np.arange(t[0] + 1.0, t[-1] - 1.5, 0.05)
    fk_links = ["rWrist"]
    errors = {r: {"body": [], "wrist": []} for r in ROWS}
    place_err, place_valid, grasp_err = [], [], []
    outputs = []
    for k, tick in enumerate(tqdm(ticks, desc=path.name, unit="tick")):
        newest = t[_nearest(t, np.array([tick]))[0]]
        times = window_times(newest)
        qw = q[_nearest(t, times)]
        links = kin.links(qw)
        poses = {n: v[_nearest(s, np.array([newest]))[0]] for n, (s, v) in bag["objects"].items()}
        held = carried_object(scene, poses, links[-1, 9])
        goal = None
        if held is not None:
            s, v = bag["objects"][held]
            est = place.estimate(links, v[_nearest(s, times)], poses, held)
            goal = est.goal
            # Where the object really comes to rest: its pose once it stands on a surface again.
            later = np.nonzero((s > newest) & np.array([scene.surface_of(p, z_tol=0.03) is not None for p in v]))[0]
            if len(later):
                final = v[later[0]]
                place_err.append(float(np.sum((est.place_point[:2] - final[:2]) ** 2)))
                surface = scene.surfaces[est.surface]
                place_valid.append(fits(scene, surface, scene.object(held), surface.to_surface(est.place_point[:2]),
                                        poses))
        elif poses:
            est_g = grasp.estimate(links, poses)
            goal = est_g.goal
        if goal is not None and not ours.goal_in_reach(qw, goal, goal_gate_m):
            goal = None
        if k % stride:
            if goal is not None:
                ours.step(qw, goal)                 # keep the warm start as the node does
            continue
        future_t = newest + 0.05 * np.arange(1, 31)
        truth = q[_nearest(t, future_t)]
        wrist_true = body.positions(truth[-1:], fk_links)[0, 0]
        preds = {"zero velocity": np.repeat(qw[-1:], 30, 0), "VRED": plain.step(qw, None).future,
                 "ours": ours.step(qw, goal).future if goal is not None else plain.step(qw, None).future,
                 "oracle goal": oracle.step(qw, wrist_true).future}
        tk = body.positions(truth, KEY_JOINTS)
        steps = np.array(HORIZONS_MS) // 50 - 1
        for row, fut in preds.items():
            d = np.linalg.norm(body.positions(fut, KEY_JOINTS) - tk, axis=-1)
            errors[row]["body"].append(d.sum(-1)[steps])
            errors[row]["wrist"].append(d[steps, KEY_JOINTS.index("rWrist")])
        outputs.append((newest, preds["ours"]))
        if held is None and poses:
            # Grasp error: the predicted wrist point of the object grasped next, against the
            # wrist when that object starts to move.
            nxt = _next_grasp(bag, scene, newest, body, t, q)
            if nxt is not None:
                name, wrist_at = nxt
                grasp_err.append(float(np.sum((est_g.points[est_g.objects.index(name)] - wrist_at) ** 2)))
    out.mkdir(parents=True, exist_ok=True)
    rows = []
    for row in ROWS:
        for part in ("body", "wrist"):
            arr = np.array(errors[row][part])
            rows.append({"prediction": row, "joints": "9 key joints (sum)" if part == "body" else "right wrist",
                         **{f"{ms} ms": float(arr[:, i].mean()) for i, ms in enumerate(HORIZONS_MS)}})
    md = write_table(rows, ["prediction", "joints"] + [f"{ms} ms" for ms in HORIZONS_MS], out / f"{path.name}_motion",
                     f"{path.name}: mean error (m) by horizon over {len(errors['VRED']['body'])} predictions")
    extra = [{"metric": "placeability MSE (m^2, expected point)", "value": float(np.mean(place_err)) if place_err else None,
              "samples": len(place_err)},
             {"metric": "valid-placement rate", "value": float(np.mean(place_valid)) if place_valid else None,
              "samples": len(place_valid)},
             {"metric": "grasp MSE (m^2)", "value": float(np.mean(grasp_err)) if grasp_err else None,
              "samples": len(grasp_err)}]
    md += write_table(extra, ["metric", "value", "samples"], out / f"{path.name}_affordances")
    log(md)
    fig, axes = plt.subplots(1, 2, figsize=(10, 3.6), constrained_layout=True)
    for ax, part in zip(axes, ("body", "wrist")):
        for row in ROWS:
            ax.plot(HORIZONS_MS, np.mean(errors[row][part], axis=0), marker="o", label=row)
        ax.set_xlabel("horizon (ms)")
        ax.set_ylabel("mean error (m)")
        ax.set_title(f"{path.name}: {'9 key joints (sum)' if part == 'body' else 'right wrist'}")
        ax.legend(fontsize=8)
    fig.savefig(out / f"{path.name}_motion.png", dpi=110)
    plt.close(fig)
    write_predictions(out / f"{path.name}_predictions", body.joint_names, outputs)
    return {"rows": rows, "affordances": extra}


def _next_grasp(bag, scene, newest, body, t, q):
    best = None
    for name, (s, v) in bag["objects"].items():
        moving = np.nonzero((s > newest) & (np.linalg.norm(v[:, :3] - v[_nearest(s, np.array([newest]))[0], :3],
                                                               axis=1) > 0.02))[0]
        if len(moving) and (best is None or s[moving[0]] < best[1]):
            best = (name, s[moving[0]])
    if best is None or best[1] - newest > 3.0:
        return None
    return best[0], body.positions(q[_nearest(t, np.array([best[1]]))], ["rWrist"])[0, 0]


def write_predictions(out: Path, joint_names: list[str], outputs) -> None:
    """The predictions as /predicted_motion (trajectory_msgs/JointTrajectory) in a rosbag2 bag."""
    import shutil

    from rosbags.rosbag2 import StoragePlugin, Writer
    from rosbags.typesys import Stores, get_typestore

    ts = get_typestore(Stores.ROS2_JAZZY)
    T = ts.types
    if out.exists():
        shutil.rmtree(out)
    with Writer(out, version=9, storage_plugin=StoragePlugin.MCAP) as w:
        conn = w.add_connection("/predicted_motion", "trajectory_msgs/msg/JointTrajectory", typestore=ts)
        for stamp, future in outputs:
            sec = int(stamp)
            header = T["std_msgs/msg/Header"](stamp=T["builtin_interfaces/msg/Time"](
                sec=sec, nanosec=int(round((stamp - sec) * 1e9)) % 1_000_000_000), frame_id="world")
            points = [T["trajectory_msgs/msg/JointTrajectoryPoint"](
                positions=np.asarray(f, dtype=float), velocities=np.zeros(0), accelerations=np.zeros(0),
                effort=np.zeros(0), time_from_start=T["builtin_interfaces/msg/Duration"](
                    sec=int((k + 1) * 0.05), nanosec=int(round(((k + 1) * 0.05 % 1) * 1e9)) % 1_000_000_000))
                for k, f in enumerate(future)]
            msg = T["trajectory_msgs/msg/JointTrajectory"](header=header, joint_names=list(joint_names), points=points)
            w.write(conn, int(round(stamp * 1e9)), ts.serialize_cdr(msg, "trajectory_msgs/msg/JointTrajectory"))
