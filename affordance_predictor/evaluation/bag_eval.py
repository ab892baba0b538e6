"""Bag evaluation in lock-step: the bag's messages go, in the order a lock-step replay sends
them, into the same buffers the nodes fill (``online.window.MocapBuffers``), and every sample
that starts a cycle runs the nodes' own cycles (``online.cycle``: place, grasp, and the
predictor with the goals of the previous sample, warm starts included). No wall clock is in
the loop, so two runs give identical numbers, and the running suite in lock-step gives the
same predictions (``score_live`` checks it). The predictions are written to an output bag
and scored against the bag's own future skeleton.
"""

from __future__ import annotations

from pathlib import Path
from typing import NamedTuple

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import torch  # noqa: E402

from ..affordance.report import save_figure, write_table  # noqa: E402
from ..atomic import written  # noqa: E402
from ..bags.io import GAZE_TOPIC, SKELETON_TOPIC, BagError, read_bag_messages  # noqa: E402
from ..body import KEY_JOINTS, KEY_WRIST, HumanBody  # noqa: E402
from ..data.history import HORIZON, STEP_S  # noqa: E402
from ..motion.goal import DEFAULTS, GoalConfig  # noqa: E402
from ..online.cycle import (GRASP, PLACE, TORCH_THREADS, Goal, GoalBoard, GraspCycle, PlaceCycle,  # noqa: E402
                            PredictorCycle)
from ..online.inputs import InputError, nearest_indices as _nearest  # noqa: E402
from ..online.window import MocapBuffers, lockstep_order, stamp_seconds  # noqa: E402
from ..scene import fits  # noqa: E402

HORIZONS_MS = (250, 500, 750, 1000, 1250, 1500)
ROWS = ("zero velocity", "VRED", "ours", "oracle goal")
TTC_ROWS = ("VRED", "ours", "oracle goal")
#: The attribution rows (``evaluate_bag(attribution=True)``): the suite's cycle with one of its two
#: estimates replaced by the truth, wherever its goal is of the next contact's kind: the time to
#: that contact (the goal step on the contact's step), or the goal point (the wrist there).
ATTRIBUTION_ROWS = ("ours, true time to contact", "ours, true goal point")


class AtContact(NamedTuple):
    """One cycle whose next contact lies within the horizon."""

    kind: str                   # of the next contact: GRASP or PLACE
    time_s: float               # true time to it
    predicted_s: float          # the time-to-contact model's, NaN where it did not run
    goal_of_kind: bool          # whether the cycle's goal was of that kind
    wrist: tuple                # right-wrist error at the contact, per row of ROWS
    attributed: tuple = ()      # with ``attribution``: the same for each row of ATTRIBUTION_ROWS
#: Bins of the time to the next contact (s) for the error-by-time-to-contact table and plot.
TTC_BINS_S = (0.0, 0.5, 1.0, 1.5, 2.0, 3.0, 4.0, np.inf)
HORIZON_STEPS = np.array(HORIZONS_MS) // int(round(STEP_S * 1000)) - 1     # indices into the 30 steps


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


class OnlineSuite:
    """The suite's three cycles fed from a bag, exactly as the nodes run them: the place and
    grasp cycles post their goals on a board, and the predictor uses those of older samples."""

    def __init__(self, scene, models: Path, config: GoalConfig = DEFAULTS, body: HumanBody | None = None,
                 use_gaze: bool = True):
        self.scene = scene
        #: Feed the bag's /mocap/gaze (when it has one) as the nodes take it.
        self.use_gaze = use_gaze
        self.body = body or HumanBody.from_urdf()
        self.buffers = MocapBuffers(self.body, [o.body_name for o in scene.objects])
        self.place, self.grasp = PlaceCycle(scene, models), GraspCycle(scene, models)
        self.predictor = PredictorCycle(self.body, models, config, scene)
        self.config = config
        self.board = GoalBoard()
        self.board.register(PLACE)
        self.board.register(GRASP)
        self._topics = {f"/mocap/objects/{o.topic_name}/pose": o.body_name for o in scene.objects}
        # As the nodes: a jump back in time starts a new timeline.
        self.buffers.reset_listeners.append(lambda _jump_s: (self.predictor.reset(), self.board.clear()))

    def feed(self, topic: str, msg) -> bool:
        """One bag message into the buffers; True when it starts a cycle (call ``cycle`` then).
        Messages the nodes would reject are skipped, as they are."""
        st = msg.header.stamp
        try:
            if topic == SKELETON_TOPIC:
                return self.buffers.add_skeleton(msg.name, msg.position, st.sec, st.nanosec) is not None
            if topic == GAZE_TOPIC and self.use_gaze:
                v = msg.vector
                self.buffers.add_gaze((v.x, v.y, v.z), stamp_seconds(st.sec, st.nanosec))
                return False
            name = self._topics.get(topic)
            if name is not None:
                p, o = msg.pose.position, msg.pose.orientation
                self.buffers.add_pose(name, (p.x, p.y, p.z), (o.x, o.y, o.z, o.w), stamp_seconds(st.sec, st.nanosec))
        except InputError:
            pass
        return False

    def cycle(self):
        """(window, place output, grasp output, predictor output) on the last sample that
        started a cycle, or None while there is less than 1 s of history."""
        window = self.buffers.window()
        if window is None:
            return None
        pred = self.predictor.run(window, self.board.goal_for(window.stamp, self.config.goal_timeout_s))
        place, grasp = self.place.run(window), self.grasp.run(window)
        self.board.post(PLACE, window.stamp, place.goal)
        self.board.post(GRASP, window.stamp, grasp.goal)
        return window, place, grasp, pred


def evaluate_bag(path: Path, scene, models: Path, out: Path, stride: int = 2, config: GoalConfig = DEFAULTS,
                 log=print, use_gaze: bool = True, attribution: bool = False) -> dict:
    """Scores three ways: every ``stride``-th cycle; the cycles 1.5 s before each contact (the
    Table III protocol); and the right wrist at the moment of contact, for every scored cycle
    whose next contact lies within the horizon. With ``attribution`` the wrist at contact and
    every tick's error by horizon also for ``ATTRIBUTION_ROWS``: two more predictor cycles,
    each with its own warm start, run on every tick with the suite's goal and the true time to
    the next contact or the true wrist there (what each estimate costs)."""
    from tqdm import tqdm

    torch.set_num_threads(TORCH_THREADS)          # as the nodes: the same sums, the same predictions
    body = HumanBody.from_urdf()
    bag = load_bag(path, body, scene)
    body.set_scale({k: v for k, v in bag["scale"].items() if k in body.scale})
    suite = OnlineSuite(scene, models, config, use_gaze=use_gaze)
    # The rows the nodes do not publish: the network alone, and the oracle's goal.
    reference = PredictorCycle(body, models, config)
    t, q = bag["t"], bag["q"]
    contacts = bag_contacts(bag, scene)
    contact_times = np.array([c[0] for c in contacts])
    attributed = ([PredictorCycle(suite.body, models, config, scene) for _ in ATTRIBUTION_ROWS]
                  if attribution else [])
    errors = {r: {"body": [], "wrist": []} for r in ROWS + (ATTRIBUTION_ROWS if attribution else ())}
    errors_before = {r: {"body": [], "wrist": []} for r in ROWS}
    at_contact: list[AtContact] = []
    place_err, place_valid, grasp_err, grasp_right = [], [], [], []
    place_by_time = []           # (time to the placement, squared error, most likely surface right, valid)
    by_ttc = []                  # (true time to the next contact, predicted, 1.5 s errors of TTC_ROWS: body, wrist)
    outputs, vred_outputs, oracle_outputs, scored_stamps = [], {}, {}, set()
    conditioned = 0
    k = -1
    bar = tqdm(desc=path.name, unit="cycle", total=int((t[-1] - t[0]) / STEP_S))
    for topic, _, msg in lockstep_order(read_bag_messages(path)):
        if not suite.feed(topic, msg):
            continue
        res = suite.cycle()
        if res is None:
            continue
        bar.update(1)
        window, place, grasp, pred = res
        newest = window.stamp
        if newest + HORIZON * STEP_S > t[-1] + 1e-6:
            break                                        # no future left to score against
        nxt = np.nonzero(contact_times > newest)[0]       # the contacts still to come
        attributed_futures = [a.prediction.future for a in _attributed(attributed, window, pred.goal, contacts,
                                                                       contact_times, nxt, body, t, q, config)]
        k += 1
        conditioned += pred.used
        outputs.append((newest, pred.prediction.future))
        before = (bool(len(contact_times))
                  and float(np.min(np.abs(contact_times - BEFORE_CONTACT_S - newest))) < STEP_S / 2)
        scored = k % stride == 0
        if scored:
            scored_stamps.add(newest)
        if not scored and not before:
            continue
        qw = window.q
        future_t = newest + STEP_S * np.arange(1, HORIZON + 1)
        truth = q[_nearest(t, future_t)]
        wrist_true = body.positions(truth[-1:], ["rWrist"])[0, 0]
        preds = {"zero velocity": np.repeat(qw[-1:], HORIZON, 0), "VRED": reference.step(qw, None).future,
                 "ours": pred.prediction.future, "oracle goal": reference.step(qw, wrist_true).future}
        reference.reset()                                # the oracle gets no warm start
        tk = body.positions(truth, KEY_JOINTS)
        contact_step = (int(round((contact_times[nxt[0]] - newest) / STEP_S)) if len(nxt) else 0)
        body_1500 = {}                                   # 9 key joints 1.5 s ahead, per row
        wrist_1500 = {}                                  # right wrist 1.5 s ahead, per row
        wrist_at = {}                                    # right wrist at the next contact, per row
        for row, fut in preds.items():
            d = np.linalg.norm(body.positions(fut, KEY_JOINTS) - tk, axis=-1)
            body_1500[row] = d[-1].sum()
            wrist_1500[row] = d[-1, KEY_WRIST]
            if scored:
                errors[row]["body"].append(d.sum(-1)[HORIZON_STEPS])
                errors[row]["wrist"].append(d[HORIZON_STEPS, KEY_WRIST])
                if 1 <= contact_step <= HORIZON:
                    wrist_at[row] = d[contact_step - 1, KEY_WRIST]
            if before:
                errors_before[row]["body"].append(d.sum(-1)[HORIZON_STEPS])
                errors_before[row]["wrist"].append(d[HORIZON_STEPS, KEY_WRIST])
        attributed_at = []                               # the attribution rows' wrist at the next contact
        if scored:
            for row, fut in zip(ATTRIBUTION_ROWS, attributed_futures):
                d = np.linalg.norm(body.positions(fut, KEY_JOINTS) - tk, axis=-1)
                errors[row]["body"].append(d.sum(-1)[HORIZON_STEPS])
                errors[row]["wrist"].append(d[HORIZON_STEPS, KEY_WRIST])
                if wrist_at:
                    attributed_at.append(float(d[contact_step - 1, KEY_WRIST]))
        wrist_attributed = tuple(attributed_at)
        if wrist_at:
            kind = contacts[nxt[0]][1]
            at_contact.append(AtContact(kind, contact_times[nxt[0]] - newest,
                                        pred.time_to_contact_s if pred.time_to_contact_s is not None else np.nan,
                                        pred.goal is not None and pred.goal.kind == kind,
                                        tuple(wrist_at[r] for r in ROWS), wrist_attributed))
        vred_outputs[newest] = preds["VRED"]
        oracle_outputs[newest] = preds["oracle goal"]
        if not scored:
            continue
        by_ttc.append((contact_times[nxt[0]] - newest if len(nxt) else np.inf,
                       pred.time_to_contact_s if pred.time_to_contact_s is not None else np.nan,
                       *[body_1500[r] for r in TTC_ROWS], *[wrist_1500[r] for r in TTC_ROWS]))
        if place.estimate is not None:
            # Where the object really comes to rest: its pose at the placement that ends the
            # carry the estimate is about (``carry_end``). (Not the first pose on a surface after
            # now: right after the grasp the object is still within reach of the surface it came from.)
            s, v = bag["objects"][place.carried]
            rest = carry_end(contacts, place.carried, newest)
            if rest is not None:
                est, final = place.estimate, v[_nearest(s, np.array([rest]))[0]]
                place_err.append(float(np.sum((est.place_point[:2] - final[:2]) ** 2)))
                surface = scene.surfaces[est.surface]
                place_valid.append(fits(scene, surface, scene.object(place.carried),
                                        surface.to_surface(est.place_point[:2]), window.poses))
                place_by_time.append((max(rest - newest, 0.0), place_err[-1], scene.surface_of(final) is surface,
                                      place_valid[-1]))
        if grasp.estimate is not None:
            # Grasp error: the predicted wrist point of the object grasped next, against the
            # wrist when that object starts to move.
            nxt_g = _next_grasp(bag, scene, newest, body, t, q)
            if nxt_g is not None:
                name, wrist_at = nxt_g
                est_g = grasp.estimate
                grasp_err.append(float(np.sum((est_g.points[est_g.objects.index(name)] - wrist_at) ** 2)))
                grasp_right.append(est_g.objects[int(np.argmax(est_g.weights))] == name)
    bar.close()
    out.mkdir(parents=True, exist_ok=True)
    cols = ["prediction", "joints"] + [f"{ms} ms" for ms in HORIZONS_MS]
    rows = _motion_rows(errors)
    md = write_table(rows, cols, out / f"{path.name}_motion",
                     f"{path.name}: mean error (m) by horizon, every {stride}. cycle ({len(errors['VRED']['body'])} "
                     f"predictions; {conditioned} of {k + 1} cycles conditioned on a goal)")
    rows_before = _motion_rows(errors_before)
    md += write_table(rows_before, cols, out / f"{path.name}_before_contact",
                      f"{path.name}: mean error (m) by horizon, predictions starting {BEFORE_CONTACT_S} s before each "
                      f"of {len(errors_before['VRED']['body'])} contacts (the Table III protocol)")
    contact_rows = [{"prediction": row, "right wrist at contact (m)": float(np.mean([c.wrist[i] for c in at_contact]))
                     if at_contact else None, "predictions": len(at_contact)} for i, row in enumerate(ROWS)]
    if attribution:
        contact_rows += [{"prediction": row, "right wrist at contact (m)":
                          float(np.mean([c.attributed[i] for c in at_contact])) if at_contact else None,
                          "predictions": len(at_contact)} for i, row in enumerate(ATTRIBUTION_ROWS)]
    md += write_table(contact_rows, ["prediction", "right wrist at contact (m)", "predictions"],
                      out / f"{path.name}_at_contact",
                      f"{path.name}: right-wrist error at the moment of the next contact, for predictions whose "
                      "next contact lies within the horizon")
    detail_rows = _at_contact_by_time(at_contact)
    md += write_table(detail_rows, list(detail_rows[0]) if detail_rows else ["next contact"],
                      out / f"{path.name}_at_contact_by_time",
                      f"{path.name}: right-wrist error at the moment of the next contact (m), by its kind and the "
                      "true time to it; how often the cycle had a goal of that kind, and the time-to-contact model's error "
                      "there on those cycles (predicted minus true, s)")
    extra = [{"metric": "placeability MSE (m^2, expected point)", "value": float(np.mean(place_err)) if place_err else None,
              "samples": len(place_err)},
             {"metric": "valid-placement rate", "value": float(np.mean(place_valid)) if place_valid else None,
              "samples": len(place_valid)},
             {"metric": "grasp MSE (m^2)", "value": float(np.mean(grasp_err)) if grasp_err else None,
              "samples": len(grasp_err)},
             {"metric": "next object right (most likely)",
              "value": float(np.mean(grasp_right)) if grasp_right else None,
              "samples": len(grasp_right)},
             {"metric": "cycles conditioned on a goal", "value": conditioned / max(k + 1, 1), "samples": k + 1}]
    md += write_table(extra, ["metric", "value", "samples"], out / f"{path.name}_affordances")
    ttc_rows = _by_time_to_contact(by_ttc)
    md += write_table(ttc_rows, list(ttc_rows[0]) if ttc_rows else ["time to next contact (s)"],
                      out / f"{path.name}_by_time_to_contact",
                      f"{path.name}: 9 key joints (sum) and right wrist 1.5 s ahead, and the time-to-contact "
                      "model's error (capped at its 3 s), by the true time to the next contact (scored cycles)")
    place_rows = _place_by_time(place_by_time)
    md += write_table(place_rows, list(place_rows[0]) if place_rows else ["time to placement (s)"],
                      out / f"{path.name}_place_by_time",
                      f"{path.name}: the published place point (surface not given) by the time left to the "
                      "placement (scored cycles while an object is carried)")
    log(md)
    _plot_by_time_to_contact(ttc_rows, out / f"{path.name}_by_time_to_contact.png", path.name)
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
    save_figure(fig, out / f"{path.name}_motion.png", dpi=110)
    plt.close(fig)
    write_predictions(out / f"{path.name}_predictions", body.joint_names, outputs)
    return {"rows": rows, "before_contact": rows_before, "at_contact": contact_rows, "affordances": extra,
            "at_contact_by_time": detail_rows, "by_time_to_contact": ttc_rows,
            "place_by_time": place_rows,
            "contacts": contacts, "predictions": dict(outputs), "vred_predictions": vred_outputs,
            "oracle_predictions": oracle_outputs, "scored": scored_stamps}


def _time_bins(times: np.ndarray):
    """(label, mask) for each bin of ``TTC_BINS_S`` that holds any of ``times``; the last bin
    also holds the cycles with no contact left in the bag (time infinite)."""
    for lo, hi in zip(TTC_BINS_S[:-1], TTC_BINS_S[1:]):
        m = (times >= lo) & ((times < hi) | (np.isinf(hi) & np.isinf(times)))
        if m.any():
            yield (f"{lo:g}-{hi:g}" if np.isfinite(hi) else f">= {lo:g}"), m


def _by_time_to_contact(samples: list) -> list[dict]:
    """Rows per bin of the true time to the next contact: mean 1.5 s error of each row (9 key
    joints, then the right wrist), and the time-to-contact model's mean absolute error (both
    capped at 3 s) where it ran."""
    if not samples:
        return []
    a = np.array(samples, dtype=float)
    n = len(TTC_ROWS)
    rows = []
    for label, m in _time_bins(a[:, 0]):
        ran = m & np.isfinite(a[:, 1])
        row = {"time to next contact (s)": label, "cycles": int(m.sum())}
        for i, name in enumerate(TTC_ROWS):
            row[f"{name} (m)"] = float(a[m, 2 + i].mean())
        row["ours / VRED"] = float(a[m, 3].mean() / max(a[m, 2].mean(), 1e-12))
        for i, name in enumerate(TTC_ROWS):
            row[f"{name} right wrist (m)"] = float(a[m, 2 + n + i].mean())
        row["ours / VRED, right wrist"] = float(a[m, 3 + n].mean() / max(a[m, 2 + n].mean(), 1e-12))
        row["time to contact MAE (s)"] = (float(np.abs(np.minimum(a[ran, 1], 3.0) - np.minimum(a[ran, 0], 3.0)).mean())
                                          if ran.any() else None)
        rows.append(row)
    return rows


def _at_contact_by_time(samples: list[AtContact]) -> list[dict]:
    """Rows per kind of the next contact and bin of the true time to it (within the horizon):
    the wrist error at the contact of each row, the share of cycles whose goal was of the
    contact's kind, and the time-to-contact model's mean signed and absolute error on those
    (a cycle that already took the object for put down times the next grasp instead: its time
    says nothing about the placement)."""
    rows = []
    for kind in (GRASP, PLACE):
        part = [s_ for s_ in samples if s_.kind == kind]
        if not part:
            continue
        time_s = np.array([s_.time_s for s_ in part])
        predicted = np.array([s_.predicted_s for s_ in part], dtype=float)
        of_kind = np.array([s_.goal_of_kind for s_ in part])
        wrist = np.array([s_.wrist for s_ in part], dtype=float)            # (n, len(ROWS))
        # The contact is within the horizon (its step in 1..HORIZON), so the last bin is open. The
        # bins hold steps 1-10, 11-20 and 21-30 (upper edges in; ``_time_bins`` has them out).
        for lo, hi in ((-np.inf, 0.5), (0.5, 1.0), (1.0, np.inf)):
            m = (time_s > lo) & (time_s <= hi)
            if not m.any():
                continue
            ran = m & np.isfinite(predicted) & of_kind
            row = {"next contact": kind, "time to it (s)": f"{max(lo, 0):g}-{min(hi, HORIZON * STEP_S):g}",
                   "cycles": int(m.sum())}
            for i, name in enumerate(ROWS):
                row[f"{name} (m)"] = float(wrist[m, i].mean())
            if part[0].attributed:
                attributed = np.array([s_.attributed for s_ in part], dtype=float)
                for i, name in enumerate(ATTRIBUTION_ROWS):
                    row[f"{name} (m)"] = float(attributed[m, i].mean())
            ours, vred = wrist[m, ROWS.index("ours")].mean(), wrist[m, ROWS.index("VRED")].mean()
            row["ours / VRED"] = float(ours / max(vred, 1e-12))
            row["goal of its kind"] = float(of_kind[m].mean())
            err = predicted[ran] - time_s[ran]
            row["time to contact bias (s)"] = float(err.mean()) if ran.any() else None
            row["time to contact MAE (s)"] = float(np.abs(err).mean()) if ran.any() else None
            rows.append(row)
    return rows


def _place_by_time(samples: list) -> list[dict]:
    """Rows per bin of the time left to the placement: ticks, place MSE, how often the most
    likely surface is the one the object comes to rest on, and the valid rate."""
    if not samples:
        return []
    a = np.array(samples, dtype=float)
    return [{"time to placement (s)": label, "cycles": int(m.sum()), "place MSE (m^2)": float(a[m, 1].mean()),
             "surface right": float(a[m, 2].mean()), "valid": float(a[m, 3].mean())}
            for label, m in _time_bins(a[:, 0])]


def _plot_by_time_to_contact(rows: list[dict], png: Path, name: str) -> None:
    if not rows:
        return
    fig, ax = plt.subplots(figsize=(6.5, 3.8), constrained_layout=True)
    x = np.arange(len(rows))
    for r in TTC_ROWS:
        ax.plot(x, [row[f"{r} (m)"] for row in rows], marker="o", label=r)
    ax.set_xticks(x, [row["time to next contact (s)"] for row in rows])
    ax.set_xlabel("time to the next grasp or placement (s)")
    ax.set_ylabel("error 1.5 s ahead, 9 key joints (m)")
    ax.set_title(f"{name}: every scored cycle", fontsize=9)
    ax.legend(fontsize=8)
    save_figure(fig, png, dpi=110)
    plt.close(fig)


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


def _attributed(cycles: list, window, goal, contacts: list, contact_times: np.ndarray, nxt: np.ndarray, body,
                t, q, config: GoalConfig) -> list:
    """The attribution cycles (``ATTRIBUTION_ROWS``) on one tick (``nxt``: the indices of the
    contacts after it): where the suite's goal is of the next contact's kind, the first gets the
    true time to that contact (a grasp's less ``grasp_hold_s``, which the goal step adds back)
    and the second the true wrist there as its goal point; elsewhere both run as the suite's
    predictor does."""
    if not cycles:
        return []
    if goal is None or not len(nxt) or contacts[nxt[0]][1] != goal.kind:
        return [c.run(window, goal) for c in cycles]
    when = contact_times[nxt[0]]
    timed, pointed = cycles
    contact_s = when - window.stamp - (config.grasp_hold_s if goal.kind == GRASP else 0.0)
    wrist = body.positions(q[_nearest(t, np.array([when]))], ["rWrist"])[0, 0]
    return [timed.run(window, goal, contact_s=contact_s),
            pointed.run(window, Goal(goal.kind, wrist, goal.stamp), exact_goal=True)]


def carry_end(contacts: list[tuple[float, str, str]], obj: str, now: float) -> float | None:
    """When the carry of ``obj`` that an estimate at ``now`` is about ends: the placement of the
    object's carry (grasp to placement, ``bag_contacts``) nearest in time to ``now``; None where
    that carry has no placement in the bag. Inside a carry it is its own placement; outside one
    it is the carry that starts next (the cycles take the object for carried a moment before its track
    leaves its rest) or the one that has just ended (a moment after it came to rest): the next
    placement would then be another carry's, seconds later and maybe on other furniture."""
    carries, start = [], -np.inf
    for when, kind, name in contacts:
        if name != obj:
            continue
        if kind == "grasp":
            start = when
        else:
            carries.append((start, when))
            start = -np.inf
    if start > -np.inf:
        carries.append((start, np.inf))           # still carried when the bag ends: no placement to score
    if not carries:
        return None
    gap = [max(a - now, now - b, 0.0) for a, b in carries]
    end = carries[int(np.argmin(gap))][1]
    return None if np.isinf(end) else float(end)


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
    from rosbags.rosbag2 import StoragePlugin, Writer
    from rosbags.typesys import Stores, get_typestore

    ts = get_typestore(Stores.ROS2_JAZZY)
    T = ts.types
    with written(out) as partial, Writer(partial, version=9, storage_plugin=StoragePlugin.MCAP) as w:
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
    """Compare the predictions that came back from the running nodes in lock-step (``live``: a
    LockstepResult) with the offline computation (``offline``: what ``evaluate_bag`` returned)
    on every cycle, and score both against the bag's future skeleton on the cycles the offline
    pass scored."""
    import json

    body = HumanBody.from_urdf()
    bag = load_bag(path, body, scene)
    body.set_scale({k: v for k, v in bag["scale"].items() if k in body.scale})
    t, q = bag["t"], bag["q"]
    index = {n: i for i, n in enumerate(live.joint_names)}
    order = [index[n] for n in body.joint_names] if live.joint_names else list(range(q.shape[1]))
    offline_preds = offline["predictions"]
    offline_stamps = np.array(sorted(offline_preds))
    before = np.array([c[0] - BEFORE_CONTACT_S for c in offline["contacts"]])
    names = ("zero velocity", "VRED", "ours, live nodes", "ours, offline", "oracle goal")
    rows_live = {r: {"body": [], "wrist": []} for r in names}
    rows_before = {r: {"body": [], "wrist": []} for r in names}
    same, diffs, pos_diffs, missing = 0, [], [], 0
    for stamp, future in live.predictions:
        if len(offline_stamps) == 0:
            break
        j = int(np.argmin(np.abs(offline_stamps - stamp)))
        if abs(offline_stamps[j] - stamp) > 1e-6:
            missing += int(stamp + HORIZON * STEP_S <= t[-1])  # a cycle the offline pass did not run
            continue
        key = offline_stamps[j]
        live_future = np.ascontiguousarray(np.asarray(future)[:, order])
        off = offline_preds[key]
        diffs.append(float(np.abs(live_future - off).max()))
        # The same prediction: every key joint within 1e-6 m of the offline one at every step.
        ours_joints = {"ours, live nodes": body.positions(live_future, KEY_JOINTS),  # (30, 9, 3), used twice
                       "ours, offline": body.positions(off, KEY_JOINTS)}
        pos = float(np.linalg.norm(ours_joints["ours, live nodes"] - ours_joints["ours, offline"], axis=-1).max())
        pos_diffs.append(pos)
        same += pos <= 1e-6
        is_before = bool(len(before)) and float(np.min(np.abs(before - stamp))) < STEP_S / 2
        if key not in offline["scored"] and not is_before:
            continue                                    # not a scored cycle offline
        truth = q[_nearest(t, stamp + STEP_S * np.arange(1, HORIZON + 1))]
        tk = body.positions(truth, KEY_JOINTS)
        zero = np.repeat(q[_nearest(t, np.array([stamp]))], HORIZON, 0)
        for row, fut in (("zero velocity", zero), ("VRED", offline["vred_predictions"][key]),
                         ("ours, live nodes", live_future), ("ours, offline", off),
                         ("oracle goal", offline["oracle_predictions"][key])):
            d = np.linalg.norm((ours_joints[row] if row in ours_joints else body.positions(fut, KEY_JOINTS)) - tk,
                               axis=-1)
            for target in [t_ for t_, on in ((rows_live, key in offline["scored"]), (rows_before, is_before)) if on]:
                target[row]["body"].append(d.sum(-1)[HORIZON_STEPS])
                target[row]["wrist"].append(d[HORIZON_STEPS, KEY_WRIST])
    out.mkdir(parents=True, exist_ok=True)
    cols = ["prediction", "joints"] + [f"{ms} ms" for ms in HORIZONS_MS]
    n = len(diffs)
    rows, rows_b = _motion_rows(rows_live), _motion_rows(rows_before)
    md = write_table(rows, cols, out / f"{path.name}_live",
                     f"{path.name}: the running nodes in lock-step ({len(live.predictions)} predictions for "
                     f"{live.ticks} cycles, {live.stale} on another sample, {live.unanswered} unanswered) against the "
                     f"offline computation, scored on the cycles the offline pass scored")
    md += write_table(rows_b, cols, out / f"{path.name}_live_before_contact",
                      f"{path.name}: the same, predictions starting {BEFORE_CONTACT_S} s before each contact")
    md += (f"\nIdentical to the offline prediction (every key joint within 1e-6 m at every step): {same} of {n} "
           f"cycles; largest key-joint difference {max(pos_diffs) if pos_diffs else float('nan'):.2e} m, largest "
           f"joint-value difference {max(diffs) if diffs else float('nan'):.2e}; {missing} live cycles the offline "
           "pass did not run.\n")
    log(md)
    write_predictions(out / f"{path.name}_live_predictions", body.joint_names,
                      [(s, np.ascontiguousarray(np.asarray(f)[:, order])) for s, f in live.predictions])
    summary = {"ticks": live.ticks, "predictions": len(live.predictions), "stale": live.stale,
               "unanswered": live.unanswered, "compared": n, "identical": same, "not_offline": missing,
               "max_key_joint_difference_m": max(pos_diffs) if pos_diffs else None,
               "max_joint_difference": max(diffs) if diffs else None, "seconds": live.seconds}
    with written(out / f"{path.name}_live_summary.json") as tmp:
        tmp.write_text(json.dumps(summary, indent=1))
    return {"rows": rows, "before_contact": rows_b, **summary}
