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
from ..online.estimators import CONTACT_SLACK_S, GraspEstimator, Kinematics, MotionPredictor, PlaceEstimator, carried_object  # noqa: E402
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


MOVING_M_S = 0.15             # object speed above which it is being carried
BEFORE_CONTACT_S = 1.5       # the Table III protocol: predictions start this long before contact


def bag_contacts(bag: dict, scene) -> list[tuple[float, str, str]]:
    """Grasps and placements seen in the object tracks: (time, "grasp" | "place", object).

    An object is carried while it moves faster than ``MOVING_M_S``, and stays carried through
    pauses off every surface; the grasp is when it leaves its resting place (by 5 mm), the
    placement when it comes to rest again."""
    out = []
    for name, (s, v) in bag["objects"].items():
        if len(s) < 3:
            continue
        # Speed over +-0.1 s: mocap noise stays far below the threshold, carrying far above.
        lo = np.searchsorted(s, s - 0.1)
        hi = np.minimum(np.searchsorted(s, s + 0.1), len(s) - 1)
        speed = np.linalg.norm(v[hi, :3] - v[lo, :3], axis=1) / np.maximum(s[hi] - s[lo], 1e-6)
        moving = speed > MOVING_M_S
        runs, a = [], None
        for i, m in enumerate(moving):
            if m and a is None:
                a = i
            elif not m and a is not None:
                runs.append([a, i])
                a = None
        if a is not None:
            runs.append([a, len(s) - 1])
        merged = []
        for r in runs:
            if merged and (s[r[0]] - s[merged[-1][1]] < 0.3 or
                           any(scene.surface_of(p, z_tol=0.03) is None for p in v[merged[-1][1]:r[0]])):
                merged[-1][1] = r[1]
            else:
                merged.append(r)
        for a, b in merged:
            if s[b] - s[a] < 0.5:
                continue                                 # a nudge, not a carry
            if a > 0:
                rest = v[np.searchsorted(s, s[a] - 0.5), :3]
                while a > 0 and np.linalg.norm(v[a - 1, :3] - rest) > 0.005:
                    a -= 1
                out.append((float(s[a]), "grasp", name))
            if b < len(s) - 1:
                rest = v[min(np.searchsorted(s, s[b] + 0.5), len(s) - 1), :3]
                while b < len(s) - 1 and np.linalg.norm(v[b, :3] - rest) > 0.005:
                    b += 1
                out.append((float(s[b]), "place", name))
    return sorted(out)


def evaluate_bag(path: Path, scene, models: Path, out: Path, stride: int = 2, alpha1: float = 1.0,
                 alpha2: float = 30.0, contact_slack_s: float = CONTACT_SLACK_S, log=print) -> dict:
    """Scores three ways: every ``stride``-th tick; the ticks 1.5 s before each contact (the
    Table III protocol); and the right wrist at the moment of contact, for every scored tick
    whose next contact lies within the horizon."""
    from tqdm import tqdm

    torch.set_num_threads(2)
    body = HumanBody.from_urdf()
    bag = load_bag(path, body, scene)
    body.set_scale({k: v for k, v in bag["scale"].items() if k in body.scale})
    kin = Kinematics(body)
    place, grasp = PlaceEstimator(scene, models), GraspEstimator(scene, models)
    ours = MotionPredictor(body, models, alpha1, alpha2, contact_slack_s=contact_slack_s, scene=scene)
    plain = MotionPredictor(body, models, alpha1, alpha2)
    oracle = MotionPredictor(body, models, alpha1, alpha2)
    t, q = bag["t"], bag["q"]
    # 20 Hz ticks from 1 s in (built per element: a float step would drift at epoch magnitudes).
    ticks = t[0] + (1.0 + 0.05 * np.arange(int(np.floor((t[-1] - t[0] - 2.5) / 0.05)) + 1))
    contacts = bag_contacts(bag, scene)
    contact_times = np.array([c[0] for c in contacts])
    before = {}                                          # tick index -> contact
    for c in contacts:
        k = int(round((c[0] - BEFORE_CONTACT_S - ticks[0]) / 0.05))
        if 0 <= k < len(ticks) and abs(ticks[k] + BEFORE_CONTACT_S - c[0]) < 0.05:
            before[k] = c
    fk_links = ["rWrist"]
    wrist_index = KEY_JOINTS.index("rWrist")
    errors = {r: {"body": [], "wrist": []} for r in ROWS}
    errors_before = {r: {"body": [], "wrist": []} for r in ROWS}
    at_contact = {r: [] for r in ROWS}
    place_err, place_valid, grasp_err = [], [], []
    outputs, vred_outputs, oracle_outputs = [], {}, {}
    for k, tick in enumerate(tqdm(ticks, desc=path.name, unit="tick")):
        # The newest skeleton sample a node has at the tick (lock-step replay sends those <= tick).
        newest = t[max(int(np.searchsorted(t, tick + 1e-5, side="right")) - 1, 0)]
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
        step, stance = None, None
        if goal is not None:
            step = ours.goal_step(ours.time_to_contact(links, qw, goal, held is not None))
            if step is None:
                goal = None                          # contact beyond the horizon, or happening now
            else:
                stance = ours.stance(links, qw, goal, held is not None)
        if k % stride and k not in before:
            if goal is not None:
                ours.step(qw, goal, step, stance)    # keep the warm start as the node does
            continue
        future_t = newest + 0.05 * np.arange(1, 31)
        truth = q[_nearest(t, future_t)]
        wrist_true = body.positions(truth[-1:], fk_links)[0, 0]
        preds = {"zero velocity": np.repeat(qw[-1:], 30, 0), "VRED": plain.step(qw, None).future,
                 "ours": ours.step(qw, goal, step, stance).future if goal is not None else plain.step(qw, None).future,
                 "oracle goal": oracle.step(qw, wrist_true).future}
        tk = body.positions(truth, KEY_JOINTS)
        steps = np.array(HORIZONS_MS) // 50 - 1
        nxt = np.nonzero(contact_times > newest)[0]
        contact_step = (int(round((contact_times[nxt[0]] - newest) / 0.05)) if len(nxt) else 0)
        for row, fut in preds.items():
            d = np.linalg.norm(body.positions(fut, KEY_JOINTS) - tk, axis=-1)
            if k % stride == 0:
                errors[row]["body"].append(d.sum(-1)[steps])
                errors[row]["wrist"].append(d[steps, wrist_index])
                if 1 <= contact_step <= 30:
                    at_contact[row].append(d[contact_step - 1, wrist_index])
            if k in before:
                errors_before[row]["body"].append(d.sum(-1)[steps])
                errors_before[row]["wrist"].append(d[steps, wrist_index])
        outputs.append((newest, preds["ours"]))
        vred_outputs[newest] = preds["VRED"]
        oracle_outputs[newest] = preds["oracle goal"]
        if held is None and poses and k % stride == 0:
            # Grasp error: the predicted wrist point of the object grasped next, against the
            # wrist when that object starts to move.
            nxt_g = _next_grasp(bag, scene, newest, body, t, q)
            if nxt_g is not None:
                name, wrist_at = nxt_g
                grasp_err.append(float(np.sum((est_g.points[est_g.objects.index(name)] - wrist_at) ** 2)))
    out.mkdir(parents=True, exist_ok=True)
    cols = ["prediction", "joints"] + [f"{ms} ms" for ms in HORIZONS_MS]
    rows = _motion_rows(errors)
    md = write_table(rows, cols, out / f"{path.name}_motion",
                     f"{path.name}: mean error (m) by horizon, every {stride}. tick ({len(errors['VRED']['body'])} "
                     "predictions)")
    rows_before = _motion_rows(errors_before)
    md += write_table(rows_before, cols, out / f"{path.name}_before_contact",
                      f"{path.name}: mean error (m) by horizon, predictions starting {BEFORE_CONTACT_S} s before each "
                      f"of {len(errors_before['VRED']['body'])} contacts (the Table III protocol)")
    contact_rows = [{"prediction": row, "right wrist at contact (m)": float(np.mean(at_contact[row]))
                     if at_contact[row] else None, "predictions": len(at_contact[row])} for row in ROWS]
    md += write_table(contact_rows, ["prediction", "right wrist at contact (m)", "predictions"],
                      out / f"{path.name}_at_contact",
                      f"{path.name}: right-wrist error at the moment of the next contact, for predictions whose "
                      "next contact lies within the horizon")
    extra = [{"metric": "placeability MSE (m^2, expected point)", "value": float(np.mean(place_err)) if place_err else None,
              "samples": len(place_err)},
             {"metric": "valid-placement rate", "value": float(np.mean(place_valid)) if place_valid else None,
              "samples": len(place_valid)},
             {"metric": "grasp MSE (m^2)", "value": float(np.mean(grasp_err)) if grasp_err else None,
              "samples": len(grasp_err)}]
    md += write_table(extra, ["metric", "value", "samples"], out / f"{path.name}_affordances")
    log(md)
    fig, axes = plt.subplots(2, 2, figsize=(10, 7), constrained_layout=True)
    for r, (errs, what) in enumerate(((errors, "every tick"), (errors_before, f"{BEFORE_CONTACT_S} s before contact"))):
        for ax, part in zip(axes[r], ("body", "wrist")):
            for row in ROWS:
                if errs[row][part]:
                    ax.plot(HORIZONS_MS, np.mean(errs[row][part], axis=0), marker="o", label=row)
            ax.set_xlabel("horizon (ms)")
            ax.set_ylabel("mean error (m)")
            ax.set_title(f"{path.name}, {what}: {'9 key joints (sum)' if part == 'body' else 'right wrist'}",
                         fontsize=9)
            ax.legend(fontsize=8)
    fig.savefig(out / f"{path.name}_motion.png", dpi=110)
    plt.close(fig)
    write_predictions(out / f"{path.name}_predictions", body.joint_names, outputs)
    return {"rows": rows, "before_contact": rows_before, "at_contact": contact_rows, "affordances": extra,
            "contacts": contacts, "predictions": dict(outputs), "vred_predictions": vred_outputs,
            "oracle_predictions": oracle_outputs}


def _motion_rows(errors: dict) -> list[dict]:
    """{prediction: {"body": [...], "wrist": [...]}} -> table rows of mean error by horizon."""
    rows = []
    for row, parts in errors.items():
        for part in ("body", "wrist"):
            arr = np.array(parts[part]).reshape(-1, len(HORIZONS_MS))
            rows.append({"prediction": row, "joints": "9 key joints (sum)" if part == "body" else "right wrist",
                         **{f"{ms} ms": float(arr[:, i].mean()) if len(arr) else None
                            for i, ms in enumerate(HORIZONS_MS)}})
    return rows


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


def score_live(path: Path, scene, live, offline: dict, out: Path, log=print) -> dict:
    """Score the predictions that came back from the running nodes in lock-step (``live``: a
    LockstepResult) against the bag's future skeleton, next to the offline lock-step
    computation (``offline``: what ``evaluate_bag`` returned) on the same ticks."""
    body = HumanBody.from_urdf()
    bag = load_bag(path, body, scene)
    body.set_scale({k: v for k, v in bag["scale"].items() if k in body.scale})
    t, q = bag["t"], bag["q"]
    index = {n: i for i, n in enumerate(live.joint_names)}
    order = [index[n] for n in body.joint_names] if live.joint_names else list(range(q.shape[1]))
    offline_preds = offline["predictions"]
    offline_stamps = np.array(sorted(offline_preds))
    before = np.array([c[0] - BEFORE_CONTACT_S for c in offline["contacts"]])
    steps = np.array(HORIZONS_MS) // 50 - 1
    wrist = KEY_JOINTS.index("rWrist")
    names = ("zero velocity", "VRED", "ours, live nodes", "ours, offline", "oracle goal")
    rows_live = {r: {"body": [], "wrist": []} for r in names}
    rows_before = {r: {"body": [], "wrist": []} for r in names}
    same, diffs = 0, []
    for stamp, future in live.predictions:
        if len(offline_stamps) == 0:
            break
        j = int(np.argmin(np.abs(offline_stamps - stamp)))
        if abs(offline_stamps[j] - stamp) > 1e-6 or stamp + 1.5 > t[-1]:
            continue                                    # not a scored tick offline
        truth = q[_nearest(t, stamp + 0.05 * np.arange(1, 31))]
        tk = body.positions(truth, KEY_JOINTS)
        live_future = np.ascontiguousarray(np.asarray(future)[:, order])
        off = offline_preds[offline_stamps[j]]
        diff = float(np.abs(live_future - off).max())
        diffs.append(diff)
        same += diff < 1e-4
        is_before = bool(len(before)) and float(np.min(np.abs(before - stamp))) < 0.025
        key = offline_stamps[j]
        zero = np.repeat(q[_nearest(t, np.array([stamp]))], 30, 0)
        for row, fut in (("zero velocity", zero), ("VRED", offline["vred_predictions"][key]),
                         ("ours, live nodes", live_future), ("ours, offline", off),
                         ("oracle goal", offline["oracle_predictions"][key])):
            d = np.linalg.norm(body.positions(fut, KEY_JOINTS) - tk, axis=-1)
            for target in ([rows_live, rows_before] if is_before else [rows_live]):
                target[row]["body"].append(d.sum(-1)[steps])
                target[row]["wrist"].append(d[steps, wrist])
    out.mkdir(parents=True, exist_ok=True)
    cols = ["prediction", "joints"] + [f"{ms} ms" for ms in HORIZONS_MS]

    n = len(diffs)
    rows, rows_b = _motion_rows(rows_live), _motion_rows(rows_before)
    md = write_table(rows, cols, out / f"{path.name}_live",
                     f"{path.name}: the running nodes in lock-step ({len(live.predictions)} predictions for "
                     f"{live.ticks} ticks, {live.stale} on an older sample, {live.unanswered} unanswered) against the "
                     f"offline computation, on the {n} ticks both scored")
    md += write_table(rows_b, cols, out / f"{path.name}_live_before_contact",
                      f"{path.name}: the same, predictions starting {BEFORE_CONTACT_S} s before each contact")
    md += (f"\nIdentical to the offline prediction (max |difference| < 1e-4): {same} of {n} ticks; "
           f"median max |difference| {float(np.median(diffs)) if diffs else float('nan'):.2e}.\n")
    log(md)
    write_predictions(out / f"{path.name}_live_predictions", body.joint_names,
                      [(s, np.ascontiguousarray(np.asarray(f)[:, order])) for s, f in live.predictions])
    summary = {"ticks": live.ticks, "predictions": len(live.predictions), "stale": live.stale,
               "unanswered": live.unanswered, "compared": n, "identical": same,
               "median_max_difference": float(np.median(diffs)) if diffs else None, "seconds": live.seconds}
    import json

    (out / f"{path.name}_live_summary.json").write_text(json.dumps(summary, indent=1))
    return {"rows": rows, "before_contact": rows_b, **summary}
