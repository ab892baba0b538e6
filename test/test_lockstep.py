"""Live = offline: ``evaluate --live`` starts the suite with sim time, replays a bag in lock-step
through it (each sample that starts a cycle waits for the predictor's answer), and the answers
must be the offline pass's predictions, on every cycle, also with the machine busy."""

from __future__ import annotations

import csv
import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from affordance_predictor.bags import read_bag_messages, record_bag
from affordance_predictor.scene import load_scene
from affordance_predictor.sim.person import sample_people
from affordance_predictor.sim.session import simulate_session


@pytest.fixture(scope="module")
def short_bag(tmp_path_factory):
    """12 s of a person nobody trained on, with grasps and placements in it."""
    scene = load_scene()
    session = simulate_session(scene, sample_people(3, 21)[2], 0.3, seed=21)
    out = tmp_path_factory.mktemp("live") / "short"
    record_bag(session, scene, out, start_s=2.0, duration_s=12.0, progress=False)
    return out


def _rows(path: Path) -> dict:
    with path.open() as f:
        return {(r["prediction"], r["joints"]): float(r["1500 ms"]) for r in csv.DictReader(f)}


def test_the_live_suite_predicts_exactly_what_the_offline_pass_predicts(short_bag, tmp_path):
    env = dict(os.environ, ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST", ROS_DOMAIN_ID=str(120 + os.getpid() % 80))
    exe = Path(sys.executable).parent / "evaluate"
    # With the machine busy: a CPU-bound job beside the replay, the suite and the offline pass.
    busy = subprocess.Popen([sys.executable, "-c", "while True: pass"])
    try:
        proc = subprocess.run([str(exe), str(short_bag), "--live", "--stride", "2", "--out", str(tmp_path)],
                              env=env, capture_output=True, text=True, timeout=600)
    finally:
        busy.kill()
        busy.wait()
    assert proc.returncode == 0, proc.stderr[-3000:]
    name = short_bag.name
    summary = json.loads((tmp_path / f"{name}_live_summary.json").read_text())
    # 12 s of bag, 1 s of history first, 1.5 s of future needed for scoring: ~190 scored cycles.
    assert summary["ticks"] >= 200 and summary["unanswered"] == 0 and summary["stale"] == 0, summary
    assert summary["compared"] >= 180 and summary["not_offline"] == 0, summary
    # Every compared cycle: the same trajectory, every key joint within 1e-6 m.
    assert summary["identical"] == summary["compared"], summary
    assert summary["max_key_joint_difference_m"] <= 1e-6, summary
    live = _rows(tmp_path / f"{name}_live.csv")
    for part in ("9 key joints (sum)", "right wrist"):
        assert live[("ours, live nodes", part)] == live[("ours, offline", part)], part
    preds = [m for _, _, m in read_bag_messages(tmp_path / f"{name}_live_predictions")]
    assert len(preds) == summary["predictions"]
    assert all(len(m.points) == 30 and len(m.joint_names) == 66 for m in preds[:50])
