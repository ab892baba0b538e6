"""Evaluation of the affordance models on the held-out people: Tables I and II and figures."""

from __future__ import annotations

from collections import Counter
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import torch  # noqa: E402

from ..data.windows import PLACE_TIMES_S  # noqa: E402
from .dataset import load_arrays, surface_table  # noqa: E402
from .grasp import GraspBaseline, grasp_nll, grasp_tensors, predict_offset  # noqa: E402
from .pipeline import dataset_scene, load_model, people_of  # noqa: E402
from .place import DEFAULT_VARIANT, VARIANTS, heuristic_baseline, place_tensors, predict, squared_error, valid  # noqa: E402
from .report import save_figure, write_table  # noqa: E402
from .grasp_model import OBJECT_GAZE_FILE  # noqa: E402
from .place_model import SURFACE_GAZE_FILE  # noqa: E402

LABELS = {"mlp": "MDN, no plane features", "conv": "MDN + conv", "conv_penalty": "MDN + conv + penalty",
          "transfer": "MDN + transfer", "transfer_penalty": "MDN + transfer + penalty",
          "transfer_penalty_free": "MDN + transfer + penalty + free-space means",
          "mlp_penalty_free": "MDN, no plane features + penalty + free-space means",
          "mlp_penalty_free_gaze": "MDN, no plane features + penalty + free-space means + gaze",
          "mlp_objects": "MDN, no plane features + penalty + free-space means + objects there, from the surface",
          "mlp_objects_gaze": "MDN, no plane features + penalty + free-space means + objects there, from the surface "
                              "+ gaze"}


def furniture_of(scene) -> list[int]:
    """An index per surface: surfaces with the same footprint (the levels of one shelf) share it."""
    first: dict = {}
    return [first.setdefault((round(float(s.center[0]), 3), round(float(s.center[1]), 3), round(float(s.yaw), 3),
                              tuple(s.size)), len(first)) for s in scene.surfaces]


def calibration_error(prob: torch.Tensor, truth: torch.Tensor, bins: int = 10) -> float:
    """Expected calibration error of categorical predictions prob (N, C) against labels (N,):
    the mean over confidence bins of |accuracy - confidence|, weighted by the bin's share."""
    conf, pred = prob.max(-1)
    right = (pred == truth).float()
    which = torch.clamp((conf * bins).long(), max=bins - 1)
    err = torch.zeros(())
    for b in range(bins):
        m = which == b
        if m.any():
            err = err + m.float().mean() * (right[m].mean() - conf[m].mean()).abs()
    return float(err)


def _by_tte(values: torch.Tensor, tte: torch.Tensor):
    times = sorted(set(tte.tolist()))
    return np.array(times), np.array([float(values[tte == t].float().mean()) for t in times])


#: Where the carried object was picked up and where the last object was put down, as the surface
#: heads read them (``place_model.context_features``): table, storage (any other surface) or not
#: known.
CONTEXT_KINDS = ("table", "storage")


def context_classes(context: torch.Tensor, surface_idx: torch.Tensor, is_table) -> list[tuple[str, str, str]]:
    """Per window, (picked up from, last placement, goes to), each "table", "storage" or "unknown"
    (the last placement: "none yet"), from ``context`` (N, 2) surface indices (-1: not known),
    the true surfaces (N,) and which surfaces are tables (S,)."""
    is_table = np.asarray(is_table, dtype=bool)

    def kind(i: int, unknown: str) -> str:
        return unknown if i < 0 else CONTEXT_KINDS[0 if is_table[i] else 1]

    c = context.numpy()
    return [(kind(int(a), "unknown"), kind(int(b), "none yet"), kind(int(s), "unknown"))
            for a, b, s in zip(c[:, 0], c[:, 1], surface_idx.numpy())]


def context_rows(train_classes: list, test_classes: list, tte: torch.Tensor, probs: dict[str, torch.Tensor],
                 truth: torch.Tensor, bands=((0.5, 1.5), (1.5, 4.0))) -> list[dict]:
    """The surface heads by task context: a row per (picked up from, last placement, goes to)
    class of ``test_classes`` with its share of the windows, the share of the training windows of
    the same (picked up from, last placement) that go where it goes (small: the context misleads
    there), and per head in ``probs`` (name: (N, S) probabilities) the surface accuracy and the
    mean probability of the true surface within each band of times before the placement (s; the
    first band holds both its ends, each later one its upper end only)."""
    going = Counter(train_classes)
    context = Counter(c[:2] for c in train_classes)
    t = tte.numpy()
    right = {name: (p.argmax(-1) == truth).numpy() for name, p in probs.items()}
    p_true = {name: p.gather(1, truth[:, None])[:, 0].numpy() for name, p in probs.items()}
    in_band = [(f"{lo:g}-{hi:g} s", (t >= lo - 1e-6 if i == 0 else t > lo + 1e-6) & (t <= hi + 1e-6))
               for i, (lo, hi) in enumerate(bands)]
    counts = Counter(test_classes)
    rows = []
    for cls in sorted(counts, key=lambda c: (-counts[c], c)):
        mine = np.array([c == cls for c in test_classes])
        row = {"picked up from / last placement / goes to": " / ".join(cls), "windows": counts[cls],
               "share of windows": counts[cls] / len(test_classes),
               "training windows of that context going there": (going[cls] / context[cls[:2]] if context[cls[:2]]
                                                                  else float("nan"))}
        for name in probs:
            for band, when in in_band:
                sel = mine & when
                row[f"{name}: surface right {band}"] = float(right[name][sel].mean()) if sel.any() else float("nan")
                row[f"{name}: p of the true surface {band}"] = (float(p_true[name][sel].mean()) if sel.any()
                                                                 else float("nan"))
        rows.append(row)
    return rows


def _require_checkpoints(models: Path, names: list[str], what: str) -> None:
    """A clear error when ``models`` holds none of the checkpoints an evaluation would use."""
    if not Path(models).is_dir():
        raise FileNotFoundError(f"models folder not found: {models}")
    if not any((Path(models) / n).is_file() for n in names):
        raise FileNotFoundError(f"none of the {what} checkpoints ({', '.join(names)}) is in {models}; train them "
                                f"with 'affordance-predictor train {what} --out {models}', or leave out --models "
                                "to evaluate the shipped weights")


PEOPLE_CHOICES = ("held-out", "all")


def _test_people(arrays, people: str) -> tuple[list, list]:
    """The training and test people: ``held-out`` tests the people no model trained on (all
    but the dataset's first three); ``all`` tests every person, for a dataset generated from
    a seed no model saw."""
    if people not in PEOPLE_CHOICES:
        raise ValueError(f"people must be one of {PEOPLE_CHOICES}, not {people!r}")
    train_people, test_people = people_of(arrays)
    if people == "all":
        test_people = sorted(set(arrays["person"].tolist()))
    return list(train_people), test_people


def _gaze_probs(path: Path, test: dict, prob: torch.Tensor, *inputs, **more) -> torch.Tensor | None:
    """The probabilities of the gaze head at ``path`` (called on ``inputs`` and the gaze of
    ``test``) where a window has gaze, and ``prob``, those of the head without it, elsewhere,
    as the nodes score them; None without that head or without gaze in the data."""
    if not path.is_file() or not bool(test["gaze_on"].any()):
        return None
    with_gaze = torch.softmax(load_model(path)(*inputs, test["gaze"], test["gaze_on"], test["gaze_eyes"], **more), -1)
    return torch.where(test["gaze_on"][:, None] > 0, with_gaze, prob)


def _who(people: str) -> str:
    return "every person of the dataset" if people == "all" else "the held-out people"


def evaluate_place(data: Path, models: Path, out: Path, log=print, people: str = "held-out") -> dict:
    _require_checkpoints(models, [f"place_{n}.pt" for n in VARIANTS] + ["place_surface.pt"], "place")
    scene = dataset_scene(data)
    arrays = load_arrays(data, scene, "place")
    # The models train on every tick of a carry (``PLACE_TRAIN_TIMES_S``); Table I and the surface
    # table score the protocol's times, 4 s ... 0.5 s before the placement.
    arrays = arrays.subset(arrays["tte"] <= PLACE_TIMES_S[-1] + 1e-6)
    train_people, test_people = _test_people(arrays, people)
    sets = {"train": place_tensors(arrays.people(train_people), scene),
            "test": place_tensors(arrays.people(test_people), scene)}
    out.mkdir(parents=True, exist_ok=True)
    rows, curves, results = [], {}, {}
    base = {k: heuristic_baseline(v, scene) for k, v in sets.items()}
    rows.append({"model": "heuristic baseline", "NLL train": None, "NLL test": None,
                 **{f"MSE {k}": float(((base[k] - v["target"]) ** 2).sum(-1).mean()) for k, v in sets.items()},
                 "MSE test (mixture mean)": None,
                 "valid test": float(valid(base["test"], sets["test"]).float().mean())})
    for name in VARIANTS:
        path = models / f"place_{name}.pt"
        if not path.is_file():
            log(f"  (no {path.name}; skipped)")
            continue
        model = load_model(path)
        preds = {k: predict(model, v) for k, v in sets.items()}
        results[name] = preds
        test = sets["test"]
        ok = valid(preds["test"]["mode"], test)
        curves[name] = _by_tte(ok, test["tte"])
        rows.append({"model": LABELS[name],
                     **{f"NLL {k}": float(p["nll"].mean()) for k, p in preds.items()},
                     **{f"MSE {k}": float(((p["mode"] - sets[k]["target"]) ** 2).sum(-1).mean())
                        for k, p in preds.items()},
                     "MSE test (mixture mean)": float(((preds["test"]["mean"] - test["target"]) ** 2).sum(-1).mean()),
                     "valid test": float(ok.float().mean())})
    cols = ["model", "NLL train", "NLL test", "MSE train", "MSE test", "MSE test (mixture mean)", "valid test"]
    md = write_table(rows, cols, out / "table1_placeability",
                     f"Table I: placeability on {_who(people)} (MSE in m^2 of the most likely kernel's mean)")
    log(md)
    # Valid-placement rate over time before placement.
    fig, ax = plt.subplots(figsize=(6.5, 4), constrained_layout=True)
    for name, (t, v) in curves.items():
        ax.plot(t, v, marker="o", ms=3, label=LABELS[name])
    ax.invert_xaxis()
    ax.set_xlabel("time before placement (s)")
    ax.set_ylabel("valid-placement rate")
    ax.axhline(0.95, color="k", lw=0.6, ls="--")
    ax.legend(fontsize=7)
    save_figure(fig, out / "valid_rate_over_time.png", dpi=120)
    plt.close(fig)
    valid_rows = [{"time before placement (s)": float(t), **{LABELS[n]: float(curves[n][1][i]) for n in curves}}
                  for i, t in enumerate(next(iter(curves.values()))[0])] if curves else []
    write_table(valid_rows, ["time before placement (s)"] + [LABELS[n] for n in curves], out / "valid_rate_over_time")
    # Which surface.
    surface_rows, by_context = [], []
    if (models / "place_surface.pt").is_file():
        scorer = load_model(models / "place_surface.pt")
        surfaces = torch.from_numpy(surface_table(scene))
        test = sets["test"]
        with torch.no_grad():
            prob = torch.softmax(scorer(test["hist"], test["otype"], surfaces, free=test["free_all"],
                                        context=test["context"]), -1)
            with_gaze = _gaze_probs(models / SURFACE_GAZE_FILE, test, prob, test["hist"], test["otype"], surfaces,
                                    free=test["free_all"], context=test["context"])
        pred = prob.argmax(-1)
        correct = pred == test["surface_idx"]
        # The levels of one shelf share a footprint: the piece of furniture may be right when the level is not.
        piece = torch.tensor(furniture_of(scene))
        same_piece = piece[pred] == piece[test["surface_idx"]]
        t, acc = _by_tte(correct, test["tte"])
        _, acc_piece = _by_tte(same_piece, test["tte"])
        # Calibration: the nodes publish these probabilities, so they should mean what they say.
        _, confidence = _by_tte(prob.max(-1).values, test["tte"])
        _, p_true = _by_tte(prob.gather(1, test["surface_idx"][:, None])[:, 0], test["tte"])
        cols = ["time before placement (s)", "surface accuracy", "piece of furniture accuracy", "mean confidence",
                "mean probability of the true surface"]
        columns = [t, acc, acc_piece, confidence, p_true]
        if with_gaze is not None:
            pred_g = with_gaze.argmax(-1)
            _, acc_g = _by_tte(pred_g == test["surface_idx"], test["tte"])
            _, piece_g = _by_tte(piece[pred_g] == piece[test["surface_idx"]], test["tte"])
            cols += ["surface accuracy with gaze", "piece of furniture accuracy with gaze"]
            columns += [acc_g, piece_g]
        surface_rows = [dict(zip(cols, map(float, row))) for row in zip(*columns)]
        ece = calibration_error(prob, test["surface_idx"])
        write_table(surface_rows, cols, out / "surface_accuracy",
                    f"Which surface: accuracy and confidence of the surface head on {_who(people)}, without "
                    f"eye gaze (and of {SURFACE_GAZE_FILE} with it, where the data has gaze; expected calibration "
                    f"error without gaze over all times: {ece:.3f})")
        # By task context: where the context points elsewhere than the carry goes, the heads must
        # follow the walk and the eyes against it.
        is_table = surfaces[:, 6].numpy() > 0          # as the heads read it (``context_features``)
        heads = {"without gaze": prob, **({"with gaze": with_gaze} if with_gaze is not None else {})}
        by_context = context_rows(context_classes(sets["train"]["context"], sets["train"]["surface_idx"], is_table),
                                  context_classes(test["context"], test["surface_idx"], is_table), test["tte"],
                                  heads, test["surface_idx"])
        write_table(by_context, list(by_context[0]), out / "surface_by_context",
                    f"Which surface, by task context, on {_who(people)}: where the carried object was picked up, "
                    "where the last object was put down and where this one goes (table or storage), how often "
                    "the training windows of that context go there, and the surface heads' accuracy and "
                    "probability of the true surface 0.5-1.5 s and 1.5-4 s before the placement")
        i1 = int(np.argmin(np.abs(t - 1.0)))
        log(f"surface accuracy at 1.0 s before placement: {acc[i1]:.3f} (overall {float(correct.float().mean()):.3f}); "
            f"piece of furniture: {acc_piece[i1]:.3f}; expected calibration error {ece:.3f}")
        if with_gaze is not None:
            i05 = int(np.argmin(np.abs(t - 0.5)))
            ece_g = calibration_error(with_gaze, test["surface_idx"])
            log(f"with gaze: surface accuracy {acc_g[i1]:.3f} at 1.0 s, {acc_g[i05]:.3f} at 0.5 s; piece of furniture "
                f"{piece_g[i1]:.3f} at 1.0 s; expected calibration error {ece_g:.3f}")
        fig, ax = plt.subplots(figsize=(5.5, 3.5), constrained_layout=True)
        ax.plot(t, acc, marker="o", ms=3, label="surface (level)")
        ax.plot(t, acc_piece, marker="o", ms=3, label="piece of furniture")
        ax.axhline(0.9, color="k", lw=0.6, ls="--")
        ax.invert_xaxis()
        ax.set_xlabel("time before placement (s)")
        ax.set_ylabel("accuracy")
        ax.legend(fontsize=8)
        save_figure(fig, out / "surface_accuracy.png", dpi=120)
        plt.close(fig)
    if results:
        # The figure shows the model the nodes use by default, else the first one there is.
        shown = DEFAULT_VARIANT if DEFAULT_VARIANT in results else next(iter(results))
        density_figure(scene, sets["test"], load_model(models / f"place_{shown}.pt"), out / "mdn_densities.png")
    return {"rows": rows, "surface": surface_rows, "by_context": by_context}


def density_figure(scene, test: dict, model, path: Path, times=(4.0, 1.0, 0.5)) -> None:
    """MDN density on the table at several times before one placement, with its kernels."""
    from ..scene import cell_centres

    table = next(s for s in scene.surfaces if s.kind == "table")
    on_table = (test["surface_idx"] == table.index)
    # The first test event on the table that has all the times.
    tte = test["tte"]
    event_ids = torch.unique(test["target"][on_table], dim=0)
    chosen = None
    for target in event_ids:
        rows = [int(i) for i in torch.nonzero(on_table & (test["target"] == target).all(-1))[:, 0]]
        have = {round(float(tte[r]), 3): r for r in rows}
        if all(t in have for t in times):
            chosen = [have[t] for t in times]
            break
    if chosen is None:
        return
    grid = cell_centres(table, 96)
    fig, axes = plt.subplots(1, len(times), figsize=(5 * len(times), 3.6), constrained_layout=True)
    su, sv = table.size
    for ax, r, t in zip(axes, chosen, times):
        batch = {k: v[r:r + 1] for k, v in test.items()}
        with torch.no_grad():
            logits, mu, log_sigma = model(batch["hist"], batch["otype"], batch["surface"], batch["plane"],
                                          batch["radius"], batch["others"])
        from .densities import mdn_log_prob

        pts = torch.from_numpy(grid.reshape(-1, 2)).float()
        dens = torch.exp(mdn_log_prob(pts, logits.expand(len(pts), -1), mu.expand(len(pts), -1, -1),
                                      log_sigma.expand(len(pts), -1, -1))).view(96, 96)
        ax.imshow(dens.numpy(), origin="lower", extent=(-su / 2, su / 2, -sv / 2, sv / 2), cmap="magma")
        ax.contour(batch["plane"][0, 0].numpy(), levels=[0.5], origin="lower", extent=(-su / 2, su / 2, -sv / 2, sv / 2),
                   colors="w", linewidths=0.8)
        w = torch.softmax(logits, -1)[0]
        for k in range(mu.shape[1]):
            if w[k] < 0.02:
                continue
            m, s = mu[0, k].numpy(), torch.exp(log_sigma[0, k]).numpy()
            ax.add_patch(matplotlib.patches.Ellipse(m, 2 * s[0], 2 * s[1], fill=False, color="cyan",
                                                    lw=0.5 + 2 * float(w[k])))
        tgt = batch["target"][0].numpy()
        ax.plot(*tgt, marker="x", color="lime", ms=10, mew=2)
        ax.set_xlim(-su / 2, su / 2)
        ax.set_ylim(-sv / 2, sv / 2)
        ax.set_title(f"{t:.1f} s before placement")
        ax.set_xlabel("u (m)")
        ax.set_ylabel("v (m)")
    fig.suptitle("placeability density on the table (white: occupied, cyan: kernels, green x: true place)")
    save_figure(fig, path, dpi=110)
    plt.close(fig)


def evaluate_grasp(data: Path, models: Path, out: Path, time_s: float = 1.0, log=print,
                   people: str = "held-out") -> dict:
    _require_checkpoints(models, ["grasp_gaussian.pt", "grasp_vmf.pt", "grasp_object.pt"], "grasp")
    scene = dataset_scene(data)
    arrays = load_arrays(data, scene, "grasp")
    train_people, test_people = _test_people(arrays, people)
    sets = {"train": grasp_tensors(arrays.people(train_people), scene),
            "test": grasp_tensors(arrays.people(test_people), scene)}
    at = {k: v["tte"] == time_s for k, v in sets.items()}
    out.mkdir(parents=True, exist_ok=True)
    baseline = GraspBaseline(sets["train"])
    rows = [{"model": "baseline (mean distance per type and surface)",
             **{f"MSE {k}": float(squared_error(baseline.predict(v)[at[k]], v["offset"][at[k]]).mean())
                for k, v in sets.items()}, "NLL train": None, "NLL test": None}]
    for head in ("gaussian", "vmf"):
        path = models / f"grasp_{head}.pt"
        if not path.is_file():
            continue
        model = load_model(path)
        row = {"model": {"gaussian": "Gaussian", "vmf": "von Mises-Fisher"}[head]}
        for k, v in sets.items():
            pred, _ = predict_offset(model, v)
            row[f"MSE {k}"] = float(squared_error(pred[at[k]], v["offset"][at[k]]).mean())
            row[f"NLL {k}"] = float(grasp_nll(model, v)[at[k]].mean())
        rows.append(row)
    md = write_table(rows, ["model", "MSE train", "MSE test", "NLL train", "NLL test"], out / "table2_graspability",
                     f"Table II: graspability {time_s:.1f} s before the grasp (MSE in m^2 of the wrist position)")
    log(md)
    object_rows = []
    if (models / "grasp_object.pt").is_file():
        scorer = load_model(models / "grasp_object.pt")
        test = sets["test"]
        with torch.no_grad():
            prob = torch.softmax(scorer(test["hist"], test["objects"], test["otypes"]), -1)
            with_gaze = _gaze_probs(models / OBJECT_GAZE_FILE, test, prob, test["hist"], test["objects"],
                                    test["otypes"])
        correct = prob.argmax(-1) == test["target_object"]
        t, acc = _by_tte(correct, test["tte"])
        _, confidence = _by_tte(prob.max(-1).values, test["tte"])
        ece = calibration_error(prob, test["target_object"])
        cols = ["time before grasp (s)", "object accuracy", "mean confidence"]
        columns = [t, acc, confidence]
        if with_gaze is not None:
            _, acc_g = _by_tte(with_gaze.argmax(-1) == test["target_object"], test["tte"])
            cols.append("object accuracy with gaze")
            columns.append(acc_g)
        object_rows = [dict(zip(cols, map(float, row))) for row in zip(*columns)]
        write_table(object_rows, cols, out / "object_accuracy",
                    f"Which object: accuracy and confidence of the object head on {_who(people)}, without eye "
                    f"gaze (and of {OBJECT_GAZE_FILE} with it, where the data has gaze; expected calibration error "
                    f"without gaze over all times: {ece:.3f})")
        at_time = float(acc[np.argmin(np.abs(t - time_s))])
        log(f"next-object accuracy at {time_s:.1f} s before the grasp: {at_time:.3f}; expected calibration error {ece:.3f}")
        if with_gaze is not None:
            log(f"with gaze: next-object accuracy {float(acc_g[np.argmin(np.abs(t - time_s))]):.3f} at {time_s:.1f} s; "
                f"expected calibration error {calibration_error(with_gaze, test['target_object']):.3f}")
    return {"rows": rows, "object": object_rows}
