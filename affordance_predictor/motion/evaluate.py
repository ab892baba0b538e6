"""Table III: full-body prediction error 250-1500 ms ahead, on the held-out people.

For every placement on the table and every grasp, the prediction starts 1.5 s before the
contact from 1 s of history. Rows: zero velocity, VRED (delta = 0), ours (goal from the
affordance models: the placeability MDN on the true target surface while carrying, the
Gaussian grasp model for the true object while the hand is empty), and the oracle (goal =
the true wrist position at the end of the horizon). "ours (online cycle)" is what the node
does on the same window: the affordance cycles (``online.cycle``, surface and object *not*
given, the session's eye gaze where it has a stream) make the goal, and the predictor's cycle
puts it on the step the time-to-contact model expects, or uses none when it expects the
contact after the horizon (plus the slack), where the path model sets the base.

Beyond the paper, the "ours" rows also pull the base towards the stance model's prediction of
where the person stands at contact (``stance.py``, from the predicted goal); "ours (wrist goal
only)" is the paper's method with the same goal, and "oracle goal and stance" adds the true
base at the end of the horizon to the oracle wrist goal. A placement's wrist goal is the place
point plus the wrist's offset from the carried object turned to the heading at the placement
(``place_heading``, facing the place point from the stance), as the node's cycle turns it where
it has no earlier prediction (these windows have none).
"""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import torch  # noqa: E402
from tqdm import tqdm  # noqa: E402

from ..affordance.evaluate import PEOPLE_CHOICES  # noqa: E402
from ..affordance.pipeline import dataset_scene  # noqa: E402
from ..affordance.place_model import DEFAULT_MODEL_FILE, PLACE_GAZE_FILE  # noqa: E402
from ..affordance.report import save_figure, write_table  # noqa: E402
from ..body import KEY_JOINTS, KEY_WRIST, HumanBody, TorchFK  # noqa: E402
from ..data import find_sessions, load_session  # noqa: E402
from ..data.history import (HISTORY, HORIZON, MOCAP_HZ, STEP, WRIST, gaze_inputs, grasp_inputs,  # noqa: E402
                            place_inputs, place_row, stack_rows, window_times)
from ..data.windows import SessionView  # noqa: E402
from ..models import load_model  # noqa: E402
from ..online.cycle import GraspCycle, PlaceCycle, PredictorCycle  # noqa: E402
from ..online.estimators import for_gaze, optional_model  # noqa: E402
from ..online.window import Window  # noqa: E402
from .data import dataset_people, session_people  # noqa: E402
from .frames import point_to_local, reference, to_local, to_world  # noqa: E402
from .goal import DEFAULTS, GoalConfig, GoalOptimizer  # noqa: E402
from .stance_model import facing_offset, predict_stance  # noqa: E402

HORIZONS_MS = (250, 500, 750, 1000, 1250, 1500)
ONLINE_ROW = "ours (online cycle)"
ROWS = ("zero velocity", "VRED", "ours (expected)", "ours (most likely kernel)", ONLINE_ROW,
        "ours (wrist goal only)", "oracle goal", "oracle goal and stance")
#: Rows whose solve also has a stance target (the others: the wrist goal alone).
STANCE_ROWS = ("ours (expected)", "ours (most likely kernel)", "oracle goal and stance")
PLACE_MODEL = DEFAULT_MODEL_FILE
GRASP_MODEL = "grasp_gaussian.pt"


class AffordanceGoals:
    """Wrist goals p* from the affordance models for one session, given the true surface or
    object (the paper's protocol), with the model inputs built as online (``data.history``)."""

    def __init__(self, models: Path, scene):
        path = models / PLACE_MODEL
        self.place = load_model(path if path.is_file() else sorted(models.glob("place_*.pt"))[0], "place_mdn")
        # For sessions with eye gaze, the MDN that reads it where the folder has one (as online).
        self.place_gaze = optional_model(models, PLACE_GAZE_FILE, "place_mdn")
        self.grasp = load_model(models / GRASP_MODEL, "grasp_net")
        self.scene = scene
        self.types = scene.object_types

    @torch.no_grad()
    def place_goal(self, view: SessionView, frame: int, obj: str, surface_index: int) -> dict[str, np.ndarray]:
        frames = view.window_frames(frame)
        row = place_row(self.scene, view.links[frames], view.session.objects[obj][frames], view.poses_at(frame), obj,
                        surface_index)
        x = place_inputs(stack_rows([row]), self.scene)
        gaze, eyes, on = view.gaze_window(frame)
        model = for_gaze(self.place, self.place_gaze, bool(on))
        g = gaze_inputs(gaze[None], eyes[None], np.array([float(on)]), 1) if model.config.gaze else {}
        logits, mu, _ = model(x["hist"], x["otype"], x["surface"], x["plane"], x["radius"], x["others"], **g)
        w = torch.softmax(logits, -1)[0]
        surface = self.scene.surfaces[surface_index]
        # The wrist goal: where the wrist is when the carried object stands at the place point.
        wrist_minus_obj = view.links[frame, WRIST] - view.session.objects[obj][frame, :3]
        out = {}
        for name, uv in (("expected", (w[:, None] * mu[0]).sum(0)), ("mode", mu[0, int(w.argmax())])):
            out[name] = surface.to_world(uv.numpy()) + wrist_minus_obj
        return out

    @torch.no_grad()
    def grasp_goal(self, view: SessionView, frame: int, obj: str) -> np.ndarray:
        frames = view.window_frames(frame)
        otype = np.array([[self.types.index(self.scene.object(obj).type)]])
        x = grasp_inputs(view.links[frames][None], view.session.objects[obj][frame, :3][None, None], otype,
                         len(self.types))
        pos = x["objects"][:, 0]
        out = self.grasp(x["hist"], pos, x["otypes"][:, 0])
        return (pos + type(self.grasp).point(out))[0].numpy()


def session_window(view: SessionView, frame: int) -> Window:
    """The window a node would read at ``frame`` of a recorded session (its 120 Hz samples),
    with the session's eye gaze where it has a stream (``SessionView.gaze_window``)."""
    frames = view.window_frames(frame)
    session = view.session
    stamp = frame / MOCAP_HZ
    times = window_times(stamp)

    def track(name: str, _times) -> np.ndarray | None:
        return session.objects[name][frames] if name in session.objects else None

    gaze, eyes, on = view.gaze_window(frame)
    return Window(stamp, frame // STEP, session.q[frames], view.links[frames], times, view.poses_at(frame),
                  dict(session.scale), track, gaze if on else None, eyes if on else None)


def evaluate_motion(data: Path, models: Path, out: Path, log=print, max_events: int | None = None,
                    config: GoalConfig = DEFAULTS, people: str = "held-out") -> dict:
    """Table III on the held-out people of ``data`` (``people="all"``: on every person, for a
    dataset no model saw, such as a room from ``simulate --rooms``)."""
    if people not in PEOPLE_CHOICES:
        raise ValueError(f"people must be one of {PEOPLE_CHOICES}, not {people!r}")
    scene = dataset_scene(data)
    test_people = dataset_people(data) if people == "all" else session_people(data)[1]
    goals = AffordanceGoals(models, scene)
    place_cycle, grasp_cycle = PlaceCycle(scene, models), GraspCycle(scene, models)
    errors = {r: {"body": [], "wrist": []} for r in ROWS}
    kinds, steps_used = [], []
    steps = [ms // 50 for ms in HORIZONS_MS]
    for person, take in find_sessions(data):
        if person not in test_people:
            continue
        body = HumanBody.from_urdf()
        session = load_session(data, person, take, joint_names=body.joint_names)
        body.set_scale({k: v for k, v in session.scale.items() if k in body.scale})
        view = SessionView.build(session, scene, body)
        # The node's predictor cycle, for this person's body; its models serve the protocol rows.
        online = PredictorCycle(body, models, config, scene)
        optimizer = GoalOptimizer(online.vred, body, config)
        stance_model = online.stance_model
        fk = TorchFK(body, KEY_JOINTS)
        table = next(s for s in scene.surfaces if s.kind == "table")
        events = [e for e in view.events()
                  if e.kind == "grasp" or scene.surface_of(session.objects[e.obj][min(e.frame + 1, session.frames - 1)],
                                                           z_tol=0.05) is table]
        if max_events:
            events = events[:max_events]
        for e in tqdm(events, desc=f"person {person}", unit="event"):
            f0 = e.frame - HORIZON * STEP
            hist_frames = f0 - STEP * np.arange(HISTORY - 1, -1, -1)
            if hist_frames[0] < 0:
                continue
            fut_frames = f0 + STEP * np.arange(1, HORIZON + 1)
            hist_world = session.q[hist_frames]
            ref = reference(hist_world[-1:])
            hist_local = torch.from_numpy(to_local(hist_world[None], ref)[0]).float()
            truth = session.q[fut_frames]
            preds = {"zero velocity": np.repeat(hist_world[-1:], HORIZON, 0),
                     "VRED": optimizer.predict(hist_local).numpy()}
            if e.kind == "place":
                g = goals.place_goal(view, f0, e.obj, table.index)
                goal_world = {"ours (expected)": g["expected"], "ours (most likely kernel)": g["mode"]}
            else:
                g = goals.grasp_goal(view, f0, e.obj)
                goal_world = {"ours (expected)": g, "ours (most likely kernel)": g}
            stances = {}
            if e.kind == "place" and config.place_heading != "prediction" and stance_model is not None:
                # The offset of the wrist from the object turned to the heading at the placement, as
                # the node's cycle turns it without a previous prediction (``PredictorCycle.
                # turned_place_goal``), from the stance for the goal with today's offset; that
                # stance is the solve's too.
                offset = view.links[f0, WRIST] - session.objects[e.obj][f0, :3]
                share = config.place_face_share(HORIZON * STEP / MOCAP_HZ)
                for row in ("ours (expected)", "ours (most likely kernel)"):
                    gw = goal_world[row]
                    b = predict_stance(stance_model, scene, view.links[hist_frames], gw, hist_world[-1, 5], True)
                    place = gw - offset
                    gw = place + facing_offset(offset, hist_world[-1, 5], place, b, config.place_lateral_m, share)
                    goal_world[row] = gw
                    stances[np.asarray(gw).tobytes()] = point_to_local(
                        torch.tensor([[b[0], b[1], 0.0]], dtype=torch.float32), torch.from_numpy(ref).float())[0, :2]
            goal_world["ours (wrist goal only)"] = goal_world["ours (expected)"]
            goal_world["oracle goal"] = view.links[fut_frames[-1], WRIST]
            goal_world["oracle goal and stance"] = goal_world["oracle goal"]
            # What the node does on this window: its affordance cycles make the goal (nothing
            # given), its predictor cycle (cold: no earlier cycle to warm-start from) the rest.
            window = session_window(view, f0)
            aff = place_cycle.run(window)
            if aff.goal is None:
                aff = grasp_cycle.run(window)
            online.reset()
            cycle = online.run(window, aff.goal)
            preds[ONLINE_ROW] = cycle.prediction.future
            steps_used.append(cycle.step or 0)
            ref_t = torch.from_numpy(ref).float()
            for row, gw in goal_world.items():
                gw, k = gw if isinstance(gw, tuple) else (gw, None)
                goal_local = point_to_local(torch.from_numpy(np.asarray(gw)[None]).float(), ref_t)[0]
                stance = None
                if row == "oracle goal and stance":
                    stance = torch.from_numpy(to_local(truth[-1:][None], ref)[0, 0, :2]).float()
                elif row in STANCE_ROWS:
                    key = np.asarray(gw).tobytes()          # rows that share a goal share its stance
                    if key not in stances:
                        b = predict_stance(stance_model, scene, view.links[hist_frames], gw, hist_world[-1, 5],
                                           e.kind == "place")
                        stances[key] = point_to_local(torch.tensor([[b[0], b[1], 0.0]], dtype=torch.float32),
                                                      ref_t)[0, :2]
                    stance = stances[key]
                preds[row] = optimizer.solve_fast(hist_local, goal_local, step=k, stance=stance).future.numpy()
            for row in ROWS:
                p = preds[row]
                world = p if row in ("zero velocity", ONLINE_ROW) else to_world(p[None], ref)[0]
                with torch.no_grad():
                    pk = fk(torch.from_numpy(world)).numpy()
                    tk = fk(torch.from_numpy(truth)).numpy()
                d = np.linalg.norm(pk - tk, axis=-1)                       # (T, 9)
                errors[row]["body"].append(d.sum(-1)[np.array(steps) - 1])
                errors[row]["wrist"].append(d[np.array(steps) - 1, KEY_WRIST])
            kinds.append(e.kind)
    out.mkdir(parents=True, exist_ok=True)
    kinds = np.array(kinds)
    tables = {}
    for subset, mask in (("all", np.ones(len(kinds), bool)), ("place", kinds == "place"), ("grasp", kinds == "grasp")):
        rows = []
        for row in ROWS:
            for part in ("body", "wrist"):
                arr = np.array(errors[row][part])[mask]
                rows.append({"prediction": row, "joints": "9 key joints (sum)" if part == "body" else "right wrist",
                             **{f"{ms} ms": float(arr[:, k].mean()) for k, ms in enumerate(HORIZONS_MS)},
                             "p90 at 1500 ms": float(np.percentile(arr[:, -1], 90))})
        tables[subset] = rows
        md = write_table(rows, ["prediction", "joints"] + [f"{ms} ms" for ms in HORIZONS_MS] + ["p90 at 1500 ms"],
                         out / f"table3_{subset}",
                         f"Table III ({subset}: {int(mask.sum())} events): mean error (m) by horizon")
        if subset == "all":
            log(md)
            used = np.array(steps_used)
            log(f"online cycle: unconditioned for {np.mean(used == 0):.0%} of the events, "
                f"median step {int(np.median(used[used > 0])) if (used > 0).any() else 0} of {HORIZON}")
    fig, axes = plt.subplots(1, 2, figsize=(11, 4), constrained_layout=True)
    for ax, part, title in zip(axes, ("body", "wrist"), ("9 key joints (sum)", "right wrist")):
        for row in ROWS:
            ax.plot(HORIZONS_MS, np.mean(errors[row][part], axis=0), marker="o", label=row)
        ax.set_xlabel("horizon (ms)")
        ax.set_ylabel("mean error (m)")
        ax.set_title(title)
        ax.legend(fontsize=8)
    save_figure(fig, out / "table3_errors.png", dpi=120)
    plt.close(fig)
    return tables
