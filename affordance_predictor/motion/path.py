"""The path model: where the body will be 0.5, 1 and 1.5 s ahead, on every tick.

Most of the full-body error 1.5 s ahead is where the body is and which way it faces, not how
the limbs are posed: on the held-out people of the default room, putting the true base x, y
and heading at the end of the horizon into VRED's prediction takes the 9 key joints' error
(sum) 1.5 s ahead from 2.59 to 0.64 m, the true x, y alone to 1.24 m. VRED does not see the
room: far from a contact, a person walks towards a piece of furniture and stops and turns in
front of it, which the network alone cannot know. The goal solve bends the prediction only
when a contact falls within the horizon.

``PathNet`` learns what VRED gets wrong about the base from what VRED cannot see: the
furniture (every surface of the room, as a set seen from the person) and the eye gaze, which
lands on where a person goes long before they get there. It is trained on every window of
the sessions (every ``SAMPLE_STRIDE`` steps) with squared error, so it predicts the expected
base given what it sees, not one guessed intention: an uncertain window gets a small
correction. The heading error is weighted as the displacement it causes at ``YAW_RADIUS_M``
from the body's vertical axis, about where the key joints are (wrists, elbows, knees).

Its labels are the shipped VRED's errors, so it belongs with that VRED: retrain it after
retraining VRED (``train motion`` does both).
"""

from __future__ import annotations

import json
from dataclasses import asdict
from pathlib import Path

import numpy as np
import torch

from ..data.cache import cache_file, file_digest, read_cache, write_cache
from ..data.history import HISTORY, HORIZON, PATH_BASE, PATH_BASE_COLUMNS, PATH_STEPS, STEP, path_inputs, surface_table
from ..data.windows import SessionView
from ..models import load_model
from ..training import TrainConfig, fit, save_checkpoint
from .data import dataset_people, session_people
from .frames import reference, to_local
from .contact import training_views
from .path_model import (PLAIN_FILE, PathConfig, PathEnsemble, PathNet, apply_path, build_path_model,  # noqa: F401
                         predict_path, run_path)

PATH_EPOCHS = 30
SAMPLE_STRIDE = 4            # 20 Hz steps between samples (0.2 s)
VAL_FRACTION = 0.1           # the last 10 % of each session validates
YAW_RADIUS_M = 0.4
#: Part of the key of the windows kept in a dataset folder (``samples_cache``): a change to
#: what ``path_samples`` stores must raise it.
CACHE_VERSION = 1


def path_samples(view: SessionView, vred, stride: int = SAMPLE_STRIDE) -> dict[str, np.ndarray]:
    """Every ``stride`` steps of a session (at 20 Hz): the local history (20, 6) and VRED's local
    prediction (30, 6), both the base's six coordinates only (all that ``path_inputs`` and the
    label read of them), the reference, the gaze window (``SessionView.gaze_window``) and the
    true local base at the horizon's steps (30, 3)."""
    q20 = view.session.q[::STEP]
    ends = np.arange(2 * HISTORY, len(q20) - HORIZON + 1, stride)       # 2 s in, so the gaze window is full
    if not len(ends):
        return {}
    w = np.stack([q20[i - HISTORY:i + HORIZON] for i in ends])
    ref = reference(w[:, HISTORY - 1])
    loc = to_local(w, ref).astype(np.float32)
    hist = torch.from_numpy(loc[:, :HISTORY])
    with torch.no_grad():
        pred = torch.cat([vred(hist[a:a + 1024]) for a in range(0, len(hist), 1024)]).numpy()
    gaze = [view.gaze_window((i - 1) * STEP) for i in ends]
    # Copies of the base columns, so that neither keeps the whole window (or all 66 joints) alive:
    # on the 215 people of `make weights` that was about 10 GB of the samples' memory.
    return {"hist": loc[:, :HISTORY, :PATH_BASE_COLUMNS].copy(), "vred": pred[:, :, :PATH_BASE_COLUMNS].copy(),
            "ref": ref.astype(np.float64),
            "gaze": np.stack([g[0] for g in gaze]), "gaze_eyes": np.stack([g[1] for g in gaze]),
            "gaze_on": np.array([g[2] for g in gaze], np.float32),
            "truth": loc[:, HISTORY:][:, :, list(PATH_BASE)]}


def samples_cache(data: Path, people, vred_digest: str) -> Path:
    """Where ``load_path_samples`` keeps the windows of ``people`` in the dataset folder ``data``
    (``data.cache.cache_file``): named by the folder's sessions, its room, the people, the
    stride and the VRED that made the labels (``vred_digest``, of its checkpoint's bytes)."""
    from ..affordance.pipeline import dataset_scene

    return cache_file(data, "path", CACHE_VERSION, SAMPLE_STRIDE, sorted(int(p) for p in people),
                      dataset_scene(data).to_dict(), vred_digest)


def load_path_samples(data: Path, people, vred, vred_digest: str | None = None) -> list[dict[str, np.ndarray]]:
    """``path_samples`` of every session of ``people``, each with its room's surface table.

    With ``vred_digest`` (``file_digest`` of the checkpoint of ``vred``) they are read from the
    folder's cache (``samples_cache``) where it has them, and written there after reading the
    sessions otherwise (a folder that cannot be written to is read every time, with a warning)."""
    cache = samples_cache(data, people, vred_digest) if vred_digest else None
    kept = read_cache(cache) if cache is not None else None
    if kept is not None and "sessions" in kept:
        out = [{} for _ in range(int(kept.pop("sessions")))]
        for key, value in kept.items():
            index, name = key.split("/", 1)
            out[int(index)][name] = value
        return out
    out = []
    for _, view, scene in training_views(data, people):
        arrays = path_samples(view, vred)
        if arrays:
            out.append({**arrays, "table": surface_table(scene)})
    if cache is not None:
        flat = {f"{i}/{k}": v for i, s in enumerate(out) for k, v in s.items()}
        write_cache(cache, {"sessions": np.array(len(out)), **flat})
    return out


def _tensors(sessions: list[dict[str, np.ndarray]], part: str) -> dict[str, torch.Tensor]:
    """The training (``part`` "train") or validation windows of the sessions as ``PathNet``
    inputs, the rooms' surfaces padded to the largest room (and masked), with the label."""
    width = max(len(s["table"]) for s in sessions)
    chunks = []
    for s in sessions:
        n = len(s["ref"])
        cut = int(n * (1.0 - VAL_FRACTION))
        sl = slice(0, cut) if part == "train" else slice(cut, n)
        tables = np.zeros((n, width, 7))
        tables[:, :len(s["table"])] = s["table"]
        mask = np.zeros((n, width), bool)
        mask[:, :len(s["table"])] = True
        x = path_inputs(s["hist"][sl], s["vred"][sl], s["ref"][sl], gaze=s["gaze"][sl], gaze_eyes=s["gaze_eyes"][sl],
                        gaze_on=s["gaze_on"][sl], tables=tables[sl], mask=mask[sl])
        steps = np.asarray(PATH_STEPS) - 1
        x["target"] = torch.from_numpy(s["truth"][sl][:, steps] - s["vred"][sl][:, steps][:, :, list(PATH_BASE)])
        chunks.append(x)
    return {k: torch.cat([c[k] for c in chunks]) for k in chunks[0]}


def path_loss(model: PathNet, batch: dict):
    err = run_path(model, batch) - batch["target"]
    loss = (err[..., :2] ** 2).sum(-1).mean() + ((YAW_RADIUS_M * err[..., 2]) ** 2).mean()
    return loss, {"base error m": float(err[:, -1, :2].norm(dim=-1).mean().detach())}


def without_gaze(x: dict[str, torch.Tensor]) -> dict[str, torch.Tensor]:
    """The same tensors with every window's gaze left out (as a stream without gaze gives them)."""
    return {**x, "gaze": torch.zeros_like(x["gaze"]), "gaze_on": torch.zeros_like(x["gaze_on"])}


@torch.no_grad()
def path_errors(model: PathNet, x: dict[str, torch.Tensor]) -> dict[str, float]:
    """Mean base (x, y) and heading error 1.5 s ahead, VRED's and corrected."""
    model.eval()
    out = run_path(model, x)
    before, after = x["target"][:, -1], x["target"][:, -1] - out[:, -1]
    return {"VRED base m": float(before[:, :2].norm(dim=-1).mean()),
            "corrected base m": float(after[:, :2].norm(dim=-1).mean()),
            "VRED heading rad": float(before[:, 2].abs().mean()),
            "corrected heading rad": float(after[:, 2].abs().mean())}


def path_vred(out: Path):
    """The VRED the path model corrects: ``out``'s when it has one (``train motion`` just made
    it), else the shipped one."""
    from ..resources import weights_dir

    path = Path(out) / "motion_vred.pt"
    return path if path.is_file() else Path(weights_dir()) / "motion_vred.pt"


def train_path(data: Path, out: Path, epochs: int = PATH_EPOCHS, seed: int = 0, device: str = "cpu",
               resume: bool = False, log=print, rooms=(), plain: bool = False) -> dict:
    """The path model on the training people of ``data`` and on every person of the dataset
    folders ``rooms`` (other rooms, each window with its own room's furniture). ``plain``: the
    model for streams without gaze (``PLAIN_FILE``): it never sees the gaze in training, and its
    epoch is chosen on the validation windows without gaze. The windows read from each folder
    are kept in it for the next path model trained on it with the same VRED (``samples_cache``;
    the members of ``make weights`` read each folder once)."""
    vred_path = path_vred(out)
    vred = load_model(vred_path, "motion_vred")
    digest = file_digest(vred_path)
    train_people, _ = session_people(data)
    sessions = load_path_samples(data, train_people, vred, digest)
    for folder in rooms:
        sessions += load_path_samples(Path(folder), dataset_people(Path(folder)), vred, digest)
    train, val = _tensors(sessions, "train"), _tensors(sessions, "val")
    log(f"path: {len(train['target'])} training / {len(val['target'])} validation windows "
        f"({len(sessions)} sessions, {1 + len(rooms)} rooms), correcting {vred_path}")
    cfg = PathConfig(gaze_dropout=1.0) if plain else PathConfig()
    if plain:
        val = without_gaze(val)
    torch.manual_seed(seed)
    model = PathNet(cfg)
    out.mkdir(parents=True, exist_ok=True)
    path = out / (PLAIN_FILE if plain else "motion_path.pt")
    tcfg = TrainConfig(epochs=epochs, batch_size=256, lr=1e-3, weight_decay=1e-4, seed=seed, device=device)
    result = fit(model, path_loss, train, val, tcfg, checkpoint=path.with_suffix(".state.pt"),
                 kind="motion_path", model_config=asdict(cfg), resume=resume)
    save_checkpoint(path, "motion_path", asdict(cfg), model.state_dict(), train_config=asdict(tcfg),
                    best_val=result["best_val"], history=result["history"])
    errors = path_errors(model, val)
    log(f"  {path.name}: best validation loss {result['best_val']:.4f} in {result['seconds']:.0f} s; base 1.5 s "
        f"ahead off by {errors['VRED base m']:.3f} m (VRED) -> {errors['corrected base m']:.3f} m, heading "
        f"{errors['VRED heading rad']:.3f} -> {errors['corrected heading rad']:.3f} rad"
        + (" (validation windows without gaze)" if plain else ""))
    name = "path_plain_training.json" if plain else "path_training.json"
    (out / name).write_text(json.dumps({"seconds": result["seconds"], "epochs": epochs, "validation": errors}, indent=1))
    return {"path_plain" if plain else "path": result["seconds"]}


def average_paths(paths: list[Path], out: Path, log=print) -> Path:
    """One path model from trained ones (``motion_path`` checkpoints): ``PathEnsemble``, whose
    correction is the mean of theirs, written to ``out`` (a file, or a folder that gets the first
    one's file name). A mean among ``paths`` is taken apart, each member counting as one model."""
    from ..models.averaging import average_checkpoints

    return average_checkpoints(paths, out, "motion_path", "path models", log)


__all__ = ["PLAIN_FILE", "PathConfig", "PathEnsemble", "PathNet", "average_paths", "apply_path", "path_inputs", "path_samples", "predict_path",
           "train_path", "without_gaze"]
