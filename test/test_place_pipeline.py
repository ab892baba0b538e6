"""``train place|grasp|motion`` and ``evaluate place|grasp|motion`` end to end on a tiny generated dataset."""

from __future__ import annotations

import csv
import json
import math

import pytest

from affordance_predictor.cli.main import main
from affordance_predictor.models.checkpoint import load_checkpoint


@pytest.fixture(scope="module")
def tiny_data(tmp_path_factory):
    out = tmp_path_factory.mktemp("tiny_place")
    data = out / "data"
    # Four people: the first three train, the fourth is held out.
    assert main(["simulate", "--out", str(data), "--participants", "4", "--minutes", "1.5", "--seed", "3"]) == 0
    return out


def test_train_and_evaluate_place(tiny_data):
    data, models, ev = tiny_data / "data", tiny_data / "models", tiny_data / "eval"
    assert main(["train", "place", "--data", str(data), "--out", str(models), "--epochs", "2",
                 "--variants", "transfer_penalty_free", "mlp_penalty_free", "--threads", "1"]) == 0
    for name in ("place_autoencoder", "place_transfer_penalty_free", "place_mlp_penalty_free", "place_surface"):
        assert (models / f"{name}.pt").is_file(), name
    assert json.loads((models / "place_training.json").read_text())["epochs"] == 2
    assert main(["evaluate", "place", "--data", str(data), "--models", str(models), "--out", str(ev)]) == 0
    place = ev / "place"
    rows = {r["model"]: r for r in csv.DictReader(open(place / "table1_placeability.csv"))}
    free_models = {"MDN + transfer + penalty + free-space means", "MDN, no plane features + penalty + free-space means"}
    assert set(rows) == {"heuristic baseline"} | free_models
    for name in free_models:
        free = rows[name]
        assert 0.0 < float(free["MSE test"]) < 1.0 and float(free["NLL test"]) == float(free["NLL test"])
        # The model keeps its kernel means clear of the objects on the surface, trained or not.
        assert float(free["valid test"]) > 0.9, name
    surface = list(csv.DictReader(open(place / "surface_accuracy.csv")))
    assert surface and all(float(r["piece of furniture accuracy"]) >= float(r["surface accuracy"]) for r in surface)
    # The most likely surface's probability is at least the true one's, and at least 1/7 (seven surfaces).
    assert all(1.0 >= float(r["mean confidence"]) >= float(r["mean probability of the true surface"]) >= 0.0
               and float(r["mean confidence"]) >= 1 / 7 - 1e-6 for r in surface)
    for png in ("valid_rate_over_time.png", "surface_accuracy.png", "mdn_densities.png"):
        assert (place / png).stat().st_size > 1000, png
    # Every held-out window falls in one task-context class.
    by_context = list(csv.DictReader(open(place / "surface_by_context.csv")))
    assert by_context and abs(sum(float(r["share of windows"]) for r in by_context) - 1.0) < 1e-6
    rates = [float(v) for r in by_context for k, v in r.items() if ": surface right" in k]
    assert rates and all(0.0 <= x <= 1.0 for x in rates if x == x)


def test_surface_heads_by_task_context():
    """Classes of (picked up from, last placement, goes to), how often the training windows of a
    context go there, and each head's accuracy and probability of the true surface per band."""
    import torch

    from affordance_predictor.affordance.evaluate import context_classes, context_rows

    is_table = [True, False, False]
    train = context_classes(torch.tensor([[1, 0], [1, 0], [1, 0], [2, 0]]), torch.tensor([0, 0, 0, 1]), is_table)
    assert train == [("storage", "table", "table")] * 3 + [("storage", "table", "storage")]
    test = context_classes(torch.tensor([[1, 0], [2, 0], [-1, -1]]), torch.tensor([0, 2, 0]), is_table)
    assert test == [("storage", "table", "table"), ("storage", "table", "storage"), ("unknown", "none yet", "table")]
    probs = torch.tensor([[0.9, 0.1, 0.0], [0.6, 0.1, 0.3], [0.2, 0.8, 0.0]])
    tte = torch.tensor([1.5, 1.0, 3.0])
    rows = {r["picked up from / last placement / goes to"]: r
            for r in context_rows(train, test, tte, {"h": probs}, torch.tensor([0, 2, 0]))}
    misled = rows["storage / table / storage"]
    assert misled["windows"] == 1 and misled["training windows of that context going there"] == 0.25
    assert misled["h: surface right 0.5-1.5 s"] == 0.0
    assert abs(misled["h: p of the true surface 0.5-1.5 s"] - 0.3) < 1e-6
    # A window 1.5 s before its placement is in the first band only.
    assert rows["storage / table / table"]["h: surface right 0.5-1.5 s"] == 1.0
    assert math.isnan(rows["storage / table / table"]["h: surface right 1.5-4 s"])
    # A context no training window had.
    unseen = rows["unknown / none yet / table"]
    assert math.isnan(unseen["training windows of that context going there"])
    assert unseen["h: surface right 1.5-4 s"] == 0.0 and abs(unseen["h: p of the true surface 1.5-4 s"] - 0.2) < 1e-6


def test_train_place_can_leave_the_surface_head_to_train_heads(tiny_data):
    models = tiny_data / "models_no_surface"
    assert main(["train", "place", "--data", str(tiny_data / "data"), "--out", str(models), "--epochs", "1",
                 "--variants", "mlp_penalty_free", "mlp_penalty_free_gaze", "--no-surface", "--threads", "1"]) == 0
    assert (models / "place_mlp_penalty_free.pt").is_file()
    # The generated people have eye gaze: the MDN that reads it is trained too.
    assert load_checkpoint(models / "place_mlp_penalty_free_gaze.pt", "place_mdn")["config"]["gaze"] is True
    assert not (models / "place_surface.pt").exists()
    assert "surface" not in json.loads((models / "place_training.json").read_text())["seconds"]


def test_evaluate_motion_with_the_shipped_weights(tiny_data):
    """The Table III evaluation runs every shipped model, the placeability one with the objects on
    the surface, through to its tables."""
    ev = tiny_data / "eval_motion"
    assert main(["evaluate", "motion", "--data", str(tiny_data / "data"), "--out", str(ev), "--max-events", "2",
                 "--threads", "1"]) == 0
    rows = list(csv.DictReader(open(ev / "motion" / "table3_all.csv")))
    names = {r["prediction"] for r in rows}
    assert {"VRED", "ours (expected)", "ours (wrist goal only)", "oracle goal", "oracle goal and stance"} <= names
    assert all(float(r["1500 ms"]) >= 0.0 for r in rows)


def test_train_motion_trains_vred_contact_and_stance(tiny_data):
    """``train motion`` trains VRED for ``--epochs`` and then the time-to-contact and stance models
    for their own epochs; ``train stance`` takes ``--epochs`` for itself; ``train vred`` trains
    VRED alone."""
    data, models = tiny_data / "data", tiny_data / "motion_models"
    assert main(["train", "motion", "--data", str(data), "--out", str(models), "--epochs", "1", "--threads", "1"]) == 0
    from affordance_predictor.motion.contact import CONTACT_EPOCHS
    from affordance_predictor.motion.stance import STANCE_EPOCHS, load_stance

    assert json.loads((models / "motion_training.json").read_text())["epochs"] == 1
    assert json.loads((models / "contact_training.json").read_text())["epochs"] == CONTACT_EPOCHS
    stance = json.loads((models / "stance_training.json").read_text())
    assert stance["epochs"] == STANCE_EPOCHS and stance["validation"]["true goal"]["mean"] < 0.3
    load_stance(models / "motion_stance.pt")
    again = tiny_data / "stance_only"
    assert main(["train", "stance", "--data", str(data), "--out", str(again), "--epochs", "2", "--threads", "1"]) == 0
    assert json.loads((again / "stance_training.json").read_text())["epochs"] == 2
    assert not (again / "motion_vred.pt").exists() and not (again / "motion_contact.pt").exists()
    vred_only = tiny_data / "vred_only"
    assert main(["train", "vred", "--data", str(data), "--out", str(vred_only), "--epochs", "1", "--threads", "1"]) == 0
    assert sorted(p.name for p in vred_only.glob("*.pt")) == ["motion_vred.pt", "motion_vred.state.pt"]


def test_train_path_plain_trains_the_path_model_without_gaze(tiny_data):
    """``train path --variants plain`` writes the path model for streams without gaze alone,
    trained with every window's gaze left out; an unknown variant is refused."""
    data, models = tiny_data / "data", tiny_data / "path_plain"
    assert main(["train", "path", "--variants", "plain", "--data", str(data), "--out", str(models), "--epochs", "1",
                 "--threads", "1"]) == 0
    assert sorted(p.name for p in models.glob("*.pt")) == ["motion_path_plain.pt", "motion_path_plain.state.pt"]
    assert load_checkpoint(models / "motion_path_plain.pt")["config"]["gaze_dropout"] == 1.0
    record = json.loads((models / "path_plain_training.json").read_text())
    assert record["epochs"] == 1 and record["validation"]["corrected base m"] > 0
    assert main(["train", "path", "--variants", "blind", "--data", str(data), "--out", str(models)]) != 0


def _train_twice(train, names, tiny_data, tag):
    """Train twice, from two different global random states; -> the two runs' state dicts."""
    import torch

    weights = []
    for i, before in enumerate((1, 2)):
        torch.manual_seed(before)
        torch.rand(7)
        out = tiny_data / f"repro_{tag}_{i}"
        train(tiny_data / "data", out)
        weights.append({name: torch.load(out / f"{name}.pt", weights_only=True)["state_dict"] for name in names})
    return weights


@pytest.mark.parametrize("what", ["place", "grasp", "motion", "contact", "stance"])
def test_training_is_reproducible_whatever_ran_before(tiny_data, what):
    """The same seed gives the same weights bit for bit (the map autoencoder's included), even
    when the process's random state differs before training starts."""
    import torch

    from affordance_predictor.affordance.pipeline import train_grasp, train_place
    from affordance_predictor.motion.contact import train_contact
    from affordance_predictor.motion.pipeline import train_motion
    from affordance_predictor.motion.stance import train_stance

    quiet = {"log": lambda *a: None}
    train, names = {
        "place": (lambda d, o: train_place(d, o, ["transfer_penalty"], epochs=1, surface_epochs=1, **quiet),
                  ("place_autoencoder", "place_transfer_penalty", "place_surface")),
        "grasp": (lambda d, o: train_grasp(d, o, epochs=1, **quiet), ("grasp_gaussian", "grasp_vmf", "grasp_object")),
        "motion": (lambda d, o: train_motion(d, o, epochs=1, **quiet), ("motion_vred",)),
        "contact": (lambda d, o: train_contact(d, o, epochs=1, **quiet), ("motion_contact",)),
        "stance": (lambda d, o: train_stance(d, o, epochs=1, **quiet), ("motion_stance",)),
    }[what]
    first, second = _train_twice(train, names, tiny_data, what)
    for name, state in first.items():
        assert state.keys() == second[name].keys()
        assert all(torch.equal(state[k], second[name][k]) for k in state), name


def test_train_and_evaluate_grasp(tiny_data):
    data, models, ev = tiny_data / "data", tiny_data / "grasp_models", tiny_data / "eval_grasp"
    assert main(["train", "grasp", "--data", str(data), "--out", str(models), "--epochs", "2", "--threads", "1"]) == 0
    for name in ("grasp_gaussian", "grasp_vmf", "grasp_object"):
        assert (models / f"{name}.pt").is_file(), name
    assert main(["evaluate", "grasp", "--data", str(data), "--models", str(models), "--out", str(ev)]) == 0
    rows = {r["model"]: r for r in csv.DictReader(open(ev / "grasp" / "table2_graspability.csv"))}
    assert set(rows) == {"baseline (mean distance per type and surface)", "Gaussian", "von Mises-Fisher"}
    for name, row in rows.items():
        assert 0.0 < float(row["MSE test"]) < 1.0, name
    objects = list(csv.DictReader(open(ev / "grasp" / "object_accuracy.csv")))
    assert objects and all(0.0 <= float(r["object accuracy"]) <= 1.0 and 0.0 < float(r["mean confidence"]) <= 1.0
                           for r in objects)
