"""Bag evaluation in lock-step: deterministic, complete tables and an output bag."""

from __future__ import annotations

import numpy as np
import pytest

from affordance_predictor.bags import BagError, read_bag_messages, record_bag
from affordance_predictor.evaluation.bag_eval import evaluate_bag
from affordance_predictor.resources import weights_dir
from affordance_predictor.scene import load_scene
from affordance_predictor.sim.person import sample_people
from affordance_predictor.sim.session import simulate_session


@pytest.fixture(scope="module")
def bag(tmp_path_factory):
    scene = load_scene()
    session = simulate_session(scene, sample_people(2, 4)[1], 0.3, seed=4)
    out = tmp_path_factory.mktemp("eval") / "bag"
    record_bag(session, scene, out, start_s=0.0, duration_s=8.0, progress=False)
    return scene, out


def test_two_runs_give_identical_numbers(bag, tmp_path):
    scene, path = bag
    a = evaluate_bag(path, scene, weights_dir(), tmp_path / "a", stride=4, log=lambda *_: None)
    b = evaluate_bag(path, scene, weights_dir(), tmp_path / "b", stride=4, log=lambda *_: None)
    assert a["rows"] == b["rows"]
    rows = {(r["prediction"], r["joints"]): r for r in a["rows"]}
    assert len(rows) == 8 and all(np.isfinite(r["1500 ms"]) for r in rows.values())
    # The oracle goal puts the wrist where it really is at 1.5 s.
    assert rows[("oracle goal", "right wrist")]["1500 ms"] < rows[("VRED", "right wrist")]["1500 ms"]
    assert (tmp_path / "a" / "bag_motion.md").is_file() and (tmp_path / "a" / "bag_motion.png").is_file()
    preds = [m for _, _, m in read_bag_messages(tmp_path / "a" / "bag_predictions")]
    assert preds and len(preds[0].points) == 30 and len(preds[0].joint_names) == 66


def test_too_short_bag(tmp_path):
    scene = load_scene()
    session = simulate_session(scene, sample_people(1, 5)[0], 0.1, seed=5)
    record_bag(session, scene, tmp_path / "short", duration_s=1.0, progress=False)
    with pytest.raises(BagError, match="at least 3 s"):
        evaluate_bag(tmp_path / "short", scene, weights_dir(), tmp_path / "out", log=lambda *_: None)
