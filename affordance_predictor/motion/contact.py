"""Time to contact, training: how long until the right hand reaches the current goal.

The affordance models say *where* the wrist will be at the next grasp or placement, not
*when*. Online, a goal may be 4 s away (the person still walks to the shelf) or 0.3 s away
(the hand is about to close), and pinning it to the end of the 1.5 s horizon would bend the
prediction the wrong way in both cases. ``ContactTimeNet`` regresses the time to contact
from the same 1 s history the affordance models read, seen from the goal in the person's
heading frame, plus whether an object is carried. The predictor then puts the goal on the
step where contact is expected, and leaves the network alone when contact lies beyond the
horizon.

Training samples are every 0.1 s of each phase of the training people: from the previous
placement (or the session start) to a grasp with the hand empty, and from the grasp to the
placement while carrying. The label is the time to that contact, capped at ``cap_s``; the
goal is the wrist at contact, jittered during training by about the affordance models'
error so the regressor tolerates predicted goals. The gaze variant's samples also carry the
gaze window of each sample (``SessionView.gaze_window``), so its angle to the goal is taken
from the jittered goal as well.
"""

from __future__ import annotations

import json
from dataclasses import asdict
from pathlib import Path

import numpy as np
import torch
import torch.nn.functional as F

from ..data import find_sessions, load_session
from ..data.history import WRIST, cue_inputs, gaze_inputs
from ..data.windows import SessionView
from ..training import TrainConfig, fit, save_checkpoint
from ..models import load_contact  # noqa: F401 (the loader, for the training and evaluation callers)
from .contact_model import (GATE_FILE, GATE_GAZE_FILE, PLAIN_GAZE_FILE, ContactConfig,  # noqa: F401
                            ContactTimeNet, goal_frame, goal_step, time_to_contact)
from .data import dataset_people, session_people

SAMPLE_EVERY = 12            # 120 Hz frames between samples (0.1 s)
CONTACT_EPOCHS = 30
AFTER_GRASP_FRAMES = 48   # 0.4 s
RELEASE_DECOY_FRAMES = 120  # 1 s
GOAL_JITTER_M = 0.08         # per-axis std of the goal noise during training
TTC_BINS_S = (0.0, 0.5, 1.0, 1.5, 2.0, 3.0, 1e6)
#: Weight of the gated model's is-this-the-coming-contact loss (binary cross-entropy, about 0.7
#: untrained) against its time loss (smooth L1, tenths of a second).
GATE_WEIGHT = 0.2


def contact_samples(view: SessionView, every: int = SAMPLE_EVERY, seed: int = 0, gaze: bool = False
                    ) -> dict[str, np.ndarray]:
    """Every ``every`` frames of each phase: history, goal (wrist at contact), heading, label;
    with ``gaze`` also the gaze window (``gaze_inputs``: gaze, gaze_eyes, gaze_on).

    Each sample also gets a *decoy*: the same history with the goal moved to another object
    (as the affordance models would place it), labelled "no contact" (the cap), so that a
    wrong goal online, the wrong object or the wrong shelf, reads as far away."""
    session = view.session
    rng = np.random.default_rng(seed + 1000 * session.person)
    names = list(session.objects)
    hist, goal, yaw, carrying, tau, event_id, gaze_rows = [], [], [], [], [], [], []
    start, released = 0, None
    for k, event in enumerate(view.events()):
        contact = event.frame
        wrist_c = view.links[contact, WRIST]
        offset = wrist_c - session.objects[event.obj][contact, :3]    # wrist relative to the object
        others = [n for n in names if n != event.obj]
        # After a grasp the object sits on its surface for a moment while the hand closes and
        # lifts, so online the hand still looks empty: those ticks are "contact now" (0).
        end = contact + (AFTER_GRASP_FRAMES if event.kind == "grasp" else 0)
        for f in np.arange(start, min(end, session.frames - 1) + 1, every):
            win = view.window_frames(int(f))
            if win is None:
                continue
            decoys = [session.objects[others[rng.integers(len(others))]][f, :3] + offset]
            if (event.kind == "grasp" and released is not None and released != event.obj
                    and f - start < RELEASE_DECOY_FRAMES):
                # Just after a placement the released object is right at the hand, and the hand
                # moves away from it: a goal there is not a coming contact either, unless that
                # object is the one grasped next (taken again to move it on), when this "decoy"
                # would be the true goal with the label "no contact".
                decoys.append(session.objects[released][f, :3] + offset)
            if gaze:
                gaze_rows += [view.gaze_window(int(f))] * (1 + len(decoys))
            for g, label in ((wrist_c, max(contact - f, 0) / 120.0), *((d, np.inf) for d in decoys)):
                hist.append(view.links[win])
                goal.append(g)
                yaw.append(session.q[f, 5])
                carrying.append(1.0 if event.kind == "place" else 0.0)
                tau.append(label)
                event_id.append(k)
        start = contact
        released = event.obj if event.kind == "place" else None
    if not hist:
        return {}
    x = cue_inputs(np.asarray(hist), np.asarray(goal), np.asarray(yaw), np.asarray(carrying))
    if gaze:
        directions, eyes, on = zip(*gaze_rows)
        x.update(gaze_inputs(np.stack(directions), np.stack(eyes), np.asarray(on, np.float32), len(gaze_rows)))
    return {**{k: v.numpy() for k, v in x.items()}, "tau": np.asarray(tau, np.float32),
            "event": np.asarray(event_id, np.int64)}


def training_views(data: Path, people):
    """(person, view, scene) for each session of ``people`` in a dataset folder."""
    from ..affordance.pipeline import dataset_scene
    from ..body import HumanBody

    scene = dataset_scene(data)
    for person, take in find_sessions(data):
        if person in people:
            body = HumanBody.from_urdf()
            view = SessionView.build(load_session(data, person, take, joint_names=body.joint_names), scene, body)
            yield person, view, scene


def load_contact_samples(data: Path, people, gaze: bool = False) -> dict[int, dict[str, np.ndarray]]:
    return {person: contact_samples(view, gaze=gaze) for person, view, _ in training_views(data, people)}


def split_by_event(per_person: dict[int, dict[str, np.ndarray]], seed: int
                   ) -> tuple[dict[str, np.ndarray], dict[str, np.ndarray]]:
    """Training and validation samples: 1/8 of each person's events (all their samples) validate."""
    tr, va = [], []
    rng = np.random.default_rng(seed)
    for arrays in per_person.values():
        events = np.unique(arrays["event"])
        held = rng.choice(events, size=max(1, len(events) // 8), replace=False)
        is_val = np.isin(arrays["event"], held)
        tr.append({k: v[~is_val] for k, v in arrays.items()})
        va.append({k: v[is_val] for k, v in arrays.items()})
    return ({k: np.concatenate([a[k] for a in tr]) for k in tr[0]},
            {k: np.concatenate([a[k] for a in va]) for k in va[0]})


def sample_tensors(arrays: dict[str, np.ndarray]) -> dict[str, torch.Tensor]:
    return {k: torch.from_numpy(v) for k, v in arrays.items() if k != "event"}


def contact_loss(model: ContactTimeNet, batch: dict):
    goal = batch["goal"]
    if model.training:
        goal = goal + GOAL_JITTER_M * torch.randn_like(goal)
    pred, logit = model.outputs(batch["hist"], goal, batch["yaw"], batch["carrying"], *_gaze(model, batch))
    target = batch["tau"].clamp(max=model.config.cap_s)
    if logit is None:
        loss = F.smooth_l1_loss(pred, target, beta=0.1)
        return loss, {"mae": float((pred - target).abs().mean().detach())}
    # Gated: the time from the true goals alone, and whether a goal is the coming contact.
    real = torch.isfinite(batch["tau"])
    time_loss = F.smooth_l1_loss(pred[real], target[real], beta=0.1) if real.any() else pred.sum() * 0.0
    gate_loss = F.binary_cross_entropy_with_logits(logit, real.float())
    return time_loss + GATE_WEIGHT * gate_loss, {"mae": float((pred[real] - target[real]).abs().mean().detach()),
                                                 "gate": float(gate_loss.detach())}


def _gaze(model: ContactTimeNet, batch: dict) -> tuple:
    """The gaze arguments of ``ContactTimeNet.outputs`` from a batch (none for a model without)."""
    return (batch["gaze"], batch["gaze_eyes"], batch["gaze_on"]) if model.config.gaze else ()


@torch.no_grad()
def contact_errors(model: ContactTimeNet, arrays: dict[str, np.ndarray]) -> list[dict]:
    """Mean absolute error (s) of the capped time to contact, by true time to contact."""
    model.eval()
    t = sample_tensors(arrays)
    pred, logit = model.outputs(t["hist"], t["goal"], t["yaw"], t["carrying"], *_gaze(model, t))
    pred = pred.numpy()
    tau = arrays["tau"]
    capped = np.minimum(tau, model.config.cap_s)
    horizon = 1.5
    rows = []
    for a, b in zip(TTC_BINS_S[:-1], TTC_BINS_S[1:]):
        m = (tau >= a) & (tau < b)
        if not m.any():
            continue
        rows.append({"time to contact (s)": f"{a:g}-{b:g}" if b < 1e5 else f">= {a:g}", "samples": int(m.sum()),
                     "MAE (s)": float(np.abs(pred[m] - capped[m]).mean()),
                     "within horizon right": float(np.mean((pred[m] <= horizon) == (tau[m] <= horizon)))})
    m = ~np.isfinite(tau)
    if m.any():
        rows.append({"time to contact (s)": "decoy goal", "samples": int(m.sum()),
                     "MAE (s)": float(np.abs(pred[m] - capped[m]).mean()),
                     "within horizon right": float(np.mean(pred[m] > horizon))})
    if logit is not None:
        p = torch.sigmoid(logit).numpy()
        rows.append({"time to contact (s)": "gate: true goals judged the coming contact",
                     "samples": int(np.isfinite(tau).sum()), "share": float(np.mean(p[np.isfinite(tau)] >= 0.5))})
        rows.append({"time to contact (s)": "gate: decoys judged not the coming contact",
                     "samples": int(m.sum()), "share": float(np.mean(p[m] < 0.5))})
    return rows


def train_contact(data: Path, out: Path, epochs: int = CONTACT_EPOCHS, seed: int = 0, device: str = "cpu",
                  resume: bool = False, log=print, rooms=(), gate: bool = False, gaze: bool = False) -> dict:
    """The time-to-contact model on the training people of ``data`` and on every person of the
    dataset folders ``rooms`` (other rooms; it reads no scene, only the history seen from the goal);
    with ``gate`` the gated one (``GATE_FILE``); with ``gaze`` the one that also reads the eye
    gaze (``PLAIN_GAZE_FILE``, with ``gate`` ``GATE_GAZE_FILE``)."""
    train_people, _ = session_people(data)
    samples = load_contact_samples(data, train_people, gaze)
    for k, folder in enumerate(rooms, start=1):
        samples.update({1000 * k + p: a for p, a in
                        load_contact_samples(Path(folder), dataset_people(Path(folder)), gaze).items()})
    train, val = split_by_event(samples, seed)
    log(f"time to contact: {len(train['tau'])} training / {len(val['tau'])} validation samples "
        f"(people {train_people})")
    cfg = ContactConfig(gate=gate, gaze=gaze)
    torch.manual_seed(seed)
    model = ContactTimeNet(cfg)
    out.mkdir(parents=True, exist_ok=True)
    path = out / {(False, False): "motion_contact.pt", (True, False): GATE_FILE,
                  (False, True): PLAIN_GAZE_FILE, (True, True): GATE_GAZE_FILE}[(gate, gaze)]
    tcfg = TrainConfig(epochs=epochs, batch_size=256, lr=1e-3, weight_decay=1e-4, seed=seed, device=device)
    result = fit(model, contact_loss, sample_tensors(train), sample_tensors(val), tcfg,
                 checkpoint=path.with_name(path.stem + ".state.pt"), kind="motion_contact",
                 model_config=asdict(cfg), resume=resume)
    save_checkpoint(path, "motion_contact", asdict(cfg), model.state_dict(), train_config=asdict(tcfg),
                    best_val=result["best_val"], history=result["history"])
    rows = contact_errors(model, val)
    log(f"  {path.name}: best validation loss {result['best_val']:.4f} in {result['seconds']:.0f} s; "
        + ", ".join(f"{r['time to contact (s)']} s: MAE {r['MAE (s)']:.2f}" if "MAE (s)" in r
                    else f"{r['time to contact (s)']}: {r['share']:.3f}" for r in rows))
    report = out / ("contact" + ("_gate" if gate else "") + ("_gaze" if gaze else "") + "_training.json")
    report.write_text(json.dumps({"seconds": result["seconds"], "epochs": epochs, "validation": rows}, indent=1))
    return {"contact" + (" gate" if gate else "") + (" gaze" if gaze else ""): result["seconds"]}


__all__ = ["GATE_FILE", "GATE_GAZE_FILE", "PLAIN_GAZE_FILE", "ContactConfig", "ContactTimeNet", "contact_samples",
           "goal_frame", "goal_step", "load_contact", "time_to_contact", "train_contact"]
