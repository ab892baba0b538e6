"""Training and evaluation of the affordance models on a dataset folder.

Checkpoints go to one folder: ``place_<variant>.pt``, ``place_autoencoder.pt``,
``place_surface.pt``, ``grasp_<head>.pt``, ``grasp_object.pt``. Validation (early stopping)
uses held-out events of the training people; the test people are only used by ``evaluate``.
"""

from __future__ import annotations

import json
from functools import partial
import time
from dataclasses import asdict
from pathlib import Path

import numpy as np
import torch

from ..data.events import split_people
from ..scene import load_scene
from ..models import load_model  # noqa: F401 (the loader, for the evaluations)
from ..training import TrainConfig, fit, save_checkpoint
from .dataset import Arrays, load_arrays
from .grasp import build_grasp_model, grasp_loss, grasp_tensors, object_loss
from .grasp_model import GraspConfig, ObjectConfig
from .place import (VARIANTS, ae_loss, build_place_model, candidate_surfaces, mdn_loss, pad_candidates,
                    place_tensors, surface_loss, variant_config)
from .place_model import AutoencoderConfig, SurfaceConfig
from .grasp_model import OBJECT_GAZE_FILE
from .place_model import SURFACE_GAZE_FILE

# Epochs chosen on the validation events of the training people. MDN (transfer + penalty +
# free space): 20, 40, 60, 80 epochs gave validation NLL -1.69, -1.76, -1.81, -1.80. Surface
# head: cross-entropy 0.790 after 40 epochs, 0.800 after 120.
PLACE_EPOCHS = 60
SURFACE_EPOCHS = 40
AE_EPOCHS = 80
GRASP_EPOCHS = 60
#: The frame of the grasp heads (``GraspConfig.frame``). On seventy-two rooms, the approach
#: frame against world axes: validation loss -10.38 -> -11.15 (Gaussian), -1.24 -> -2.09 (vMF).
GRASP_FRAME = "approach"
#: The frame of the object heads (``ObjectConfig.frame``). The head without gaze on seventy-two
#: rooms, world axes -> approach frame: validation loss 0.2026 -> 0.1683.
OBJECT_FRAME = "approach"


def dataset_scene(data: Path):
    path = data / "scene.yaml"
    return load_scene(path if path.is_file() else None)


def split_events(arrays: Arrays, people, val_fraction: float = 0.15, seed: int = 0) -> tuple[Arrays, Arrays]:
    """Training people's samples split by event (all times of one event on one side)."""
    arrays = arrays.people(people)
    keys = arrays["person"] * 10_000_000 + arrays["event"]
    events = np.unique(keys)
    rng = np.random.default_rng(seed)
    held = rng.choice(events, size=max(1, int(len(events) * val_fraction)), replace=False)
    is_val = np.isin(keys, held)
    return arrays.subset(~is_val), arrays.subset(is_val)


def _one_per_event(tensors: dict, arrays: Arrays) -> dict:
    keys = arrays["person"] * 10_000_000 + arrays["event"]
    _, first = np.unique(keys, return_index=True)
    idx = torch.from_numpy(np.sort(first))
    return {k: v[idx] for k, v in tensors.items()}


def people_of(arrays: Arrays, n_train: int = 3):
    return split_people(sorted(set(arrays["person"].tolist())), n_train)


def _train_one(model, loss_fn, train, val, epochs, seed, device, path, kind, config, resume, log, batch_size=256,
               lr=1e-3):
    cfg = TrainConfig(epochs=epochs, batch_size=batch_size, lr=lr, weight_decay=1e-4, seed=seed, device=device)
    state = path.with_name(path.stem + ".state.pt")       # resumable training state
    result = fit(model, loss_fn, train, val, cfg, checkpoint=state, kind=kind, model_config=config, resume=resume)
    # Ship the best weights under the final name (the running checkpoint holds the optimizer too).
    save_checkpoint(path, kind, config, model.state_dict(), train_config=asdict(cfg), best_val=result["best_val"],
                    history=result["history"])
    log(f"  {path.name}: best validation loss {result['best_val']:.4f} in {result['seconds']:.0f} s")
    return result


def _concat(parts: list[dict]) -> dict:
    if "surfaces" in parts[0]:
        parts = pad_candidates(parts)
    return {k: torch.cat([p[k] for p in parts]) for k in parts[0]}


def room_place_tensors(arrays: Arrays, scene) -> dict:
    """``place_tensors`` with the room's candidate surfaces (for the surface head)."""
    return candidate_surfaces(place_tensors(arrays, scene), scene)


def other_rooms(folders, kind: str, seed: int, build_tensors, log=print) -> tuple[list[dict], list[dict]]:
    """Training and validation tensors of every person of each dataset folder in ``folders``,
    each in its own room (its scene.yaml): split by event as the training people's are."""
    train, val = [], []
    for folder in folders:
        scene = dataset_scene(Path(folder))
        arrays = load_arrays(Path(folder), scene, kind)
        people = sorted(set(arrays["person"].tolist()))
        tr, va = split_events(arrays, people, seed=seed)
        train.append(build_tensors(tr, scene))
        val.append(build_tensors(va, scene))
        log(f"  {folder} ({scene.name}): {len(tr)} training / {len(va)} validation samples")
    return train, val


def train_place(data: Path, out: Path, variants, epochs: int = PLACE_EPOCHS, seed: int = 0, device: str = "cpu",
                resume: bool = False, log=print, surface_epochs: int | None = None, rooms=(),
                surface: bool = True) -> dict:
    """The placeability models on the training people of ``data``, and also on every person of
    the dataset folders ``rooms`` (other rooms): each window carries its own surface for the MDNs
    and its own room's candidate surfaces for the surface head, so both learn across layouts.
    ``surface=False`` leaves the surface head (``place_surface.pt``) out, for a models folder whose
    surface head ``train_heads`` trains (variant ``surface_plain``)."""
    surface_epochs = surface_epochs or SURFACE_EPOCHS
    scene = dataset_scene(data)
    arrays = load_arrays(data, scene, "place")
    train_people, _ = people_of(arrays)
    tr_a, va_a = split_events(arrays, train_people, seed=seed)
    own_train, own_val = train, val = room_place_tensors(tr_a, scene), room_place_tensors(va_a, scene)
    if rooms:
        more_train, more_val = other_rooms(rooms, "place", seed, room_place_tensors, log)
        train, val = _concat([train] + more_train), _concat([val] + more_val)
    n_types = len(scene.object_types)
    out.mkdir(parents=True, exist_ok=True)
    timings = {}
    log(f"placeability: {len(tr_a)} training / {len(va_a)} validation samples (people {train_people})")
    autoencoder = None
    if any(VARIANTS[v].plane == "transfer" for v in variants):
        cfg = AutoencoderConfig(n_types=n_types)
        torch.manual_seed(seed)               # before the build, so the initial weights are seeded too
        autoencoder = build_place_model("place_autoencoder", asdict(cfg))
        # The maps do not change while one object is carried: one sample per placement event (of
        # the training room's people).
        timings["autoencoder"] = _train_one(autoencoder, ae_loss, _one_per_event(own_train, tr_a),
                                            _one_per_event(own_val, va_a), AE_EPOCHS, seed, device,
                                            out / "place_autoencoder.pt", "place_autoencoder", asdict(cfg), resume,
                                            log, batch_size=64)["seconds"]
    for name in variants:
        cfg = variant_config(name, n_types)
        if cfg.gaze and not _has_gaze(arrays):
            log(f"  place_{name}.pt skipped: {data} has no eye gaze (pN_K_gaze_data.hdf5 and a goggles body) to "
                "read")
            continue
        torch.manual_seed(seed)
        model = build_place_model("place_mdn", asdict(cfg))
        if cfg.plane == "transfer":
            model.load_encoder(autoencoder)
        timings[name] = _train_one(model, mdn_loss, train, val, epochs, seed, device, out / f"place_{name}.pt",
                                   "place_mdn", asdict(cfg), resume, log)["seconds"]
    if surface:
        timings["surface"] = _surface(scene, train, val, surface_epochs, seed, device, out, resume, log, False)
    (out / "place_training.json").write_text(json.dumps(
        {"seconds": timings, "epochs": epochs, "surface_epochs": surface_epochs, "seed": seed},
        indent=1))
    return timings


def _has_gaze(arrays: Arrays) -> bool:
    return "gaze_on" in arrays.data and bool(np.asarray(arrays["gaze_on"]).any())


def _surface(scene, train, val, epochs, seed, device, out, resume, log, gaze: bool, rank: bool = False,
             reach: bool = False) -> float:
    """The surface head without gaze (``place_surface.pt``) or reading it (``place_surface_gaze.pt``;
    with ``rank`` also which candidate the gaze meets best, ``SurfaceConfig.gaze_rank``; with
    ``reach`` also how near to each candidate the gaze comes down, ``SurfaceConfig.gaze_reach``)."""
    cfg = SurfaceConfig(n_types=len(scene.object_types), gaze=gaze, gaze_in_head=gaze, gaze_rank=rank,
                        gaze_reach=reach, free=True, context=True)
    torch.manual_seed(seed)
    name = SURFACE_GAZE_FILE if gaze else "place_surface.pt"
    return _train_one(build_place_model("place_surface", asdict(cfg)), surface_loss, train, val, epochs,
                      seed, device, out / name, "place_surface", asdict(cfg), resume, log)["seconds"]


def _object(scene, train, val, epochs, seed, device, out, resume, log, gaze: bool) -> float:
    """The object head without gaze (``grasp_object.pt``) or reading it (``grasp_object_gaze.pt``),
    in the frame ``OBJECT_FRAME``."""
    cfg = ObjectConfig(n_types=len(scene.object_types), gaze=gaze, gaze_in_head=gaze, frame=OBJECT_FRAME)
    torch.manual_seed(seed)
    name = OBJECT_GAZE_FILE if gaze else "grasp_object.pt"
    return _train_one(build_grasp_model("grasp_object", asdict(cfg)), object_loss, train, val, epochs, seed, device,
                      out / name, "grasp_object", asdict(cfg), resume, log, batch_size=128)["seconds"]


def _with_extra(arrays: Arrays, extra: list[Arrays]) -> tuple[Arrays, list[int]]:
    """The training people's samples of ``arrays`` and every sample of the ``extra`` datasets
    (their people renumbered from 1000 so that none is taken for another), and the training
    people; the test people of ``arrays`` stay out."""
    train_people = list(people_of(arrays)[0])
    parts = [arrays.people(train_people)]
    for k, more in enumerate(extra, start=1):
        renumbered = dict(more.data)
        renumbered["person"] = more["person"] + 1000 * k
        parts.append(Arrays(renumbered))
        train_people += sorted(set(renumbered["person"].tolist()))
    keys = parts[0].data.keys()
    return Arrays({k: np.concatenate([p[k] for p in parts]) for k in keys}), train_people


def _head_samples(data: Path, scene, kind: str, build_tensors, seed: int, extra, rooms, log) -> tuple:
    """The training and validation tensors of the heads of ``kind`` ("place" or "grasp") and the
    training people: those of ``data`` and every person of the ``extra`` folders (same scene,
    all with eye gaze), split by event, and every person of the ``rooms`` folders."""
    arrays = load_arrays(data, scene, kind)
    more = [load_arrays(Path(folder), scene, kind) for folder in extra]
    for folder, a in [(data, arrays)] + list(zip(extra, more)):
        if not _has_gaze(a):
            raise ValueError(f"{folder} has no eye gaze (pN_K_gaze_data.hdf5 and a goggles body): nothing to train "
                             "the gaze heads on")
    pool, train_people = _with_extra(arrays, more)
    tr_a, va_a = split_events(pool, train_people, seed=seed)
    train, val = build_tensors(tr_a, scene), build_tensors(va_a, scene)
    if rooms:
        more_train, more_val = other_rooms(rooms, kind, seed, build_tensors, log)
        train, val = _concat([train] + more_train), _concat([val] + more_val)
    return train, val, train_people


#: What ``train_heads`` trains: the surface and object heads that read the eye gaze, and the
#: surface head without gaze (``place_surface.pt``, which ``train_place`` also trains, on its data).
HEAD_VARIANTS = ("surface", "surface_plain", "surface_rank", "surface_reach", "object")


def train_heads(data: Path, out: Path, which=("surface", "object"), seed: int = 0, device: str = "cpu",
                resume: bool = False, log=print, epochs: int | None = None, extra=(), rooms=()) -> dict:
    """The surface and/or object heads that read the eye gaze (and with ``surface_plain`` the
    surface head without gaze, on the same samples), on the training people of
    ``data``, on every person of the ``extra`` dataset folders (same scene; generated data is
    free, and these heads gain from more people: 3 people gave 91.5 % for the next object 1 s
    before the grasp, 3 + 8 gave 95.8 %, 3 + 20 gave 96.9 %, on the same held-out people) and on
    every person of the ``rooms`` folders (other rooms, each with its own candidates)."""
    scene = dataset_scene(data)
    out.mkdir(parents=True, exist_ok=True)
    timings = {}
    unknown = set(which) - set(HEAD_VARIANTS)
    if unknown:
        raise ValueError(f"unknown head variants {sorted(unknown)}; choose from {list(HEAD_VARIANTS)}")
    samples = {}
    for kind, name, build_tensors, train_fn, default_epochs, gaze in (
            ("place", "surface", room_place_tensors, _surface, SURFACE_EPOCHS, True),
            ("place", "surface_plain", room_place_tensors, _surface, SURFACE_EPOCHS, False),
            ("place", "surface_rank", room_place_tensors, partial(_surface, rank=True), SURFACE_EPOCHS, True),
            ("place", "surface_reach", room_place_tensors, partial(_surface, reach=True), SURFACE_EPOCHS, True),
            ("grasp", "object", grasp_tensors, _object, GRASP_EPOCHS, True)):
        if name not in which:
            continue
        if kind not in samples:           # the two surface heads train on the same samples
            samples[kind] = _head_samples(data, scene, kind, build_tensors, seed, extra, rooms, log)
        train, val, train_people = samples[kind]
        log(f"{name} head {'with' if gaze else 'without'} gaze: {len(train['hist'])} training / {len(val['hist'])} "
            f"validation samples ({len(train_people)} people of {data.name}"
            f"{' and ' + str(len(rooms)) + ' other rooms' if rooms else ''})")
        timings[name] = train_fn(scene, train, val, epochs or default_epochs, seed, device, out, resume, log, gaze)
    return timings


def average_heads(paths: list[Path], out: Path, log=print) -> Path:
    """One surface head from trained ones (``place_surface`` checkpoints that read the same
    inputs): ``SurfaceEnsemble``, whose probabilities are the mean of theirs, written to ``out``
    (a file, or a folder that gets the first one's file name). Each member keeps its weights and
    config; the nodes and the evaluations load it as any surface head. An average among
    ``paths`` is taken apart: each of its members counts as one head (so a shipped mean of two
    and one more head make a mean of three)."""
    from ..models.averaging import average_checkpoints

    return average_checkpoints(paths, out, "place_surface", "surface heads", log)


def train_grasp(data: Path, out: Path, heads=("gaussian", "vmf"), epochs: int = GRASP_EPOCHS, seed: int = 0,
                device: str = "cpu", resume: bool = False, log=print, rooms=()) -> dict:
    """The graspability models on the training people of ``data``, and also on every person of the
    dataset folders ``rooms`` (other rooms; each window carries its own objects), the heads in the
    frame ``GRASP_FRAME``."""
    scene = dataset_scene(data)
    arrays = load_arrays(data, scene, "grasp")
    train_people, _ = people_of(arrays)
    tr_a, va_a = split_events(arrays, train_people, seed=seed)
    train, val = grasp_tensors(tr_a, scene), grasp_tensors(va_a, scene)
    net_train, net_val = train, val
    if rooms:
        more_train, more_val = other_rooms(rooms, "grasp", seed, grasp_tensors, log)
        net_train, net_val = _concat([train] + more_train), _concat([val] + more_val)
    n_types = len(scene.object_types)
    out.mkdir(parents=True, exist_ok=True)
    log(f"graspability: {len(tr_a)} training / {len(va_a)} validation samples (people {train_people})")
    timings = {}
    for head in heads:
        cfg = GraspConfig(n_types=n_types, head=head, frame=GRASP_FRAME)
        torch.manual_seed(seed)
        timings[head] = _train_one(build_grasp_model("grasp_net", asdict(cfg)), grasp_loss, net_train, net_val, epochs,
                                   seed, device, out / f"grasp_{head}.pt", "grasp_net", asdict(cfg), resume, log,
                                   batch_size=128)["seconds"]
    timings["object"] = _object(scene, net_train, net_val, epochs, seed, device, out, resume, log, False)
    (out / "grasp_training.json").write_text(json.dumps({"seconds": timings, "epochs": epochs, "seed": seed}, indent=1))
    return timings


def elapsed(t0: float) -> str:
    return f"{time.perf_counter() - t0:.0f} s"
